"""Figures of the steering study, each a function of the loaded data that saves a PNG and returns it.

Paper figures: 6 (sensory input s over time), 10 and 12 (paths and theta over time per gain), 11 and 13
(per-robot correlations), Table I (the correlation cascade). Every panel has its own legend. Colours are
Okabe and Ito's (2008) palette, told apart with every common colour-vision deficiency, and gains differ by
line style as well: negative gains vermillion dashed, no input black solid, positive gains blue
dash-dotted (the paper's Figs. 10, 12 use green, light blue and dark blue); several gains of one sign
fade with decreasing magnitude. Figures are at most ``PAGE_WIDTH`` inches wide at ``DPI`` (shown at full
size in the report) and built on ``matplotlib.figure.Figure`` directly (no pyplot state, no display).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from morphevo.analysis.statistics import (
    CASCADE_FORMATS,
    METRIC_LABELS,
    CascadeTable,
    Encoding,
    correlation_cascade,
    metric_names,
    robot_correlations,
)
from morphevo.analysis.trajectories import SteeringData
from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError

#: Okabe and Ito's colour-blind safe palette (Color Universal Design, 2008).
OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky blue": "#56B4E9",
    "bluish green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish purple": "#CC79A7",
}
#: Colour and line style of a gain by its sign.
GAIN_STYLES = {
    -1.0: (OKABE_ITO["vermillion"], "--"),
    0.0: (OKABE_ITO["black"], "-"),
    1.0: (OKABE_ITO["blue"], "-."),
}
#: Colour and hatching of the bars of each per-robot correlation (Figs. 11, 13).
METRIC_STYLES = {
    "final_x": (OKABE_ITO["blue"], ""),
    "final_y": (OKABE_ITO["orange"], "//"),
    "final_theta": (OKABE_ITO["sky blue"], ".."),
    "final_heading": (OKABE_ITO["black"], "xx"),
}
#: Width of the report's figures, inches, and their resolution (1100 pixels wide at most).
PAGE_WIDTH = 11.0
DPI = 100
#: Robots per row of the per-robot figures (paths: two panels per robot).
PATH_ROBOTS_PER_ROW = 2
ROBOTS_PER_ROW = 3
#: Fewest robots whose bootstrap interval of r says something: with n robots, a resample holds only two
#: distinct robots with probability C(n, 2) (2^n - 2) / n^n, and then r is exactly +-1. That is 9.6 % of
#: resamples at n = 5 (33 % at 4, 67 % at 3): at least one end of a 95 % interval is +-1 whatever the data.
#: At n = 6 it is 2.0 %, below the 2.5 % of one tail.
MIN_ROBOTS_FOR_INTERVAL = 6


def two_robot_share(n: int) -> float:
    """The share of bootstrap resamples of ``n`` robots that hold exactly two distinct robots."""
    return math.comb(n, 2) * (2**n - 2) / n**n if n >= 2 else 0.0


def gain_style(gain: float, gains: tuple[float, ...]) -> dict[str, object]:
    """Line colour, style and alpha of a gain: by its sign, fading with decreasing magnitude."""
    colour, style = GAIN_STYLES[float(np.sign(gain))]
    largest = max(abs(g) for g in gains if np.sign(g) == np.sign(gain))
    alpha = 1.0 if gain == 0 else 0.35 + 0.65 * abs(gain) / largest
    return {"color": colour, "linestyle": style, "alpha": alpha}


def _broken_at_wraps(t: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gaps (NaN) where theta wraps across +-180 degrees, so the plot draws no false vertical jumps."""
    jumps = np.flatnonzero(np.abs(np.diff(theta)) > 180.0) + 1
    return np.insert(t, jumps, np.nan), np.insert(theta, jumps, np.nan)


def _robot_axes(fig: Figure, n_robots: int, panels: int, per_row: int) -> list[list[Axes]]:
    """``panels`` axes per robot, ``per_row`` robots per row."""
    rows = math.ceil(n_robots / per_row)
    columns = min(n_robots, per_row) * panels
    grid = fig.add_gridspec(rows, columns)
    return [
        [fig.add_subplot(grid[i // per_row, (i % per_row) * panels + p]) for p in range(panels)]
        for i in range(n_robots)
    ]


def _save(fig: Figure, path: str | Path) -> Figure:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return fig


def _legend(ax: Axes, handles: list | None = None) -> None:
    ax.legend(handles=handles, fontsize=7, loc="best", framealpha=0.85, handlelength=2.6)


def plot_paths(data: SteeringData, path: str | Path, title: str | None = None) -> Figure:
    """Figs. 10, 12: per robot, the xy path of each gain and theta (polar angle of the position) over t.

    The start (+) and each run's end (a dot in its gain's colour) are marked and named in the legend.
    """
    n = len(data.robots)
    rows = math.ceil(n / PATH_ROBOTS_PER_ROW)
    fig = Figure(figsize=(PAGE_WIDTH * min(n, PATH_ROBOTS_PER_ROW) / 2, 3.1 * rows), layout="constrained")
    axes = _robot_axes(fig, n, 2, PATH_ROBOTS_PER_ROW)
    for (xy, angle), (robot_id, robot) in zip(axes, data.robots.items(), strict=True):
        for gain, run in robot.runs.items():
            style = gain_style(gain, data.gains)
            xy.plot(run.x, run.y, linewidth=1.2, label=f"gain {gain:g}", **style)
            xy.plot(run.x[-1], run.y[-1], "o", color=style["color"], alpha=style["alpha"], markersize=5)
            angle.plot(*_broken_at_wraps(run.t, run.theta), linewidth=1, label=f"gain {gain:g}", **style)
        first = next(iter(robot.runs.values()))
        xy.plot(first.x[0], first.y[0], "+", color="black", markersize=10, markeredgewidth=1.5)
        xy.set_aspect("equal", adjustable="datalim")
        xy.set(title=f"robot {robot_id}: path", xlabel="x (m)", ylabel="y (m)")
        markers = [
            Line2D([], [], ls="", marker="+", color="black", ms=8, mew=1.5, label="start"),
            Line2D([], [], ls="", marker="o", color="0.4", ms=5, label="end (gain's colour)"),
        ]
        _legend(xy, [*xy.get_legend_handles_labels()[0], *markers])
        angle.set(
            title=f"robot {robot_id}: θ = atan2(y, x)", xlabel="t (s)", ylabel="θ (deg)", ylim=(-185, 185)
        )
        _legend(angle)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_robot_correlations(
    data: SteeringData, path: str | Path, encoding: Encoding = "numeric", title: str | None = None
) -> Figure:
    """Figs. 11, 13: per robot, Pearson's r of the gain with each final value ("n/a": undefined)."""
    correlations = robot_correlations(data, encoding)
    metrics = metric_names(data)
    width = min(PAGE_WIDTH, max(6.0, 0.9 * len(correlations) + 2))
    fig = Figure(figsize=(width, 4.0), layout="constrained")
    ax = fig.add_subplot()
    positions = np.arange(len(correlations))
    bar = 0.8 / len(metrics)
    for k, metric in enumerate(metrics):
        values = np.array([correlations[robot_id][metric] for robot_id in correlations])
        where = positions + (k - (len(metrics) - 1) / 2) * bar
        colour, hatch = METRIC_STYLES.get(metric, (OKABE_ITO["black"], ""))
        ax.bar(
            where,
            values,
            bar,
            label=f"gain vs {METRIC_LABELS[metric]}",
            color=colour,
            hatch=hatch,
            edgecolor="white",
            linewidth=0,
        )
        for x in where[np.isnan(values)]:
            ax.text(x, 0.02, "n/a", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.axhline(0, color="black", linewidth=0.8)
    ax.set_xticks(positions, [f"robot {robot_id}" for robot_id in correlations], rotation=30, ha="right")
    ax.set(
        ylim=(-1.05, 1.05), ylabel="Pearson r", title=title or f"Sensory input vs final values ({encoding})"
    )
    ax.legend(fontsize="small", ncols=len(metrics), loc="lower center", bbox_to_anchor=(0.5, 1.08))
    return _save(fig, path)


def plot_cascade(table: CascadeTable, path: str | Path) -> Figure:
    """Table I as a heat map of r (annotated; bootstrap interval below each value where computed, marked
    † where fewer than ``MIN_ROBOTS_FOR_INTERVAL`` robots make it uninformative)."""
    values = np.array([[table.cells[name][m].r for m in table.metrics] for name in PAPER_MEASURES])
    fig = Figure(figsize=(min(PAGE_WIDTH, 2.6 + 1.9 * len(table.metrics)), 6.3), layout="constrained")
    ax = fig.add_subplot()
    image = ax.imshow(np.ma.masked_invalid(values), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_facecolor("0.9")
    flagged = False
    for i, name in enumerate(PAPER_MEASURES):
        for j, metric in enumerate(table.metrics):
            cell = table.cells[name][metric]
            text = "n/a" if math.isnan(cell.r) else f"{cell.r:.3f}"
            if not math.isnan(cell.ci_low):
                weak = cell.n_robots < MIN_ROBOTS_FOR_INTERVAL
                flagged |= weak
                text += f"\n[{cell.ci_low:.2f}, {cell.ci_high:.2f}]" + ("†" if weak else "")
            dark = not math.isnan(cell.r) and abs(cell.r) > 0.55
            ax.text(j, i, text, ha="center", va="center", fontsize=8, color="white" if dark else "black")
    first = table.cells[PAPER_MEASURES[0]]
    ax.set_xticks(
        range(len(table.metrics)),
        [f"gain vs {METRIC_LABELS[m]}\n({first[m].n_robots} robots)" for m in table.metrics],
    )
    ax.set_yticks(range(len(PAPER_MEASURES)), PAPER_MEASURES)
    ax.set_title(f"Correlation cascade (Table I), gain encoding: {table.encoding}")
    fig.colorbar(image, ax=ax, label="Pearson r (across robots)")
    notes = ["n/a (grey): r undefined, the measure (or the correlation) is the same for every robot."]
    if flagged:
        notes.append(
            f"†: fewer than {MIN_ROBOTS_FOR_INTERVAL} robots, so the bootstrap interval is uninformative "
            "(resamples of two robots give r = ±1)."
        )
    fig.supxlabel("\n".join(notes), fontsize=8, ha="left", x=0.01)
    return _save(fig, path)


def plot_sensory_input(data: SteeringData, path: str | Path) -> Figure:
    """Fig. 6: per robot, s over time for each gain, with its mean (dashed) +- std over the run (band)."""
    if not data.has_s:
        raise MorphevoError(f"{data.folder}: no 's' column, so no sensory-input figure (Fig. 6)")
    n = len(data.robots)
    rows = math.ceil(n / ROBOTS_PER_ROW)
    fig = Figure(figsize=(PAGE_WIDTH * min(n, ROBOTS_PER_ROW) / 3, 3.0 * rows), layout="constrained")
    for (ax,), (robot_id, robot) in zip(
        _robot_axes(fig, n, 1, ROBOTS_PER_ROW), data.robots.items(), strict=True
    ):
        for gain, run in robot.runs.items():
            assert run.s is not None
            style = gain_style(gain, data.gains)
            colour, alpha = style["color"], style["alpha"]
            mean, std = float(run.s.mean()), float(run.s.std())
            ax.plot(run.t, run.s, linewidth=1, label=f"gain {gain:g}", **style)
            ax.axhspan(mean - std, mean + std, color=colour, alpha=0.12 * alpha, linewidth=0)
            ax.axhline(mean, color=colour, alpha=alpha, linestyle=":", linewidth=1.2)
        ax.set(title=f"robot {robot_id}", xlabel="t (s)", ylabel="s (Eq. 3)")
        summary = [
            Line2D([], [], color="0.3", linestyle=":", linewidth=1.2, label="mean of s"),
            Patch(facecolor="0.3", alpha=0.2, label="mean ± std"),
        ]
        _legend(ax, [*ax.get_legend_handles_labels()[0], *summary])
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
