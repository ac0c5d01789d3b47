"""Dose-response of steering and its cost (docs/steering-analysis.md), from a replicated trajectory folder.

Per robot and gain g: the effect on the course turning rate against the zero-gain replicates
(``morphevo.analysis.significance.gain_effects``: mean difference, deg/s, Welch's interval), and the
displacement kept, mean fitness at g / mean fitness at 0 (fitness: the core's displacement from the
first to the last sample, paper Eq. 4; the paper's "efficiency of movement"), with a delta-method
interval on its logarithm: var(log R) = s_g^2 / (n_g m_g^2) + s_0^2 / (n_0 m_0^2), R * exp(+-t sd),
t of Welch's degrees of freedom for log-scale values (undefined, NaN, when a mean fitness is 0).
``plot_dose_response`` draws both against the gain, one colour-blind-safe colour and marker per robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy import stats

from morphevo.analysis.significance import ALPHA, MIN_EFFECT, Track, course_turning_rate, gain_effects
from morphevo.analysis.trajectories import SteeringData
from morphevo.errors import MorphevoError

OKABE_ITO = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000", "#F0E442")
"""Okabe and Ito's colour-blind-safe palette (yellow, faint on white, last); with the markers, every
robot of up to 64 gets its own pair."""
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


@dataclass(frozen=True)
class DosePoint:
    """One gain of one robot: the effect on the turning rate (deg/s; 0 at gain 0) with its interval,
    and the displacement kept (1 at gain 0) with its interval."""

    gain: float
    effect: float
    effect_low: float
    effect_high: float
    p: float
    kept: float
    kept_low: float
    kept_high: float


@dataclass(frozen=True)
class DoseResponse:
    """A robot's dose-response: one point per gain of the folder, ascending."""

    robot_id: str
    points: tuple[DosePoint, ...]


def fitness(run: Track) -> float:
    """Displacement of the core in the plane from the first to the last sample, m (paper Eq. 4)."""
    return math.hypot(float(run.x[-1] - run.x[0]), float(run.y[-1] - run.y[0]))


def displacement_kept(
    steered: Sequence[float], zero: Sequence[float], confidence: float = 1 - ALPHA
) -> tuple[float, float, float]:
    """Mean of ``steered`` over mean of ``zero`` and its delta-method interval (module docstring)."""
    a, b = np.asarray(steered, dtype=float), np.asarray(zero, dtype=float)
    if len(a) < 2 or len(b) < 2:
        raise MorphevoError("the displacement kept needs >= 2 replicates per gain")
    ma, mb = a.mean(), b.mean()
    if ma <= 0 or mb <= 0:
        return (math.nan if mb <= 0 else 0.0), math.nan, math.nan
    ratio = float(ma / mb)
    va, vb = a.var(ddof=1) / (len(a) * ma**2), b.var(ddof=1) / (len(b) * mb**2)
    if va + vb == 0:
        return ratio, ratio, ratio
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    spread = float(stats.t.ppf(0.5 + confidence / 2, df)) * math.sqrt(va + vb)
    return ratio, ratio * math.exp(-spread), ratio * math.exp(spread)


def dose_response(data: SteeringData, confidence: float = 1 - ALPHA) -> list[DoseResponse]:
    """Every robot's dose-response over the folder's gains (it needs replicates, K >= 2)."""
    if data.replicates < 2:
        raise MorphevoError(
            f"{data.folder}: one run per gain; a dose-response needs replicates (steer with "
            "--replicates K, K >= 2)"
        )
    results = []
    for robot_id, robot in data.robots.items():
        rates = {g: [course_turning_rate(r) for r in runs] for g, runs in robot.replicates.items()}
        moved = {g: [fitness(r) for r in runs] for g, runs in robot.replicates.items()}
        effects = {e.gain: e for e in gain_effects(rates, confidence)}
        points = []
        for gain in data.gains:
            kept = displacement_kept(moved[gain], moved[0.0], confidence) if gain else (1.0, 1.0, 1.0)
            e = effects.get(gain)
            shift = (e.effect, e.low, e.high, e.p) if e else (0.0, 0.0, 0.0, 1.0)
            points.append(DosePoint(gain, *shift, *kept))
        results.append(DoseResponse(robot_id, tuple(points)))
    return results


def dose_to_json(results: Sequence[DoseResponse]) -> dict[str, object]:
    """A JSON-ready object: ``robots``, a list of {robot, points: [{gain, effect, ..., kept_high}]}."""

    def number(value: float) -> float | None:
        return None if math.isnan(value) else value

    robots = [
        {"robot": r.robot_id, "points": [{k: number(v) for k, v in vars(p).items()} for p in r.points]}
        for r in results
    ]
    return {
        "measure": "course turning rate, deg/s, left positive",
        "min_effect": MIN_EFFECT,
        "robots": robots,
    }


def plot_dose_response(results: Sequence[DoseResponse], path: str | Path, title: str | None = None) -> Figure:
    """Effect on the turning rate and displacement kept against the gain, every robot, with intervals."""
    if not results:
        raise MorphevoError("no robots to plot")
    fig = Figure(figsize=(11, 4.4), layout="constrained")
    effect_axes, kept_axes = fig.subplots(1, 2)
    n = len(results)
    gains = np.array([p.gain for p in results[0].points])
    spread = 0.3 * float(np.diff(gains).min()) if n > 1 and len(gains) > 1 else 0.0
    for index, result in enumerate(results):
        shifted = gains + spread * (index / max(n - 1, 1) - 0.5)  # robots side by side, not on top
        style = {
            "color": OKABE_ITO[(index + index // len(OKABE_ITO)) % len(OKABE_ITO)],
            "marker": MARKERS[index % len(MARKERS)],
            "capsize": 2,
            "markersize": 4,
            "linewidth": 1,
        }
        for axes, name in ((effect_axes, "effect"), (kept_axes, "kept")):
            centre = np.array([getattr(p, name) for p in result.points])
            low = np.array([getattr(p, f"{name}_low") for p in result.points])
            high = np.array([getattr(p, f"{name}_high") for p in result.points])
            bars = np.nan_to_num(np.vstack([centre - low, high - centre]))
            axes.errorbar(shifted, centre, yerr=bars, label=f"robot {result.robot_id}", **style)
    effect_axes.axhspan(-MIN_EFFECT, MIN_EFFECT, color="0.85", zorder=0, label=f"|effect| < {MIN_EFFECT:g}")
    effect_axes.axhline(0, color="0.4", linewidth=0.8)
    effect_axes.set(
        xlabel="sensory gain",
        ylabel="effect on the course turning rate (deg/s, left > 0)",
        title="dose-response",
    )
    kept_axes.axhline(1, color="0.4", linewidth=0.8)
    kept_axes.set(
        xlabel="sensory gain",
        ylabel="displacement kept (mean fitness at g / at 0)",
        title="efficiency of movement",
        ylim=(0, None),
    )
    effect_axes.legend(fontsize="small", ncols=1 + n // 8)
    if title:
        fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return fig
