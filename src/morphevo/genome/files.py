"""Read a body, and a brain where there is one, from a body file, a standard body's name, a genome or a
phenotype file (the command line's agents and bodies, a settings file's fixed ``body``).

The file is read once; its top-level ``format`` says what it is (a body file has none).
"""

from __future__ import annotations

import os
from pathlib import Path

from morphevo.body.body import Body
from morphevo.body.io import body_from_dict, load_body, standard_body_names
from morphevo.errors import MorphevoError
from morphevo.files import read_json
from morphevo.genome.genome import develop
from morphevo.genome.phenotype import PHENOTYPE_FORMAT, phenotype_from_dict
from morphevo.genome.serialize import GENOME_FORMAT, genome_from_dict
from morphevo.sim.controller import Brain


def load_phenotype(spec: str) -> tuple[Body, Brain | None]:
    """A body and, for a genome or phenotype file, its brain (``None`` for a body file or a name)."""
    if spec in standard_body_names() and not Path(spec).exists():
        return load_body(spec), None
    try:
        data = read_json(spec, "body, genome or phenotype", constants_as_names=True)
    except MorphevoError as exc:
        names = f"; standard bodies: {', '.join(standard_body_names())}" if not os.path.exists(spec) else ""
        raise MorphevoError(f"{exc}{names}") from None
    kind = data.get("format") if isinstance(data, dict) else None
    try:
        if kind == GENOME_FORMAT:
            return develop(genome_from_dict(data))
        if kind == PHENOTYPE_FORMAT:
            return phenotype_from_dict(data)
        if kind is not None:
            raise MorphevoError(
                f"unknown format {kind!r} (genome files say {GENOME_FORMAT!r}, phenotype files "
                f"{PHENOTYPE_FORMAT!r}, body files have no format)"
            )
        return body_from_dict(data), None
    except MorphevoError as exc:
        raise MorphevoError(f"{spec}: {exc}") from None
