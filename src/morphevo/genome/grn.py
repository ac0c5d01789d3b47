"""The body genotype: a gene regulatory network grown into a body (docs/genotypes.md).

After Bongard's artificial ontogeny as adapted by Miras. The genome is a list of floats in [0, 1];
``g[0]`` is the concentration threshold for placing a module, the rest is read left to right: a value
below 0.8 is a promoter and the 6 values after it form a gene ``[regulator_tf, regulator_min,
regulator_max, product_tf, amount, site]``. Transcription factors (TFs) are labelled by bins of 0.2
(TF1, TF2 regulatory; TF3 brick, TF4 hinge, TF5 rotation), sites by bins of 0.25 (FRONT, RIGHT, BACK,
LEFT: quarter turns about the vertical, so a site's index is also its face's).

Development starts from one cell, the core, and runs 100 steps; every cell is a module. Its rules,
constants and the choices where the reference was vague are listed in ``docs/genotypes.md``.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from morphevo.body.body import CORE_CELLS, MAX_MODULES, Body
from morphevo.body.modules import ActiveHinge, Brick, Core, Face, Module
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_BODY_GENES

#: A genome value below this starts a gene.
PROMOTER_THRESHOLD = 0.8
#: Values in a gene after its promoter.
GENE_LENGTH = 6
#: Length of a random genome: the threshold g[0] and 150 values.
RANDOM_GENOME_LENGTH = 151
#: Random genomes drawn at most until one grows a body with a hinge (most plain draws have none).
INIT_TRIES = 100
#: Upper bin edges of the TF labels TF1..TF5 (bins of 0.2).
TF_EDGES = (0.2, 0.4, 0.6, 0.8)
NUM_TFS = len(TF_EDGES) + 1
#: TF indices (TF1, TF2 are regulatory only).
BRICK_TF, HINGE_TF, ROTATION_TF = 2, 3, 4
#: Upper bin edges of the diffusion sites FRONT, RIGHT, BACK, LEFT (bins of 0.25).
SITE_EDGES = (0.25, 0.5, 0.75)
NUM_SITES = len(SITE_EDGES) + 1
BACK_SITE = 2
#: Development steps, and the divisor of a gene's amount per step of expression.
DEVELOPMENT_STEPS = 100
INCREASE_SCALING = 100.0
#: Concentration lost per site and step, and moved per step to a neighbouring site / cell.
DECAY = 0.005
INTRA_DIFFUSION = DECAY / 2
INTER_DIFFUSION = INTRA_DIFFUSION / 8
#: A hinge is rotated 90 degrees when the rotation TF's total exceeds this.
ROTATION_THRESHOLD = 0.5
#: Unit grid steps of the quarter-turn headings 0..3 (Body's convention: FRONT +x, RIGHT +y).
_STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))


def _site(face: Face) -> int:
    """The site index (quarter turns) of a face."""
    return round(face.value / (math.pi / 2)) % NUM_SITES


class Gene(NamedTuple):
    """One parsed gene: expressed while the regulator's total lies in ``[low, high]``."""

    regulator: int
    low: float
    high: float
    product: int
    amount: float
    site: int


@dataclass(frozen=True)
class BodyGenotype:
    """The GRN genome: ``genes[0]`` is the placement threshold, the rest holds promoters and genes."""

    genes: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.genes) > MAX_BODY_GENES:
            raise MorphevoError(
                f"body genome has {len(self.genes)} values, more than the limit of {MAX_BODY_GENES}"
            )
        values = tuple(float(g) for g in self.genes)
        for index, value in enumerate(values):
            if not 0.0 <= value <= 1.0:
                raise MorphevoError(f"body gene {index} is {value!r}, not a number in [0, 1]")
        object.__setattr__(self, "genes", values)


def _promoter_positions(values: tuple[float, ...]) -> list[int]:
    """Where genes start in ``values`` (the genome after g[0]): a value below 0.8 with at least 6 values
    after it; the gene's values are skipped."""
    positions: list[int] = []
    index = 0
    while index < len(values):
        if values[index] < PROMOTER_THRESHOLD and len(values) - 1 - index >= GENE_LENGTH:
            positions.append(index)
            index += GENE_LENGTH
        index += 1
    return positions


def parse_genes(genotype: BodyGenotype) -> list[Gene]:
    """The genes of ``g[1:]``, with TF and site labels and the regulation range ordered."""
    values = genotype.genes[1:]
    genes: list[Gene] = []
    for position in _promoter_positions(values):
        reg, v1, v2, product, amount, site = values[position + 1 : position + 1 + GENE_LENGTH]
        genes.append(
            Gene(
                bisect.bisect_right(TF_EDGES, reg),
                min(v1, v2),
                max(v1, v2),
                bisect.bisect_right(TF_EDGES, product),
                amount,
                bisect.bisect_right(SITE_EDGES, site),
            )
        )
    return genes


@dataclass
class _Cell:
    """A growing module: its TF concentrations per site (``None``: the TF is absent) and its place."""

    module: Module
    grid: tuple[int, int]
    heading: int
    roll: int
    tfs: list[list[float] | None] = field(default_factory=lambda: [None] * NUM_TFS)
    #: Site -> (neighbouring cell, its site): the parent at BACK, children at their faces.
    links: dict[int, tuple[_Cell, int]] = field(default_factory=dict)

    def total(self, tf: int) -> float:
        sites = self.tfs[tf]
        return 0.0 if sites is None else sum(sites)

    def holds(self, tf: int) -> list[float]:
        """The TF's sites, making it present (all zero) if it was absent."""
        sites = self.tfs[tf]
        if sites is None:
            sites = self.tfs[tf] = [0.0] * NUM_SITES
        return sites


class _Development:
    """One run of development: ``grow()`` builds the module tree under ``root``."""

    def __init__(self, genotype: BodyGenotype) -> None:
        self.genes = parse_genes(genotype)
        self.threshold = genotype.genes[0] if genotype.genes else math.inf  # no genome, no growth
        self.by_product = [[g for g in self.genes if g.product == tf] for tf in range(NUM_TFS)]
        self.root = Core()
        self.core = _Cell(self.root, (0, 0), 0, 0)
        self.cells = [self.core]
        self.taken = set(CORE_CELLS)

    def _regulated(self, cell: _Cell, gene: Gene) -> bool:
        """True when the cell holds the gene's regulator with a total in the gene's range."""
        return cell.tfs[gene.regulator] is not None and gene.low <= cell.total(gene.regulator) <= gene.high

    def _express(self, cell: _Cell) -> None:
        """A new cell expresses every regulated gene once, in genome order, adding its full amount."""
        for gene in self.genes:
            if self._regulated(cell, gene):
                cell.holds(gene.product)[gene.site] += gene.amount

    def grow(self) -> None:
        """Maternal injection, then 100 steps over the cells alive at each step's start, oldest first."""
        if not self.genes:
            return
        first = self.genes[0]
        self.core.tfs[first.regulator] = [first.low / NUM_SITES] * NUM_SITES
        self._express(self.core)
        for _ in range(DEVELOPMENT_STEPS):
            for cell in self.cells[:]:
                for tf in range(NUM_TFS):
                    if cell.tfs[tf] is not None:
                        self._increase(cell, tf)
                        self._diffuse(cell, tf)
                self._place(cell)
                if len(self.cells) == MAX_MODULES:
                    return
                for sites in cell.tfs:
                    if sites is not None:
                        sites[:] = [max(0.0, c - DECAY) for c in sites]

    def _increase(self, cell: _Cell, tf: int) -> None:
        """Each regulated gene making ``tf`` adds amount / 100 at its site."""
        for gene in self.by_product[tf]:
            if self._regulated(cell, gene):
                cell.tfs[tf][gene.site] += gene.amount / INCREASE_SCALING

    def _diffuse(self, cell: _Cell, tf: int) -> None:
        """Within the cell, each site passes 0.0025 to its right then its left neighbour site (while it
        holds that much); then each linked site passes 0.0003125 to the neighbouring cell."""
        sites = cell.tfs[tf]
        for ds in range(NUM_SITES):
            for other in ((ds + 1) % NUM_SITES, (ds - 1) % NUM_SITES):
                if sites[ds] >= INTRA_DIFFUSION:
                    sites[ds] -= INTRA_DIFFUSION
                    sites[other] += INTRA_DIFFUSION
        for ds in range(NUM_SITES):
            if ds in cell.links and sites[ds] >= INTER_DIFFUSION:
                neighbour, their_site = cell.links[ds]
                sites[ds] -= INTER_DIFFUSION
                neighbour.holds(tf)[their_site] += INTER_DIFFUSION

    def _place(self, cell: _Cell) -> None:
        """Grow a brick or hinge (the stronger TF, tie -> brick) on the free site where it is highest,
        when its total exceeds g[0] and the grid cell there is free."""
        brick, hinge = cell.total(BRICK_TF), cell.total(HINGE_TF)
        tf = BRICK_TF if brick >= hinge else HINGE_TF
        if max(brick, hinge) <= self.threshold:
            return
        free = [_site(face) for face in cell.module.FACES if face not in cell.module.children]
        if not free:
            return
        site = max(free, key=lambda s: (cell.tfs[tf][s], -s))
        heading = (cell.heading + site) % NUM_SITES
        stride = 2 if cell is self.core else 1
        dx, dy = _STEPS[heading]
        grid = (cell.grid[0] + stride * dx, cell.grid[1] + stride * dy)
        if grid in self.taken:
            return
        if tf == HINGE_TF:
            rotation = 90 if cell.total(ROTATION_TF) > ROTATION_THRESHOLD else 0
            module: Module = ActiveHinge(rotation=rotation)
        else:
            rotation = -cell.roll % 360
            module = Brick(rotation=rotation)
        face = next(f for f in cell.module.FACES if _site(f) == site)
        cell.module.children[face] = module
        child = _Cell(module, grid, heading, (cell.roll + rotation) % 360)
        for tf_index, sites in enumerate(cell.tfs):
            if sites is None:
                continue
            inherited = child.holds(tf_index)
            if sites[site] > 0:
                sites[site] /= 2
                inherited[BACK_SITE] = sites[site]
        cell.links[site] = (child, BACK_SITE)
        child.links[BACK_SITE] = (cell, site)
        self._express(child)
        self.cells.append(child)
        self.taken.add(grid)


def develop_body(genotype: BodyGenotype) -> Body:
    """Grow the body a genome encodes (deterministic; a genome without genes gives a lone core)."""
    development = _Development(genotype)
    development.grow()
    return Body(development.root)


def random_body_genotype(
    rng: np.random.Generator, *, length: int = RANDOM_GENOME_LENGTH, tries: int = INIT_TRIES
) -> BodyGenotype:
    """``length`` uniform values rounded to two decimals, drawn again (``tries`` draws at most) until
    the body has a hinge; the last draw stands if none has. ``tries=1`` is the reference's plain draw."""

    def draw() -> BodyGenotype:
        return BodyGenotype(tuple(round(v, 2) for v in rng.random(length).tolist()))

    genotype = draw()
    for _ in range(tries - 1):
        if develop_body(genotype).hinges:
            break
        genotype = draw()
    return genotype


def mutate_body(genotype: BodyGenotype, rng: np.random.Generator) -> BodyGenotype:
    """One of perturb (+N(0, 0.1), rounded, clipped to [0, 1]), delete, insert (a uniform value) or swap
    (with another uniform position), at a uniform position; drawn among those the length allows (no
    insert at ``MAX_BODY_GENES`` values)."""
    genes = list(genotype.genes)
    if not genes:
        operators = ["insert"]
    else:
        operators = ["perturb", "delete"] + ["insert"] * (len(genes) < MAX_BODY_GENES)
        operators += ["swap"] * (len(genes) > 1)
    operator = operators[rng.integers(len(operators))]
    position = int(rng.integers(len(genes) + (operator == "insert")))
    if operator == "perturb":
        genes[position] = float(np.clip(round(genes[position] + rng.normal(0.0, 0.1), 2), 0.0, 1.0))
    elif operator == "delete":
        del genes[position]
    elif operator == "insert":
        genes.insert(position, round(float(rng.random()), 2))
    else:
        other = (position + 1 + int(rng.integers(len(genes) - 1))) % len(genes)
        genes[position], genes[other] = genes[other], genes[position]
    return BodyGenotype(tuple(genes))


def crossover_body(parent1: BodyGenotype, parent2: BodyGenotype, rng: np.random.Generator) -> BodyGenotype:
    """Child threshold = mean of the parents'; then each parent's genome up to the end of a uniformly
    chosen gene (a parent without genes contributes nothing; two empty parents give an empty child).

    Parent 2's gene is chosen among those that keep the child within ``MAX_BODY_GENES`` values (none
    fits: it contributes nothing); below the bound this is every gene, so the draw is the plain one.
    """
    thresholds = [p.genes[0] for p in (parent1, parent2) if p.genes]
    if not thresholds:
        return BodyGenotype(())
    child = [sum(thresholds) / len(thresholds)]
    for parent in (parent1, parent2):
        values = parent.genes[1:]
        room = MAX_BODY_GENES - len(child)
        positions = [p for p in _promoter_positions(values) if p + 1 + GENE_LENGTH <= room]
        if positions:
            cut = positions[int(rng.integers(len(positions)))]
            child.extend(values[: cut + 1 + GENE_LENGTH])
    return BodyGenotype(tuple(child))
