"""``morphevo steer``: re-simulate the chosen agents of an experiment with sensory gains."""

from __future__ import annotations

import argparse
import sys

from morphevo.cli._common import add_db_argument, add_experiment_argument
from morphevo.store.db import open_store
from morphevo.study.steer import DEFAULT_DURATION, DEFAULT_GAINS, SteeringSummary, run_steering


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "steer",
        help="steering runs: every chosen agent with every sensory gain (paper-notes section 9)",
        description="Re-simulate every agent chosen by `morphevo select` with each gain of the sensory "
        "input (paper Eq. 3) fed into one hinge's oscillator. Runs are stored; runs already stored are "
        "skipped, so an interrupted steer resumes.",
    )
    add_db_argument(parser)
    add_experiment_argument(parser)
    parser.add_argument(
        "--gains",
        nargs="+",
        type=float,
        default=list(DEFAULT_GAINS),
        metavar="G",
        help="sensory gains (default: -0.05 0 0.05; any list, e.g. a dose-response sweep)",
    )
    parser.add_argument(
        "--input-joint",
        type=int,
        default=0,
        metavar="K",
        help="the hinge (depth-first index) whose oscillator gets the input (default 0)",
    )
    parser.add_argument("--physics", metavar="NAME", help="a physics preset (default: the experiment's)")
    parser.add_argument(
        "--duration", type=float, default=DEFAULT_DURATION, help="simulated seconds (default 30)"
    )
    parser.add_argument("--export", metavar="DIR", help="also write the runs as a trajectory folder")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _print(summary: SteeringSummary) -> None:
    print(
        f"experiment {summary.experiment!r}, {summary.setup.describe()}, gains "
        f"{' '.join(f'{g:g}' for g in summary.gains)}: {summary.ran} runs simulated, "
        f"{summary.already_stored} already stored, {len(summary.failures)} failed"
    )
    for line in summary.notes + [f"failed: {f}" for f in summary.failures]:
        print(line)
    if summary.export is not None:
        export = summary.export
        print(f"exported {len(export.files)} files of {len(export.robots)} robots to {export.folder}")
        for note in export.notes:
            print(note)


def run(args: argparse.Namespace) -> int:
    store = open_store(args.db, create=False)
    try:
        summary = run_steering(
            store,
            args.experiment,
            args.gains,
            input_hinge=args.input_joint,
            physics=args.physics,
            duration=args.duration,
            export=args.export,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    finally:
        store.close()
    _print(summary)
    return 0
