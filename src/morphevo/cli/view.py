"""``morphevo view``: watch a simulation in MuJoCo's interactive viewer (needs a display)."""

from __future__ import annotations

import argparse
import os
import sys
import time

import mujoco

from morphevo.cli.simulate import add_phenotype_arguments, evaluation_failed, phenotype_from_args
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.sim.simulate import Simulator


class _ViewerClosed(Exception):
    """The person closed the viewer's window."""


GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "view",
        help="watch a body walk in MuJoCo's viewer (needs a display)",
        description="Simulate a body in real time in MuJoCo's passive viewer; close the window to stop.",
    )
    add_phenotype_arguments(parser, duration=30.0)
    parser.set_defaults(func=run)


def has_display() -> bool:
    """True where a window can open: macOS and Windows, or an X11 / Wayland display on Linux."""
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


def run(args: argparse.Namespace) -> int:
    if not has_display():
        raise MorphevoError(
            "no display ($DISPLAY and $WAYLAND_DISPLAY are unset): `morphevo view` needs a screen; "
            "use `morphevo video BODY --out walk.mp4` or `morphevo draw BODY --render --out body.png`"
        )
    import mujoco.viewer

    body, brain = phenotype_from_args(args)
    simulator = Simulator(body, args.physics)
    start = time.perf_counter()

    def show(data: mujoco.MjData) -> None:
        if not viewer.is_running():
            raise _ViewerClosed
        viewer.sync()
        time.sleep(max(0.0, data.time - (time.perf_counter() - start)))

    with mujoco.viewer.launch_passive(simulator.model, simulator.data) as viewer:
        try:
            trajectory = simulator.run(brain, args.duration, observe=show)
        except _ViewerClosed:
            return 0
        except EvaluationError as exc:
            return evaluation_failed(exc)
    print(f"{args.duration:g} s, fitness {trajectory.fitness:.4f} m")
    return 0
