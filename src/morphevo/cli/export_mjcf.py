"""``morphevo export-mjcf``: write a body's MuJoCo model (MJCF XML) for any MuJoCo tool."""

from __future__ import annotations

import argparse
from pathlib import Path

from morphevo.body.mjcf import build_mjcf
from morphevo.cli._common import output_file
from morphevo.cli.simulate import add_body_argument, add_physics_argument
from morphevo.errors import MorphevoError
from morphevo.genome.files import load_phenotype

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "export-mjcf",
        help="write the MuJoCo model (MJCF XML) of a body",
        description="Write the MJCF of a body on the flat floor, e.g. for `python -m mujoco.viewer`.",
    )
    add_body_argument(parser)
    add_physics_argument(parser)
    parser.add_argument(
        "--out", required=True, type=output_file("model file"), metavar="F.xml", help="the XML file to write"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    body, _ = load_phenotype(args.body)
    try:
        Path(args.out).write_text(build_mjcf(body, args.physics))
    except OSError as exc:
        raise MorphevoError(f"{args.out}: cannot write ({exc.strerror})") from None
    print(f"{args.out}: {body.num_modules} modules, {len(body.hinges)} hinges")
    return 0
