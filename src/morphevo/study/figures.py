"""Figures of the steering study, each a function of the loaded data that saves a PNG and returns it.

Paper figures: 6 (sensory input s over time), 10 and 12 (paths and theta over time per gain), 11 and 13
(per-robot correlations), Table I (the correlation cascade). Colours follow the paper's Figs. 10, 12:
bright blue no input, green negative, dark blue positive. Figures are built on ``matplotlib.figure.Figure``
directly (no pyplot state, no display needed).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.study.statistics import (
    CASCADE_FORMATS,
    METRIC_LABELS,
    CascadeTable,
    Encoding,
    correlation_cascade,
    metric_names,
    robot_correlations,
)
from morphevo.study.trajectories import SteeringData

ROBOTS_PER_ROW = 3
_SIGN_COLOURS = {-1.0: "tab:green", 0.0: "deepskyblue", 1.0: "darkblue"}
_METRIC_COLOURS = {"final_x": "tab:blue", "final_y": "tab:orange", "final_theta": "tab:purple"}


def _gain_colour(gain: float, gains: tuple[float, ...]) -> tuple[str, float]:
    """Colour by the gain's sign; several gains of one sign fade with decreasing magnitude."""
    largest = max(abs(g) for g in gains if np.sign(g) == np.sign(gain))
    alpha = 1.0 if gain == 0 else 0.35 + 0.65 * abs(gain) / largest
    return _SIGN_COLOURS[float(np.sign(gain))], alpha


def _broken_at_wraps(t: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gaps (NaN) where theta wraps across +-180 degrees, so the plot draws no false vertical jumps."""
    jumps = np.flatnonzero(np.abs(np.diff(theta)) > 180.0) + 1
    return np.insert(t, jumps, np.nan), np.insert(theta, jumps, np.nan)


def _robot_axes(fig: Figure, n_robots: int, panels: int) -> list[list[Axes]]:
    """``panels`` axes per robot, ``ROBOTS_PER_ROW`` robots per row."""
    rows = math.ceil(n_robots / ROBOTS_PER_ROW)
    columns = min(n_robots, ROBOTS_PER_ROW) * panels
    grid = fig.add_gridspec(rows, columns)
    return [
        [fig.add_subplot(grid[i // ROBOTS_PER_ROW, (i % ROBOTS_PER_ROW) * panels + p]) for p in range(panels)]
        for i in range(n_robots)
    ]


def _save(fig: Figure, path: str | Path) -> Figure:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return fig


def plot_paths(data: SteeringData, path: str | Path, title: str | None = None) -> Figure:
    """Figs. 10, 12: per robot, the xy path of each gain and theta (polar angle of the position) over t."""
    n = len(data.robots)
    rows = math.ceil(n / ROBOTS_PER_ROW)
    fig = Figure(figsize=(5.2 * min(n, ROBOTS_PER_ROW) * 1.15, 3.3 * rows), layout="constrained")
    for (xy, angle), (robot_id, robot) in zip(_robot_axes(fig, n, 2), data.robots.items(), strict=True):
        for gain, run in robot.runs.items():
            colour, alpha = _gain_colour(gain, data.gains)
            xy.plot(run.x, run.y, color=colour, alpha=alpha, label=f"gain {gain:g}")
            xy.plot(run.x[-1], run.y[-1], "o", color=colour, alpha=alpha, markersize=4)
            angle.plot(*_broken_at_wraps(run.t, run.theta), color=colour, alpha=alpha, linewidth=1)
        xy.plot(0, 0, "k+", markersize=8)
        xy.set_aspect("equal", adjustable="datalim")
        xy.set(title=f"robot {robot_id}", xlabel="x (m)", ylabel="y (m)")
        angle.set(title="θ = atan2(y, x)", xlabel="t (s)", ylabel="θ (deg)", ylim=(-185, 185))
    fig.axes[0].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_robot_correlations(
    data: SteeringData, path: str | Path, encoding: Encoding = "numeric", title: str | None = None
) -> Figure:
    """Figs. 11, 13: per robot, Pearson's r of the gain with each final value (a gap: undefined)."""
    correlations = robot_correlations(data, encoding)
    metrics = metric_names(data)
    fig = Figure(figsize=(max(6.0, 0.9 * len(correlations) + 2), 4.0), layout="constrained")
    ax = fig.add_subplot()
    positions = np.arange(len(correlations))
    width = 0.8 / len(metrics)
    for k, metric in enumerate(metrics):
        values = [correlations[robot_id][metric] for robot_id in correlations]
        ax.bar(
            positions + (k - (len(metrics) - 1) / 2) * width,
            values,
            width,
            label=f"gain vs {METRIC_LABELS[metric]}",
            color=_METRIC_COLOURS.get(metric, "tab:red"),
        )
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xticks(positions, [f"robot {robot_id}" for robot_id in correlations], rotation=30, ha="right")
    ax.set(
        ylim=(-1.05, 1.05), ylabel="Pearson r", title=title or f"Sensory input vs final values ({encoding})"
    )
    ax.legend(fontsize="small", ncols=len(metrics), loc="lower center", bbox_to_anchor=(0.5, 1.08))
    return _save(fig, path)


def plot_cascade(table: CascadeTable, path: str | Path) -> Figure:
    """Table I as a heat map of r (annotated; bootstrap interval below each value where computed)."""
    values = np.array([[table.cells[name][m].r for m in table.metrics] for name in PAPER_MEASURES])
    fig = Figure(figsize=(2.0 + 1.9 * len(table.metrics), 6.0), layout="constrained")
    ax = fig.add_subplot()
    image = ax.imshow(np.ma.masked_invalid(values), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for i, name in enumerate(PAPER_MEASURES):
        for j, metric in enumerate(table.metrics):
            cell = table.cells[name][metric]
            text = "n/a" if math.isnan(cell.r) else f"{cell.r:.3f}"
            if not math.isnan(cell.ci_low):
                text += f"\n[{cell.ci_low:.2f}, {cell.ci_high:.2f}]"
            ax.text(j, i, text, ha="center", va="center", fontsize=8)
    first = table.cells[PAPER_MEASURES[0]]
    ax.set_xticks(
        range(len(table.metrics)),
        [f"gain vs {METRIC_LABELS[m]}\n({first[m].n_robots} robots)" for m in table.metrics],
    )
    ax.set_yticks(range(len(PAPER_MEASURES)), PAPER_MEASURES)
    ax.set_title(f"Correlation cascade (Table I), gain encoding: {table.encoding}")
    fig.colorbar(image, ax=ax, label="Pearson r")
    return _save(fig, path)


def plot_sensory_input(data: SteeringData, path: str | Path) -> Figure:
    """Fig. 6: per robot, s over time for each gain, with its mean +- std over the run as a band."""
    if not data.has_s:
        raise MorphevoError(f"{data.folder}: no 's' column, so no sensory-input figure (Fig. 6)")
    n = len(data.robots)
    rows = math.ceil(n / ROBOTS_PER_ROW)
    fig = Figure(figsize=(4.5 * min(n, ROBOTS_PER_ROW), 3.0 * rows), layout="constrained")
    for (ax,), (robot_id, robot) in zip(_robot_axes(fig, n, 1), data.robots.items(), strict=True):
        for gain, run in robot.runs.items():
            assert run.s is not None
            colour, alpha = _gain_colour(gain, data.gains)
            mean, std = float(run.s.mean()), float(run.s.std())
            ax.plot(run.t, run.s, color=colour, alpha=alpha, linewidth=1, label=f"gain {gain:g}")
            ax.axhspan(mean - std, mean + std, color=colour, alpha=0.12 * alpha)
            ax.axhline(mean, color=colour, alpha=alpha, linestyle="--", linewidth=1)
        ax.set(title=f"robot {robot_id}", xlabel="t (s)", ylabel="s")
    fig.axes[0].legend(fontsize="small")
    return _save(fig, path)


def steering_figures(
    data: SteeringData,
    out: str | Path,
    encoding: Encoding = "numeric",
    rng: np.random.Generator | None = None,
) -> dict[str, Path]:
    """Write every figure the folder supports, and Table I as md/csv/json, into ``out``.

    Returns the written files by name. ``rng`` (optional) gives Table I its bootstrap intervals.
    """
    out = Path(out)
    table = correlation_cascade(data, encoding, rng=rng)
    written = {
        "paths": out / "paths.png",
        "robot_correlations": out / "robot-correlations.png",
        "cascade": out / "cascade.png",
    }
    for figure in (
        plot_paths(data, written["paths"]),
        plot_robot_correlations(data, written["robot_correlations"], encoding),
        plot_cascade(table, written["cascade"]),
    ):
        figure.clear()
    if data.has_s:
        written["sensory_input"] = out / "sensory-input.png"
        plot_sensory_input(data, written["sensory_input"]).clear()
    suffixes = {"markdown": "md", "csv": "csv", "json": "json"}
    for fmt, render in CASCADE_FORMATS.items():
        written[f"cascade_{fmt}"] = out / f"cascade.{suffixes[fmt]}"
        written[f"cascade_{fmt}"].write_text(render(table))
    return written
