"""The course turning rate of a run: how fast its direction of travel turns, deg/s, left positive.

The measure of the statistical steering verdict (``morphevo.analysis.significance``,
docs/steering-analysis.md) and of the steerable fitness (``morphevo.evolve.fitness``), defined once
here, below both. The course at sample k is the direction of the chord of the path from k to
``COURSE_WINDOW_S`` seconds later (five periods of a 1-Hz gait: the undulation averages out); the rate
is the mean over k of the course change from that chord to the next one, wrapped to (-180, 180], per
window. A chord shorter than ``MIN_SPEED`` * window has no course and a change from or to it counts 0:
a body that barely moves has rate 0. Only x, y at 5 Hz are needed; rotating or moving a path leaves
its rate unchanged, mirroring it negates it.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from morphevo.errors import MorphevoError

COURSE_WINDOW_S = 5.0
"""Time over which a chord of the path gives the course, and the lag between the two courses compared:
five periods of a 1-Hz gait, so the undulation averages out (docs/steering-analysis.md)."""
MIN_SPEED = 0.002
"""Slowest mean speed (m/s) over a course window that gives a course: 1 cm in 5 s."""


class Track(Protocol):
    """What the measure needs of a run: times (s) and core positions (m), arrays of one length."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray


def course_turning_rate(run: Track, window_s: float = COURSE_WINDOW_S, min_speed: float = MIN_SPEED) -> float:
    """Signed turning rate of the course, deg/s, left (counter-clockwise) positive.

    The course of the chord from sample k to k + w (w samples span ``window_s``) is c_k; the rate is
    the mean over k of wrap(c_(k+w) - c_k) / ``window_s``, a change counting 0 when either chord is
    shorter than ``min_speed * window_s``. ``MorphevoError`` for a run shorter than two windows.
    """
    t, x, y = (np.asarray(a, dtype=float) for a in (run.t, run.x, run.y))
    w = int(np.searchsorted(t, t[0] + window_s - 1e-9))
    if w < 1 or len(t) <= 2 * w:
        raise MorphevoError(
            f"a run of {t[-1] - t[0]:g} s is too short for the course turning rate: it needs two "
            f"{window_s:g}-s windows and one sample more"
        )
    dx, dy = x[w:] - x[:-w], y[w:] - y[:-w]
    moving = np.hypot(dx, dy) >= min_speed * window_s
    course = np.arctan2(dy, dx)
    change = (course[w:] - course[:-w] + math.pi) % (2 * math.pi) - math.pi
    change[~(moving[w:] & moving[:-w])] = 0.0
    return math.degrees(float(change.mean())) / float(t[w] - t[0])
