"""Phenotype files: a developed genome's body and CPG brain in one JSON file, so nothing is lost.

Version 1::

    {"format": "morphevo-phenotype", "version": 1,
     "body": {"type": "core", "children": {...}},          # a body file's form (morphevo.body.io)
     "brain": {"weights": [[0.3, -0.1], [0.2, 0.0]],       # every field of CpgBrain: arrays as lists
               "omega": null, "amplitude": null, "input_hinge": 0, "sensory_gain": 0.0,
               "steering_strength": 0.4, "initial_state": null, "max_step": 0.025,
               "dynamics": "continuous", "input_weights": null, "sensory_limit": null,
               "carrier": "imu", "sensory_entry": "state"}}

Floats keep Python's shortest round-trip repr, so ``phenotype_from_dict(phenotype_to_dict(b, c))``
gives the same body and brain, and a simulation of either is identical. The brain takes every field of
``CpgBrain``; a file may leave out any but ``weights`` (a reader of a later version, whose brain has
more fields, reads it with their defaults: a file written before the sensory channel,
``input_weights``, and its saturation, ``sensory_limit``, existed reads as the paper's channel without
saturation, one without ``sensory_entry`` as s entering the oscillators' state, Eq. 2). ``null`` is an
unset field (the dynamics' default).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from morphevo.body.body import Body
from morphevo.body.io import body_from_dict, body_to_dict
from morphevo.brain.cpg import CpgBrain
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_GAIN, check_magnitude

#: The ``format`` field that marks a phenotype file.
PHENOTYPE_FORMAT = "morphevo-phenotype"
#: The version this code writes; the versions it reads.
VERSION = 1
READABLE_VERSIONS = (1,)
#: The brain's array fields and their dimensions.
_ARRAYS = {"weights": 2, "omega": 1, "amplitude": 1, "initial_state": 2, "input_weights": 1}


def _plain(value: Any) -> Any:
    """A brain field as JSON data: arrays as (nested) lists of floats."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def phenotype_to_dict(body: Body, brain: CpgBrain) -> dict[str, Any]:
    """The JSON form of a body and its brain."""
    fields = {f.name: _plain(getattr(brain, f.name)) for f in dataclasses.fields(CpgBrain)}
    return {"format": PHENOTYPE_FORMAT, "version": VERSION, "body": body_to_dict(body), "brain": fields}


def _numbers(value: Any, dimensions: int, where: str) -> np.ndarray:
    """A list (``dimensions`` 1) or list of equal-length lists (2) of numbers, as a float array."""
    rows = value if dimensions == 2 else [value]
    if not isinstance(value, list) or not all(isinstance(row, list) for row in rows):
        shape = "a list of lists" if dimensions == 2 else "a list"
        raise MorphevoError(f"{where} must be {shape} of numbers, not {type(value).__name__}")
    for row in rows:
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in row):
            raise MorphevoError(f"{where} must hold numbers only")
    if len({len(row) for row in rows}) > 1:
        raise MorphevoError(f"{where}: rows of different lengths")
    array = np.array(value, dtype=float)
    return (
        array.reshape(0, 0) if dimensions == 2 and array.ndim == 1 else array
    )  # [] of a body without hinges


def brain_from_dict(data: Any) -> CpgBrain:
    """A CPG brain from its JSON form; ``MorphevoError`` naming the bad field."""
    if not isinstance(data, dict):
        raise MorphevoError(f"brain must be a JSON object, not {type(data).__name__}")
    known = {f.name: f.default for f in dataclasses.fields(CpgBrain)}
    unknown = sorted(set(data) - set(known))
    if unknown or "weights" not in data:
        raise MorphevoError(f"brain: unknown key(s) {unknown}, needs 'weights' (keys: {sorted(known)})")
    fields = {}
    for key, value in data.items():
        if key in _ARRAYS and not (value is None and known[key] is None):
            fields[key] = _numbers(value, _ARRAYS[key], f"brain {key}")
        elif isinstance(value, list | dict):
            raise MorphevoError(f"brain {key} must be a single value, not {type(value).__name__}")
        else:
            fields[key] = value
    try:
        if "sensory_gain" in fields:  # a gain a person gives (a run's own may be any finite product)
            check_magnitude("sensory_gain", fields["sensory_gain"], MAX_GAIN)
        return CpgBrain(**fields)
    except (TypeError, ValueError) as exc:  # a value CpgBrain cannot take
        raise MorphevoError(f"brain: {exc}") from None


def phenotype_from_dict(data: Any) -> tuple[Body, CpgBrain]:
    """The body and brain of a phenotype file's JSON form; its brain must drive the body's hinges."""
    if not isinstance(data, dict):
        raise MorphevoError(f"a phenotype must be a JSON object, not {type(data).__name__}")
    keys = {"format", "version", "body", "brain"}
    if set(data) != keys:
        missing, unknown = sorted(keys - set(data)), sorted(set(data) - keys)
        raise MorphevoError(f"phenotype: missing key(s) {missing}, unknown key(s) {unknown}")
    if data["format"] != PHENOTYPE_FORMAT:
        raise MorphevoError(f"format is {data['format']!r}, not {PHENOTYPE_FORMAT!r}")
    if type(data["version"]) is not int or data["version"] not in READABLE_VERSIONS:
        raise MorphevoError(
            f"unknown phenotype format version {data['version']!r} (readable: {READABLE_VERSIONS})"
        )
    body = body_from_dict(data["body"])
    brain = brain_from_dict(data["brain"])
    if brain.num_hinges != len(body.hinges):
        raise MorphevoError(f"the brain drives {brain.num_hinges} hinges, the body has {len(body.hinges)}")
    return body, brain
