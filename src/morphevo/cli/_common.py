"""Helpers shared by the sub-commands: argument types that turn bad values into clear errors."""

from __future__ import annotations

import argparse
import contextlib
import math
from concurrent.futures import Executor


def finite_float(text: str) -> float:
    """An argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def positive_float(text: str) -> float:
    """An argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def seed(text: str) -> int:
    """An argparse type: a non-negative integer seed."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def add_executor_arguments(parser: argparse.ArgumentParser, what: str = "evaluate") -> None:
    """``--workers N`` or ``--dask-scheduler ADDRESS``: where evaluations run."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=positive_int, metavar="N", help="local worker processes (default: one per core)"
    )
    where.add_argument("--dask-scheduler", metavar="ADDRESS", help=f"{what} on this Dask distributed cluster")


def executor_from_args(stack: contextlib.ExitStack, args: argparse.Namespace) -> Executor | None:
    """The Dask cluster's executor, held open by ``stack``, when ``--dask-scheduler`` was given."""
    if not args.dask_scheduler:
        return None
    from morphevo.evolve.evaluation import dask_executor

    return stack.enter_context(dask_executor(args.dask_scheduler))


def add_db_argument(parser: argparse.ArgumentParser) -> None:
    """``--db URL``: the store, an SQLite file path or a database URL."""
    parser.add_argument(
        "--db", required=True, metavar="URL", help="an SQLite file path, or a URL (postgresql+psycopg://...)"
    )


def add_experiment_argument(parser: argparse.ArgumentParser, repeatable: bool = False) -> None:
    """``--experiment ID``: one experiment (required), or with ``repeatable`` any number (default all)."""
    if repeatable:
        parser.add_argument(
            "--experiment",
            action="append",
            metavar="ID",
            help="an experiment id or name (repeatable; default: every experiment)",
        )
    else:
        parser.add_argument("--experiment", required=True, metavar="ID", help="an experiment id or name")
