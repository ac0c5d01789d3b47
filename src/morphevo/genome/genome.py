"""A genome: a body genotype (the paper's GRN, or a module tree) and a brain genotype (CPPN), and the
phenotype they develop into."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from morphevo.body.body import Body
from morphevo.brain.cpg import CpgBrain, check_dynamics, hinge_neighbourhood
from morphevo.genome.cppn import Cppn, mutate_brain, query_channel, query_weights, random_brain_genotype
from morphevo.genome.grn import BodyGenotype, crossover_body, develop_body, mutate_body, random_body_genotype
from morphevo.genome.tree import TreeGenotype, mutate_tree

#: Probability that a child is mutated (docs/paper-notes.md section 2).
MUTATION_PROBABILITY = 0.9


@dataclass(frozen=True)
class Genome:
    """One individual's heritable material: the body's GRN (or its module tree, ``morphevo.genome.tree``)
    and the brain's CPPN."""

    body: BodyGenotype | TreeGenotype
    brain: Cppn


def random_genome(rng: np.random.Generator, *, with_channel: bool = False) -> Genome:
    """A random body genotype (resampled until its body has a hinge, see ``random_body_genotype``), then
    a random brain genotype (``with_channel``: with the sensory channel output), both from ``rng``."""
    return Genome(random_body_genotype(rng), random_brain_genotype(rng, with_channel=with_channel))


def mutate(
    genome: Genome,
    rng: np.random.Generator,
    probability: float = MUTATION_PROBABILITY,
    body_probability: float = 1.0,
) -> Genome:
    """With ``probability``, one body mutation and one brain mutation; otherwise the genome unchanged.

    With ``body_probability`` below 1 the body is mutated only with that probability (one more draw),
    the brain always: the body changes less often than the brain (docs/evolution.md, "Bodies as trees").
    """
    if rng.random() >= probability:
        return genome
    body = genome.body
    if body_probability >= 1.0 or rng.random() < body_probability:
        body = mutate_tree(body, rng) if isinstance(body, TreeGenotype) else mutate_body(body, rng)
    return Genome(body, mutate_brain(genome.brain, rng))


def crossover(parent1: Genome, parent2: Genome, rng: np.random.Generator) -> Genome:
    """The GRN bodies crossed over (a tree body is parent 1's); the brain is parent 1's (the reference
    never crosses brains)."""
    if isinstance(parent1.body, TreeGenotype) or isinstance(parent2.body, TreeGenotype):
        return Genome(parent1.body, parent1.brain)
    return Genome(crossover_body(parent1.body, parent2.body, rng), parent1.brain)


def tree_genome(body: Body, rng: np.random.Generator, *, with_channel: bool = False) -> Genome:
    """A genome whose body genotype is ``body`` as a module tree and whose brain is random (as
    ``random_genome``'s, from ``rng``)."""
    return Genome(TreeGenotype.of(body), random_brain_genotype(rng, with_channel=with_channel))


def cpg_weights(brain: Cppn, body: Body) -> np.ndarray:
    """(n, n) coupling weights ``w[j, i]`` from hinge j into hinge i, the CPPN queried with their grid
    cells for every pair within 2 hops (the diagonal: one cell twice); zero elsewhere."""
    mask = hinge_neighbourhood(body)
    cells = np.array([hinge.cell for hinge in body.hinges], dtype=float).reshape(-1, 2)
    sources, targets = np.nonzero(mask)
    weights = np.zeros(mask.shape)
    weights[sources, targets] = query_weights(brain, cells[sources], cells[targets])
    return weights


def sensory_channel(brain: Cppn, body: Body) -> np.ndarray | None:
    """The (n,) sensory channel v, v_i the CPPN's channel output at hinge i's grid cell (given twice),
    or None for a CPPN without the channel (the paper's: s enters the input hinge only)."""
    if not brain.with_channel:
        return None
    cells = np.array([hinge.cell for hinge in body.hinges], dtype=float).reshape(-1, 2)
    return query_channel(brain, cells)


def develop(genome: Genome, dynamics: str = "continuous", body: Body | None = None) -> tuple[Body, CpgBrain]:
    """The phenotype: the body the GRN grows or the tree is (or ``body``, a fixed one, whatever the
    genotype says) and a CPG
    brain whose weights (and, for a CPPN with the channel, sensory channel) the CPPN gives on it,
    running ``dynamics`` (one of ``morphevo.brain.cpg.DYNAMICS``; docs/cpg.md)."""
    dynamics = check_dynamics(dynamics)
    if body is None:
        body = genome.body.develop() if isinstance(genome.body, TreeGenotype) else develop_body(genome.body)
    channel = sensory_channel(genome.brain, body)
    return body, CpgBrain(cpg_weights(genome.brain, body), dynamics=dynamics, input_weights=channel)
