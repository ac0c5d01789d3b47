"""A computed verdict per robot for the paper's visual judgement of steering (section IV-A).

The paper calls a robot steered "as intended" when the zero-gain path lies between the negative- and
positive-gain paths, positive steering left; "swapped" when bounded with the roles exchanged. Here each
steered run (gain != 0) gets a signed deviation from the zero-gain run, positive = to the left:

- ``lateral`` (default): signed distance (m) of the run's final position from the zero-gain run's line
  of travel (the line from its first to its last position); left of that line is positive.
- ``heading``: final true heading minus the zero-gain run's final heading, wrapped to (-180, 180]
  degrees (counter-clockwise = left); needs a folder with a ``heading`` column.
- ``course``: the same for the direction of travel over the last ``COURSE_WINDOW_S`` seconds, computed
  from x, y (a heading proxy for folders without ``heading``, such as the published data).

Verdict: "as intended" if every positive gain deviates left (> 0) and every negative gain right (< 0);
"swapped" if the reverse; "not bounded" otherwise (including an undefined deviation: a zero-gain run or a
final window without displacement).

This verdict is for folders with one run per gain (the paper's protocol; replicated folders get
``morphevo.analysis.significance``). ``chance_test`` compares a folder's verdict counts with what
independent fair coins for the signs of the deviations give (1/4 as intended, 1/4 swapped, 1/2 not
bounded with two steered gains): an exact multinomial test.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from scipy.special import gammaln

from morphevo.analysis.trajectories import SteeringData, Trajectory
from morphevo.errors import MorphevoError

Criterion = Literal["lateral", "heading", "course"]
CRITERIA: tuple[Criterion, ...] = ("lateral", "heading", "course")
CRITERION_UNITS = {"lateral": "m", "heading": "deg", "course": "deg"}
COURSE_WINDOW_S = 5.0
"""Length of the final stretch whose displacement gives the ``course`` direction (25 samples at 5 Hz)."""


class Verdict(StrEnum):
    AS_INTENDED = "as intended"
    SWAPPED = "swapped"
    NOT_BOUNDED = "not bounded"


PAPER_VERDICTS = {
    "20339": Verdict.AS_INTENDED,
    "20338": Verdict.AS_INTENDED,
    "13556": Verdict.SWAPPED,
    "79061": Verdict.AS_INTENDED,
}
"""The robots the paper's results (section IV-A) judge by eye; the others it names neither way."""


@dataclass(frozen=True)
class RobotVerdict:
    """A robot's verdict and the signed deviation (left > 0) of each steered run, keyed by gain."""

    robot_id: str
    verdict: Verdict
    deviations: Mapping[float, float]
    criterion: Criterion


def _wrap_degrees(angle: float) -> float:
    return 180.0 - (180.0 - angle) % 360.0


def lateral_deviation(zero: Trajectory, run: Trajectory) -> float:
    """Signed distance (m) of ``run``'s final position from ``zero``'s line of travel; NaN if it has none."""
    start = np.array([zero.x[0], zero.y[0]])
    travel = np.array([zero.x[-1], zero.y[-1]]) - start
    length = math.hypot(*travel)
    if length == 0:
        return math.nan
    offset = np.array([run.x[-1], run.y[-1]]) - start
    return float(travel[0] * offset[1] - travel[1] * offset[0]) / length


def heading_deviation(zero: Trajectory, run: Trajectory) -> float:
    """Final true heading of ``run`` minus that of ``zero``, degrees in (-180, 180]."""
    if zero.heading is None or run.heading is None:
        raise MorphevoError("criterion 'heading' needs trajectories with a 'heading' column")
    return _wrap_degrees(math.degrees(run.heading[-1] - zero.heading[-1]))


def course(run: Trajectory, window_s: float = COURSE_WINDOW_S) -> float:
    """Direction (degrees) of the displacement over the run's last ``window_s`` seconds; NaN if none."""
    first = int(np.searchsorted(run.t, run.t[-1] - window_s))
    dx, dy = run.x[-1] - run.x[first], run.y[-1] - run.y[first]
    return math.nan if dx == dy == 0 else math.degrees(math.atan2(dy, dx))


def course_deviation(zero: Trajectory, run: Trajectory) -> float:
    """Final course of ``run`` minus that of ``zero``, degrees in (-180, 180]; NaN where undefined."""
    return _wrap_degrees(course(run) - course(zero))


_DEVIATIONS = {"lateral": lateral_deviation, "heading": heading_deviation, "course": course_deviation}


def classify(deviations: Mapping[float, float]) -> Verdict:
    """The verdict from the signed deviations (left > 0) of the steered runs, keyed by gain."""
    if all(np.sign(deviation) == np.sign(gain) for gain, deviation in deviations.items()):
        return Verdict.AS_INTENDED
    if all(np.sign(deviation) == -np.sign(gain) for gain, deviation in deviations.items()):
        return Verdict.SWAPPED
    return Verdict.NOT_BOUNDED


def steering_verdicts(data: SteeringData, criterion: Criterion = "lateral") -> list[RobotVerdict]:
    """One verdict per robot of the folder, in the folder's robot order."""
    if criterion not in _DEVIATIONS:
        raise MorphevoError(f"unknown criterion {criterion!r} (one of {list(CRITERIA)})")
    if criterion == "heading" and not data.has_heading:
        raise MorphevoError(
            f"{data.folder}: criterion 'heading' needs a 'heading' column (the published data have none; "
            "use 'lateral' or 'course')"
        )
    deviation = _DEVIATIONS[criterion]
    verdicts = []
    for robot_id, robot in data.robots.items():
        zero = robot.runs[0.0]
        deviations = {gain: deviation(zero, run) for gain, run in robot.runs.items() if gain != 0}
        verdicts.append(RobotVerdict(robot_id, classify(deviations), deviations, criterion))
    return verdicts


@dataclass(frozen=True)
class ChanceTest:
    """Observed verdict counts, those expected if the sign of every deviation were a fair coin, and the
    exact multinomial p of the counts under that model."""

    counts: Mapping[Verdict, int]
    expected: Mapping[Verdict, float]
    p: float


def coin_probabilities(steered_gains: int) -> dict[Verdict, float]:
    """P(verdict) when each of ``steered_gains`` deviations is left or right with probability 1/2."""
    if steered_gains < 1:
        raise MorphevoError("the chance test needs at least one steered gain")
    bounded = 0.5**steered_gains
    return {Verdict.AS_INTENDED: bounded, Verdict.SWAPPED: bounded, Verdict.NOT_BOUNDED: 1 - 2 * bounded}


def multinomial_p(counts: Sequence[int], probabilities: Sequence[float]) -> float:
    """Exact two-sided multinomial test of three counts: the total probability of every outcome with
    the same total that is no more probable than the observed one (ties within 1e-7 relative)."""
    if len(counts) != 3 or len(probabilities) != 3:
        raise MorphevoError("the exact multinomial test here takes three categories")
    n = int(sum(counts))
    a, b = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    c = n - a - b
    possible = c >= 0
    a, b, c = a[possible], b[possible], c[possible]
    with np.errstate(divide="ignore"):
        logs = np.log(np.asarray(probabilities, dtype=float))

    def log_pmf(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        terms = [np.where(k > 0, k * log, 0.0) for k, log in zip((x, y, z), logs, strict=True)]
        return gammaln(n + 1) - gammaln(x + 1) - gammaln(y + 1) - gammaln(z + 1) + sum(terms)

    observed = log_pmf(*(np.array([k]) for k in counts))[0]
    every = log_pmf(a, b, c)
    return float(min(1.0, np.exp(every[every <= observed + 1e-7]).sum()))


def chance_test(verdicts: Sequence[RobotVerdict]) -> ChanceTest:
    """The verdict counts of one folder against independent fair coins for the deviations' signs."""
    if not verdicts:
        raise MorphevoError("no verdicts to test")
    steered = {len(v.deviations) for v in verdicts}
    if len(steered) != 1:
        raise MorphevoError("the robots of one chance test must have the same steered gains")
    probabilities = coin_probabilities(steered.pop())
    counts = {verdict: sum(v.verdict is verdict for v in verdicts) for verdict in Verdict}
    expected = {verdict: probabilities[verdict] * len(verdicts) for verdict in Verdict}
    p = multinomial_p([counts[v] for v in Verdict], [probabilities[v] for v in Verdict])
    return ChanceTest(counts, expected, p)
