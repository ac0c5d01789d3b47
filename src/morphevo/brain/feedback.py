"""Steering to a target by feedback (docs/goto.md): the feedback law and the Brain / Controller pair.

The paper's Eq. 3 signal s = atan2(Fy, Fx) (Fx + Fy) g stays the carrier into the CPG through its
sensory channel (Eq. 2: the input hinge's oscillator, or an evolved channel's weights); at every
control tick the feedback only chooses the gain g = u x ``magnitude`` x the agent's left gain, with
the turn command u in {-1, 0, +1}. From the core's positions it measures
the course (the direction of the displacement over the last ``window`` seconds) and the bearing error
e = wrap(bearing to the target - course), left positive. It learns the course turning rate r_u each
command gives (an exponential average over ``tau`` seconds, starting from the calibration's promise
r_u = u x ``prior``), and after at least ``dwell`` seconds under one command chooses the next: with
the target outside +-``aligned`` deg, the command that brings the course onto it soonest (the short
way round or, when that command turns the other way, the long way); within, the command whose rate is
closest to e / ``align_time``. A turn under which the core stops (no course for ``window`` + ``dwell``
seconds) gives way to no turn: a strong input can hold a gait still, and without a course the law
would never choose again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from morphevo.brain.cpg import CpgBrain, CpgController
from morphevo.errors import MorphevoError
from morphevo.physics import CONTROL_RATE
from morphevo.sim.controller import Sensors


@dataclass(frozen=True)
class FeedbackLaw:
    """The tuned constants of the feedback (docs/goto.md gives the numbers behind them).

    ``window``: seconds of core positions the course is measured over. ``aligned``: half-width of the
    band of bearing errors (deg) within which the course counts as on target. ``dwell``: the least
    seconds between two changes of command. ``tau``: seconds of the average of each command's turning
    rate. ``prior``: the turning rate (deg/s) each command is assumed to give before it was measured,
    left for +1. ``align_time``: seconds in which the course should close an error within the band.
    ``magnitude``: the turning gain as a multiple of the agent's left gain. ``min_motion``: the least
    displacement over the window, m, for the course to count as measured (else nothing changes).
    """

    window: float = 1.0
    aligned: float = 30.0
    dwell: float = 1.5
    tau: float = 3.0
    prior: float = 5.0
    align_time: float = 2.0
    magnitude: float = 1.0
    min_motion: float = 0.01

    def __post_init__(self) -> None:
        for name, maximum in _LIMITS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise MorphevoError(f"{name} must be a number, not {value!r}")
            least = _LEAST.get(name)
            if not (math.isfinite(value) and 0 < value <= maximum) or (least and value < least):
                low = f"[{least:g}" if least else "(0"
                raise MorphevoError(f"{name} must be in {low}, {maximum:g}], not {value!r}")
            object.__setattr__(self, name, float(value))

    def ticks(self, seconds: float) -> int:
        """Control ticks in ``seconds`` (at least 1)."""
        return max(1, round(seconds * CONTROL_RATE))

    def as_dict(self) -> dict[str, float]:
        """The constants by name (stored with an evaluation)."""
        return {name: getattr(self, name) for name in _LIMITS}


#: The largest value of each constant of the law (all must be > 0), and its unit.
LAW_UNITS = {
    "window": "s",
    "aligned": "deg",
    "dwell": "s",
    "tau": "s",
    "prior": "deg/s",
    "align_time": "s",
    "magnitude": "x the left gain",
    "min_motion": "m",
}
_LIMITS = {
    "window": 60.0,
    "aligned": 180.0,
    "dwell": 60.0,
    "tau": 600.0,
    "prior": 360.0,
    "align_time": 60.0,
    "magnitude": 1000.0,
    "min_motion": 10.0,
}
#: The least seconds of the constants that divide (a tick's share dt / tau of the rate's average, the
#: wanted rate error / align_time) or count ticks: one control tick, so that both stay finite.
_LEAST = {name: 1 / CONTROL_RATE for name in ("window", "dwell", "tau", "align_time")}
#: Turning rates (deg/s) below this do not turn the course at all for choosing a command.
MIN_RATE = 0.5
#: The turn commands: right, none, left.
COMMANDS = (-1, 0, 1)


#: The tuned law (docs/goto.md).
DEFAULT_LAW = FeedbackLaw()


def wrap_angle(angle: float) -> float:
    """``angle`` in rad wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def bearing_error(past: np.ndarray, now: np.ndarray, target: np.ndarray) -> float:
    """wrap(bearing from ``now`` to ``target`` - course from ``past`` to ``now``), rad; left is positive.

    ``past``, ``now``, ``target``: planar (x, y) points (extra components are ignored).
    """
    course = math.atan2(now[1] - past[1], now[0] - past[0])
    bearing = math.atan2(target[1] - now[1], target[0] - now[0])
    return wrap_angle(bearing - course)


def time_to_align(error_deg: float, rate: float) -> float:
    """Seconds a course turning at ``rate`` deg/s takes to close a bearing error of ``error_deg`` (left
    positive): the short way when it turns toward the error, else the long way round; infinite when it
    hardly turns (|rate| < ``MIN_RATE``)."""
    if abs(rate) < MIN_RATE:
        return math.inf
    if error_deg * rate > 0:
        return error_deg / rate
    return (360.0 - abs(error_deg)) / abs(rate)


def choose_command(error_deg: float, rates: np.ndarray, law: FeedbackLaw) -> int:
    """The command (-1, 0, +1) for a bearing error (deg) given each command's turning rate ``rates``
    (deg/s, indexed by command + 1): outside the aligned band the one that closes the error soonest,
    within it the one whose rate is closest to error / ``align_time``."""
    if abs(error_deg) > law.aligned:
        return min(COMMANDS, key=lambda u: time_to_align(error_deg, rates[u + 1]))
    wanted = error_deg / law.align_time
    return min(COMMANDS, key=lambda u: abs(rates[u + 1] - wanted))


@dataclass(frozen=True)
class FeedbackBrain:
    """A ``CpgBrain`` steered to ``target`` (world x, y in m) by ``law``.

    ``left_gain``: the signed gain of Eq. 3 that turns this agent left (its calibrated gain, with the
    sign that gives a left turn, or an evolved channel's gain); the brain's own ``sensory_gain`` is
    ignored, its sensory channel (``CpgBrain.channel``) and saturation used as they are.
    """

    cpg: CpgBrain
    target: tuple[float, float]
    left_gain: float
    law: FeedbackLaw = DEFAULT_LAW

    def __post_init__(self) -> None:
        target = tuple(float(v) for v in self.target)
        if len(target) != 2 or not all(math.isfinite(v) for v in target):
            raise MorphevoError(f"the target must be two finite numbers (x, y), not {self.target!r}")
        gain = float(self.left_gain)
        if not math.isfinite(gain) or gain == 0:
            raise MorphevoError(f"the left gain must be a finite number other than 0, not {self.left_gain!r}")
        object.__setattr__(self, "target", target)
        object.__setattr__(self, "left_gain", gain)

    @property
    def num_hinges(self) -> int:
        """How many hinges the CPG drives."""
        return self.cpg.num_hinges

    def controller(self) -> FeedbackController:
        """A fresh CPG controller under the feedback."""
        return FeedbackController(self)


class FeedbackController:
    """The running feedback: past core positions, each command's learned turning rate, the current
    command, and the CPG's controller."""

    def __init__(self, brain: FeedbackBrain) -> None:
        law = brain.law
        self._law = law
        self._target = np.array(brain.target)
        self._turn_gain = brain.left_gain * law.magnitude
        self._cpg: CpgController = brain.cpg.controller()
        self._cpg.sensory_gain = 0.0
        self._window = law.ticks(law.window)
        self._dwell = law.ticks(law.dwell)
        self._positions = np.empty((self._window + 1, 2))
        self._ticks = 0
        self._held = 0
        self._course: float | None = None
        self.rates = np.array([u * law.prior for u in COMMANDS])
        self.turn = 0

    @property
    def sensory_value(self) -> float:
        """The s of Eq. 3 the CPG used at the last tick."""
        return self._cpg.sensory_value

    @property
    def gain(self) -> float:
        """The gain of Eq. 3 chosen at the last tick (0 before the first)."""
        return self._cpg.sensory_gain

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        """Measure the course, learn the current command's rate, choose the command, set the CPG's gain
        and advance the CPG."""
        slots = len(self._positions)
        now = np.asarray(sensors.position[:2], dtype=float)
        self._positions[self._ticks % slots] = now
        past = self._positions[max(0, self._ticks - self._window) % slots]
        self._ticks += 1
        self._held += 1
        if math.hypot(*(now - past)) >= self._law.min_motion:
            self._steer(past, now, dt)
        else:
            self._course = None
            if self.turn != 0 and self._held >= self._window + self._dwell:  # stopped under a turn
                self.turn, self._held = 0, 0
        self._cpg.sensory_gain = self.turn * self._turn_gain
        return self._cpg.control(sensors, dt)

    def _steer(self, past: np.ndarray, now: np.ndarray, dt: float) -> None:
        course = math.atan2(now[1] - past[1], now[0] - past[0])
        if self._course is not None and self._held > self._window + 1:  # the window saw one command only
            rate = math.degrees(wrap_angle(course - self._course)) / dt
            self.rates[self.turn + 1] += dt / self._law.tau * (rate - self.rates[self.turn + 1])
        self._course = course
        if self._held >= self._dwell:
            error = math.degrees(bearing_error(past, now, self._target))
            command = choose_command(error, self.rates, self._law)
            if command != self.turn:
                self.turn, self._held = command, 0
