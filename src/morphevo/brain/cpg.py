"""The CPG brain: one Hopf oscillator per active hinge (paper Eq. 1, 2), driven by the IMU signal (Eq. 3).

``CpgBrain`` is pure data; ``brain.controller()`` makes a ``CpgController`` holding the running state
of one simulation. Each control tick the controller computes s from the core IMU (Eq. 3), holds it
for the tick, advances the oscillators under one of two ``DYNAMICS`` (docs/cpg.md) and returns the
hinge targets:

- ``continuous``: Eq. 2 in seconds, integrated with RK4 in substeps of at most ``max_step`` seconds;
  targets ``tanh(x_i / A_i) * pi/3``. Defaults omega = 2 pi rad/s (a 1 Hz gait), A = 1; every
  oscillator starts on its limit cycle at x = y = A / sqrt(2).
- ``paper-code``: the authors' map per tick: a unit-step Euler update of the uncoupled Eq. 2 (time in
  ticks), then one RK4 step over the tick of the linear coupling (internal x-y and external x-x
  weights); targets ``tanh(x_i) * pi/3``. Defaults omega = A = 0.5; start x = y = sqrt(2)/2.

Under both, s enters oscillator i as +-v_i s lambda_i on dx and dy with lambda_i = kappa omega_i A_i:
``steering_strength`` kappa is the dimensionless shift of the oscillation per unit s; its default 0.4
is the authors' (lambda = 0.1 with omega = A = 0.5). The sensory channel v (docs/cpg.md, "Sensory
channel") is the paper's, v = e_input (s into the input hinge only), or any (n,) weights, such as
those the CPPN evolves (``input_weights``). An optional saturation s <- S tanh(s / S)
(``sensory_limit`` S) bounds what enters. The ``carrier`` of s is the IMU (Eq. 3, the paper's), the size
of Eq. 3's IMU term signed by the gain, or, as a baseline that takes the IMU out, the gain alone (s = g:
docs/cpg.md, "Sensory channel"). Where s enters (``sensory_entry``): the oscillators' state (Eq. 2, the
paper's), or the amplitude of the hinge targets, each scaled by 1 - clip(v_i s, 0, 1) (one side of the
channel damped per sign of s: the one-sided output scaling of the Revolve2 lineage's targeted locomotion).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from morphevo.body.body import Body
from morphevo.body.modules import HINGE_RANGE
from morphevo.brain.hopf import HopfNetwork, coupling_matrix, oscillator_parameters, rk4_propagator
from morphevo.brain.sensor import sensory_signal
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.limits import (
    MAX_INPUT_WEIGHT,
    MAX_OSCILLATOR_PARAMETER,
    MAX_SENSORY_LIMIT,
    MIN_CPG_STEP,
    MIN_SENSORY_LIMIT,
    check_magnitude,
    check_number,
)
from morphevo.sim.controller import Sensors

#: The two oscillator dynamics a CpgBrain can run (docs/cpg.md).
DYNAMICS = ("continuous", "paper-code")
#: What carries the gain into s: the IMU (Eq. 3, s = atan2(Fy, Fx) (Fx + Fy) g), the size of Eq. 3's
#: IMU term with the gain's sign (s = |atan2(Fy, Fx) (Fx + Fy)| g), or nothing (s = g).
CARRIERS = ("imu", "imu-magnitude", "command")
#: Where s enters: the oscillators' state (Eq. 2: +-v_i s lambda_i on dx_i, dy_i) or the targets'
#: amplitude (target_i scaled by 1 - clip(v_i s, 0, 1); the oscillators get no input).
ENTRIES = ("state", "amplitude")
#: Intrinsic frequency of every oscillator under ``continuous``, rad/s: a 1 Hz joint oscillation.
DEFAULT_OMEGA = 2 * math.pi
#: Amplitude of every oscillator under ``continuous`` (the radius of its limit cycle, in state units).
DEFAULT_AMPLITUDE = 1.0
#: The authors' omega and A (``paper-code``; omega in rad per tick) and their start x = y.
PAPER_CODE_OMEGA = 0.5
PAPER_CODE_AMPLITUDE = 0.5
PAPER_CODE_START = math.sqrt(2) / 2
#: The authors' lambda of Eq. 2 (paper section III-C), per tick.
PAPER_CODE_LAMBDA = 0.1
#: Default steering strength kappa = lambda / (omega A): the authors' 0.1 / (0.5 * 0.5).
DEFAULT_STEERING_STRENGTH = 0.4
#: (omega, A) of each dynamics when a brain leaves them unset.
_DEFAULTS = {
    "continuous": (DEFAULT_OMEGA, DEFAULT_AMPLITUDE),
    "paper-code": (PAPER_CODE_OMEGA, PAPER_CODE_AMPLITUDE),
}
#: Longest RK4 substep under ``continuous``, s: two substeps per 0.05 s control tick.
DEFAULT_MAX_STEP = 0.025
#: A state component beyond this magnitude means the integration blew up.
BLOW_UP = 1e6


def check_dynamics(name: object) -> str:
    """``name`` when it is one of ``DYNAMICS``, else a MorphevoError listing them."""
    if not isinstance(name, str) or name not in DYNAMICS:
        raise MorphevoError(f"unknown dynamics {name!r} (dynamics: {', '.join(DYNAMICS)})")
    return name


def check_carrier(name: object) -> str:
    """``name`` when it is one of ``CARRIERS``, else a MorphevoError listing them."""
    if not isinstance(name, str) or name not in CARRIERS:
        raise MorphevoError(f"unknown carrier {name!r} (carriers: {', '.join(CARRIERS)})")
    return name


def check_entry(name: object) -> str:
    """``name`` when it is one of ``ENTRIES``, else a MorphevoError listing them."""
    if not isinstance(name, str) or name not in ENTRIES:
        raise MorphevoError(f"unknown sensory_entry {name!r} (sensory_entry: {', '.join(ENTRIES)})")
    return name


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


def check_sensory_limit(value: object) -> float:
    """The saturation S of s as a float in [``MIN_SENSORY_LIMIT``, ``MAX_SENSORY_LIMIT``], else a
    ``MorphevoError`` (docs/limits.md)."""
    return check_number("sensory_limit", value, MIN_SENSORY_LIMIT, MAX_SENSORY_LIMIT)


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

    ``weights`` (n, n): under ``continuous`` ``weights[j, i]`` = w_ji, from oscillator j into i (zero
    outside the neighbourhood; the diagonal is the self-weight, entering as w_ii x_i); under
    ``paper-code`` the diagonal is each oscillator's internal x-y weight and ``weights[a, b]`` (a < b)
    the pair's external x-x weight (``hopf.coupling_matrix``). ``omega``, ``amplitude``: floats or (n,)
    arrays, ``None`` for the dynamics' defaults; ``oscillator_omega`` and ``oscillator_amplitude`` give
    the (n,) values used. The sensory signal s (Eq. 3, with ``sensory_gain``) enters oscillator i as +v_i
    s lambda_i on dx and -v_i s lambda_i on dy, lambda_i = ``steering_strength`` * omega_i * A_i, with
    the channel v = ``input_weights`` ((n,), |v_i| <= ``MAX_INPUT_WEIGHT``) or, when that is ``None``,
    the paper's channel: v = 1 at ``input_hinge``, 0 elsewhere (``channel`` gives the v used).
    ``sensory_limit`` S > 0 saturates s to S tanh(s / S) before it enters (``None``: no saturation, the
    paper's Eq. 2). ``carrier`` is one of ``CARRIERS``: "imu" (Eq. 3), "imu-magnitude" (the size of Eq.
    3's IMU term, signed by the gain) or "command" (s = the gain, the IMU left out). ``sensory_entry``,
    one of ``ENTRIES``: "state" (the above, Eq. 2) or "amplitude" (no input to the oscillators; hinge i's
    target scaled by 1 - clip(v_i s, 0, 1), so s > 0 damps the hinges with v_i > 0 and s < 0 those with
    v_i < 0, down to a standstill at |v_i s| >= 1). ``initial_state``:
    (2, n), rows x and y; ``None`` for the dynamics' start (``start_state``). ``max_step``: longest RK4
    substep under ``continuous``, s. ``dynamics``: one of ``DYNAMICS``. Unset fields stay unset, so
    ``dataclasses.replace(brain, dynamics=...)`` gives the other dynamics with its own defaults.
    """

    weights: np.ndarray
    omega: np.ndarray | float | None = None
    amplitude: np.ndarray | float | None = None
    input_hinge: int = 0
    sensory_gain: float = 0.0
    steering_strength: float = DEFAULT_STEERING_STRENGTH
    initial_state: np.ndarray | None = None
    max_step: float = DEFAULT_MAX_STEP
    dynamics: str = "continuous"
    input_weights: np.ndarray | None = None
    sensory_limit: float | None = None
    carrier: str = "imu"
    sensory_entry: str = "state"

    def __post_init__(self) -> None:
        weights = np.asarray(self.weights, dtype=float)
        if weights.ndim != 2 or weights.shape[0] != weights.shape[1]:
            raise MorphevoError(f"CPG weights must be a square (n, n) matrix, not shape {weights.shape}")
        if not np.abs(weights).max(initial=0.0) <= MAX_OSCILLATOR_PARAMETER:  # NaN too
            raise MorphevoError(
                f"CPG weights must be finite, at most {MAX_OSCILLATOR_PARAMETER:g} in size (docs/limits.md)"
            )
        n = weights.shape[0]
        default_omega, default_amplitude = _DEFAULTS[check_dynamics(self.dynamics)]
        omega, amplitude = oscillator_parameters(
            default_omega if self.omega is None else self.omega,
            default_amplitude if self.amplitude is None else self.amplitude,
            n,
        )
        hinge = self.input_hinge
        if isinstance(hinge, bool) or not isinstance(hinge, int | np.integer):
            raise MorphevoError(f"input_hinge must be a hinge index, not {hinge!r}")
        if not 0 <= hinge < max(n, 1):
            raise MorphevoError(f"input_hinge {hinge} does not exist: the brain has {n} hinge(s)")
        fields = {
            "weights": _read_only(weights),
            "input_hinge": int(hinge),
            "sensory_gain": check_magnitude("sensory_gain", self.sensory_gain, math.inf),  # finite
            "steering_strength": check_magnitude(
                "steering_strength", self.steering_strength, MAX_OSCILLATOR_PARAMETER
            ),
            "max_step": check_number("max_step", self.max_step, MIN_CPG_STEP, math.inf, " s"),
            "_omega": omega,
            "_amplitude": amplitude,
        }
        for name in ("omega", "amplitude"):
            if getattr(self, name) is not None:
                fields[name] = fields[f"_{name}"]
        if self.input_weights is not None:
            v = np.asarray(self.input_weights, dtype=float)
            if v.shape != (n,) or not (np.abs(v) <= MAX_INPUT_WEIGHT).all():
                raise MorphevoError(
                    f"input_weights must be {n} finite numbers within +-{MAX_INPUT_WEIGHT:g} (one per "
                    f"hinge), not shape {v.shape} with largest |v| {np.abs(v).max(initial=0)}"
                )
            fields["input_weights"] = _read_only(v)
        check_carrier(self.carrier)
        check_entry(self.sensory_entry)
        if self.sensory_limit is not None:
            fields["sensory_limit"] = check_sensory_limit(self.sensory_limit)
        if self.initial_state is not None:
            state = np.asarray(self.initial_state, dtype=float)
            if state.shape != (2, n) or not np.abs(state).max(initial=0.0) <= MAX_OSCILLATOR_PARAMETER:
                raise MorphevoError(
                    f"initial_state must be finite, at most {MAX_OSCILLATOR_PARAMETER:g} in size "
                    f"(docs/limits.md), with shape (2, {n}), not {state.shape}"
                )
            fields["initial_state"] = _read_only(state)
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    @property
    def num_hinges(self) -> int:
        """How many hinges (oscillators) the brain drives."""
        return self.weights.shape[0]

    @property
    def oscillator_omega(self) -> np.ndarray:
        """The (n,) intrinsic frequencies used: ``omega`` or the dynamics' default (read-only)."""
        return self._omega

    @property
    def oscillator_amplitude(self) -> np.ndarray:
        """The (n,) amplitudes used: ``amplitude`` or the dynamics' default (read-only)."""
        return self._amplitude

    @property
    def channel(self) -> np.ndarray:
        """The (n,) channel v: ``input_weights``, or the paper's (1 at ``input_hinge``, 0 elsewhere)."""
        if self.input_weights is not None:
            return self.input_weights.copy()
        return (np.arange(self.num_hinges) == self.input_hinge).astype(float)

    @property
    def oscillator_lambda(self) -> np.ndarray:
        """The (n,) lambda_i of Eq. 2: ``steering_strength`` * omega_i * A_i."""
        return self.steering_strength * self._omega * self._amplitude

    @property
    def input_lambda(self) -> float:
        """lambda of Eq. 2 at the input hinge: ``steering_strength`` * omega * A there (0 without hinges)."""
        if self.num_hinges == 0:
            return 0.0
        hinge = self.input_hinge
        return self.steering_strength * float(self._omega[hinge]) * float(self._amplitude[hinge])

    def start_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Fresh copies of the initial (x, y), each (n,): ``initial_state``, else x = y = A / sqrt(2)
        (``continuous``: on the limit cycle) or x = y = sqrt(2)/2 (``paper-code``: the authors' start)."""
        if self.initial_state is not None:
            return self.initial_state[0].copy(), self.initial_state[1].copy()
        if self.dynamics == "paper-code":
            x = np.full(self.num_hinges, PAPER_CODE_START)
        else:
            x = self._amplitude / math.sqrt(2)
        return x.copy(), x.copy()

    def controller(self) -> CpgController:
        """A new controller in the initial state."""
        return CpgController(self)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CpgBrain):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None  # type: ignore[assignment]


class CpgController:
    """The running state of one CpgBrain in one simulation, held in a ``HopfNetwork`` stepped in place.

    The overflow of a state that blows up is caught by the check after each tick (NumPy may warn of it
    first; the simulator turns those warnings off). ``sensory_gain`` (settable) is the gain of Eq. 3 from
    the next tick on; it starts at the brain's. A feedback controller sets it per tick
    (``morphevo.goto``).
    """

    def __init__(self, brain: CpgBrain) -> None:
        self._brain = brain
        self.sensory_gain = brain.sensory_gain
        n = brain.num_hinges
        self._paper_code = brain.dynamics == "paper-code"
        self._network = HopfNetwork(
            brain.oscillator_omega, brain.oscillator_amplitude, None if self._paper_code else brain.weights
        )
        self._network.load(np.stack(brain.start_state()))
        self._z, self._inputs = self._network.state, self._network.inputs
        self._x, self._abs = self._z[0], np.zeros((2, n))
        self._amplitude = brain.oscillator_amplitude
        self._scaled = brain.sensory_entry == "amplitude"
        self._channel = brain.channel
        # v_i lambda_i into the state, or (amplitude entry) nothing: v scales the targets instead.
        self._input_scale = self._channel * (0.0 if self._scaled else brain.oscillator_lambda)
        self._limit = brain.sensory_limit
        self._carrier = brain.carrier
        self._inputs_for: float | None = None  # the s the inputs were made for
        self._propagators: dict[float, np.ndarray] = {}
        self._s = math.nan

    @property
    def sensory_value(self) -> float:
        """The s of Eq. 3 used at the last tick, saturated when the brain says so (NaN before the first)."""
        return self._s

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current (x, y), each (n,)."""
        return self._z[0].copy(), self._z[1].copy()

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        """Compute s from the IMU (or, with the "command" carrier, s = the gain), advance the oscillators
        one tick of ``dt`` s with s held, return the targets (n,) rad.

        Raises EvaluationError when the IMU reading or the state stops being finite, or the state
        grows beyond ``BLOW_UP``.
        """
        if not dt > 0:
            raise MorphevoError(f"control period must be > 0 s, not {dt!r}")
        accelerometer = sensors.accelerometer
        fx, fy = float(accelerometer[0]), float(accelerometer[1])
        if self._carrier == "command":
            s = self.sensory_gain
        elif self._carrier == "imu-magnitude":
            s = abs(sensory_signal(fx, fy, 1.0)) * self.sensory_gain
        else:
            s = sensory_signal(fx, fy, self.sensory_gain)
        if not math.isfinite(s):
            raise EvaluationError(f"sensory signal not finite at t = {sensors.t:.3f} s (IMU {fx}, {fy})")
        if self._limit is not None:
            s = self._limit * math.tanh(s / self._limit)
        return self._tick(s, sensors.t, dt)

    def plan(self, ticks: int, dt: float) -> tuple[np.ndarray, EvaluationError | None] | None:
        """The targets of the next ``ticks`` ticks of ``dt`` s, (ticks, n), when they do not depend on
        the sensors (sensory gain 0: s = 0 at every tick), else None; the run starts at t = 0.

        What ``control`` returns tick by tick, the same bits (s = 0 instead of the IMU's +-0, which no
        update can tell apart): the oscillators step through every tick, then the blow-up check and the
        targets run once over all of them. A state that blows up ends the plan: the targets before it
        and the ``EvaluationError`` that ``control`` raises at that tick (the state is left at the end).
        """
        if not dt > 0:
            raise MorphevoError(f"control period must be > 0 s, not {dt!r}")
        if self.sensory_gain != 0:
            return None
        self._s = 0.0
        self._set_inputs(0.0)
        states = np.empty((ticks, *self._z.shape))
        with np.errstate(all="ignore"):  # a state that blows up runs on to the end as inf or NaN
            for tick in range(ticks):
                self._step(dt)
                states[tick] = self._z
            peaks = np.abs(states).reshape(ticks, -1).max(axis=1, initial=0.0)
            bad = ~(peaks <= BLOW_UP)
            good = int(np.argmax(bad)) if bad.any() else ticks
            targets = self._targets(np.ascontiguousarray(states[:good, 0]))  # as each tick's x
        if good < ticks:
            return targets, _blew_up(good * dt, peaks[good])
        return targets, None

    def _tick(self, s: float, t: float, dt: float) -> np.ndarray:
        """Advance the oscillators one tick of ``dt`` s with s held (the tick at ``t`` s) and return
        the targets; ``EvaluationError`` when the state grows beyond ``BLOW_UP``."""
        self._s = s
        self._set_inputs(s)
        self._step(dt)
        peak = np.abs(self._z, out=self._abs).max(initial=0.0)
        if not peak <= BLOW_UP:
            raise _blew_up(t, peak)
        targets = self._targets(self._x)
        if self._scaled and s != 0:
            targets *= 1.0 - np.clip(self._channel * s, 0.0, 1.0)
        return targets

    def _step(self, dt: float) -> None:
        """The oscillators' update over one tick of ``dt`` s, the inputs held (``DYNAMICS``)."""
        if self._paper_code:
            self._network.unit_step()
            self._network.apply(self._propagator(dt))
        else:
            self._network.rk4(dt, max(1, math.ceil(dt / self._brain.max_step - 1e-9)))

    def _targets(self, x: np.ndarray) -> np.ndarray:
        """The hinge targets of oscillator states ``x`` (n,) or (ticks, n), rad."""
        targets = np.tanh(x) if self._paper_code else np.tanh(x / self._amplitude)
        targets *= HINGE_RANGE
        return targets

    def _set_inputs(self, s: float) -> None:
        """Rows +v_i s lambda_i and -v_i s lambda_i (signed zeros where v_i = 0), unless made for s."""
        last = self._inputs_for
        if last is not None and s == last and math.copysign(1.0, s) == math.copysign(1.0, last):
            return
        np.multiply(self._input_scale, s, out=self._inputs[0])
        np.negative(self._inputs[0], out=self._inputs[1])
        self._inputs_for = s

    def _propagator(self, dt: float) -> np.ndarray:
        """The RK4 step of the authors' linear coupling over ``dt``, made once per control period."""
        propagator = self._propagators.get(dt)
        if propagator is None:
            propagator = rk4_propagator(coupling_matrix(self._brain.weights), dt)
            self._propagators[dt] = propagator
        return propagator


def _blew_up(t: float, peak: float) -> EvaluationError:
    """The error of a state beyond ``BLOW_UP`` at the tick at ``t`` s."""
    return EvaluationError(f"CPG state blew up at t = {t:.3f} s (largest |x|, |y| {peak:.3g} > {BLOW_UP:g})")


def random_cpg_brain(
    body: Body,
    rng: np.random.Generator,
    *,
    sensory_gain: float = 0.0,
    input_hinge: int = 0,
    dynamics: str = "continuous",
) -> CpgBrain:
    """A brain for ``body`` with weights uniform in [-1, 1] on the 2-hop neighbourhood, zero elsewhere."""
    mask = hinge_neighbourhood(body)
    weights = np.where(mask, rng.uniform(-1.0, 1.0, size=mask.shape), 0.0)
    return CpgBrain(weights, input_hinge=input_hinge, sensory_gain=sensory_gain, dynamics=dynamics)
