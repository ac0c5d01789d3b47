"""Steering to a target by feedback (docs/goto.md): the feedback law and the Brain / Controller pair.

The paper's Eq. 3 signal s = atan2(Fy, Fx) (Fx + Fy) g stays the carrier into the input hinge's
oscillator (Eq. 2); at every control tick the feedback only chooses the gain g from the bearing error
e = wrap(bearing to the target - course), where the course is the direction of the core's
displacement over the last ``window`` seconds. With hysteresis it turns left (g = +``left_gain``
x ``magnitude``) once e > ``turn_on``, right (g = -``left_gain`` x ``magnitude``) once e < -``turn_on``,
and walks open loop (g = 0) again once |e| < ``turn_off``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from morphevo.brain.cpg import CpgBrain, CpgController
from morphevo.errors import MorphevoError
from morphevo.physics import CONTROL_RATE
from morphevo.sim.controller import Sensors


def _check_positive(name: str, value: float, maximum: float) -> float:
    number = float(value)
    if not (math.isfinite(number) and 0 < number <= maximum):
        raise MorphevoError(f"{name} must be a number in (0, {maximum:g}], not {value!r}")
    return number


@dataclass(frozen=True)
class FeedbackLaw:
    """The tuned constants of the feedback (docs/goto.md gives the numbers behind them).

    ``window``: seconds of core positions the course is measured over. ``turn_on``, ``turn_off``:
    bearing errors in degrees where a turn starts and ends (``turn_off`` < ``turn_on``: hysteresis).
    ``magnitude``: the turning gain as a multiple of the agent's calibrated gain. ``min_motion``: the
    least displacement over the window, m, for the course to count as measured (else the choice holds).
    """

    window: float = 2.0
    turn_on: float = 30.0
    turn_off: float = 10.0
    magnitude: float = 1.0
    min_motion: float = 0.01

    def __post_init__(self) -> None:
        _check_positive("window", self.window, 60.0)
        _check_positive("turn_on", self.turn_on, 180.0)
        if not (math.isfinite(float(self.turn_off)) and self.turn_off >= 0):
            raise MorphevoError(f"turn_off must be a number >= 0, not {self.turn_off!r}")
        _check_positive("magnitude", self.magnitude, 1000.0)
        _check_positive("min_motion", self.min_motion, 10.0)
        if self.turn_off >= self.turn_on:
            raise MorphevoError(
                f"turn_off ({self.turn_off:g} deg) must be below turn_on ({self.turn_on:g} deg)"
            )

    @property
    def window_ticks(self) -> int:
        """Control ticks in ``window``."""
        return max(1, round(self.window * CONTROL_RATE))

    def as_dict(self) -> dict[str, float]:
        """The constants by name (stored with an evaluation)."""
        return {
            "window": self.window,
            "turn_on": self.turn_on,
            "turn_off": self.turn_off,
            "magnitude": self.magnitude,
            "min_motion": self.min_motion,
        }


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


def turn_choice(error_deg: float, current: int, law: FeedbackLaw) -> int:
    """The turn for a bearing error (deg, left positive) given the current one: +1 left, -1 right, 0 none.

    A turn starts beyond ``turn_on`` and ends within ``turn_off``. A turn against the error's sign
    goes on while the target lies behind (|error| > 180 - ``turn_on``), so an error near +-180 deg
    does not flip the turn from tick to tick.
    """
    magnitude = abs(error_deg)
    side = 1 if error_deg > 0 else -1
    if current == 0:
        return side if magnitude > law.turn_on else 0
    if magnitude < law.turn_off:
        return 0
    if side != current and magnitude < 180.0 - law.turn_on:
        return side
    return current


@dataclass(frozen=True)
class FeedbackBrain:
    """A ``CpgBrain`` steered to ``target`` (world x, y in m) by ``law``.

    ``left_gain``: the signed gain of Eq. 3 that turns this agent left (its calibrated gain, with the
    sign that gives a left turn); the brain's own ``sensory_gain`` is ignored, its ``input_hinge``
    used as it is.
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
    """The running feedback: past core positions, the current turn, and the CPG's controller."""

    def __init__(self, brain: FeedbackBrain) -> None:
        self._law = brain.law
        self._target = np.array(brain.target)
        self._turn_gain = brain.left_gain * brain.law.magnitude
        self._cpg: CpgController = brain.cpg.controller()
        self._cpg.sensory_gain = 0.0
        self._positions = np.empty((brain.law.window_ticks + 1, 2))
        self._ticks = 0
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
        """Choose the turn from the course over the window, set the CPG's gain, advance the CPG."""
        slots = len(self._positions)
        now = np.asarray(sensors.position[:2], dtype=float)
        self._positions[self._ticks % slots] = now
        past = self._positions[max(0, self._ticks - slots + 1) % slots]
        self._ticks += 1
        if math.hypot(*(now - past)) >= self._law.min_motion:
            error = math.degrees(bearing_error(past, now, self._target))
            self.turn = turn_choice(error, self.turn, self._law)
        self._cpg.sensory_gain = self.turn * self._turn_gain
        return self._cpg.control(sensors, dt)
