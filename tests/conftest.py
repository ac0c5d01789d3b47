"""Shared test helpers: a strategy for random body trees in dict form, a constant-target brain."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from morphevo.sim.controller import Sensors

#: Faces each kind has.
_FACES = {
    "core": ("front", "back", "right", "left"),
    "brick": ("front", "right", "left"),
    "hinge": ("front",),
}
#: One defect a body file must refuse, planted in a random module (or none).
_DEFECTS = {
    "kind": lambda node: node.update(type="wheel"),
    "face": lambda node: node["children"].update(top={"type": "brick"}),
    "rotation": lambda node: node.update(rotation=45),
    "core": lambda node: node.update(type="core"),
}


@st.composite
def body_trees(draw, max_modules: int = 16) -> dict:
    """Random body trees in body-file form: a core and up to ``max_modules`` bricks and hinges below it.

    Random growth makes some overlap or leave the plane; a third carry one planted defect as well
    (an unknown kind or face, a rotation of 45 degrees, a second core).
    """
    budget = [draw(st.integers(0, max_modules))]
    nodes: list[dict] = []

    def grow(kind: str) -> dict:
        node: dict = {"type": kind, "children": {}}
        if kind != "core" and draw(st.booleans()):
            node["rotation"] = draw(st.sampled_from([0, 90, 180, 270]))
        for face in _FACES[kind]:
            if budget[0] > 0 and draw(st.integers(0, 2)) > 0:
                budget[0] -= 1
                node["children"][face] = grow(draw(st.sampled_from(["brick", "hinge", "hinge"])))
        nodes.append(node)
        return node

    tree = grow("core")
    defect = draw(st.sampled_from([None, None, *_DEFECTS]))
    if defect is not None:
        _DEFECTS[defect](draw(st.sampled_from(nodes)))
    return tree


class ConstantController:
    """Holds every hinge at one target and records what it sensed; reports s = t when asked to."""

    def __init__(self, targets: np.ndarray, report_s: bool) -> None:
        self.targets = targets
        self.report_s = report_s
        self.sensed: list[Sensors] = []

    @property
    def sensory_value(self) -> float:
        return self.sensed[-1].t if self.report_s else math.nan

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        self.sensed.append(sensors)
        return self.targets


class ConstantBrain:
    """A brain whose controllers hold constant targets; keeps its last controller for inspection."""

    def __init__(self, targets, report_s: bool = False) -> None:
        self.targets = np.asarray(targets, dtype=float)
        self.report_s = report_s
        self.last: ConstantController | None = None

    @property
    def num_hinges(self) -> int:
        return len(self.targets)

    def controller(self) -> ConstantController:
        self.last = ConstantController(self.targets, self.report_s)
        return self.last
