"""``morphevo goto-eval``: feedback against open loop and fixed gains on targets in 8 directions."""

from __future__ import annotations

import argparse
import json
import sys

from morphevo.cli._common import (
    add_db_argument,
    add_experiment_argument,
    at_most,
    bounded,
    index,
    magnitude,
    seconds,
)
from morphevo.cli.goto import add_choice_arguments, add_law_arguments, choice_from_args, law_from_args
from morphevo.errors import MorphevoError
from morphevo.goto.evaluate import GotoDesign, GotoSummary, run_goto_eval
from morphevo.limits import MAX_DISTANCE, MAX_GAIN, MAX_REPLICATES, MAX_SEED, MAX_WORKERS
from morphevo.steering.steer import EVOLVED_CHANNEL
from morphevo.store.db import Store, check_writable, find_experiment, open_store, repetition_bests

_DEFAULT = GotoDesign()


GROUP = "targeted locomotion"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "goto-eval",
        help="evaluate feedback steering to targets in 8 directions against open loop (docs/goto.md)",
        description="Per agent (the chosen ones, --robot, or --best of each repetition): targets at D "
        "(its 30-s zero-gain displacement, at most 3 m) in 8 directions, K replicates each, by feedback; "
        "the open loop and the fixed gains on the same replicates. Success: the core comes within 0.25 D "
        "of the target. Runs are stored; an interrupted evaluation resumes.",
    )
    add_db_argument(parser)
    add_experiment_argument(parser)
    agents = parser.add_mutually_exclusive_group()
    agents.add_argument(
        "--robot", type=index(MAX_SEED), action="append", metavar="ID", help="an individual (repeatable)"
    )
    agents.add_argument(
        "--best",
        action="store_true",
        help="the best member of each repetition's final population (by the fitness selection used)",
    )
    parser.add_argument(
        "--replicates", type=at_most(MAX_REPLICATES), default=3, metavar="K", help="replicates (default 3)"
    )
    parser.add_argument(
        "--duration", type=seconds(), default=_DEFAULT.duration, help="seconds per run (default 60)"
    )
    parser.add_argument(
        "--distance-duration",
        type=seconds(),
        default=_DEFAULT.distance_duration,
        help="seconds of the zero-gain run that measures D (default 30)",
    )
    parser.add_argument(
        "--fixed",
        type=magnitude(MAX_GAIN),
        nargs="+",
        default=list(_DEFAULT.fixed),
        metavar="M",
        help="fixed-gain baselines as multiples of the turning gain (default -1 1)",
    )
    parser.add_argument(
        "--min-distance",
        type=bounded(0.0, MAX_DISTANCE, " m"),
        default=_DEFAULT.min_distance,
        metavar="M",
        help=f"agents with D below this do not walk: 0 successes (default {_DEFAULT.min_distance:g} m)",
    )
    add_choice_arguments(parser)
    add_law_arguments(parser)
    parser.add_argument("--threads", type=at_most(MAX_WORKERS), help="runs at once (default: one per core)")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="output (default text)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _hinge(input_hinge: int) -> str:
    """The input hinge, or ``chan`` for an evolved sensory channel."""
    return "chan" if input_hinge == EVOLVED_CHANNEL else str(input_hinge)


def _print(summary: GotoSummary) -> None:
    data = summary.as_dict()
    cost = data["cost"]
    print(
        f"experiment {summary.experiment!r}, evaluation {summary.evaluation_id}, K = {summary.replicates}: "
        f"{summary.ran} runs simulated, {summary.already_stored} already stored; "
        f"{cost['runs_per_agent']} runs ({cost['simulated_s_per_agent']:g} simulated s) per agent"
    )
    print("robot  hinge  left gain  D (m)  feedback  open loop  best fixed (gain)")
    for agent in data["agents"]:
        distance = "-" if agent["distance"] is None else f"{agent['distance']:.3f}"
        best = (
            "-"
            if agent["best_fixed_gain"] is None
            else f"{agent['best_fixed_successes']} ({agent['best_fixed_gain']:g})"
        )
        print(
            f"{agent['robot']:>5}  {_hinge(agent['input_hinge']):>5}  {agent['left_gain']:>9g}  "
            f"{distance:>5}  "
            f"{agent['successes']:>6}/8  {agent['baseline_successes']:>7}/8  {best}"
            + (f"  ({agent['note']})" if agent["note"] else "")
        )
    if summary.uncalibrated:
        print(f"left out (no qualified calibration): robot(s) {', '.join(map(str, summary.uncalibrated))}")
    if summary.without_hinges:
        print(f"left out (a body without a hinge): robot(s) {', '.join(map(str, summary.without_hinges))}")
    print(
        f"share with >= 6 of 8: feedback {data['share_6_of_8']}, open loop {data['baseline_share_6_of_8']}, "
        f"best fixed gain {data['best_fixed_share_6_of_8']}"
    )


def best_robots(store: Store, experiment: str) -> list[int]:
    """The best final member of each repetition of ``experiment``; ``MorphevoError`` when it has none."""
    with store.session() as session:
        found = find_experiment(session, experiment)
        robots = [member.individual.id for member in repetition_bests(session, found.id)]
    if not robots:
        raise MorphevoError(f"experiment {found.name!r} has no final population yet: evolve it first")
    return robots


def run(args: argparse.Namespace) -> int:
    design = GotoDesign(
        args.duration,
        distance_duration=args.distance_duration,
        fixed=tuple(args.fixed),
        law=law_from_args(args),
        min_distance=args.min_distance,
    )
    choice = choice_from_args(args, stored=True)
    store = open_store(args.db, create=False)
    try:
        check_writable(store)  # the runs are stored: a read-only store is refused before any run
        summary = run_goto_eval(
            store,
            args.experiment,
            design=design,
            replicates=args.replicates,
            robots=best_robots(store, args.experiment) if args.best else args.robot,
            choice=choice,
            threads=args.threads,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    finally:
        store.close()
    if args.format == "json":
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        _print(summary)
    return 0
