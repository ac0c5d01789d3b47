"""The CPG brain: one Hopf oscillator per active hinge (paper Eq. 1, 2), driven by the IMU signal (Eq. 3).

``CpgBrain`` is pure data; ``brain.controller()`` makes a ``CpgController`` holding the running state
of one simulation. Each control tick the controller computes s from the core IMU (Eq. 3), holds it
for the tick, integrates Eq. 2 with RK4 in substeps of at most ``max_step`` seconds, and returns the
hinge targets ``tanh(x_i / A_i) * pi/3``: x_i normalised by its amplitude (the paper's normalisation
factor), squashed by tanh into the joint range +-pi/3.

Defaults (documented in docs/cpg.md): omega = 2 pi rad/s (a 1 Hz gait), A = 1, time in seconds; every
oscillator starts on its limit cycle at x = y = A / sqrt(2).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from morphevo.body.body import Body
from morphevo.body.modules import HINGE_RANGE
from morphevo.brain.hopf import integrate, oscillator_parameters
from morphevo.brain.sensor import sensory_signal
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.sim.controller import Sensors

#: Intrinsic frequency of every oscillator, rad/s: a 1 Hz joint oscillation.
DEFAULT_OMEGA = 2 * math.pi
#: Amplitude of every oscillator (the radius of its limit cycle, in state units).
DEFAULT_AMPLITUDE = 1.0
#: The sensory input coefficient lambda of Eq. 2 (paper section III-C).
DEFAULT_LAMBDA = 0.1
#: Longest RK4 substep, s: two substeps per 0.05 s control tick.
DEFAULT_MAX_STEP = 0.025
#: A state component beyond this magnitude means the integration blew up.
BLOW_UP = 1e6


def _tree_steps_up(body: Body, index: int) -> dict[int, int]:
    """Every ancestor of placement ``index`` (itself included) and how many tree edges up it lies."""
    steps: dict[int, int] = {}
    up = 0
    current: int | None = index
    while current is not None:
        steps[current] = up
        current = body.placements[current].parent
        up += 1
    return steps


def hinge_neighbourhood(body: Body, hops: int = 2) -> np.ndarray:
    """(n, n) bool: hinges i, j at most ``hops`` tree edges apart (through any module; diagonal true).

    Siblings are two hops apart (hinge - parent - hinge), so they count at the default of 2.
    """
    if isinstance(hops, bool) or not isinstance(hops, int | np.integer) or hops < 0:
        raise MorphevoError(f"hops must be a whole number >= 0, not {hops!r}")
    ups = [_tree_steps_up(body, hinge.index) for hinge in body.hinges]
    n = len(ups)
    mask = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(i, n):
            distance = min(ups[i][k] + ups[j][k] for k in ups[i].keys() & ups[j].keys())
            mask[i, j] = mask[j, i] = distance <= hops
    return mask


def _finite_float(name: str, value: float) -> float:
    """``value`` as a float, or a MorphevoError naming ``name`` when it is not a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise MorphevoError(f"{name} must be a number, not {value!r}") from None
    if not math.isfinite(number):
        raise MorphevoError(f"{name} must be finite, not {value!r}")
    return number


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _same(a: object, b: object) -> bool:
    """Field equality for numbers, arrays and None."""
    if a is None or b is None:
        return a is b
    return np.array_equal(np.asarray(a), np.asarray(b))


@dataclass(frozen=True, eq=False)
class CpgBrain:
    """A network of coupled Hopf oscillators (Eq. 2), one per hinge in the body's depth-first order.

    ``weights[j, i]`` = w_ji, from oscillator j into i (zero outside the neighbourhood; the diagonal is
    the self-weight, entering as w_ii x_i). ``omega``, ``amplitude``: floats or (n,) arrays (stored as
    (n,) arrays). The sensory signal s (Eq. 3, with ``sensory_gain``) enters oscillator
    ``input_hinge`` as +s*lam on dx and -s*lam on dy. ``initial_state``: (2, n), rows x and y; ``None``
    puts every oscillator on its limit cycle at x = y = A / sqrt(2). ``max_step``: longest RK4 substep, s.
    """

    weights: np.ndarray
    omega: np.ndarray | float = DEFAULT_OMEGA
    amplitude: np.ndarray | float = DEFAULT_AMPLITUDE
    input_hinge: int = 0
    sensory_gain: float = 0.0
    lam: float = DEFAULT_LAMBDA
    initial_state: np.ndarray | None = None
    max_step: float = DEFAULT_MAX_STEP

    def __post_init__(self) -> None:
        weights = np.asarray(self.weights, dtype=float)
        if weights.ndim != 2 or weights.shape[0] != weights.shape[1]:
            raise MorphevoError(f"CPG weights must be a square (n, n) matrix, not shape {weights.shape}")
        if not np.isfinite(weights).all():
            raise MorphevoError("CPG weights must be finite (found NaN or infinity)")
        n = weights.shape[0]
        omega, amplitude = oscillator_parameters(self.omega, self.amplitude, n)
        if (amplitude == 0).any():
            raise MorphevoError("amplitude must be > 0: the hinge target is tanh(x / A)")
        hinge = self.input_hinge
        if isinstance(hinge, bool) or not isinstance(hinge, int | np.integer):
            raise MorphevoError(f"input_hinge must be a hinge index, not {hinge!r}")
        if not 0 <= hinge < max(n, 1):
            raise MorphevoError(f"input_hinge {hinge} does not exist: the brain has {n} hinge(s)")
        max_step = _finite_float("max_step", self.max_step)
        if max_step <= 0:
            raise MorphevoError(f"max_step must be > 0, not {max_step!r}")
        fields = {
            "weights": _read_only(weights),
            "omega": omega,
            "amplitude": amplitude,
            "input_hinge": int(hinge),
            "sensory_gain": _finite_float("sensory_gain", self.sensory_gain),
            "lam": _finite_float("lam", self.lam),
            "max_step": max_step,
        }
        if self.initial_state is not None:
            state = np.asarray(self.initial_state, dtype=float)
            if state.shape != (2, n) or not np.isfinite(state).all():
                raise MorphevoError(f"initial_state must be finite with shape (2, {n}), not {state.shape}")
            fields["initial_state"] = _read_only(state)
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    @property
    def num_hinges(self) -> int:
        """How many hinges (oscillators) the brain drives."""
        return self.weights.shape[0]

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Fresh copies of the initial (x, y), each (n,)."""
        if self.initial_state is None:
            x = self.amplitude / math.sqrt(2)
            return x.copy(), x.copy()
        return self.initial_state[0].copy(), self.initial_state[1].copy()

    def controller(self) -> CpgController:
        """A new controller in the initial state."""
        return CpgController(self)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CpgBrain):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None  # type: ignore[assignment]


class CpgController:
    """The running state of one CpgBrain in one simulation."""

    def __init__(self, brain: CpgBrain) -> None:
        self._brain = brain
        self._x, self._y = brain.start_state()
        self._input = np.arange(brain.num_hinges) == brain.input_hinge
        self._s = math.nan

    @property
    def sensory_value(self) -> float:
        """The s of Eq. 3 used at the last tick (NaN before the first)."""
        return self._s

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current (x, y), each (n,)."""
        return self._x.copy(), self._y.copy()

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        """Compute s from the IMU, advance Eq. 2 by ``dt`` s with s held, return the targets (n,) rad.

        Raises EvaluationError when the IMU reading or the state stops being finite, or the state
        grows beyond ``BLOW_UP``.
        """
        brain = self._brain
        if not dt > 0:
            raise MorphevoError(f"control period must be > 0 s, not {dt!r}")
        fx, fy = float(sensors.accelerometer[0]), float(sensors.accelerometer[1])
        s = sensory_signal(fx, fy, brain.sensory_gain)
        if not math.isfinite(s):
            raise EvaluationError(f"sensory signal not finite at t = {sensors.t:.3f} s (IMU {fx}, {fy})")
        self._s = s
        substeps = max(1, math.ceil(dt / brain.max_step - 1e-9))
        s_lambda = self._input * (s * brain.lam)
        params = (brain.omega, brain.amplitude, brain.weights, s_lambda)
        with np.errstate(over="ignore", invalid="ignore"):
            x, y = integrate(self._x, self._y, dt, substeps, *params)
        peak = max(np.abs(x).max(initial=0.0), np.abs(y).max(initial=0.0))
        if not peak <= BLOW_UP:
            raise EvaluationError(
                f"CPG state blew up at t = {sensors.t:.3f} s (largest |x|, |y| {peak:.3g} > {BLOW_UP:g})"
            )
        self._x, self._y = x, y
        return np.tanh(x / brain.amplitude) * HINGE_RANGE


def random_cpg_brain(
    body: Body, rng: np.random.Generator, *, sensory_gain: float = 0.0, input_hinge: int = 0
) -> CpgBrain:
    """A brain for ``body`` with weights uniform in [-1, 1] on the 2-hop neighbourhood, zero elsewhere."""
    mask = hinge_neighbourhood(body)
    weights = np.where(mask, rng.uniform(-1.0, 1.0, size=mask.shape), 0.0)
    return CpgBrain(weights, input_hinge=input_hinge, sensory_gain=sensory_gain)
