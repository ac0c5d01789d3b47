"""Goto runs of one agent: feedback to a target, or a fixed gain; how close a path comes to a target;
the path as CSV and as a picture.

Every run of an agent goes through ``sim.batch.iter_batch`` on one model (threads; each trajectory is
bit for bit the one a run alone gives). Replicate r is the agent's CPG under ``brain.perturb``.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from morphevo.brain.feedback import DEFAULT_LAW, FeedbackBrain, FeedbackLaw
from morphevo.errors import MorphevoError
from morphevo.evolve.targeted import distances
from morphevo.goto.agent import SteeredAgent
from morphevo.sim.batch import Outcome, iter_batch
from morphevo.sim.controller import Brain
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory


@dataclass(frozen=True)
class RunSpec:
    """One run of an agent: ``target`` (x, y) steered to by feedback, or None for the fixed ``gain``."""

    replicate: int
    target: tuple[float, float] | None = None
    gain: float = 0.0


def run_brain(agent: SteeredAgent, spec: RunSpec, law: FeedbackLaw) -> Brain:
    """The brain of one run: the replicate's CPG under feedback to the target, or with the fixed gain."""
    cpg = agent.replicate(spec.replicate)
    if spec.target is None:
        return dataclasses.replace(cpg, sensory_gain=spec.gain)
    return FeedbackBrain(cpg, spec.target, agent.choice.left_gain, law)


def iter_agent(
    agent: SteeredAgent,
    specs: Sequence[RunSpec],
    duration: float,
    law: FeedbackLaw = DEFAULT_LAW,
    threads: int | None = None,
    simulator: Simulator | None = None,
) -> Iterator[Outcome]:
    """Simulate the runs of ``specs`` for ``duration`` s, ``threads`` at a time; yield each run's trajectory
    or the error that ended it, in order, as soon as it is done (``sim.batch.iter_batch``)."""
    simulator = simulator or Simulator(agent.body, agent.physics)
    brains = [run_brain(agent, spec, law) for spec in specs]
    return iter_batch(simulator, brains, duration, threads)


def reaches(x: np.ndarray, y: np.ndarray, target: Sequence[float], radius: float) -> bool:
    """True when the path ``x``, ``y`` comes within ``radius`` m of ``target`` at some sample."""
    return bool(distances(x, y, target).min() <= radius)


def write_paths(path: str | Path, runs: Sequence[tuple[int, Trajectory]], target: Sequence[float]) -> Path:
    """One CSV of the paths of (replicate, trajectory) ``runs``, full float precision: columns
    ``replicate,t,x,y,z,heading,s,distance`` (s of the latest control tick, distance to the target)."""
    path = Path(path)
    try:
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["replicate", "t", "x", "y", "z", "heading", "s", "distance"])
            for replicate, run in runs:
                columns = (
                    run.t,
                    run.x,
                    run.y,
                    run.z,
                    run.heading,
                    run.sample_s(),
                    distances(run.x, run.y, target),
                )
                writer.writerows(
                    [replicate, *map(repr, map(float, row))] for row in zip(*columns, strict=True)
                )
    except OSError as exc:
        raise MorphevoError(f"{path}: cannot write the paths ({exc.strerror or exc})") from None
    return path


def draw_target(axes: Axes, target: Sequence[float], radius: float, colour: str = "tab:red") -> None:
    """The target as a cross inside its arrival circle."""
    axes.plot(*target, "x", color=colour, markersize=8)
    axes.add_patch(Circle(tuple(target), radius, fill=False, color=colour, linestyle="--", linewidth=1))


def plot_paths(
    path: str | Path,
    runs: Sequence[tuple[int, Trajectory]],
    target: Sequence[float],
    radius: float,
    title: str,
) -> Path:
    """A picture of the paths of (replicate, trajectory) ``runs``, the start (black +) and the target with
    its arrival circle."""
    fig = Figure(figsize=(5.5, 5.0), layout="constrained")
    axes = fig.add_subplot()
    for replicate, run in runs:
        axes.plot(run.x, run.y, linewidth=1, label=f"replicate {replicate}")
        axes.plot(run.x[-1], run.y[-1], "o", markersize=3, color=axes.lines[-1].get_color())
    axes.plot(0, 0, "k+", markersize=10, label="start")
    draw_target(axes, target, radius)
    axes.set_aspect("equal", adjustable="datalim")
    axes.set(title=title, xlabel="x (m)", ylabel="y (m)")
    if len(runs) <= 10:
        axes.legend(fontsize="small")
    path = Path(path)
    try:
        fig.savefig(path, dpi=110)
    except (OSError, ValueError) as exc:
        raise MorphevoError(f"{path}: cannot write the picture ({exc})") from None
    return path


def reach_summary(trajectory: Trajectory, target: Sequence[float], radius: float) -> dict[str, float | None]:
    """Closest approach (m, and when, s), first arrival within ``radius`` (s, or None), final distance."""
    gaps = distances(trajectory.x, trajectory.y, target)
    closest = int(np.argmin(gaps))
    inside = np.flatnonzero(gaps <= radius)
    return {
        "closest": float(gaps[closest]),
        "closest_t": float(trajectory.t[closest]),
        "arrival_t": float(trajectory.t[inside[0]]) if inside.size else None,
        "final": float(gaps[-1]),
        "travelled": float(np.hypot(np.diff(trajectory.x), np.diff(trajectory.y)).sum()),
    }


def targets_around(distance: float, directions: int = 8) -> list[tuple[float, float]]:
    """``directions`` targets ``distance`` m from the start (0, 0), 360 / ``directions`` deg apart from +x."""
    angles = [2 * math.pi * k / directions for k in range(directions)]
    return [(distance * math.cos(a), distance * math.sin(a)) for a in angles]
