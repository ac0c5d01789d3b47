"""A statistical steering verdict from replicated runs (docs/steering-analysis.md).

The gaits are chaotic: where a robot goes in 30 s changes with a 1e-9 change of its start. So the
measure does not look at where it goes but at how its course turns, and the steered runs are compared
with zero-gain replicates by a stated test:

- **Measure**: the signed turning rate of the course, deg/s, counter-clockwise (left) positive
  (``course_turning_rate``). The course at sample k is the direction of the chord of the path from k to
  ``COURSE_WINDOW_S`` seconds later (five gait periods: the undulation averages out); the rate is the
  mean over k of the course change from that chord to the next one, wrapped to (-180, 180], per
  window. A chord shorter than ``MIN_SPEED`` * window has no course and a change from or to it counts
  0: a body that barely moves has rate 0. Only x, y at 5 Hz are needed, so the published data are
  measured alike; rotating or moving a path leaves its rate unchanged, mirroring it negates it. It
  lives in ``morphevo.sim.course``, below ``evolve`` (whose steerable fitness uses it too).
- **Effect** of a gain g: mean rate of the replicates at g minus that of the zero-gain replicates, with
  Welch's (1 - alpha) confidence interval (``gain_effects``).
- **Test**: Welch's two-sided t-test per gain (unequal variances; valid, if conservative, for the
  paired design of the steering runs too). An exact permutation test cannot reach p < 0.05 / 10 with
  K = 4 replicates per group (its smallest p is 2 / C(8, 4) = 0.029); Welch's t can, and the rates are
  sums of many course changes, so close to normal. The suite checks its false-positive rate.
- **Verdict** per robot: its p is the largest of its steered gains' p (an intersection-union test:
  the claim is that every gain has an effect), Holm-corrected across the robots at ``ALPHA``; the
  robot is steered only if that corrected p < ALPHA and every steered gain's |effect| >=
  ``MIN_EFFECT``. Then "as intended" if every positive gain turns left (effect > 0) and every negative
  gain right, "swapped" if the reverse, otherwise (and when not steered) "no effect".

``judge`` works on plain sequences of trajectories (anything with ``t``, ``x``, ``y`` arrays, such as
``morphevo.sim.trajectory.Trajectory``), ``judge_values`` on measure values, and
``steering_significance`` on a replicated trajectory folder.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import stats

from morphevo.analysis.trajectories import SteeringData
from morphevo.errors import MorphevoError
from morphevo.sim.course import Track, course_turning_rate

ALPHA = 0.05
"""Family-wise error rate of the verdicts of one folder (Holm across robots)."""
MIN_EFFECT = 1.0
"""Smallest |effect| (deg/s) that counts as steering: a course turned 30 degrees further in 30 s."""


class SteeringVerdict(StrEnum):
    AS_INTENDED = "as intended"
    SWAPPED = "swapped"
    NO_EFFECT = "no effect"


#: The verdicts that show steering, either sign convention: a robot "steerable".
STEERED = frozenset({SteeringVerdict.AS_INTENDED, SteeringVerdict.SWAPPED})


@dataclass(frozen=True)
class GainEffect:
    """The effect of one steered gain: mean turning rate at ``gain`` minus at gain 0 (deg/s), its
    confidence interval [low, high], Welch's two-sided p (not corrected) and the replicates compared."""

    gain: float
    effect: float
    low: float
    high: float
    p: float
    n: int
    n_zero: int


@dataclass(frozen=True)
class RobotSignificance:
    """A robot's verdict: the effects of its steered gains (ascending), the intersection-union p (the
    largest of theirs), that p Holm-corrected across the robots judged together, and the verdict."""

    robot_id: str
    effects: tuple[GainEffect, ...]
    p: float
    p_adjusted: float
    verdict: SteeringVerdict


def welch(
    steered: Sequence[float], zero: Sequence[float], confidence: float = 1 - ALPHA
) -> tuple[float, float, float, float]:
    """Mean of ``steered`` minus mean of ``zero``, Welch's confidence interval and two-sided p.

    Both groups need two values or more. With no spread in either group the difference is exact:
    p = 1 when it is 0, else p = 0 (a ``MIN_EFFECT`` keeps such differences of 1e-16 out of a verdict).
    """
    a, b = np.asarray(steered, dtype=float), np.asarray(zero, dtype=float)
    if len(a) < 2 or len(b) < 2:
        raise MorphevoError(
            f"Welch's test needs >= 2 replicates per group, got {len(a)} steered and {len(b)} at gain 0"
        )
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise MorphevoError("the measure is not finite for every replicate")
    effect = float(a.mean() - b.mean())
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = math.sqrt(va + vb)
    if se == 0 or se <= 1e-12 * max(abs(a).max(), abs(b).max()):
        return effect, effect, effect, 1.0 if effect == 0 else 0.0
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    p = float(2 * stats.t.sf(abs(effect) / se, df))
    half = float(stats.t.ppf(0.5 + confidence / 2, df)) * se
    return effect, effect - half, effect + half, p


def gain_effects(
    values: Mapping[float, Sequence[float]], confidence: float = 1 - ALPHA
) -> tuple[GainEffect, ...]:
    """The effect of every steered gain (ascending) against the values at gain 0 (which must be there)."""
    if 0.0 not in values:
        raise MorphevoError(f"no zero-gain replicates among the gains {sorted(values)}")
    zero = values[0.0]
    effects = []
    for gain in sorted(g for g in values if g != 0):
        effect, low, high, p = welch(values[gain], zero, confidence)
        effects.append(GainEffect(gain, effect, low, high, p, len(values[gain]), len(zero)))
    if not effects:
        raise MorphevoError("no steered gain (only gain 0) to compare")
    return tuple(effects)


def holm(p_values: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order): max over j <= rank of (m - j) * p_(j), capped at 1."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p, kind="stable")
    scaled = np.maximum.accumulate((len(p) - np.arange(len(p))) * p[order])
    adjusted = np.empty_like(p)
    adjusted[order] = np.minimum(scaled, 1.0)
    return adjusted


def _verdict(
    effects: tuple[GainEffect, ...], p_adjusted: float, alpha: float, min_effect: float
) -> SteeringVerdict:
    if not (p_adjusted < alpha and all(abs(e.effect) >= min_effect for e in effects)):
        return SteeringVerdict.NO_EFFECT
    signs = {int(np.sign(e.effect) * np.sign(e.gain)) for e in effects}
    if signs == {1}:
        return SteeringVerdict.AS_INTENDED
    if signs == {-1}:
        return SteeringVerdict.SWAPPED
    return SteeringVerdict.NO_EFFECT


def check_level(alpha: float, min_effect: float) -> None:
    """``MorphevoError`` unless 0 < ``alpha`` < 1 and ``min_effect`` is a finite number >= 0."""
    if not 0 < alpha < 1:
        raise MorphevoError(f"alpha must be in (0, 1), not {alpha!r}")
    if not (math.isfinite(min_effect) and min_effect >= 0):
        raise MorphevoError(f"the minimum effect must be a finite number >= 0, not {min_effect!r}")


def judge_values(
    robots: Mapping[str, Mapping[float, Sequence[float]]],
    *,
    alpha: float = ALPHA,
    min_effect: float = MIN_EFFECT,
) -> list[RobotSignificance]:
    """Verdicts from measure values: robot id -> gain -> one value per replicate (gain 0 included).

    The robots are judged together (Holm across them); the order is kept.
    """
    check_level(alpha, min_effect)
    if not robots:
        raise MorphevoError("no robots to judge")
    effects = {robot: gain_effects(values, 1 - alpha) for robot, values in robots.items()}
    p = [max(e.p for e in found) for found in effects.values()]
    adjusted = holm(p)
    return [
        RobotSignificance(robot, found, p_i, float(q), _verdict(found, float(q), alpha, min_effect))
        for (robot, found), p_i, q in zip(effects.items(), p, adjusted, strict=True)
    ]


def judge(
    robots: Mapping[str, Mapping[float, Sequence[Track]]],
    *,
    alpha: float = ALPHA,
    min_effect: float = MIN_EFFECT,
) -> list[RobotSignificance]:
    """Verdicts from plain runs: robot id -> gain -> the replicates' trajectories (gain 0 included).

    For calibration and other callers without a folder: e.g. ``judge({"7": {0.0: zero_runs, 0.05:
    left_runs, -0.05: right_runs}})``. Each run is measured by ``course_turning_rate``.
    """
    return judge_values(turning_rates(robots), alpha=alpha, min_effect=min_effect)


def turning_rates(
    robots: Mapping[str, Mapping[float, Sequence[Track]]],
) -> dict[str, dict[float, list[float]]]:
    """Robot id -> gain -> each replicate's ``course_turning_rate``: what the verdicts judge."""
    return {
        robot: {gain: [course_turning_rate(run) for run in runs] for gain, runs in by_gain.items()}
        for robot, by_gain in robots.items()
    }


def steering_significance(
    data: SteeringData,
    gains: Sequence[float] | None = None,
    *,
    alpha: float = ALPHA,
    min_effect: float = MIN_EFFECT,
) -> list[RobotSignificance]:
    """Verdicts of a replicated folder (K >= 2), in its robot order, on its steered gains or ``gains``."""
    if data.replicates < 2:
        raise MorphevoError(
            f"{data.folder}: one run per gain; the significance verdict needs replicates (steer with "
            "--replicates K, K >= 2), the single-run verdict and the chance test judge this folder"
        )
    chosen = [g for g in data.gains if g != 0] if gains is None else sorted({float(g) + 0.0 for g in gains})
    unknown = [g for g in chosen if g not in data.gains or g == 0]
    if unknown or not chosen:
        raise MorphevoError(
            f"{data.folder}: gains {[f'{g:g}' for g in unknown or chosen]} are not steered gains of this "
            f"folder (it has {[f'{g:g}' for g in data.gains]})"
        )
    runs = {
        robot_id: {gain: robot.replicates[gain] for gain in (0.0, *chosen)}
        for robot_id, robot in data.robots.items()
    }
    return judge(runs, alpha=alpha, min_effect=min_effect)
