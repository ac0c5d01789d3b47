"""The ``morphevo`` command line: thin, over functions the tests also call.

Each sub-command lives in its own module of this package and exposes ``register(subparsers)``, which
adds its parser and sets ``func`` (taking the parsed arguments, returning the exit code) and, for a
command that an interrupted run continues, ``continue_with`` (the command line as given -> the command
that continues it). Modules are found by name (command ``export-mjcf`` lives in ``export_mjcf.py``),
so adding a command never touches this file, and a command imports only its own module (start-up
stays fast). Each module names the stage of the flow its command belongs to (``GROUP``, one of
``GROUPS``); ``morphevo --help`` lists the commands by stage.

Every bad input, a usage error included, prints one ``error: ...`` line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import shutil
import sys
import textwrap
from collections.abc import Sequence
from typing import NoReturn

from morphevo import __version__
from morphevo.errors import MorphevoError

#: The stages of the flow, in the order ``morphevo --help`` lists their commands (README, "Each stage").
GROUPS = ("bodies and brains", "evolution", "steering study", "targeted locomotion", "report")


def _command_modules() -> list[str]:
    """Names of the sub-command modules, sorted."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


class _Parser(argparse.ArgumentParser):
    """A parser whose usage errors are ``MorphevoError``s (``error: ...``, exit 2) pointing at ``--help``."""

    def error(self, message: str) -> NoReturn:
        raise MorphevoError(f"{message} (`{self.prog} --help` shows the options)")


class _Commands(argparse._SubParsersAction):
    """argparse's sub-parsers, keeping the one-line help of every command added (for the listing)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.helps: dict[str, str] = {}

    def add_parser(self, name: str, **kwargs) -> argparse.ArgumentParser:
        self.helps[name] = kwargs.get("help", "")
        return super().add_parser(name, **kwargs)


def _listing(helps: dict[str, str], groups: dict[str, str]) -> str:
    """The commands by stage: a heading per stage of ``GROUPS``, then its commands with their help."""
    width = max(shutil.get_terminal_size().columns - 2, 40)
    column = max(len(name) for name in helps) + 4
    blocks = []
    for group in GROUPS:
        lines = [f"{group}:"]
        for name in sorted(n for n in helps if groups[n] == group):
            text = textwrap.wrap(helps[name], max(width - column, 20)) or [""]
            lines.append(f"  {name:<{column - 2}}{text[0]}")
            lines += [" " * column + more for more in text[1:]]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with sub-command ``command`` registered, or every one (for help and unknown names),
    whose help then lists the commands by stage."""
    parser = _Parser(prog="morphevo", usage="%(prog)s [-h] [--version] COMMAND ...")
    parser.add_argument("--version", action="version", version=f"morphevo {__version__}")
    subparsers = parser.add_subparsers(
        prog="morphevo", dest="command", metavar="COMMAND", action=_Commands, help=argparse.SUPPRESS
    )
    modules = _command_modules()
    wanted = command.replace("-", "_") if command else None
    groups = {}
    for name in [wanted] if wanted in modules else modules:
        module = importlib.import_module(f"{__name__}.{name}")
        module.register(subparsers)
        if module.GROUP not in GROUPS:
            raise ValueError(f"{module.__name__}.GROUP {module.GROUP!r} is none of {GROUPS}")
        groups[name.replace("_", "-")] = module.GROUP
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = (
        "Evolve modular creatures in MuJoCo and steer them with sensory input.\n\n"
        + _listing(subparsers.helps, groups)
    )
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
