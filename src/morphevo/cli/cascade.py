"""``morphevo cascade``: the correlation cascade (Table I) of a trajectory folder."""

from __future__ import annotations

import argparse

import numpy as np

from morphevo.analysis.statistics import CASCADE_FORMATS, ENCODINGS, correlation_cascade
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.cli._common import at_most, seed
from morphevo.limits import MAX_BOOTSTRAP

GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "cascade",
        help="Table I: correlations of the morphological measures with the per-robot steering correlations",
    )
    parser.add_argument("traj_dir", metavar="TRAJ_DIR", help="trajectory folder (docs/steering-analysis.md)")
    parser.add_argument(
        "--encoding",
        choices=ENCODINGS,
        default="numeric",
        help="gains as numbers (default) or as the published analysis's categories 0/1/2 with theta mod 360",
    )
    parser.add_argument("--format", choices=list(CASCADE_FORMATS), default="markdown")
    parser.add_argument(
        "--bootstrap",
        type=at_most(MAX_BOOTSTRAP),
        default=1000,
        metavar="N",
        help="bootstrap resamples (default 1000)",
    )
    parser.add_argument("--seed", type=seed, default=0, help="seed of the bootstrap (default 0)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    data = read_steering_folder(args.traj_dir)
    table = correlation_cascade(
        data, args.encoding, rng=np.random.default_rng(args.seed), n_bootstrap=args.bootstrap
    )
    print(CASCADE_FORMATS[args.format](table), end="")
    return 0
