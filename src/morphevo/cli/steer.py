"""``morphevo steer``: re-simulate the chosen agents of an experiment with sensory gains, in replicates."""

from __future__ import annotations

import argparse
import sys

from morphevo.cli._common import add_db_argument, add_experiment_argument, output_folder
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_DURATION, MAX_GAINS, MAX_REPLICATES
from morphevo.steering.steer import DEFAULT_DURATION, DEFAULT_GAINS, SteeringSummary, run_steering
from morphevo.store.db import check_writable, open_store

GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "steer",
        help="steering runs: every chosen agent with every sensory gain, in replicates",
        description="Re-simulate every agent chosen by `morphevo select` with each gain of the sensory "
        "input (paper Eq. 3) fed into one hinge's oscillator, in replicates (0: the paper's unperturbed "
        "run; r >= 1: the CPG started a seeded 1e-3 step off, docs/steering-study.md). Runs are stored; "
        "runs already stored are skipped, so an interrupted steer resumes.",
    )
    add_db_argument(parser)
    add_experiment_argument(parser)
    parser.add_argument(
        "--gains",
        nargs="+",
        type=float,
        default=list(DEFAULT_GAINS),
        metavar="G",
        help=f"sensory gains, 0 among them (default: -0.05 0 0.05; at most {MAX_GAINS}, e.g. a "
        "dose-response sweep)",
    )
    parser.add_argument(
        "--replicates",
        type=int,
        default=1,
        metavar="K",
        help=f"replicates 0..K-1 of every run (default 1: the paper's protocol; at most {MAX_REPLICATES})",
    )
    parser.add_argument(
        "--input-joint",
        type=int,
        metavar="K",
        help="the hinge (depth-first index) whose oscillator gets the input (default: the experiment's "
        "evolved sensory channel if it evolved one, else hinge 0)",
    )
    parser.add_argument(
        "--dynamics",
        metavar="NAME",
        help="CPG dynamics: continuous or paper-code (default: the experiment's)",
    )
    parser.add_argument("--physics", metavar="NAME", help="a physics preset (default: the experiment's)")
    parser.add_argument(
        "--duration",
        type=float,
        default=DEFAULT_DURATION,
        help=f"simulated seconds, a multiple of 0.2 (default 30, at most {MAX_DURATION:g})",
    )
    parser.add_argument(
        "--export",
        type=output_folder("export folder"),
        metavar="DIR",
        help="also write the runs as a trajectory folder",
    )
    parser.add_argument("--retry-failed", action="store_true", help="run stored failed runs again")
    parser.add_argument("--threads", type=int, metavar="N", help="runs at once (default: one per core)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _print(summary: SteeringSummary) -> None:
    replicates = f", {summary.replicates} replicates" if summary.replicates > 1 else ""
    retried = f" ({summary.retried} of them failed before)" if summary.retried else ""
    print(
        f"experiment {summary.experiment!r}, {summary.setup.describe()}, gains "
        f"{' '.join(f'{g:g}' for g in summary.gains)}{replicates}: {summary.ran} runs simulated{retried}, "
        f"{summary.already_stored} already stored, {len(summary.failures)} failed"
    )
    for line in summary.notes + [f"failed: {f}" for f in summary.failures]:
        print(line)
    if summary.failed_before:
        print(f"{summary.failed_before} failed runs were stored before: --retry-failed runs them again")
    if summary.export is not None:
        export = summary.export
        print(f"exported {len(export.files)} files of {len(export.robots)} robots to {export.folder}")
        for note in export.notes:
            print(note)


def run(args: argparse.Namespace) -> int:
    if args.input_joint is not None and args.input_joint < 0:  # the evolved channel is the default's
        raise MorphevoError(f"input hinge must be a hinge index >= 0, not {args.input_joint}")
    store = open_store(args.db, create=False)
    try:
        check_writable(store)  # the runs are stored: a read-only store is refused before any run
        summary = run_steering(
            store,
            args.experiment,
            args.gains,
            replicates=args.replicates,
            input_hinge=args.input_joint,
            dynamics=args.dynamics,
            physics=args.physics,
            duration=args.duration,
            export=args.export,
            retry_failed=args.retry_failed,
            threads=args.threads,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    finally:
        store.close()
    _print(summary)
    return 0
