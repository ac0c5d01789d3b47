"""``morphevo develop``: grow a genome's body and brain; write them as a phenotype file and/or a body file."""

from __future__ import annotations

import argparse

from morphevo.body.io import save_body
from morphevo.errors import MorphevoError
from morphevo.files import check_output, json_text, write_text
from morphevo.genome.genome import develop
from morphevo.genome.phenotype import phenotype_to_dict
from morphevo.genome.serialize import load_genome

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "develop",
        help="develop a genome file into a phenotype file (body and brain) or a body file",
        description="Grow the genome's GRN into a body and query its CPPN for the CPG weights. --out "
        "writes both as a phenotype file, which simulate, video, view, draw and measures read like the "
        "genome itself; --out-body writes the body alone (the brain is not in a body file).",
    )
    parser.add_argument("genome", metavar="GENOME.json", help="a genome file")
    parser.add_argument(
        "--out", metavar="PHENOTYPE.json", help="the phenotype file to write (body and brain)"
    )
    parser.add_argument("--out-body", metavar="BODY.json", help="the body file to write (the body only)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.out and not args.out_body:
        raise MorphevoError("name what to write: --out PHENOTYPE.json (body and brain), --out-body BODY.json")
    for path, kind in ((args.out, "phenotype file"), (args.out_body, "body file")):
        if path:
            check_output(path, kind)
    body, brain = develop(load_genome(args.genome))
    coupled = int((brain.weights != 0).sum())
    shape = f"{body.num_modules} modules, {len(body.hinges)} hinges, {coupled} non-zero CPG weights"
    if args.out:
        write_text(args.out, json_text(phenotype_to_dict(body, brain)), "phenotype file")
        print(f"{args.out}: {shape}")
    if args.out_body:
        save_body(body, args.out_body)
        kept = f"; the brain is in {args.out}" if args.out else " (the brain is not kept: add --out P.json)"
        print(f"{args.out_body}: {body.num_modules} modules, {len(body.hinges)} hinges{kept}")
    return 0
