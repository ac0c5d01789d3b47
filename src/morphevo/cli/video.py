"""``morphevo video``: a simulation of a body rendered offscreen to MP4 or GIF."""

from __future__ import annotations

import argparse

from morphevo.cli._common import at_most, output_file
from morphevo.cli.simulate import add_phenotype_arguments, evaluation_failed, phenotype_from_args
from morphevo.errors import EvaluationError
from morphevo.limits import MAX_PICTURE_SIZE, MAX_VIDEO_DURATION

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "video",
        help="simulate a body and write a video of it (MP4 or GIF, offscreen)",
        description=(
            "Simulate a body and render every control tick (20 fps) into a video; "
            "the imageio-ffmpeg wheel's FFmpeg encodes it."
        ),
    )
    add_phenotype_arguments(parser, duration=10.0, max_duration=MAX_VIDEO_DURATION)
    parser.add_argument(
        "--out",
        required=True,
        type=output_file("video", (".mp4", ".gif")),
        metavar="walk.mp4",
        help="the video to write (.mp4 or .gif)",
    )
    width, height = MAX_PICTURE_SIZE
    parser.add_argument("--width", type=at_most(width), default=640, help="width in pixels (even for MP4)")
    parser.add_argument("--height", type=at_most(height), default=480, help="height in pixels (even for MP4)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from morphevo.render import record_video

    body, brain = phenotype_from_args(args)
    try:
        trajectory = record_video(
            body, brain, args.out, args.duration, width=args.width, height=args.height, physics=args.physics
        )
    except EvaluationError as exc:
        return evaluation_failed(exc)
    print(f"{args.out}: {args.duration:g} s, fitness {trajectory.fitness:.4f} m")
    return 0
