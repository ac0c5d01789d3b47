"""``morphevo random-genome``: write a random genome (GRN body, CPPN brain) drawn from a seed."""

from __future__ import annotations

import argparse

import numpy as np

from morphevo.cli._common import output_file, seed
from morphevo.genome.genome import random_genome
from morphevo.genome.grn import develop_body
from morphevo.genome.serialize import save_genome

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "random-genome",
        help="write a random genome file",
        description="Draw a random genome (as evolution's initial population does) and write it as JSON.",
    )
    parser.add_argument("--seed", type=seed, required=True, help="seed of the random generator")
    parser.add_argument(
        "--out",
        required=True,
        type=output_file("genome file"),
        metavar="GENOME.json",
        help="the genome file to write",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    genome = random_genome(np.random.default_rng(args.seed))
    save_genome(genome, args.out)
    body = develop_body(genome.body)
    print(
        f"{args.out}: {len(genome.body.genes)} body genes, {len(genome.brain.links)} CPPN links; "
        f"body of {body.num_modules} modules, {len(body.hinges)} hinges"
    )
    return 0
