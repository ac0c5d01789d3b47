"""``morphevo measures``: print a body's morphological measures as a JSON object."""

from __future__ import annotations

import argparse
import json

from morphevo.body.measures import PAPER_MEASURES, compute_measures
from morphevo.genome.files import load_phenotype

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "measures",
        help="print the morphological measures of a body or genome as JSON",
        description="Print the morphological measures (docs/measures.md) keyed by name.",
    )
    parser.add_argument(
        "body", metavar="BODY_OR_GENOME", help="a body file, a standard body name or a genome file"
    )
    parser.add_argument("--paper", action="store_true", help="only the nine measures of the paper")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    body, _ = load_phenotype(args.body)
    measures = compute_measures(body)
    if args.paper:
        measures = {name: measures[name] for name in PAPER_MEASURES}
    print(json.dumps(measures, indent=2))
    return 0
