"""The targeted and arrival fitnesses' targets and scores (docs/evolution.md, "Fitness").

One replicate of an evaluation sends the agent, under the feedback law of ``morphevo.brain.feedback``,
toward N targets at distance D from the start, one run each, at the bearings
theta_k = theta_0 + 2 pi k / N (k = 0..N-1), theta_0 uniform in [0, 2 pi) drawn per genome and
replicate. Its score is the mean progress toward them, each capped at the target's distance::

    F = (1/N) sum_k min(D, (p_k(T) - p_k(0)) . (cos theta_k, sin theta_k))

the final displacement of run k projected on the bearing of its target, in metres, at most D (arriving
counts, going on past the target does not). The N unit vectors sum to zero (N >= 2), so an agent whose
path does not depend on where it is sent scores at most 0: exactly 0 when it ends within D of the start
(circling, or walking straight less than D), below 0 when it walks straight further (the cap takes
from the target it walks toward, not from those it walks away from). Only an agent steered toward its
targets scores above 0, and a lucky path of an agent that is not gains at most D.

The ``arrival`` fitness asks what the goto evaluation asks (docs/goto.md), in its geometry: the targets
lie at the agent's own distance D, its displacement over the first ``DISTANCE_SHARE`` of the run at
gain 0 (at most ``MAX_OWN_DISTANCE``), and a run arrives when it comes within ``ARRIVAL_RADIUS`` x D of
its target. With c_jk the closest approach (5 Hz samples) of run j, sent to target j, to target k, its
closeness a_jk = clip((D - c_jk) / ((1 - rho) D), 0, 1) is 1 within the arrival disc of radius rho D and
0 when the path comes no nearer than its start (every path starts at the origin, D from the target)::

    F = (1/N) sum_k (a_kk - (1/(N - 1)) sum_{j != k} a_jk)

how much closer each run came to its own target than the runs sent elsewhere came to it, in [-1, 1]:
1 when every run arrives and no run sent elsewhere passes near it. An agent whose path does not depend
on where it is sent scores 0 (to rounding: every row of a is the same), a circler passing near every
target as well, and a chaotic one 0 in expectation (its runs are exchangeable).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from morphevo.sim.trajectory import Trajectory


def target_bearings(rng: np.random.Generator, count: int) -> np.ndarray:
    """The (count,) bearings theta_k = theta_0 + 2 pi k / count in rad, theta_0 one uniform draw of
    ``rng`` in [0, 2 pi)."""
    start = rng.uniform(0.0, 2 * math.pi)
    return start + 2 * math.pi * np.arange(count) / count


def target_points(bearings: np.ndarray, distance: float) -> list[tuple[float, float]]:
    """The targets (x, y) in m at ``distance`` from the start (the origin) along each bearing."""
    return [(distance * math.cos(b), distance * math.sin(b)) for b in bearings]


#: The goto evaluation's geometry (docs/goto.md; ``GotoDesign`` takes its defaults from here), which
#: ``arrival`` scores in: the share of a run's duration over which the zero-gain run measures D (30 of
#: 60 s there), the arrival disc's radius as a share of D, and the bounds of D in m (below the least,
#: the agent does not walk: score 0).
DISTANCE_SHARE = 0.5
ARRIVAL_RADIUS = 0.25
MIN_OWN_DISTANCE = 0.05
MAX_OWN_DISTANCE = 3.0


def own_distance(zero_gain: Trajectory) -> float:
    """The agent's own distance D, m: the displacement of its zero-gain run, at most
    ``MAX_OWN_DISTANCE``."""
    return min(zero_gain.fitness, MAX_OWN_DISTANCE)


def distances(x: np.ndarray, y: np.ndarray, target: Sequence[float]) -> np.ndarray:
    """Distance in the plane of each point of the path ``x``, ``y`` (m) from ``target``, m."""
    return np.hypot(np.asarray(x) - target[0], np.asarray(y) - target[1])


def closeness(run: Trajectory, target: tuple[float, float], distance: float) -> float:
    """a = clip((D - c) / ((1 - rho) D), 0, 1) for the run's closest approach c to ``target`` (module
    docstring): 1 within the arrival disc, 0 no nearer than the start."""
    gaps = distances(run.x, run.y, target)  # the start is the origin, as goto's
    return float(np.clip((distance - gaps.min()) / ((1 - ARRIVAL_RADIUS) * distance), 0.0, 1.0))


def arrival_score(
    runs: Sequence[Trajectory], targets: Sequence[tuple[float, float]], distance: float
) -> float:
    """F = mean over targets k of a_kk - mean_{j != k} a_jk (module docstring), run k sent to target k."""
    count = len(targets)
    if len(runs) != count or count < 2:
        raise ValueError(f"{len(runs)} runs for {count} targets (at least 2)")
    a = np.array([[closeness(run, target, distance) for target in targets] for run in runs])
    own = np.diag(a)
    others = (a.sum(axis=0) - own) / (count - 1)
    return float(np.mean(own - others))


def progress(run: Trajectory, bearing: float) -> float:
    """The run's final displacement projected on ``bearing`` (rad), m: how far it came toward a target
    that lies that way."""
    return (run.x[-1] - run.x[0]) * math.cos(bearing) + (run.y[-1] - run.y[0]) * math.sin(bearing)


def targeted_score(runs: Sequence[Trajectory], bearings: Sequence[float], distance: float) -> float:
    """F = the mean of ``progress`` over the runs toward each bearing (one run per bearing), each capped
    at the targets' ``distance``, m (the mean capped too: its rounding can pass the cap by an ulp)."""
    if len(runs) != len(bearings) or not runs:
        raise ValueError(f"{len(runs)} runs for {len(bearings)} targets")
    capped = [min(distance, progress(run, b)) for run, b in zip(runs, bearings, strict=True)]
    return min(distance, float(np.mean(capped)))
