"""``morphevo goto``: steer an agent to a target point by feedback; write its paths (CSV) and a picture."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from morphevo.brain.cpg import DYNAMICS
from morphevo.brain.feedback import DEFAULT_LAW, LAW_UNITS, FeedbackLaw
from morphevo.cli._common import (
    at_most,
    bounded,
    finite_float,
    index,
    magnitude,
    output_file,
    seconds,
    seed,
)
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.files import check_output
from morphevo.genome.files import load_phenotype
from morphevo.goto.agent import (
    Choice,
    SteeredAgent,
    load_stored_agent,
    phenotype_agent,
    split_agent_spec,
)
from morphevo.goto.path import RunSpec, iter_agent, plot_paths, reach_summary, run_brain, write_paths
from morphevo.limits import (
    MAX_DISTANCE,
    MAX_GAIN,
    MAX_REPLICATES,
    MAX_SEED,
    MAX_VIDEO_DURATION,
    MAX_WORKERS,
    check_duration,
)
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.simulate import control_ticks
from morphevo.steering.steer import EVOLVED_CHANNEL, describe_input

#: Default arrival radius, as a fraction of the start's distance from the target.
DEFAULT_RADIUS = 0.25


def add_choice_arguments(parser: argparse.ArgumentParser) -> None:
    """``--input-joint K --left-gain G``: the steering choice instead of the agent's calibration."""
    parser.add_argument(
        "--input-joint",
        type=index(MAX_SEED),
        metavar="K",
        help="hinge (depth-first index) that gets s (default: calibrated)",
    )
    parser.add_argument(
        "--left-gain",
        type=magnitude(MAX_GAIN),
        metavar="G",
        help="the signed gain that turns the agent left (default: calibrated; needed for a file)",
    )


def add_law_arguments(parser: argparse.ArgumentParser) -> None:
    """The feedback law's constants (docs/goto.md), defaulting to the tuned ones."""
    law = parser.add_argument_group("feedback law (docs/goto.md)")
    for name, unit in LAW_UNITS.items():
        default = getattr(DEFAULT_LAW, name)
        flag = "--" + name.replace("_", "-")
        law.add_argument(
            flag, type=finite_float, default=default, metavar="X", help=f"{unit} (default {default:g})"
        )


def law_from_args(args: argparse.Namespace) -> FeedbackLaw:
    """The law of ``add_law_arguments``' options."""
    return FeedbackLaw(**{name: getattr(args, name) for name in LAW_UNITS})


def choice_from_args(args: argparse.Namespace, stored: bool) -> Choice | None:
    """The given choice; None (take the calibration) when neither option is given for a stored agent.

    A stored agent takes both options or neither; a file needs ``--left-gain`` (input joint default:
    the genome's evolved channel if it has one, else 0).
    """
    if args.left_gain is None and args.input_joint is None:
        return None
    if args.left_gain is None:
        raise MorphevoError("--input-joint needs --left-gain (the signed gain that turns the agent left)")
    if args.input_joint is None and stored:
        raise MorphevoError(
            "--left-gain needs --input-joint for a stored agent (or give neither: calibration)"
        )
    return Choice(EVOLVED_CHANNEL if args.input_joint is None else args.input_joint, args.left_gain, "given")


GROUP = "targeted locomotion"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "goto",
        help="steer an agent to a target point by feedback on its course (docs/goto.md)",
        description="Simulate an agent whose sensory gain is chosen at every control tick from the bearing "
        "error between its recent course and the direction to the target. AGENT is DB_URL:EXPERIMENT:ROBOT "
        "(ROBOT an individual id; its calibration gives the input hinge and gain) or a genome or phenotype "
        "file (give --left-gain). Writes the paths of every replicate (CSV) and a picture (PATH.png).",
    )
    parser.add_argument(
        "agent", metavar="AGENT", help="DB_URL:EXPERIMENT:ROBOT, or a genome or phenotype file"
    )
    parser.add_argument(
        "--target",
        nargs=2,
        type=magnitude(MAX_DISTANCE, " m"),
        required=True,
        metavar=("X", "Y"),
        help="target point, m",
    )
    parser.add_argument("--duration", type=seconds(), default=60.0, help="simulated seconds (default 60)")
    parser.add_argument(
        "--replicates", type=at_most(MAX_REPLICATES), default=1, help="replicates (default 1)"
    )
    parser.add_argument(
        "--out",
        required=True,
        type=output_file("paths file", (".csv",)),
        metavar="PATH.csv",
        help="paths (CSV)",
    )
    parser.add_argument(
        "--video", nargs="?", const="", metavar="PATH.mp4", help="also render replicate 0 (default PATH.mp4)"
    )
    parser.add_argument(
        "--radius",
        type=bounded(0.0, MAX_DISTANCE, " m"),
        help="arrival radius, m (default 0.25 x the target's distance)",
    )
    add_choice_arguments(parser)
    parser.add_argument("--dynamics", choices=DYNAMICS, default="continuous", help="a file's CPG dynamics")
    parser.add_argument("--physics", choices=list(PHYSICS_PRESETS), default="paper", help="a file's physics")
    parser.add_argument("--seed", type=seed, default=0, help="seed of a file's replicates (default 0)")
    parser.add_argument("--threads", type=at_most(MAX_WORKERS), help="runs at once (default: one per core)")
    add_law_arguments(parser)
    parser.set_defaults(func=run)


def _agent(args: argparse.Namespace) -> SteeredAgent:
    parts = split_agent_spec(args.agent)
    if parts is not None:
        return load_stored_agent(*parts, choice_from_args(args, stored=True))
    body, brain = load_phenotype(args.agent)
    choice = choice_from_args(args, stored=False)
    if choice is not None and choice.input_hinge == EVOLVED_CHANNEL and brain and brain.input_weights is None:
        choice = dataclasses.replace(choice, input_hinge=0)  # no channel of its own: the paper's hinge 0
    name = Path(args.agent).stem
    return phenotype_agent(
        name, body, brain, choice, dynamics=args.dynamics, physics=args.physics, seed=args.seed
    )


def _outputs(args: argparse.Namespace, duration: float) -> tuple[Path, Path, Path | None]:
    """The CSV, the picture and the video (or None), checked before any work."""
    out = Path(args.out)
    picture = check_output(out.with_suffix(".png"), "picture")
    if args.video is None:
        return out, picture, None
    from morphevo.render import VIDEO_SUFFIXES  # rendering is imported only when asked for

    check_duration(duration, "video duration", MAX_VIDEO_DURATION)
    return out, picture, check_output(args.video or out.with_suffix(".mp4"), "video", VIDEO_SUFFIXES)


def run(args: argparse.Namespace) -> int:
    target = tuple(args.target)
    duration = args.duration
    control_ticks(duration)
    law = law_from_args(args)
    distance = math.hypot(*target)
    radius = DEFAULT_RADIUS * distance if args.radius is None else args.radius
    if not radius > 0:
        raise MorphevoError(f"the arrival radius must be > 0 m, not {radius:g} (is the target the start?)")
    out, picture, video = _outputs(args, duration)
    agent = _agent(args)
    specs = [RunSpec(r, target) for r in range(args.replicates)]
    outcomes = list(iter_agent(agent, specs, duration, law, args.threads))
    paths = [(r, o) for r, o in enumerate(outcomes) if not isinstance(o, EvaluationError)]
    for replicate, outcome in enumerate(outcomes):
        if isinstance(outcome, EvaluationError):
            print(f"replicate {replicate}: failed: {outcome}")
            continue
        reach = reach_summary(outcome, target, radius)
        arrived = "not reached" if reach["arrival_t"] is None else f"reached at {reach['arrival_t']:g} s"
        print(
            f"replicate {replicate}: {arrived}; closest {reach['closest']:.3f} m at {reach['closest_t']:g} s,"
            f" final {reach['final']:.3f} m, travelled {reach['travelled']:.2f} m"
        )
    if not paths:
        print("error: every replicate failed", file=sys.stderr)
        return 1
    if video is not None and paths[0][0] != 0:
        print("no video: replicate 0 failed", file=sys.stderr)
        video = None
    if video is not None:
        from morphevo.render import record_video

        record_video(agent.body, run_brain(agent, specs[0], law), video, duration, physics=agent.physics)
    write_paths(out, paths, target)
    choice = agent.choice
    entry = describe_input(choice.input_hinge)
    title = f"{agent.name}: {entry}, left gain {choice.left_gain:g} ({choice.source})"
    plot_paths(picture, paths, target, radius, title)
    print(f"wrote {out}, {picture}" + ("" if video is None else f", {video}"))
    return 0
