"""``morphevo report``: the steering study of a database as one self-contained HTML page."""

from __future__ import annotations

import argparse
import sys

from morphevo.cli._common import add_db_argument, add_experiment_argument, output_folder, seed
from morphevo.report.page import write_report
from morphevo.store.db import open_store

GROUP = "report"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report",
        help="one HTML page of the study: a summary figure and counts, Figs. 5-13, Table I, verdicts",
        description="Write DIR/report.html, a self-contained page (figures embedded) of every experiment "
        "asked for, read from the database alone; the figures are also kept in DIR.",
    )
    add_db_argument(parser)
    parser.add_argument(
        "--out",
        required=True,
        type=output_folder("report folder"),
        metavar="DIR",
        help="folder of the page and its figures",
    )
    add_experiment_argument(parser, repeatable=True)
    parser.add_argument("--seed", type=seed, default=0, help="seed of Table I's bootstrap (default 0)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    store = open_store(args.db, create=False)
    try:
        page = write_report(
            store, args.out, args.experiment, seed=args.seed, progress=not args.quiet and sys.stderr.isatty()
        )
    finally:
        store.close()
    print(f"wrote {page}")
    return 0
