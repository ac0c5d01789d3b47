"""Top-view drawings of bodies (the paper's Figs. 8-9) with Matplotlib.

Boxes are drawn at their true size, coloured by module kind. A hinge that lifts (horizontal axis) shows
its axis as a black bar across the joint; a hinge that swings in the plane (vertical axis) shows a
circled dot at the joint. Each hinge carries its depth-first index (its oscillator and actuator).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from morphevo.body.body import Body
from morphevo.body.mjcf import layout
from morphevo.body.modules import ActiveHinge, Brick, Core
from morphevo.errors import MorphevoError

#: Half length of a lifting hinge's axis bar, m.
_AXIS_HALF = 0.034
#: Space around the body, m.
_MARGIN = 0.03
#: Drawing order of the boxes: the core, bricks, hinge frames, servo boxes.
_ORDER = {"core": 0, "brick": 1, "frame": 2, "servo1": 3, "servo2": 3}


def _legend() -> list:
    return [
        Patch(facecolor=Core.COLOR, edgecolor="black", label="core"),
        Patch(facecolor=Brick.COLOR, edgecolor="black", label="brick"),
        Patch(facecolor=ActiveHinge.COLOR, edgecolor="black", label="active hinge"),
        Line2D([], [], color="black", lw=2.5, label="hinge axis (lifts)"),
        Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=7, label="vertical axis (swings)"),
    ]


def draw_body(body: Body, ax: Axes, title: str | None = None, legend: bool = True) -> None:
    """Draw ``body`` seen from above into ``ax`` (x right, y up, metres; the core's front is +x)."""
    lay = layout(body)
    for part in sorted(lay.parts, key=lambda p: _ORDER[p.box]):
        module = body.placements[part.placement].module
        (cx, cy), (hx, hy) = part.center[:2], part.half_extent[:2]
        ax.add_patch(
            Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, facecolor=module.COLOR, edgecolor="black", lw=0.6)
        )
    for number, rigid in enumerate(lay.bodies[1:]):
        placement = body.placements[rigid.placement]
        jx, jy = rigid.joint_position[:2]
        if placement.bends_in_plane:
            ax.plot(jx, jy, ls="", marker="o", mfc="white", mec="black", ms=7, zorder=5)
            ax.plot(jx, jy, ls="", marker=".", color="black", ms=3, zorder=6)
        else:
            ax_x, ax_y = rigid.joint_axis[:2] * _AXIS_HALF
            ax.plot([jx - ax_x, jx + ax_x], [jy - ax_y, jy + ax_y], color="black", lw=2.5, zorder=5)
        tx, ty = rigid.origin[:2] + placement.orientation[:2, 0] * 0.016
        ax.text(tx, ty, str(number), ha="center", va="center", fontsize=7, zorder=7)
    x0, y0 = np.min([p.center[:2] - p.half_extent[:2] for p in lay.parts], axis=0) - _MARGIN
    x1, y1 = np.max([p.center[:2] + p.half_extent[:2] for p in lay.parts], axis=0) + _MARGIN
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title is not None:
        ax.set_title(title)
    if legend:
        ax.legend(handles=_legend(), loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)


def save_body_drawing(body: Body, path: str | Path, title: str | None = None) -> None:
    """Write a top-view drawing of ``body`` (PNG, SVG or PDF by the file's suffix)."""
    lay = layout(body)
    width, height = np.ptp([p.center[:2] for p in lay.parts], axis=0) + 0.2
    scale = 6.0 / max(width, height)
    figure = Figure(figsize=(width * scale + 2.5, max(height * scale, 2.0) + 0.8), layout="constrained")
    draw_body(body, figure.add_subplot(), title=title)
    try:
        figure.savefig(path, dpi=150)
    except (OSError, ValueError) as exc:
        raise MorphevoError(f"{path}: cannot write the drawing ({exc})") from None
