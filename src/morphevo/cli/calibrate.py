"""``morphevo calibrate``: per agent, the input hinge and gain that steer it, judged on held-out runs."""

from __future__ import annotations

import argparse
import json
import sys

from tqdm import tqdm

from morphevo.cli._common import add_db_argument, add_experiment_argument
from morphevo.steering.calibrate import (
    DEFAULT_CALIBRATION_REPLICATES,
    DEFAULT_DURATION,
    DEFAULT_HELD_OUT_REPLICATES,
    DEFAULT_KEPT_CANDIDATES,
    DEFAULT_MAGNITUDES,
    DEFAULT_SCREEN_REPLICATES,
    CalibrationResult,
    Design,
    run_calibration,
)
from morphevo.store.db import check_writable, open_store

GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "calibrate",
        help="per agent: the input hinge and gain that steer it, judged on held-out replicates",
        description="For every chosen agent try every hinge as the input and both signs of each gain "
        "magnitude on calibration replicates, choose the largest significant steering that keeps half "
        "the zero-gain displacement, then judge it and the paper's protocol (hinge 0, +-0.05) on "
        "held-out replicates (docs/steering-study.md). Runs per agent of n hinges: Kc (1 + 2 n M) + "
        "at most 5 Kh. Stored and resumable.",
    )
    add_db_argument(parser)
    add_experiment_argument(parser)
    parser.add_argument(
        "--magnitudes",
        nargs="+",
        type=float,
        default=list(DEFAULT_MAGNITUDES),
        metavar="M",
        help="gain magnitudes, each tried with both signs (default: "
        f"{' '.join(map(str, DEFAULT_MAGNITUDES))})",
    )
    parser.add_argument(
        "--calibration-replicates",
        type=int,
        default=DEFAULT_CALIBRATION_REPLICATES,
        metavar="K",
        help=f"replicates 0..K-1 choose (default {DEFAULT_CALIBRATION_REPLICATES})",
    )
    parser.add_argument(
        "--held-out-replicates",
        type=int,
        default=DEFAULT_HELD_OUT_REPLICATES,
        metavar="K",
        help=f"the next K replicates judge (default {DEFAULT_HELD_OUT_REPLICATES})",
    )
    parser.add_argument(
        "--screen-replicates",
        type=int,
        default=DEFAULT_SCREEN_REPLICATES,
        metavar="S",
        help="every candidate first on replicates 0..S-1, then the --kept-candidates best on all K "
        f"(default {DEFAULT_SCREEN_REPLICATES}; 0: every candidate on all K)",
    )
    parser.add_argument(
        "--kept-candidates",
        type=int,
        default=None,
        metavar="T",
        help=f"candidates the screen keeps (default {DEFAULT_KEPT_CANDIDATES}, none without a screen)",
    )
    parser.add_argument(
        "--duration", type=float, default=DEFAULT_DURATION, help="simulated seconds per run (default 30)"
    )
    parser.add_argument("--dynamics", metavar="NAME", help="CPG dynamics (default: the experiment's)")
    parser.add_argument("--physics", metavar="NAME", help="a physics preset (default: the experiment's)")
    parser.add_argument("--threads", type=int, metavar="N", help="runs at once (default: one per core)")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="output (default text)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def _text(result: CalibrationResult) -> str:
    lines = [
        f"experiment {result.experiment!r}, {result.setup.describe().split(', ', 1)[1]}: "
        f"{result.ran} runs simulated, {result.already_stored} already stored",
        "robot\thinges\tinput hinge\tgain\tqualified\tcalibrated (held out)\tpaper protocol (held out)",
    ]
    for agent in result.agents:
        assert agent.calibrated is not None and agent.paper is not None
        lines.append(
            f"{agent.robot}\t{agent.hinges}\t{agent.choice.input_hinge}\t{agent.choice.gain:g}\t"
            f"{'yes' if agent.choice.qualified else 'no'}\t{agent.calibrated.verdict}\t{agent.paper.verdict}"
        )
    lines.append(
        f"as intended: paper protocol {result.rate('paper'):.0%}, calibrated {result.rate('calibrated'):.0%} "
        f"of {len(result.agents)} agents"
    )
    return "\n".join(lines + result.notes)


def run(args: argparse.Namespace) -> int:
    keep = args.kept_candidates
    if keep is None:
        keep = DEFAULT_KEPT_CANDIDATES if args.screen_replicates else 0
    design = Design(
        tuple(args.magnitudes),
        args.calibration_replicates,
        args.held_out_replicates,
        args.screen_replicates,
        keep,
    )
    store = open_store(args.db, create=False)
    try:
        check_writable(store)  # the runs are stored: a read-only store is refused before any run
        with tqdm(unit="run", desc="calibrate", disable=args.quiet or not sys.stderr.isatty()) as bar:
            result = run_calibration(
                store,
                args.experiment,
                design,
                dynamics=args.dynamics,
                physics=args.physics,
                duration=args.duration,
                threads=args.threads,
                progress=bar.update,
            )
    finally:
        store.close()
    print(json.dumps(result.record(), indent=1) if args.format == "json" else _text(result))
    return 0
