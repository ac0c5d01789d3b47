"""The ``morphevo`` command line: thin, over functions the tests also call.

Each sub-command lives in its own module of this package and exposes ``register(subparsers)``, which
adds its parser and sets ``func`` (taking the parsed arguments, returning the exit code) and, for a
command that an interrupted run continues, ``continue_with`` (the command line as given -> the command
that continues it). Modules are found by name (command ``export-mjcf`` lives in ``export_mjcf.py``),
so adding a command never touches this file, and a command imports only its own module (start-up
stays fast).

Every bad input, a usage error included, prints one ``error: ...`` line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from typing import NoReturn

from morphevo import __version__
from morphevo.errors import MorphevoError


def _command_modules() -> list[str]:
    """Names of the sub-command modules, sorted."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


class _Parser(argparse.ArgumentParser):
    """A parser whose usage errors are ``MorphevoError``s (``error: ...``, exit 2) pointing at ``--help``."""

    def error(self, message: str) -> NoReturn:
        raise MorphevoError(f"{message} (`{self.prog} --help` shows the options)")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with sub-command ``command`` registered, or every one (for help and unknown names)."""
    parser = _Parser(
        prog="morphevo",
        description="Evolve modular creatures in MuJoCo and steer them with sensory input.",
    )
    parser.add_argument("--version", action="version", version=f"morphevo {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = _command_modules()
    wanted = command.replace("-", "_") if command else None
    for name in [wanted] if wanted in modules else modules:
        importlib.import_module(f"{__name__}.{name}").register(subparsers)
    return parser


def _resumable(error: MorphevoError) -> bool:
    """True for a store failure after which the same work continues (``store.db.StoreError``)."""
    return bool(getattr(error, "resumable", False))


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; bad input prints ``error: ...`` and returns 2."""
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    args = argparse.Namespace()
    try:
        parser = build_parser(first)
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            raise MorphevoError("name a command (listed above)")
        return int(args.func(args) or 0)
    except MorphevoError as exc:
        continue_with = getattr(args, "continue_with", None)
        then = f"; then continue with: {continue_with(argv)}" if continue_with and _resumable(exc) else ""
        print(f"error: {exc}{then}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a command that stopped reading (``| head``)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        continue_with = getattr(args, "continue_with", None)
        how = f"; to continue, run: {continue_with(argv)}" if continue_with else ""
        print(f"interrupted: the work committed so far is kept{how}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
