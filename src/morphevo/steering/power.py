"""The power of a calibration design (docs/steering-study.md, "calibrate"; docs/paper-job.md, "The
calibration's size"), and the fewest runs per agent that reach a power, per body size.

The model: an agent's course turning rate (deg/s) per run is normal with the null scatter ``sd`` at
every gain; one candidate (hinge, magnitude) steers, +``effect`` at +m and -``effect`` at -m, every
other candidate has no effect, and the zero-gain runs are shared. ``calibration_power`` plays the
calibration's decisions (``steering.calibrate``) on draws of that model: on Kc calibration replicates
a candidate steers when both signs differ from zero by Welch's test at ``ALPHA``, in opposite
directions, each by at least ``MIN_EFFECT``; the choice is the steering candidate with the largest
smaller |effect| (none: the paper's protocol, which is the steering candidate only for a one-hinge body
at the paper's gain), among those a screen keeps when the design screens (``calibrate.screen`` on the
first S replicates: the T candidates with opposite mean effects whose smaller |effect| is largest);
on Kh held-out replicates the choice is "as intended" when both its gains differ
from zero at ``ALPHA`` (the larger p below it) in the right directions by at least ``MIN_EFFECT``. The
power is the share of draws whose held-out verdict is "as intended": P(the steering candidate is chosen)
x P(its held-out runs show it), each estimated from ``draws`` seeded draws. One agent's verdict at
alpha 0.05: Holm across A agents asks at most alpha / A of the smallest p.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cache

import numpy as np
from scipy import stats

from morphevo.analysis.significance import ALPHA, MIN_EFFECT
from morphevo.limits import MAX_REPLICATES
from morphevo.steering.calibrate import PAPER_GAIN, Design

#: The effect the calibration is sized to find, deg/s: a course turned half a turn (180 degrees) further
#: over a 30-s run, left at +g and right at -g; above the steerable fitness's 5 deg/s (docs/evolution.md)
#: and within the authorities the goto law was tuned on (5-12 deg/s, docs/goto.md).
SIZED_EFFECT = 6.0
#: The null scatter it is sized at, deg/s: the course turning rate's spread over replicates of the
#: evolved-like agents (``benchmarks/calibration_power.py``: 3.4 at gain 0, 4.3 at +-0.05, pooled), as
#: one zero-against-steered comparison sees it: sqrt((3.4^2 + 4.3^2) / 2).
SIZED_SD = 3.8
#: The body size it is sized for: the largest (30 modules, 29 hinges; the evolved agents have 27-29),
#: whose power the screen lowers the most (the design holds at every smaller size).
SIZED_HINGES = 29
#: Draws per estimated probability (standard error at most 0.011).
DRAWS = 2000
#: Replicates tried per phase when sizing a design.
MOST_REPLICATES = 24
#: The screens tried when sizing a design (``benchmarks/calibration_power.py --size``): none, or every
#: candidate on S = 2..5 replicates and the T = 1..4 best on the rest.
SCREENS: tuple[tuple[int, int], ...] = ((0, 0), *((s, t) for s in range(2, 6) for t in range(1, 5)))


def _welch_p(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Effect (mean of ``a`` - mean of ``b`` over the last axis) and Welch's two-sided p, vectorized."""
    va, vb = a.var(axis=-1, ddof=1) / a.shape[-1], b.var(axis=-1, ddof=1) / b.shape[-1]
    effect = a.mean(axis=-1) - b.mean(axis=-1)
    df = (va + vb) ** 2 / (va**2 / (a.shape[-1] - 1) + vb**2 / (b.shape[-1] - 1))
    return effect, 2 * stats.t.sf(np.abs(effect) / np.sqrt(va + vb), df)


def _normals(seed: tuple[int, ...], shape: tuple[int, ...]) -> np.ndarray:
    """Standard normal draws seeded by ``seed`` (the same for every effect and scatter: common random
    numbers, so that a larger effect never looks weaker by chance)."""
    return np.random.default_rng(np.random.SeedSequence(seed)).standard_normal(shape)


@cache
def selection(
    candidates: int,
    replicates: int,
    effect: float,
    sd: float,
    draws: int = DRAWS,
    screen: int = 0,
    keep: int = 0,
) -> tuple[float, float]:
    """P(the steering candidate is the calibration's choice) and P(some candidate steers, else the choice
    falls back to the paper's protocol), among ``candidates`` on ``replicates`` calibration replicates;
    with ``screen`` S >= 1 only the ``keep`` candidates the screen passes (replicates 0..S-1 against
    every zero-gain replicate, ``calibrate.screen``) may be chosen."""
    z = _normals((1, candidates, replicates, draws), (3, draws, candidates, replicates)) * sd
    zero, plus, minus = z[0, :, :1], z[1], z[2]
    plus[:, 0] += effect
    minus[:, 0] -= effect
    (up, p_up), (down, p_down) = _welch_p(plus, zero), _welch_p(minus, zero)
    steers = (p_up < ALPHA) & (p_down < ALPHA) & (up * down < 0)
    steers &= (np.abs(up) >= MIN_EFFECT) & (np.abs(down) >= MIN_EFFECT)
    if screen:
        steers &= _screened(plus[..., :screen], minus[..., :screen], zero, keep)
    score = np.where(steers, np.minimum(np.abs(up), np.abs(down)), -1.0)
    return float(np.mean(steers[:, 0] & (score.argmax(axis=1) == 0))), float(np.mean(steers.any(axis=1)))


def _screened(plus: np.ndarray, minus: np.ndarray, zero: np.ndarray, keep: int) -> np.ndarray:
    """Which candidates the screen keeps, (draws, candidates): the ``keep`` whose signs move the mean
    course in opposite directions by the largest smaller |effect| (the first on ties)."""
    zero_mean = zero.mean(axis=-1)
    up, down = plus.mean(axis=-1) - zero_mean, minus.mean(axis=-1) - zero_mean
    opposite = up * down < 0
    score = np.where(opposite, np.minimum(np.abs(up), np.abs(down)), -np.inf)
    order = np.argsort(-score, axis=1, kind="stable")
    kept = np.zeros_like(opposite)
    np.put_along_axis(kept, order[:, :keep], True, axis=1)
    return kept & opposite


@cache
def shown(replicates: int, effect: float, sd: float, draws: int = DRAWS) -> float:
    """P(a candidate that steers by ``effect`` is "as intended" on ``replicates`` held-out replicates)."""
    zero, left, right = _normals((3, replicates, draws), (3, draws, replicates)) * sd
    (up, p_up), (down, p_down) = _welch_p(left + effect, zero), _welch_p(right - effect, zero)
    return float(np.mean((np.maximum(p_up, p_down) < ALPHA) & (up >= MIN_EFFECT) & (down <= -MIN_EFFECT)))


def calibration_power(design: Design, hinges: int, effect: float, sd: float, draws: int = DRAWS) -> float:
    """The power of ``design`` for an agent of ``hinges`` hinges whose steering candidate moves the course
    turning rate by +-``effect`` deg/s against the null scatter ``sd`` deg/s (module docstring)."""
    candidates = max(hinges, 1) * len(design.magnitudes)
    held_out = shown(design.held_out, effect, sd, draws)
    picked, any_steers = selection(
        candidates, design.calibration, effect, sd, draws, design.screen, design.keep
    )
    if candidates == 1 and design.magnitudes == (PAPER_GAIN,):  # the fallback is the steering candidate
        picked += 1 - any_steers
    return picked * held_out


def sized_design(
    hinges: int,
    effect: float,
    sd: float,
    cost: Callable[[Design], int] | None = None,
    magnitudes: tuple[float, ...] = (PAPER_GAIN,),
    power: float = 0.8,
    draws: int = DRAWS,
    screens: Sequence[tuple[int, int]] = ((0, 0),),
) -> Design | None:
    """The design of ``magnitudes`` with the fewest runs (``cost``, default ``Design.runs_per_agent``)
    whose ``calibration_power`` for an agent of ``hinges`` hinges reaches ``power``, among the
    ``screens`` (screen replicates S, kept candidates T; (0, 0) no screen) and up to
    ``MOST_REPLICATES`` replicates per phase; None when none does."""
    costs = cost or (lambda design: design.runs_per_agent(hinges))
    best: tuple[int, Design] | None = None
    most = min(MOST_REPLICATES, MAX_REPLICATES - 2)
    for screen, keep in screens:
        for calibration in range(max(2, screen + 1), most + 1):
            for held_out in range(2, min(most, MAX_REPLICATES - calibration) + 1):
                design = Design(magnitudes, calibration, held_out, screen, keep)
                if calibration_power(design, hinges, effect, sd, draws) >= power:
                    if best is None or costs(design) < best[0]:
                        best = (costs(design), design)
                    break  # more held-out replicates only cost more
    return None if best is None else best[1]
