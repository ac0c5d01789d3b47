"""A body genotype that is the body itself: a module tree mutated by adding, removing and turning modules.

The paper grows bodies from a GRN (``morphevo.genome.grn``); a random GRN body rarely walks and is rarely
one a sensory channel can turn (docs/evolution.md, "Targeted locomotion"). A tree genotype starts from
a given body (a standard one, or an evolved agent's) and evolves it by small steps, so that co-evolution
can begin from bodies that brains are known to steer (``EvolutionSettings.initial_bodies``). One
mutation is one of, drawn uniformly:

- **add**: a hinge (rotation 0 or 90, even odds) or a brick on a free face of a module, both uniform;
- **remove**: a leaf module other than the core, uniform;
- **turn**: a hinge's rotation by +90 or -90 deg, uniform.

A mutation that gives no valid body (an overlap, more modules than ``MAX_MODULES``, no hinge left) is
drawn again, ``TRIES`` times at most, then the body is kept. Trees are not crossed over: a child has
parent 1's body, as it has parent 1's brain.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphevo.body.body import Body, BodyError
from morphevo.body.io import body_from_dict, body_to_dict
from morphevo.body.modules import MODULE_KINDS

#: Draws of a mutation before the body is kept as it is.
TRIES = 20


@dataclass(frozen=True)
class TreeGenotype:
    """A body as its canonical JSON text (``morphevo.body.io``): hashable, and equal when the bodies are."""

    tree: str

    @classmethod
    def of(cls, body: Body) -> TreeGenotype:
        """The genotype of ``body``."""
        return cls(json.dumps(body_to_dict(body), sort_keys=True))

    def develop(self) -> Body:
        """The body (validated)."""
        return body_from_dict(json.loads(self.tree))


def _modules(module: dict[str, Any], parent: dict[str, Any] | None = None, face: str | None = None):
    """Every module of a body's JSON form, depth first, with its parent and the face it hangs on."""
    yield module, parent, face
    for key, child in module.get("children", {}).items():
        yield from _modules(child, module, key)


def _draw(data: dict[str, Any], rng: np.random.Generator) -> None:
    """Apply one mutation, drawn as the module docstring says, to ``data`` in place (when it has a
    place to apply; every body with a hinge can at least be turned)."""
    modules = list(_modules(data))
    places = {
        "add": [
            (m, face.key)
            for m, _, _ in modules
            for face in MODULE_KINDS[m["type"]].FACES
            if face.key not in m.get("children", {})
        ],
        "remove": [(m, p, f) for m, p, f in modules if p is not None and not m.get("children")],
        "turn": [m for m, _, _ in modules if m["type"] == "hinge"],
    }
    operator = list(places)[int(rng.integers(3))]
    choices = places[operator]
    if not choices:
        return
    place = choices[int(rng.integers(len(choices)))]
    if operator == "add":
        module, face = place
        kind = "hinge" if rng.random() < 0.5 else "brick"
        child: dict[str, Any] = {"type": kind, "children": {}}
        if kind == "hinge" and rng.random() < 0.5:
            child["rotation"] = 90
        module.setdefault("children", {})[face] = child
    elif operator == "remove":
        _, parent, face = place
        del parent["children"][face]
    else:
        place["rotation"] = (place.get("rotation", 0) + (90 if rng.random() < 0.5 else -90)) % 360


def mutate_tree(genotype: TreeGenotype, rng: np.random.Generator) -> TreeGenotype:
    """One mutation (add, remove or turn; module docstring), drawn again while the body is not valid."""
    for _ in range(TRIES):
        data = json.loads(genotype.tree)
        _draw(data, rng)
        try:
            body = body_from_dict(data)
        except BodyError:
            continue
        if body.hinges:
            return TreeGenotype.of(body)
    return genotype
