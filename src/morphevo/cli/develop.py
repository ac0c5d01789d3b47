"""``morphevo develop``: grow a genome's body (and brain) and write the body file."""

from __future__ import annotations

import argparse

from morphevo.body.io import save_body
from morphevo.genome.genome import develop
from morphevo.genome.serialize import load_genome


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "develop",
        help="develop a genome file into a body file",
        description="Grow the genome's GRN into a body, query its CPPN for the CPG weights, and write "
        "the body as a body file.",
    )
    parser.add_argument("genome", metavar="GENOME.json", help="a genome file")
    parser.add_argument("--out-body", required=True, metavar="BODY.json", help="the body file to write")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    body, brain = develop(load_genome(args.genome))
    save_body(body, args.out_body)
    coupled = int((brain.weights != 0).sum())
    print(
        f"{args.out_body}: {body.num_modules} modules, {len(body.hinges)} hinges, "
        f"{coupled} non-zero CPG weights"
    )
    return 0
