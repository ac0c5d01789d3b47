"""Genome files: JSON, stable across versions.

Version 1::

    {"format": "morphevo-genome", "version": 1,
     "body": {"genes": [0.42, ...]},
     "brain": {"hidden": [{"id": 11, "activation": "tanh"}],
               "links": [{"innovation": 6, "source": 0, "target": 5, "weight": -0.31}],
               "next_innovation": 14}}

Version 2 is version 1 whose brain has the sensory channel output (``morphevo.genome.cppn``,
``with_channel``): its brain object holds one more key, ``"channel": true``, and its links may target
the channel output, node -1. A genome without the channel is written as version 1, byte for byte as
before, so every stored genome and its seeds stay as they were.

Version 3 is a genome whose body genotype is a module tree (``morphevo.genome.tree``): its body object
is ``{"tree": BODY}``, BODY a body file's form (``morphevo.body.io``), and its brain has the channel
key when the CPPN has the channel output. GRN genomes are written as versions 1 and 2 as before.

Floats are written with Python's shortest round-trip repr, so ``genome_from_json(genome_to_json(g)) == g``
exactly. A reader of a later version keeps reading the earlier ones; an unknown version is refused.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from morphevo.body.io import body_from_dict
from morphevo.errors import MorphevoError
from morphevo.files import json_text, parse_json, read_text, write_text
from morphevo.genome.cppn import Cppn, Link, Node
from morphevo.genome.genome import Genome
from morphevo.genome.grn import BodyGenotype
from morphevo.genome.tree import TreeGenotype

#: The ``format`` field that marks a genome file.
GENOME_FORMAT = "morphevo-genome"
#: The version this code writes for a genome without the sensory channel, and with it; the versions it
#: reads.
VERSION = 1
CHANNEL_VERSION = 2
TREE_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)


def genome_to_dict(genome: Genome) -> dict[str, Any]:
    """The JSON form of a genome."""
    brain = genome.brain
    fields: dict[str, Any] = {
        "hidden": [{"id": n.id, "activation": n.activation} for n in brain.hidden],
        "links": [
            {"innovation": k.innovation, "source": k.source, "target": k.target, "weight": k.weight}
            for k in brain.links
        ],
        "next_innovation": brain.next_innovation,
    }
    if brain.with_channel:
        fields["channel"] = True
    if isinstance(genome.body, TreeGenotype):
        version, body = TREE_VERSION, {"tree": json.loads(genome.body.tree)}
    else:
        version = CHANNEL_VERSION if brain.with_channel else VERSION
        body = {"genes": list(genome.body.genes)}
    return {"format": GENOME_FORMAT, "version": version, "body": body, "brain": fields}


def _object(data: Any, where: str, keys: set[str]) -> dict[str, Any]:
    """``data`` as a JSON object with exactly ``keys``."""
    if not isinstance(data, dict):
        raise MorphevoError(f"{where} must be a JSON object, not {type(data).__name__}")
    if set(data) != keys:
        missing, unknown = sorted(keys - set(data)), sorted(set(data) - keys)
        raise MorphevoError(f"{where}: missing key(s) {missing}, unknown key(s) {unknown}")
    return data


def _list(data: Any, where: str) -> list[Any]:
    if not isinstance(data, list):
        raise MorphevoError(f"{where} must be a JSON list, not {type(data).__name__}")
    return data


def _int(data: Any, where: str) -> int:
    if isinstance(data, bool) or not isinstance(data, int):
        raise MorphevoError(f"{where} must be a whole number, not {data!r}")
    return data


def _float(data: Any, where: str) -> float:
    if isinstance(data, bool) or not isinstance(data, int | float) or not math.isfinite(data):
        raise MorphevoError(f"{where} must be a finite number, not {data!r}")
    return float(data)


def genome_from_dict(data: Any) -> Genome:
    """A genome from its JSON form; raises ``MorphevoError`` naming the bad field."""
    top = _object(data, "genome", {"format", "version", "body", "brain"})
    if top["format"] != GENOME_FORMAT:
        raise MorphevoError(f"format is {top['format']!r}, not {GENOME_FORMAT!r}")
    if type(top["version"]) is not int or top["version"] not in READABLE_VERSIONS:
        raise MorphevoError(
            f"unknown genome format version {top['version']!r} (readable: {READABLE_VERSIONS})"
        )
    version = top["version"]
    body = _body_genotype(top["body"], version)
    keys = {"hidden", "links", "next_innovation"}
    channel = isinstance(top["brain"], dict) and "channel" in top["brain"]  # optional in version 3
    if version == CHANNEL_VERSION or (version == TREE_VERSION and channel):
        keys.add("channel")
    brain = _object(top["brain"], "brain", keys)
    if brain.get("channel", True) is not True:
        raise MorphevoError(
            f"brain channel must be true in a version-{version} genome, not {brain['channel']!r}"
        )
    hidden = []
    for i, node in enumerate(_list(brain["hidden"], "brain hidden")):
        node = _object(node, f"brain hidden node {i}", {"id", "activation"})
        if not isinstance(node["activation"], str):
            raise MorphevoError(
                f"brain hidden node {i} activation must be a name, not {node['activation']!r}"
            )
        hidden.append(Node(_int(node["id"], f"brain hidden node {i} id"), node["activation"]))
    links = []
    for i, link in enumerate(_list(brain["links"], "brain links")):
        where = f"brain link {i}"
        link = _object(link, where, {"innovation", "source", "target", "weight"})
        links.append(
            Link(
                _int(link["innovation"], f"{where} innovation"),
                _int(link["source"], f"{where} source"),
                _int(link["target"], f"{where} target"),
                _float(link["weight"], f"{where} weight"),
            )
        )
    next_innovation = _int(brain["next_innovation"], "brain next_innovation")
    cppn = Cppn(tuple(hidden), tuple(links), next_innovation, with_channel="channel" in brain)
    return Genome(body, cppn)


def _body_genotype(data: Any, version: int) -> BodyGenotype | TreeGenotype:
    """The body genotype of a genome's ``body`` object: GRN genes (versions 1, 2) or a module tree (3)."""
    if version != TREE_VERSION:
        body = _object(data, "body", {"genes"})
        return BodyGenotype(
            tuple(_float(g, f"body gene {i}") for i, g in enumerate(_list(body["genes"], "body genes")))
        )
    body = _object(data, "body", {"tree"})
    try:
        return TreeGenotype.of(body_from_dict(body["tree"]))
    except MorphevoError as exc:
        raise MorphevoError(f"body tree: {exc}") from None


def genome_to_json(genome: Genome) -> str:
    """Canonical JSON text of a genome: one line per top-level key."""
    return json_text(genome_to_dict(genome))


def genome_from_json(text: str, source: str = "genome") -> Genome:
    """Parse genome JSON text; ``source`` names the file in error messages."""
    data = parse_json(text, source, constants_as_names=True)
    try:
        return genome_from_dict(data)
    except MorphevoError as exc:
        raise MorphevoError(f"{source}: {exc}") from None


def load_genome(path: str | Path) -> Genome:
    """Read a genome file."""
    return genome_from_json(read_text(path, "genome"), source=str(path))


def save_genome(genome: Genome, path: str | Path) -> None:
    """Write a genome file (whole or not at all)."""
    write_text(path, genome_to_json(genome), "genome file")
