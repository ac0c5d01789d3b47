"""``morphevo paper``: the paper's whole study in one command, resumable (docs/paper-job.md)."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

from morphevo.cli._common import add_executor_arguments, executor_from_args, same_command, seed
from morphevo.job.folder import check_folder
from morphevo.job.run import JobOutcome, run_job
from morphevo.job.settings import JOB_PRESET_NAMES, JobSettings, job_preset, load_job
from morphevo.physics import PHYSICS_PRESETS

DEFAULT_PRESET = "quick"


GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "paper",
        help="the whole study: evolve both population sizes, choose, steer and calibrate agents, analyse, "
        "report",
        description="Evolve both population configurations, choose diverse agents of each, steer them "
        "with the sensory gains in replicates, calibrate their input hinge and gain, compute Table I and "
        "the verdicts and write DIR/report.html, all into DIR (database DIR/morphevo.sqlite). "
        "Interrupted, the same command continues where it stopped.",
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--preset",
        metavar="NAME",
        help=f"a job preset: {', '.join(JOB_PRESET_NAMES)} (default {DEFAULT_PRESET})",
    )
    source.add_argument("--config", metavar="FILE", help="a job TOML file (see docs/paper-job.md)")
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="the job's folder: database, report, figures, trajectories",
    )
    add_executor_arguments(parser, "evaluate the evolution")
    parser.add_argument(
        "--physics",
        metavar="NAME",
        help=f"evolve and steer in this physics preset ({', '.join(PHYSICS_PRESETS)}; default: the job's)",
    )
    parser.add_argument("--seed", type=seed, help="the job's seed (default: the job's own)")
    parser.add_argument("--quiet", action="store_true", help="no progress, only the summary at the end")
    parser.set_defaults(func=run, continue_with=same_command)


def job_from_args(args: argparse.Namespace) -> JobSettings:
    """The preset or job file with the command line's seed and physics applied (validated)."""
    if args.config is not None:
        job = load_job(args.config)
    else:
        job = job_preset(DEFAULT_PRESET if args.preset is None else args.preset)
    if args.seed is not None:
        job = job.with_seed(args.seed)
    if args.physics is not None:
        job = job.with_physics(args.physics)
    return job


def _print(outcome: JobOutcome) -> None:
    folder = outcome.folder
    print(f"job {outcome.job.name!r} (seed {outcome.job.seed}) complete in {outcome.seconds:.0f} s")
    print(f"database:   {folder.database}")
    print(f"report:     {folder.report}")
    print(f"job record: {folder.record}")
    for e in outcome.experiments:
        chosen = ", ".join(map(str, e.chosen)) or "none"
        if e.verdicts:
            verdicts = ", ".join(f"{count} {verdict}" for verdict, count in e.verdicts.items())
        else:
            verdicts = "none (no agent has a successful run at every gain and replicate)"
        figures = len(list(e.figures.rglob("*.png")))
        print(f"{e.name}: best fitness {e.best_fitness:.3f} m (final populations)")
        print(f"  chosen agents: {len(e.chosen)} (individuals {chosen})")
        print(f"  verdicts ({e.verdict_kind}): {verdicts}")
        if e.commands:
            print(f"  command verdicts: {', '.join(f'{count} {word}' for word, count in e.commands.items())}")
        if e.calibration is not None:
            print(f"  calibration: {e.calibration.describe()}")
        if e.goto is not None:
            print(f"  goto: {e.goto.describe()}")
        print(f"  trajectories: {e.trajectories}")
        print(f"  figures:      {e.figures} ({figures} PNG files)")
        for note in e.notes:
            print(f"  note: {note}")


def run(args: argparse.Namespace) -> int:
    job = job_from_args(args)
    check_folder(job, args.out)  # before connecting to a cluster or writing anything

    started = time.monotonic()

    def say(line: str) -> None:
        if not args.quiet:
            print(f"[{time.monotonic() - started:5.0f} s] {line}", file=sys.stderr, flush=True)

    say(f"job {job.name!r} (seed {job.seed}) into {args.out}")
    with contextlib.ExitStack() as stack:
        executor = executor_from_args(stack, args)
        outcome = run_job(
            job,
            args.out,
            workers=args.workers,
            executor=executor,
            progress=not args.quiet and sys.stderr.isatty(),
            say=say,
        )
    _print(outcome)
    return 0
