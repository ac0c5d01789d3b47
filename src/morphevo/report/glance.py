"""The summary's figure: does the input steer? Per experiment (a row of panels), each chosen agent's paths
at the gains (replicate 0, small multiples on one scale per experiment) with its verdict in the panel's
title, and below it the calibrated choice's held-out verdict and the goto directions reached, where
stored. Gains are drawn as in Figs. 10, 12 (``figures.gain_style``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from morphevo.analysis.trajectories import SteeringData
from morphevo.report.figures import DPI, OKABE_ITO, PAGE_WIDTH, gain_style

#: Panels per row.
PER_ROW = 5
#: The title's colour per verdict word (both families): steered, steered the wrong way, neither.
VERDICT_COLOURS = {
    "as intended": OKABE_ITO["bluish green"],
    "swapped": OKABE_ITO["vermillion"],
    "no effect": "0.35",
    "not bounded": "0.35",
}


@dataclass
class AgentGlance:
    """One agent's panel: its replicate-0 path (x, y in m) per gain, its verdict word, the held-out verdict
    of its calibrated choice and the goto directions reached (feedback, open loop), where stored."""

    robot: str
    paths: dict[float, tuple[np.ndarray, np.ndarray]]
    verdict: str
    calibrated: str | None = None
    goto: tuple[int, int] | None = None


@dataclass
class ExperimentGlance:
    """One experiment's row: its name, the gains drawn, and its agents."""

    name: str
    gains: tuple[float, ...]
    agents: list[AgentGlance] = field(default_factory=list)


def agents_of(data: SteeringData, verdicts: dict[str, str]) -> list[AgentGlance]:
    """An ``AgentGlance`` per robot of a trajectory folder, with its verdict word (robot id -> word;
    "not judged" where it has none)."""
    return [
        AgentGlance(
            robot, {g: (run.x, run.y) for g, run in runs.runs.items()}, verdicts.get(robot, "not judged")
        )
        for robot, runs in data.robots.items()
    ]


def _limits(agents: Sequence[AgentGlance]) -> tuple[tuple[float, float], tuple[float, float]]:
    """A square window (x and y limits, m) that holds every path of the experiment, a margin around."""
    x = np.concatenate([px for a in agents for px, _ in a.paths.values()])
    y = np.concatenate([py for a in agents for _, py in a.paths.values()])
    half = max(float(np.ptp(x)), float(np.ptp(y)), 0.05) * 0.55
    cx, cy = (x.min() + x.max()) / 2, (y.min() + y.max()) / 2
    return (cx - half, cx + half), (cy - half, cy + half)


def plot_glance(experiments: Sequence[ExperimentGlance], path: str | Path) -> Figure:
    """The summary figure (PNG at ``path``): a row of panels per experiment, ``PER_ROW`` at most per row
    (as many columns as the most agents of an experiment need)."""
    shown = [e for e in experiments if e.agents]
    if not shown:
        raise ValueError("no experiment has agents to draw")
    rows = [math.ceil(len(e.agents) / PER_ROW) for e in shown]
    columns = min(PER_ROW, max(len(e.agents) for e in shown))
    panel = PAGE_WIDTH / PER_ROW
    width = max(panel * columns, 4.5)
    fig = Figure(figsize=(width, sum(rows) * (panel + 0.55) + 0.45 * len(shown)), layout="constrained")
    subfigures = fig.subfigures(len(shown), 1, height_ratios=rows, squeeze=False)[:, 0]
    for sub, experiment, n_rows in zip(subfigures, shown, rows, strict=True):
        xlim, ylim = _limits(experiment.agents)
        axes = sub.subplots(n_rows, columns, squeeze=False).ravel()
        for ax, agent in zip(axes, experiment.agents, strict=False):
            for gain, (x, y) in sorted(agent.paths.items()):
                ax.plot(x, y, linewidth=1.1, **gain_style(gain, experiment.gains))
            x, y = next(iter(agent.paths.values()))
            ax.plot(x[0], y[0], "+", color="black", markersize=8, markeredgewidth=1.3)
            ax.set(xlim=xlim, ylim=ylim, aspect="equal")
            ax.tick_params(labelsize=6)
            ax.xaxis.set_major_locator(MaxNLocator(4))
            ax.yaxis.set_major_locator(MaxNLocator(4))
            ax.set_title(
                f"robot {agent.robot}: {agent.verdict}",
                fontsize=8.5,
                color=VERDICT_COLOURS.get(agent.verdict, "black"),
                fontweight="bold",
            )
            below = []
            if agent.calibrated is not None:
                below.append(f"calibrated: {agent.calibrated}")
            if agent.goto is not None:
                below.append(f"goto {agent.goto[0]}/8 (open loop {agent.goto[1]}/8)")
            ax.set_xlabel("\n".join(below) if below else "x (m)", fontsize=7)
        for ax in axes[len(experiment.agents) :]:
            ax.set_axis_off()
        handles = [
            Line2D([], [], linewidth=1.4, label=f"gain {g:g}", **gain_style(g, experiment.gains))
            for g in experiment.gains
        ]
        sub.legend(handles=handles, loc="outside upper right", ncols=len(handles), fontsize=7, frameon=False)
        sub.suptitle(f"{experiment.name} (x, y in m; + start)", fontsize=9.5, ha="left", x=0.01)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return fig
