"""``morphevo simulate``: one closed-loop evaluation of a body, its trajectory written as CSV."""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from morphevo.body.body import Body
from morphevo.brain.cpg import DYNAMICS, random_cpg_brain
from morphevo.cli._common import index, magnitude, output_file, seconds, seed
from morphevo.errors import EvaluationError
from morphevo.genome.files import load_phenotype
from morphevo.limits import MAX_DURATION, MAX_GAIN, MAX_SEED
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.controller import Brain
from morphevo.sim.simulate import Simulator
from morphevo.sim.sine import random_sine_brain

CONTROLLERS = ("sine", "cpg")


def add_body_argument(parser: argparse.ArgumentParser) -> None:
    """The positional BODY: a body file, a standard body's name or a genome file."""
    parser.add_argument(
        "body", metavar="BODY", help="a body file, a standard body name, a genome or a phenotype file"
    )


def add_physics_argument(parser: argparse.ArgumentParser) -> None:
    """``--physics``: a preset of ``morphevo.physics``."""
    parser.add_argument("--physics", choices=list(PHYSICS_PRESETS), default="paper", help="physics preset")


def add_phenotype_arguments(
    parser: argparse.ArgumentParser, duration: float, max_duration: float = MAX_DURATION
) -> None:
    """BODY and the options that choose its brain and physics (shared with ``view`` and ``video``);
    ``--duration`` defaults to ``duration`` and may be at most ``max_duration`` seconds."""
    add_body_argument(parser)
    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="sine",
        help="brain for a body without one: open-loop sine or a random CPG (a genome brings its own)",
    )
    parser.add_argument("--seed", type=seed, default=0, help="seed of the random brain (default 0)")
    parser.add_argument(
        "--duration",
        type=seconds(max_duration),
        default=duration,
        help=f"seconds (default {duration:g}, at most {max_duration:g})",
    )
    add_physics_argument(parser)
    parser.add_argument(
        "--gain",
        type=magnitude(MAX_GAIN),
        default=0.0,
        help="sensory gain of the CPG (paper: -0.05, 0, 0.05)",
    )
    parser.add_argument(
        "--input-joint",
        type=index(MAX_SEED),
        default=0,
        help="hinge (depth-first index) that gets the sensory input",
    )
    parser.add_argument(
        "--dynamics", choices=DYNAMICS, default="continuous", help="the CPG's dynamics (docs/cpg.md)"
    )


def phenotype_from_args(args: argparse.Namespace) -> tuple[Body, Brain]:
    """The body named by ``args.body`` and its brain: the genome's own or a random ``--controller``.

    A genome's CPG takes ``--gain``, ``--input-joint`` and ``--dynamics`` too (the steering study's
    re-simulation).
    """
    body, brain = load_phenotype(args.body)
    if brain is not None:
        if args.controller != "sine":
            print("note: a genome brings its own brain; --controller is ignored", file=sys.stderr)
        changes = {"sensory_gain": args.gain, "input_hinge": args.input_joint, "dynamics": args.dynamics}
        return body, dataclasses.replace(brain, **changes)
    rng = np.random.default_rng(args.seed)
    if args.controller == "cpg":
        settings = {"sensory_gain": args.gain, "input_hinge": args.input_joint, "dynamics": args.dynamics}
        return body, random_cpg_brain(body, rng, **settings)
    return body, random_sine_brain(body, rng)


def evaluation_failed(error: EvaluationError) -> int:
    """Report a failed simulation (diverging physics, a failing brain) and return exit code 1."""
    print(f"error: the simulation failed: {error}", file=sys.stderr)
    return 1


GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="simulate a body under a closed-loop controller and write its trajectory (CSV)",
        description="Simulate a body in MuJoCo; write the core's trajectory sampled at 5 Hz as CSV.",
    )
    add_phenotype_arguments(parser, duration=30.0)
    parser.add_argument(
        "--out",
        required=True,
        type=output_file("trajectory file"),
        metavar="TRAJ.csv",
        help="the CSV to write",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    body, brain = phenotype_from_args(args)
    try:
        trajectory = Simulator(body, args.physics).run(brain, args.duration)
    except EvaluationError as exc:
        return evaluation_failed(exc)
    trajectory.to_csv(args.out)
    summary = trajectory.summary()
    print(
        f"{args.out}: {summary['samples']} samples over {summary['duration']:g} s, "
        f"fitness {summary['fitness']:.4f} m, "
        f"final (x, y) = ({summary['final_x']:.4f}, {summary['final_y']:.4f}) m, "
        f"heading {summary['final_heading']:.3f} rad"
    )
    return 0
