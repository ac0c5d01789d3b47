"""An open-loop sine controller for bodies without a CPG: hinge i follows A sin(2 pi f t + phi_i).

It ignores the sensors and reports no sensory value (s is NaN). Targets are in rad, within the hinges'
range (A at most ``HINGE_RANGE``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from morphevo.body.body import Body
from morphevo.body.modules import HINGE_RANGE
from morphevo.errors import MorphevoError
from morphevo.sim.controller import Sensors

#: Defaults: 1 Hz at the joint, full range.
SINE_FREQUENCY = 1.0
SINE_AMPLITUDE = HINGE_RANGE


@dataclass(frozen=True)
class SineBrain:
    """Phases (n_hinges,) in rad, one frequency in Hz and one amplitude in rad for every hinge."""

    phases: tuple[float, ...]
    frequency: float = SINE_FREQUENCY
    amplitude: float = SINE_AMPLITUDE

    def __post_init__(self) -> None:
        if not all(math.isfinite(p) for p in self.phases):
            raise MorphevoError("sine phases must be finite")
        if not (math.isfinite(self.frequency) and self.frequency >= 0):
            raise MorphevoError(f"sine frequency must be >= 0 Hz, not {self.frequency!r}")
        if not (0 <= self.amplitude <= HINGE_RANGE):
            raise MorphevoError(f"sine amplitude must be in [0, {HINGE_RANGE}] rad, not {self.amplitude!r}")

    @property
    def num_hinges(self) -> int:
        return len(self.phases)

    def controller(self) -> SineController:
        return SineController(self)


class SineController:
    """The running clock of a ``SineBrain``: each tick advances it by ``dt`` and returns the targets."""

    sensory_value = math.nan

    def __init__(self, brain: SineBrain) -> None:
        self._omega = 2 * math.pi * brain.frequency
        self._phases = np.asarray(brain.phases, dtype=float)
        self._amplitude = brain.amplitude
        self._t = 0.0

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        self._t += dt
        return self._amplitude * np.sin(self._omega * self._t + self._phases)


def random_sine_brain(body: Body, rng: np.random.Generator) -> SineBrain:
    """A sine brain for ``body`` with phases drawn uniformly from [0, 2 pi)."""
    return SineBrain(tuple(rng.uniform(0.0, 2 * math.pi, len(body.hinges)).tolist()))
