"""``morphevo unlock``: clear the lock a gone process left on an experiment (docs/store.md)."""

from __future__ import annotations

import argparse

from morphevo.cli._common import add_db_argument
from morphevo.store.db import open_store
from morphevo.store.lock import clear_lock

GROUP = "evolution"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "unlock",
        help="clear the writer lock of an experiment whose process is gone",
        description="One process at a time writes an experiment (evolve, select, paper); it holds a lock "
        "row in the database meanwhile. A process killed on this machine leaves a lock that the next "
        "writer clears by itself; one on another machine (a shared PostgreSQL) needs this command. It "
        "refuses while the holder still runs on this machine.",
    )
    add_db_argument(parser)
    parser.add_argument("--experiment", required=True, metavar="NAME", help="the experiment's name")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    store = open_store(args.db, create=False)
    try:
        holder = clear_lock(store, args.experiment)
    finally:
        store.close()
    if holder is None:
        print(f"experiment {args.experiment!r} was not locked")
    else:
        print(f"cleared the lock of experiment {args.experiment!r} held by {holder.describe()}")
    return 0
