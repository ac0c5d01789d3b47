"""Morphological measures of a body on its 2D grid (docs/paper-notes.md section 7).

The grid is ``Body.cells()``: the core fills 3 x 3 cells centred on (0, 0), every other module one cell.
Notation: n modules including the core, B bricks, H hinges, D x W the bounding box of the occupied
cells (D along the core's front-back axis, W along its right-left axis), L_f the attachment length of
core face f. The nine measures of the paper are ``PAPER_MEASURES``; ``compute_measures`` returns them
followed by the corrected surface and the plain descriptive measures, all as floats.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from morphevo.body.body import Body
from morphevo.body.modules import Brick

Cell = tuple[int, int]

#: The nine measures the paper's data carry, in the order of its CSV columns.
PAPER_MEASURES: tuple[str, ...] = (
    "attachment_length_max",
    "attachment_length_mean",
    "attachment_length_std",
    "joint_brick_ratio",
    "symmetry_incl_sum",
    "symmetry_excl_sum",
    "coverage",
    "branching",
    "surface",
)

#: The four mirrors of the symmetry measures, about the core's centre.
MIRRORS: dict[str, Callable[[Cell], Cell]] = {
    "main_diagonal": lambda c: (c[1], c[0]),
    "anti_diagonal": lambda c: (-c[1], -c[0]),
    "horizontal": lambda c: (c[0], -c[1]),
    "vertical": lambda c: (-c[0], c[1]),
}


def attachment_lengths(body: Body) -> list[int]:
    """L_f for each non-empty core face, in face order: modules on the longest chain hanging from f.

    A chain counts the module on the face itself, so one hinge on a face gives L_f = 1. The longest
    chain of a subtree is its depth, so branches below a brick do not add up.
    """
    lengths: dict[str, int] = {}
    for p in body.placements[1:]:
        face = p.path.split("/")[1]
        lengths[face] = max(lengths.get(face, 0), p.depth)
    return list(lengths.values())


def attachment_length_max(body: Body) -> float:
    """max_f L_f / (n - 1); 0 for a lone core."""
    lengths = attachment_lengths(body)
    return max(lengths) / (body.num_modules - 1) if lengths else 0.0


def attachment_length_mean(body: Body) -> float:
    """mean of L_f / (n - 1) over the non-empty core faces; 0 for a lone core."""
    lengths = attachment_lengths(body)
    return float(np.mean(lengths)) / (body.num_modules - 1) if lengths else 0.0


def attachment_length_std(body: Body) -> float:
    """std(L) / std([n - k, 1, ..., 1]) over the k non-empty faces (population stds, k - 1 ones).

    The divisor is the std of the most uneven spread of n - 1 modules over k faces, so the value lies
    in [0, 1]. 0 where the divisor is 0: a lone core, one used face (k = 1), or one module per face.
    """
    lengths = attachment_lengths(body)
    k = len(lengths)
    extreme = float(np.std([body.num_modules - k] + [1] * (k - 1))) if k else 0.0
    return float(np.std(lengths)) / extreme if extreme > 0 else 0.0


def joint_brick_ratio(body: Body) -> float:
    """((H - B) / (n - 1) + 1) / 2: 0 for bricks only, 1 for hinges only; 0 for a lone core."""
    if body.num_modules == 1:
        return 0.0
    return ((len(body.hinges) - len(body.bricks)) / (body.num_modules - 1) + 1) / 2


def _mirror_symmetry(cells: dict[Cell, str], mirror: Callable[[Cell], Cell], same_kind: bool) -> float:
    """Share of the non-empty cells off the mirror's axis whose mirror image is a match."""
    off_axis = matched = 0
    for cell, kind in cells.items():
        image = mirror(cell)
        if image == cell:
            continue
        off_axis += 1
        if image in cells and (not same_kind or cells[image] == kind):
            matched += 1
    return matched / off_axis


def _kinds(body: Body) -> dict[Cell, str]:
    return {cell: p.module.KIND for cell, p in body.cells().items()}


def symmetry_incl_sum(body: Body) -> float:
    """Sum over the four ``MIRRORS`` of 2 * #(mirrored pairs of the same module kind) / #(cells off axis).

    Cells on a mirror's axis are left out; counting both cells of a pair gives the factor 2. The core's
    own cells always count (6 off every axis, all matched), so each term lies in (0, 1] and the sum in
    (0, 4]; a lone core scores 4.
    """
    cells = _kinds(body)
    return sum(_mirror_symmetry(cells, mirror, same_kind=True) for mirror in MIRRORS.values())


def symmetry_excl_sum(body: Body) -> float:
    """As ``symmetry_incl_sum`` but any two non-empty cells match, whatever their kinds (so >= incl)."""
    cells = _kinds(body)
    return sum(_mirror_symmetry(cells, mirror, same_kind=False) for mirror in MIRRORS.values())


def bounding_box(body: Body) -> tuple[int, int]:
    """(D, W): the occupied cells' extent along the core's front-back (x) and right-left (y) axes."""
    xs, ys = zip(*body.cells(), strict=True)
    return max(xs) - min(xs) + 1, max(ys) - min(ys) + 1


def bounding_box_depth(body: Body) -> float:
    """D, cells along the core's front-back axis (3 for a lone core)."""
    return float(bounding_box(body)[0])


def bounding_box_width(body: Body) -> float:
    """W, cells along the core's right-left axis (3 for a lone core)."""
    return float(bounding_box(body)[1])


def proportion(body: Body) -> float:
    """min(D, W) / max(D, W): 1 for a square bounding box."""
    d, w = bounding_box(body)
    return min(d, w) / max(d, w)


def coverage(body: Body) -> float:
    """n / (D * W), the core counted once although it fills 9 cells (as published; 1/9 for a lone core)."""
    d, w = bounding_box(body)
    return body.num_modules / (d * w)


def branching(body: Body) -> float:
    """(#bricks with all 3 slots used + [all 4 core faces used]) / min(floor((n - 2) / 3), 1 + B).

    The divisor bounds how many fully branched modules n modules can hold, so the value lies in [0, 1].
    0 when n < 5 (nothing can branch fully).
    """
    n = body.num_modules
    if n < 5:
        return 0.0
    full = sum(len(p.module.children) == len(Brick.FACES) for p in body.bricks)
    full += len(body.core.children) == len(body.core.FACES)
    return full / min((n - 2) // 3, 1 + len(body.bricks))


def minimal_surface(cells: int) -> int:
    """Surface of ``cells`` unit cubes laid flat as squarely as possible: 2 N + 2 ceil(2 sqrt(N)).

    2 N for the tops and bottoms, plus the least perimeter of N unit squares (Harary and Harborth 1976).
    """
    return 2 * cells + 2 * (math.isqrt(4 * cells - 1) + 1)


def surface(body: Body) -> float:
    """Published variant: minimal_surface(n + 8) / (2 (D W + D + W)).

    n + 8 is the body's cell count (the core fills 9). The divisor is the surface of the whole D x W x 1
    bounding box, as if every cell in it were filled: that is how the paper's code counted, and the
    published values use it. 1 for a lone core; see ``surface_exposed`` for the body's true surface.
    """
    d, w = bounding_box(body)
    return minimal_surface(body.num_modules + 8) / (2 * (d * w + d + w))


def surface_exposed(body: Body) -> float:
    """Corrected variant: minimal_surface(n + 8) / (2 (n + 8) + P), P the cell sides facing an empty cell.

    The divisor is the true surface of the body's cells as unit cubes (tops, bottoms and exposed sides),
    so the value lies in (0, 1] and is 1 for a body laid out as squarely as possible (a lone core).
    """
    cells = body.cells()
    exposed = sum(
        (x + dx, y + dy) not in cells for x, y in cells for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
    )
    return minimal_surface(len(cells)) / (2 * len(cells) + exposed)


def num_modules(body: Body) -> float:
    """n, modules including the core."""
    return float(body.num_modules)


def num_bricks(body: Body) -> float:
    """B."""
    return float(len(body.bricks))


def num_hinges(body: Body) -> float:
    """H, active hinges (= oscillators)."""
    return float(len(body.hinges))


#: Every measure by name: the paper's nine first, then the rest.
MEASURES: dict[str, Callable[[Body], float]] = {
    "attachment_length_max": attachment_length_max,
    "attachment_length_mean": attachment_length_mean,
    "attachment_length_std": attachment_length_std,
    "joint_brick_ratio": joint_brick_ratio,
    "symmetry_incl_sum": symmetry_incl_sum,
    "symmetry_excl_sum": symmetry_excl_sum,
    "coverage": coverage,
    "branching": branching,
    "surface": surface,
    "surface_exposed": surface_exposed,
    "num_modules": num_modules,
    "num_bricks": num_bricks,
    "num_hinges": num_hinges,
    "bounding_box_depth": bounding_box_depth,
    "bounding_box_width": bounding_box_width,
    "proportion": proportion,
}


def compute_measures(body: Body) -> dict[str, float]:
    """Every measure of ``body``, keyed by name in ``MEASURES`` order (``PAPER_MEASURES`` first)."""
    return {name: float(measure(body)) for name, measure in MEASURES.items()}
