"""A body: a tree of modules rooted at one core, laid out on the 2D grid and validated.

Frames: a module's x axis points away from its parent (out of the face it hangs on), z is up at the
core. A child's frame is ``R_parent @ Rz(face) @ Rx(rotation)``; the face's direction in the world is
``R_parent @ (cos face, sin face, 0)``. The core covers 3 x 3 grid cells centred on (0, 0); every other
module covers one cell, one step from its parent (two from the core's centre).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from morphevo.body.modules import FACE_ORDER, ActiveHinge, Brick, Core, Face, Module
from morphevo.errors import MorphevoError

#: The paper's module limit, core included (docs/paper-notes.md section 2).
MAX_MODULES = 30

#: Grid cells the core covers.
CORE_CELLS: frozenset[tuple[int, int]] = frozenset((i, j) for i in (-1, 0, 1) for j in (-1, 0, 1))


class BodyError(MorphevoError):
    """A body that cannot exist: overlapping modules, a module off the plane, too many modules."""


def rotation_z(angle: float) -> np.ndarray:
    """Integer rotation matrix about z by a multiple of pi/2."""
    c, s = round(math.cos(angle)), round(math.sin(angle))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.int64)


def rotation_x(degrees: int) -> np.ndarray:
    """Integer rotation matrix about x by a multiple of 90 degrees."""
    angle = math.radians(degrees)
    c, s = round(math.cos(angle)), round(math.sin(angle))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.int64)


@dataclass(frozen=True)
class Placement:
    """Where one module sits: its path from the core, its parent, its grid cell and its frame."""

    module: Module
    path: str
    index: int
    parent: int | None
    face: Face | None
    cell: tuple[int, int]
    orientation: np.ndarray
    depth: int

    @property
    def direction(self) -> tuple[int, int]:
        """The module's outward x axis projected on the grid (unit step)."""
        return int(self.orientation[0, 0]), int(self.orientation[1, 0])

    @property
    def bends_in_plane(self) -> bool:
        """True for a hinge whose axis is vertical (it swings in the horizontal plane)."""
        return abs(int(self.orientation[2, 1])) == 1


def _iter_children(module: Module) -> Iterator[tuple[Face, Module]]:
    """Children in depth-first attachment order (FRONT, BACK, RIGHT, LEFT)."""
    for face in FACE_ORDER:
        if face in module.children:
            yield face, module.children[face]


class Body:
    """A validated body: one core, modules in distinct grid cells on the core's horizontal plane.

    ``placements`` lists every module in depth-first order (the core first); ``hinges`` the active
    hinges in that order, which is the order of the brain's oscillators and the model's actuators.
    """

    def __init__(self, core: Core, max_modules: int | None = MAX_MODULES) -> None:
        if not isinstance(core, Core):
            raise BodyError(f"a body's root must be a core, not a {type(core).__name__}")
        self.core = core
        self.max_modules = max_modules
        self.placements: tuple[Placement, ...] = tuple(self._layout())

    def _layout(self) -> list[Placement]:
        """Place every module, depth-first pre-order, refusing overlaps and off-plane modules."""
        identity = np.eye(3, dtype=np.int64)
        placed = [Placement(self.core, "core", 0, None, None, (0, 0), identity, 0)]
        taken: dict[tuple[int, int], str] = dict.fromkeys(CORE_CELLS, "core")
        stack = [(face, child, 0) for face, child in reversed(list(_iter_children(self.core)))]
        while stack:
            face, child, parent_index = stack.pop()
            parent = placed[parent_index]
            path = f"{parent.path}/{face.key}"
            if face not in parent.module.FACES:
                raise BodyError(f"{parent.path}: a {parent.module.KIND} has no {face.key} face")
            if isinstance(child, Core):
                raise BodyError(f"{path}: a body has exactly one core")
            if child.rotation % 90 != 0:
                raise BodyError(f"{path}: rotation {child.rotation} is not a multiple of 90")
            world = parent.orientation @ rotation_z(face.value)
            if world[2, 0] != 0:
                raise BodyError(f"{path}: {child.KIND} leaves the core's horizontal plane")
            step = 2 if parent.parent is None else 1
            cell = (parent.cell[0] + step * int(world[0, 0]), parent.cell[1] + step * int(world[1, 0]))
            if cell in taken:
                raise BodyError(f"{path}: {child.KIND} overlaps {taken[cell]} in grid cell {cell}")
            taken[cell] = path
            if self.max_modules is not None and len(placed) >= self.max_modules:
                raise BodyError(f"body has more modules than the limit of {self.max_modules}")
            orientation = world @ rotation_x(child.rotation)
            placement = Placement(
                child, path, len(placed), parent_index, face, cell, orientation, parent.depth + 1
            )
            placed.append(placement)
            stack.extend((f, c, placement.index) for f, c in reversed(list(_iter_children(child))))
        return placed

    @cached_property
    def hinges(self) -> tuple[Placement, ...]:
        """Active hinges in depth-first order."""
        return tuple(p for p in self.placements if isinstance(p.module, ActiveHinge))

    @cached_property
    def bricks(self) -> tuple[Placement, ...]:
        """Bricks in depth-first order."""
        return tuple(p for p in self.placements if isinstance(p.module, Brick))

    @property
    def num_modules(self) -> int:
        """Modules including the core."""
        return len(self.placements)

    @property
    def mass(self) -> float:
        """Sum of the modules' masses."""
        return sum(p.module.MASS for p in self.placements)

    def cells(self) -> dict[tuple[int, int], Placement]:
        """Every occupied grid cell and the module in it (the core fills its 3 x 3 cells)."""
        out = {cell: self.placements[0] for cell in CORE_CELLS}
        out.update((p.cell, p) for p in self.placements[1:])
        return out

    def children_of(self, index: int) -> list[int]:
        """Indices of the placements whose parent is ``index``, in attachment order."""
        return [p.index for p in self.placements if p.parent == index]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Body) and self.core == other.core

    def __repr__(self) -> str:
        return f"Body({self.num_modules} modules, {len(self.hinges)} hinges)"
