"""Read a body or a genome from the command line: a genome file is accepted wherever a body is."""

from __future__ import annotations

import json
from pathlib import Path

from morphevo.body.body import Body
from morphevo.body.io import load_body
from morphevo.genome.genome import develop
from morphevo.genome.serialize import GENOME_FORMAT, load_genome
from morphevo.sim.controller import Brain


def is_genome_file(spec: str) -> bool:
    """True when ``spec`` names a readable JSON file whose top level says ``format: morphevo-genome``."""
    path = Path(spec)
    if not path.is_file():
        return False
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and data.get("format") == GENOME_FORMAT


def load_phenotype(spec: str) -> tuple[Body, Brain | None]:
    """A body and, for a genome file, its developed brain (``None`` for a plain body or standard name).

    A file that is not valid JSON, or has no genome ``format`` field, is read as a body file, whose
    reader names the file in its error.
    """
    if is_genome_file(spec):
        return develop(load_genome(spec))
    return load_body(spec), None
