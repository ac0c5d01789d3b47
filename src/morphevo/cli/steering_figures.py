"""``morphevo steering-figures``: Figs. 6, 10-13 and Table I of a trajectory folder, as files."""

from __future__ import annotations

import argparse

import numpy as np

from morphevo.analysis.statistics import ENCODINGS
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.cli._common import output_folder, seed
from morphevo.report.figures import steering_figures

GROUP = "report"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "steering-figures", help="paths, per-robot correlations, Table I (and s over time) as PNG files"
    )
    parser.add_argument("traj_dir", metavar="TRAJ_DIR", help="trajectory folder (docs/steering-analysis.md)")
    parser.add_argument(
        "--out",
        required=True,
        type=output_folder("figure folder"),
        metavar="DIR",
        help="folder for the figures (created)",
    )
    parser.add_argument("--encoding", choices=ENCODINGS, default="numeric")
    parser.add_argument("--seed", type=seed, default=0, help="seed of Table I's bootstrap (default 0)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    data = read_steering_folder(args.traj_dir)
    written = steering_figures(data, args.out, args.encoding, rng=np.random.default_rng(args.seed))
    for path in written.values():
        print(path)
    return 0
