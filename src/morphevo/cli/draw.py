"""``morphevo draw``: a picture of a body, a top-view drawing or an offscreen MuJoCo render.

The picture modules are imported when the command runs, so that other commands start without them.
"""

from __future__ import annotations

import argparse

from morphevo.cli._common import PICTURES, at_most
from morphevo.cli.develop import describe_channel
from morphevo.cli.simulate import add_body_argument
from morphevo.files import check_output
from morphevo.genome.files import load_phenotype
from morphevo.limits import MAX_PICTURE_SIZE

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "draw",
        help="draw a body from above (Matplotlib) or render it in MuJoCo (--render)",
        description="Top-view drawing of a body: modules by kind, hinge axes, hinge numbers; for a genome "
        "or phenotype with an evolved sensory channel, which hinges' oscillators receive the sensory input "
        "and how strongly (docs/cpg.md, 'Sensory channel').",
    )
    add_body_argument(parser)
    parser.add_argument("--out", required=True, metavar="body.png", help="the picture to write")
    parser.add_argument("--render", action="store_true", help="an offscreen MuJoCo render instead (PNG)")
    parser.add_argument("--title", help="title of the drawing (default: BODY)")
    width, height = MAX_PICTURE_SIZE
    parser.add_argument("--width", type=at_most(width), default=800, help="render width in pixels")
    parser.add_argument("--height", type=at_most(height), default=600, help="render height in pixels")
    parser.set_defaults(func=run)


#: What each kind of picture can be written as.
SUFFIXES = {"drawing": PICTURES, "render": (".png",)}


def run(args: argparse.Namespace) -> int:
    check_output(args.out, "picture", SUFFIXES["render" if args.render else "drawing"])
    body, brain = load_phenotype(args.body)
    channel = None if brain is None else brain.input_weights
    if args.render:
        from morphevo.render import render_body

        render_body(body, args.out, width=args.width, height=args.height)
    else:
        from morphevo.body.draw import save_body_drawing

        save_body_drawing(body, args.out, args.body if args.title is None else args.title, channel)
    print(f"{args.out}: {body.num_modules} modules, {len(body.hinges)} hinges")
    if channel is not None:
        print(describe_channel(channel))
    return 0
