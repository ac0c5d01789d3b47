"""``morphevo bodies``: list the standard bodies."""

from __future__ import annotations

import argparse

from morphevo.body.io import standard_body, standard_body_names

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bodies", help="list the standard bodies shipped with morphevo")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    for name in standard_body_names():
        body = standard_body(name)
        print(f"{name:10s} {body.num_modules:3d} modules {len(body.hinges):3d} hinges {body.mass:.4f} kg")
    return 0
