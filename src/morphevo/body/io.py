"""Body files: JSON a person can write by hand, and the standard bodies shipped with the package.

Form: ``{"type": "core", "children": {"front": {"type": "hinge", "rotation": 90, "children": {...}}}}``.
``rotation`` is optional (0) and saved only when non-zero; children are saved in face order, so
``save(load(text))`` gives the canonical text and ``load(save(body)) == body``.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

from morphevo.body.body import MAX_MODULES, Body, BodyError
from morphevo.body.modules import FACE_ORDER, MODULE_KINDS, Core, Face, Module
from morphevo.errors import MorphevoError
from morphevo.files import parse_json, read_text, write_text

_FACES = {face.key: face for face in Face}
_ROTATIONS = (0, 90, 180, 270)


def _module_from_dict(data: Any, path: str, budget: list[float]) -> Module:
    """The module of ``data`` and its subtree; ``budget`` is [modules still allowed, the limit], so a
    body far over the module limit is refused before its depth costs anything."""
    budget[0] -= 1
    if budget[0] < 0:
        raise BodyError(f"body has more modules than the limit of {budget[1]}")
    if not isinstance(data, dict):
        raise BodyError(f"{path}: a module must be a JSON object, not {type(data).__name__}")
    unknown = set(data) - {"type", "rotation", "children"}
    if unknown:
        raise BodyError(f"{path}: unknown key(s) {sorted(unknown)}")
    kind = data.get("type")
    if not isinstance(kind, str) or kind not in MODULE_KINDS:
        raise BodyError(f"{path}: unknown module type {kind!r} (one of {sorted(MODULE_KINDS)})")
    rotation = data.get("rotation", 0)
    if isinstance(rotation, bool) or rotation not in _ROTATIONS:
        raise BodyError(f"{path}: rotation {rotation!r} is not one of {list(_ROTATIONS)}")
    cls = MODULE_KINDS[kind]
    children_data = data.get("children", {})
    if not isinstance(children_data, dict):
        raise BodyError(f"{path}: 'children' must be an object keyed by face")
    children: dict[Face, Module] = {}
    for key, child in children_data.items():
        face = _FACES.get(key)
        if face is None or face not in cls.FACES:
            allowed = [f.key for f in cls.FACES]
            raise BodyError(f"{path}: a {kind} has no face {key!r} (faces: {allowed})")
        children[face] = _module_from_dict(child, f"{path}/{key}", budget)
    return cls(rotation=int(rotation), children=children)


def body_from_dict(data: Any, max_modules: int | None = MAX_MODULES) -> Body:
    """Build and validate a body from its JSON form; raises ``BodyError`` naming the module."""
    core = _module_from_dict(
        data, "core", [math.inf, math.inf] if max_modules is None else [max_modules, max_modules]
    )
    if not isinstance(core, Core):
        raise BodyError(f"core: the root module must be a core, not a {core.KIND}")
    return Body(core, max_modules=max_modules)


def _module_to_dict(module: Module) -> dict[str, Any]:
    out: dict[str, Any] = {"type": module.KIND}
    if module.rotation:
        out["rotation"] = module.rotation
    out["children"] = {
        face.key: _module_to_dict(module.children[face]) for face in FACE_ORDER if face in module.children
    }
    return out


def body_to_dict(body: Body) -> dict[str, Any]:
    """The JSON form of a body."""
    return _module_to_dict(body.core)


def body_to_json(body: Body) -> str:
    """Canonical JSON text of a body (indented, face order)."""
    return json.dumps(body_to_dict(body), indent=2) + "\n"


def body_from_json(text: str, source: str = "body", max_modules: int | None = MAX_MODULES) -> Body:
    """Parse JSON text into a body; ``source`` names the file in error messages."""
    try:
        data = parse_json(text, source)
    except MorphevoError as exc:
        raise BodyError(str(exc)) from None
    try:
        return body_from_dict(data, max_modules=max_modules)
    except BodyError as exc:
        raise BodyError(f"{source}: {exc}") from None


def standard_body_names() -> list[str]:
    """Names of the standard bodies shipped with the package."""
    folder = resources.files("morphevo.body") / "standard"
    return sorted(p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json"))


def standard_body(name: str) -> Body:
    """A standard body by name (see ``standard_body_names``)."""
    if name not in standard_body_names():
        raise BodyError(f"no standard body {name!r} (standard bodies: {', '.join(standard_body_names())})")
    text = (resources.files("morphevo.body") / "standard" / f"{name}.json").read_text()
    return body_from_json(text, source=name)


def body_of(spec: str | dict[str, Any]) -> Body:
    """The body a setting names: a standard body's name, or a body's JSON form."""
    return standard_body(spec) if isinstance(spec, str) else body_from_dict(spec)


def load_body(spec: str | Path, max_modules: int | None = MAX_MODULES) -> Body:
    """A body from a file path, or a standard body's name."""
    if str(spec) in standard_body_names() and not Path(spec).exists():
        return standard_body(str(spec))
    try:
        text = read_text(spec, "body")
    except MorphevoError as exc:
        raise BodyError(f"{exc}; standard bodies: {', '.join(standard_body_names())}") from None
    return body_from_json(text, source=str(spec), max_modules=max_modules)


def save_body(body: Body, path: str | Path) -> None:
    """Write a body file (whole or not at all)."""
    write_text(path, body_to_json(body), "body file")
