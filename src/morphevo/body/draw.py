"""Top-view drawings of bodies (the paper's Figs. 8-9) with Matplotlib.

Boxes are drawn at their true size, coloured by module kind. A hinge that lifts (horizontal axis) shows
its axis as a black bar across the joint; a hinge that swings in the plane (vertical axis) shows a
circled dot at the joint. Each hinge carries its depth-first index (its oscillator and actuator); where
the labels would overlap (long chains drawn small) only every 2nd, 5th, 10th, ... hinge is numbered, and
the last one. Marks scale with the drawing; ticks (m) and faint grid lines every 0.1 m give the scale;
``draw_bodies`` draws several bodies to one common scale where they fit. With a sensory channel v
(docs/cpg.md, "Sensory channel"), each hinge whose oscillator listens is ringed in red (v_i > 0) or blue
(v_i < 0), the ring's area growing with |v_i|.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import MultipleLocator

from morphevo.body.body import Body
from morphevo.body.mjcf import Layout, layout
from morphevo.body.modules import ActiveHinge, Brick, Core
from morphevo.errors import MorphevoError

#: Half length of a lifting hinge's axis bar, m.
_AXIS_HALF = 0.034
#: Radius of the circled dot of a hinge that swings in the plane, m.
_SWING_RADIUS = 0.011
#: Space around the body, m.
_MARGIN = 0.03
#: Drawing order of the boxes: the core, bricks, hinge frames, servo boxes.
_ORDER = {"core": 0, "brick": 1, "frame": 2, "servo1": 3, "servo2": 3}
#: Where a hinge's number sits: along the hinge from its servo body's origin, m (midway between its own
#: joint and the next hinge's in a chain).
_LABEL_OFFSET = 0.03
#: Tick spacings tried (m), and the least distance between two ticks on paper (inches).
_TICKS = (0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0)
_TICK_ROOM = 0.5
#: Font size of the hinge numbers, points.
LABEL_POINTS = 7.0
#: Label steps tried, smallest first: every hinge, every 2nd, 5th, 10th, ...
_STEPS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000)
#: Scale of ``draw_bodies`` (inches of paper per metre of body): at most, and the least a common scale
#: may shrink to before the bodies that do not fit get a smaller scale of their own.
MAX_SCALE = 7.0
MIN_SCALE = 2.5
#: Largest axes of ``draw_bodies``, inches: the page's width less the tick labels; and height.
_MAX_AXES = (10.2, 8.0)
#: Smallest axes side, inches (a small body is padded, not enlarged, to keep its scale).
_MIN_AXES = 1.3
#: Room around each axes for tick labels, axis labels and title, inches: left, bottom, right, top.
_DECOR = (0.6, 0.45, 0.15, 0.35)
#: Height of the legend row above the panels; the least width of drawings it goes above (narrower ones
#: get it beside them), and the width it takes there; inches.
_LEGEND_ROW = 0.35
_LEGEND_ABOVE = 8.5
_LEGEND_BESIDE = 2.6
#: Colours of the sensory channel's rings (v_i > 0, v_i < 0), the largest ring's radius (m) at |v_i| = 1,
#: and the smallest |v_i| ringed.
CHANNEL_COLOURS = ("tab:red", "tab:blue")
_RING_RADIUS = 0.03
_MIN_RING = 0.01
#: Width of a page of drawings, inches (1100 pixels at 100 dpi: shown at full size in the report).
PAGE_WIDTH = 11.0
DPI = 100


def channel_handles() -> list:
    """Legend entries of the sensory channel's rings."""
    return [
        Line2D(
            [], [], ls="", marker="o", mfc=colour, mec="none", alpha=0.45, ms=9, label=f"channel v {sign} 0"
        )
        for colour, sign in zip(CHANNEL_COLOURS, (">", "<"), strict=True)
    ]


def legend_handles() -> list:
    """What the marks of a drawing mean."""
    return [
        Patch(facecolor=Core.COLOR, edgecolor="black", label="core"),
        Patch(facecolor=Brick.COLOR, edgecolor="black", label="brick"),
        Patch(facecolor=ActiveHinge.COLOR, edgecolor="black", label="active hinge (n: its oscillator)"),
        Line2D([], [], color="black", lw=2.5, label="hinge axis horizontal (lifts)"),
        Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=7, label="axis vertical (swings)"),
    ]


def extent(body: Body) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corner (m) of the body seen from above, margin included."""
    return _extent(layout(body))


def _extent(lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    low = np.min([p.center[:2] - p.half_extent[:2] for p in lay.parts], axis=0) - _MARGIN
    high = np.max([p.center[:2] + p.half_extent[:2] for p in lay.parts], axis=0) + _MARGIN
    return low, high


def label_step(positions: np.ndarray, points_per_metre: float, font: float = LABEL_POINTS) -> int:
    """The smallest step k of ``_STEPS`` such that the labels of hinges 0, k, 2k, ... do not overlap.

    ``positions`` (n, 2) in m; a label is taken as a box 0.62 em per digit wide and 1 em high plus
    0.3 em of space, at ``points_per_metre``.
    """
    n = len(positions)
    for step in _STEPS:
        chosen = np.arange(0, n, step)
        if len(chosen) < 2:
            return step
        p = positions[chosen] * points_per_metre
        widths = (0.62 * np.floor(np.log10(np.maximum(chosen, 1)) + 1) + 0.3) * font
        dx = np.abs(p[:, None, 0] - p[None, :, 0]) < (widths[:, None] + widths[None, :]) / 2
        dy = np.abs(p[:, None, 1] - p[None, :, 1]) < 1.3 * font
        clash = dx & dy
        np.fill_diagonal(clash, False)
        if not clash.any():
            return step
    return _STEPS[-1]


def _points_per_metre(ax: Axes, low: np.ndarray, high: np.ndarray) -> float:
    """Points of paper per metre in ``ax`` (equal aspect), from its current size."""
    box = ax.get_window_extent()
    inches = np.array([box.width, box.height]) / ax.figure.dpi
    return float(np.min(inches * 72.0 / (high - low)))


def draw_body(
    body: Body,
    ax: Axes,
    title: str | None = None,
    legend: bool = True,
    *,
    points_per_metre: float | None = None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
    channel: np.ndarray | None = None,
) -> None:
    """Draw ``body`` seen from above into ``ax`` (x right, y up, metres; the core's front is +x).

    ``points_per_metre`` is the drawing's scale on paper (None: from the axes' current size); it sizes
    the hinge marks and decides which hinges are numbered. ``limits`` (low, high corners, m) default to
    the body's extent. ``channel``: the (n,) sensory channel v, ringed at each hinge (module docstring).
    """
    lay = layout(body)
    low, high = limits if limits is not None else _extent(lay)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    scale = points_per_metre if points_per_metre is not None else _points_per_metre(ax, low, high)
    for part in sorted(lay.parts, key=lambda p: _ORDER[p.box]):
        module = body.placements[part.placement].module
        (cx, cy), (hx, hy) = part.center[:2], part.half_extent[:2]
        ax.add_patch(
            Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, facecolor=module.COLOR, edgecolor="black", lw=0.5)
        )
    hinges = lay.bodies[1:]
    if channel is not None:
        _draw_channel(ax, [r.joint_position[:2] for r in hinges], np.asarray(channel, dtype=float), scale)
    marker = float(np.clip(2 * _SWING_RADIUS * scale, 2.5, 7.0))
    bar = float(np.clip(0.006 * scale, 0.8, 2.5))
    for rigid in hinges:
        placement = body.placements[rigid.placement]
        jx, jy = rigid.joint_position[:2]
        if placement.bends_in_plane:
            ax.plot(jx, jy, ls="", marker="o", mfc="white", mec="black", ms=marker, mew=0.8, zorder=5)
            ax.plot(jx, jy, ls="", marker=".", color="black", ms=marker / 2.3, zorder=6)
        else:
            ax_x, ax_y = rigid.joint_axis[:2] * _AXIS_HALF
            ax.plot([jx - ax_x, jx + ax_x], [jy - ax_y, jy + ax_y], color="black", lw=bar, zorder=5)
    positions = np.array(
        [r.origin[:2] + body.placements[r.placement].orientation[:2, 0] * _LABEL_OFFSET for r in hinges]
    ).reshape(-1, 2)
    step = label_step(positions, scale)
    numbered = [k for k in range(len(hinges)) if k % step == 0]
    last = len(hinges) - 1
    if step > 1 and last not in numbered and label_step(positions[[numbered[-1], last]], scale) == 1:
        numbered.append(last)
    for number in numbered:
        ax.text(
            *positions[number],
            str(number),
            ha="center",
            va="center",
            fontsize=LABEL_POINTS,
            zorder=7,
            bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "edgecolor": "none", "alpha": 0.75},
        )
    spacing = next((t for t in _TICKS if t * scale / 72.0 >= _TICK_ROOM), _TICKS[-1])
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MultipleLocator(spacing))
        axis.set_minor_locator(MultipleLocator(0.1))
    ax.grid(True, which="major", color="0.8", linewidth=0.6)
    ax.grid(True, which="minor", color="0.92", linewidth=0.4)
    ax.set_axisbelow(True)
    ax.tick_params(labelsize=8)
    ax.set_xlabel("x (m)", fontsize=8, labelpad=1)
    ax.set_ylabel("y (m)", fontsize=8, labelpad=1)
    if title is not None:
        nth = {2: "2nd"}.get(step, f"{step}th")
        suffix = "" if step == 1 else f"; every {nth} hinge numbered"
        ax.set_title(title + suffix, fontsize=9)
    if legend:
        ax.legend(handles=legend_handles(), loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)


def _draw_channel(ax: Axes, joints: Sequence[np.ndarray], channel: np.ndarray, scale: float) -> None:
    """A translucent disc under each listening hinge's joint: colour by the sign of v_i, area by |v_i|."""
    if len(channel) != len(joints):
        raise MorphevoError(f"a channel of {len(channel)} weights for a body of {len(joints)} hinges")
    for (jx, jy), v in zip(joints, channel, strict=True):
        if abs(v) < _MIN_RING:
            continue
        size = 2 * _RING_RADIUS * min(abs(v), 1.0) ** 0.5 * scale
        colour = CHANNEL_COLOURS[0 if v > 0 else 1]
        ax.plot(jx, jy, ls="", marker="o", mfc=colour, mec="none", ms=size, alpha=0.45, zorder=4)


@dataclass(frozen=True)
class _Panel:
    body: Body
    title: str
    low: np.ndarray
    high: np.ndarray
    scale: float  # inches per metre
    channel: np.ndarray | None = None

    @property
    def axes_size(self) -> np.ndarray:
        return (self.high - self.low) * self.scale

    @property
    def size(self) -> np.ndarray:
        left, bottom, right, top = _DECOR
        return self.axes_size + np.array([left + right, bottom + top])


def _panels(
    bodies: Sequence[tuple[Body, str]], channels: Sequence[np.ndarray | None]
) -> tuple[list[_Panel], float]:
    """Every body with its limits and scale: one common scale where they fit (``MIN_SCALE`` at least)."""
    extents = [extent(body) for body, _ in bodies]
    fits = [float(np.min(np.array(_MAX_AXES) / (high - low))) for low, high in extents]
    common = max(MIN_SCALE, min(MAX_SCALE, *fits))
    panels = []
    for (body, title), (low, high), fit, channel in zip(bodies, extents, fits, channels, strict=True):
        scale = min(common, fit)
        pad = np.maximum(_MIN_AXES / scale - (high - low), 0.0) / 2
        panels.append(_Panel(body, title, low - pad, high + pad, scale, channel))
    return panels, common


def draw_bodies(
    bodies: Sequence[tuple[Body, str]],
    width: float = PAGE_WIDTH,
    channels: Sequence[np.ndarray | None] | None = None,
) -> Figure:
    """One figure of ``(body, title)`` pairs from above, packed in rows ``width`` inches wide, with one
    legend above them (beside a narrow drawing), all to one scale (a body too large for it is drawn
    smaller and says so in its title); ``channels`` (one per body, or None) rings their sensory
    channels."""
    if not bodies:
        raise MorphevoError("no bodies to draw")
    channels = [None] * len(bodies) if channels is None else list(channels)
    if len(channels) != len(bodies):
        raise MorphevoError(f"{len(channels)} channels for {len(bodies)} bodies")
    panels, common = _panels(bodies, channels)
    rows: list[list[_Panel]] = [[]]
    for panel in panels:
        if rows[-1] and sum(p.size[0] for p in rows[-1]) + panel.size[0] > width:
            rows.append([])
        rows[-1].append(panel)
    heights = [max(p.size[1] for p in row) for row in rows]
    content_width = max(sum(p.size[0] for p in row) for row in rows)
    beside = content_width < _LEGEND_ABOVE  # the legend to the right of a narrow drawing, else above
    legend_height = 0.0 if beside else _LEGEND_ROW
    figure_width = content_width + (_LEGEND_BESIDE if beside else 0.0)
    figure_height = sum(heights) + legend_height
    figure = Figure(figsize=(figure_width, figure_height))
    left, _, _, top = _DECOR
    y = figure_height - legend_height
    for row, height in zip(rows, heights, strict=True):
        x = 0.0
        for panel in row:
            w, h = panel.axes_size
            rect = (
                (x + left) / figure_width,
                (y - top - h) / figure_height,
                w / figure_width,
                h / figure_height,
            )
            smaller = "" if panel.scale == common else " (drawn smaller)"
            ax = figure.add_axes(rect)
            draw_body(
                panel.body,
                ax,
                panel.title + smaller,
                legend=False,
                points_per_metre=panel.scale * 72.0,
                limits=(panel.low, panel.high),
                channel=panel.channel,
            )
            x += panel.size[0]
        y -= height
    handles = legend_handles() + (channel_handles() if any(c is not None for c in channels) else [])
    place = (
        {"loc": "center left", "ncols": 1, "bbox_to_anchor": (content_width / figure_width, 0.5)}
        if beside
        else {"loc": "upper center", "ncols": len(handles), "bbox_to_anchor": (0.5, 1.0)}
    )
    figure.legend(handles=handles, fontsize=8, frameon=False, **place)
    return figure


def save_body_drawing(
    body: Body, path: str | Path, title: str | None = None, channel: np.ndarray | None = None
) -> None:
    """Write a top-view drawing of ``body`` (PNG, SVG or PDF by the file's suffix), its sensory
    ``channel`` ringed when given."""
    figure = draw_bodies([(body, "" if title is None else title)], channels=[channel])
    try:
        figure.savefig(path, dpi=150)
    except (OSError, ValueError) as exc:
        raise MorphevoError(f"{path}: cannot write the drawing ({exc})") from None
