"""Helpers shared by the sub-commands: argument types that turn bad values into clear errors."""

from __future__ import annotations

import argparse
import contextlib
import math
import shlex
from collections.abc import Callable, Sequence
from concurrent.futures import Executor

from morphevo.errors import MorphevoError
from morphevo.files import check_output, check_output_folder
from morphevo.limits import MAX_DURATION, MAX_SEED, MAX_WORKERS, check_at_most, check_number

#: Suffixes of the pictures Matplotlib writes for us.
PICTURES = (".png", ".pdf", ".svg")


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


def bounded(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite float in [``low``, ``high``] (a range of ``morphevo.limits``)."""

    def number(text: str) -> float:
        value = finite_float(text)
        try:
            return check_number("", value, low, high, unit)
        except MorphevoError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return number


def magnitude(maximum: float, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite float in [-``maximum``, ``maximum``] (``bounded``)."""
    return bounded(-maximum, maximum, unit)


def _whole(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= {minimum}")
    return value


def _limited(value: int | float, maximum: int | float, unit: str = "") -> None:
    try:
        check_at_most("", value, maximum, unit)
    except MorphevoError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _whole(text, 1)


def at_most(maximum: int, minimum: int = 1) -> Callable[[str], int]:
    """An argparse type: an integer in [``minimum``, ``maximum``] (a limit of ``morphevo.limits``)."""

    def whole_number(text: str) -> int:
        value = _whole(text, minimum)
        _limited(value, maximum)
        return value

    return whole_number


def index(maximum: int) -> Callable[[str], int]:
    """An argparse type: an index or id, an integer in [0, ``maximum``] (a limit of ``morphevo.limits``)."""
    return at_most(maximum, minimum=0)


def seconds(maximum: float = MAX_DURATION) -> Callable[[str], float]:
    """An argparse type: seconds, a finite float in (0, ``maximum``]."""

    def duration(text: str) -> float:
        value = positive_float(text)
        _limited(value, maximum, " s")
        return value

    return duration


def seed(text: str) -> int:
    """An argparse type: a seed, an integer in [0, 2^63 - 1] (a store keeps it as a signed 64-bit one)."""
    value = _whole(text, 0)
    if value > MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text!r} must be <= 2^63 - 1")
    return value


def _path(check: Callable[[str], object]) -> Callable[[str], str]:
    """An argparse type: the text, once ``check`` (raising ``MorphevoError``) accepts it."""

    def path(text: str) -> str:
        try:
            check(text)
        except MorphevoError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text

    return path


def output_file(kind: str, suffixes: Sequence[str] = (), make_folders: bool = False) -> Callable[[str], str]:
    """An argparse type: a file to write, checked before any work (``morphevo.files.check_output``)."""
    return _path(lambda text: check_output(text, kind, suffixes, make_folders))


def output_folder(kind: str) -> Callable[[str], str]:
    """An argparse type: a folder to write in, checked before any work (``check_output_folder``)."""
    return _path(lambda text: check_output_folder(text, kind))


def add_executor_arguments(parser: argparse.ArgumentParser, what: str = "evaluate") -> None:
    """``--workers N`` or ``--dask-scheduler ADDRESS``: where evaluations run."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=at_most(MAX_WORKERS),
        metavar="N",
        help="local worker processes (default: one per core)",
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


def same_command(argv: Sequence[str]) -> str:
    """The command line as given (for ``continue_with``: a command whose every stage resumes)."""
    return shlex.join(["morphevo", *argv])
