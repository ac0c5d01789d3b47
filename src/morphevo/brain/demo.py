"""One Hopf oscillator with sensory input (paper Figs. 1-3): a timed input window, the stopping sweep, plots.

A single oscillator of Eq. 2 under a constant input b = s * lambda has one equilibrium whenever
A^4 < 3 omega^2. Its oscillation *stops* when that equilibrium is linearly stable (every eigenvalue of
the Jacobian has a negative real part): below that |s| the equilibrium repels, and since every
trajectory stays bounded, a limit cycle surrounds it (Poincare-Bendixson), so the oscillation goes on.
The loss of stability is a Hopf bifurcation at r*^2 = A^2 / 2, which gives the closed form
|s*| = (A / 2) sqrt(A^4 / 4 + omega^2) / |lambda|; ``stopping_threshold`` finds it by bisection on the
stability test, and ``limit_cycle_amplitude`` measures by simulation how the oscillation shrinks to
zero there.

``run_oscillator`` also runs the authors' map (``dynamics="paper-code"``, docs/cpg.md): one unit-step
update per tick of ``dt`` seconds, time counted in ticks; a lone oscillator has no coupling to advance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from morphevo.brain.cpg import (
    BLOW_UP,
    PAPER_CODE_AMPLITUDE,
    PAPER_CODE_OMEGA,
    PAPER_CODE_START,
    check_dynamics,
)
from morphevo.brain.hopf import HopfNetwork, hopf_jacobian, integrate, oscillator_parameters
from morphevo.errors import MorphevoError
from morphevo.limits import (
    MAX_DURATION,
    MAX_OSCILLATOR_PARAMETER,
    MAX_OSCILLATOR_STEPS,
    MAX_SWEEP_STEPS,
    MIN_OSCILLATOR_PARAMETER,
    check_at_most,
    check_duration,
    check_magnitude,
)

#: The paper's Fig. 1 oscillator: omega, A, x = y at the start.
PAPER_OMEGA = 0.122
PAPER_AMPLITUDE = 0.31415 / 2
PAPER_START = 0.1
#: The |s| the paper reports as the first that stops the oscillation (Fig. 3, lambda = 0.1).
PAPER_STOPPING_S = 7.4
#: ``run_oscillator``'s omega, A, x0 = y0 and dt per dynamics: the paper's Fig. 1 oscillator integrated
#: in seconds, and the authors' oscillator and start, one unit step per 0.05 s control tick.
DEMO_DEFAULTS = {
    "continuous": {"omega": PAPER_OMEGA, "amplitude": PAPER_AMPLITUDE, "start": PAPER_START, "dt": 0.01},
    "paper-code": {
        "omega": PAPER_CODE_OMEGA,
        "amplitude": PAPER_CODE_AMPLITUDE,
        "start": PAPER_CODE_START,
        "dt": 0.05,
    },
}


@dataclass(frozen=True)
class Oscillation:
    """A single oscillator's run: times ``t`` and states ``x``, ``y``, each (steps + 1,)."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray


def _bounded(maximum: float, **values: float) -> None:
    """Each value a finite number in [-``maximum``, ``maximum``] (docs/limits.md)."""
    for name, value in values.items():
        check_magnitude(name, value, maximum)


def run_oscillator(
    omega: float,
    amplitude: float,
    x0: float,
    y0: float,
    *,
    s: float = 0.0,
    lam: float = 0.1,
    t_on: float = 6.0,
    t_off: float = 14.0,
    duration: float = 30.0,
    dt: float = 0.01,
    dynamics: str = "continuous",
) -> Oscillation:
    """One oscillator of Eq. 2 with input s on during [t_on, t_off): integrated with RK4 in steps of
    ``dt`` s (``continuous``), or the authors' unit-step update once per tick of ``dt`` s (``paper-code``).

    The input is held over each step and switched at the step whose start time enters the window;
    ``duration`` is rounded to a whole number of steps.
    """
    _bounded(MAX_OSCILLATOR_PARAMETER, x0=x0, y0=y0, s=s, lam=lam)
    _bounded(MAX_DURATION, t_on=t_on, t_off=t_off)
    check_duration(duration)
    check_duration(dt, "dt")
    paper_code = check_dynamics(dynamics) == "paper-code"
    omega_arr, amplitude_arr = oscillator_parameters(omega, amplitude, 1)
    check_at_most("steps (duration / dt)", duration / dt, MAX_OSCILLATOR_STEPS)
    if t_off < t_on:
        raise MorphevoError(f"the input window ends (t_off = {t_off}) before it starts (t_on = {t_on})")
    steps = max(1, round(duration / dt))
    t = np.arange(steps + 1) * dt
    states = np.empty((steps + 1, 2))
    states[0] = x0, y0
    network = HopfNetwork(omega_arr, amplitude_arr, None)
    network.load(states[:1].T)
    for k in range(steps):
        s_lambda = s * lam if t_on <= t[k] < t_off else 0.0
        network.inputs[:, 0] = s_lambda, -s_lambda
        with np.errstate(over="ignore", invalid="ignore"):  # a step that blows up is refused below
            if paper_code:
                network.unit_step()
            else:
                network.rk4(dt, 1)
        states[k + 1] = network.state[:, 0]
        if not abs(states[k + 1]).max() <= BLOW_UP:
            cure = "another start or other parameters" if paper_code else "a smaller dt (RK4: omega dt < 2.8)"
            raise MorphevoError(
                f"the oscillator diverged at t = {t[k + 1]:g} s (|x| or |y| above {BLOW_UP:g}): {cure}"
            )
    return Oscillation(t, states[:, 0].copy(), states[:, 1].copy())


def _check_sweep_parameters(omega: float, amplitude: float, lam: float) -> None:
    oscillator_parameters(omega, amplitude, 1)
    _bounded(MAX_OSCILLATOR_PARAMETER, lam=lam)
    if abs(lam) < MIN_OSCILLATOR_PARAMETER:
        raise MorphevoError(
            f"|lam| must be at least {MIN_OSCILLATOR_PARAMETER:g}, not {lam:g}: with lambda = 0 the input "
            "never reaches the oscillator (docs/limits.md)"
        )
    if amplitude**4 >= 3 * omega**2:
        raise MorphevoError(
            f"the stopping sweep needs A^4 < 3 omega^2 (one equilibrium for every s); "
            f"got A = {amplitude}, omega = {omega}"
        )


def equilibrium(omega: float, amplitude: float, b: float) -> tuple[float, float]:
    """The equilibrium (x*, y*) of one oscillator of Eq. 2 under the constant input b = s * lambda.

    With g = A^2 - r^2, dx = dy = 0 gives x = b (omega - g) / (g^2 + omega^2), y = b (omega + g) /
    (g^2 + omega^2) and (A^2 - g)(g^2 + omega^2) = 2 b^2, a cubic in g with one real root g <= A^2
    when A^4 < 3 omega^2.
    """
    a2 = amplitude * amplitude
    roots = np.roots([-1.0, a2, -(omega**2), a2 * omega**2 - 2 * b * b])
    real = roots[np.abs(roots.imag) <= 1e-9 * (1 + np.abs(roots))].real
    g = float(real[real <= a2 * (1 + 1e-9) + 1e-12].max())
    denominator = g * g + omega**2
    return b * (omega - g) / denominator, b * (omega + g) / denominator


def is_stopped(omega: float, amplitude: float, b: float) -> bool:
    """True when the equilibrium under input b = s * lambda is linearly stable: the oscillation stops."""
    x, y = equilibrium(omega, amplitude, b)
    jacobian = hopf_jacobian(np.array([x]), np.array([y]), omega, amplitude, np.zeros((1, 1)))
    return bool(np.linalg.eigvals(jacobian).real.max() < 0)


def stopping_threshold(omega: float, amplitude: float, lam: float = 0.1, *, rtol: float = 1e-12) -> float:
    """The smallest |s| at which the oscillation of Eq. 2 stops (bisection on ``is_stopped``)."""
    _check_sweep_parameters(omega, amplitude, lam)
    low, high = 0.0, amplitude * (omega + amplitude**2)
    while not is_stopped(omega, amplitude, high):
        low, high = high, 2 * high
    while high - low > rtol * high:
        middle = 0.5 * (low + high)
        if is_stopped(omega, amplitude, middle):
            high = middle
        else:
            low = middle
    return high / abs(lam)


def limit_cycle_amplitude(
    s_values: np.ndarray, omega: float, amplitude: float, lam: float = 0.1
) -> np.ndarray:
    """The amplitude (max x - min x) / 2 left after a long run under each constant s, (m,).

    All s values run at once as independent oscillators from x = y = A / sqrt(2): 30 of the slower of
    one period and one relaxation time 1 / (2 A^2) to settle, then 3 periods measured; the RK4 step is
    1/100 of the faster of those and at most 0.1 / (4 r^2) for the largest equilibrium radius r (its
    decay rate is below 4 r^2).
    """
    _check_sweep_parameters(omega, amplitude, lam)
    s_values = np.asarray(s_values, dtype=float)
    if not np.isfinite(s_values).all() or np.abs(s_values).max(initial=0.0) > MAX_OSCILLATOR_PARAMETER:
        raise MorphevoError(
            f"the s values of the sweep must be finite, |s| at most {MAX_OSCILLATOR_PARAMETER:g} "
            "(docs/limits.md)"
        )
    x_far, y_far = equilibrium(omega, amplitude, lam * np.abs(s_values).max(initial=0.0))
    r2_max = max(amplitude**2, x_far**2 + y_far**2)
    period, relaxation = 2 * math.pi / omega, 1 / (2 * amplitude**2)
    dt = min(period / 100, relaxation / 100, 0.1 / (4 * r2_max))
    steps = (30 * max(period, relaxation) + 3 * period) / dt
    check_at_most("RK4 steps of the sweep (from s-max, omega and A)", steps, MAX_SWEEP_STEPS)
    settle, measure = round(30 * max(period, relaxation) / dt), round(3 * period / dt)
    start = amplitude / math.sqrt(2)
    x, y = np.full(s_values.shape, start), np.full(s_values.shape, start)
    params = (omega, amplitude, None, s_values * lam)
    x, y = integrate(x, y, settle * dt, settle, *params)
    low, high = x.copy(), x.copy()
    for _ in range(measure):
        x, y = integrate(x, y, dt, 1, *params)
        np.minimum(low, x, out=low)
        np.maximum(high, x, out=high)
    return (high - low) / 2


def write_csv(path: str | Path, header: str, columns: list[np.ndarray]) -> None:
    """Write equal-length columns as CSV with a one-line header; unwritable paths are a MorphevoError."""
    try:
        np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="", fmt="%.10g")
    except OSError as exc:
        raise MorphevoError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _save(fig: Figure, path: str | Path) -> None:
    """Put the legend under the axes and write the figure."""
    fig.axes[0].legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=3, fontsize="small", frameon=False
    )
    try:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    except OSError as exc:
        raise MorphevoError(f"{path}: cannot write ({exc.strerror or exc})") from None


def plot_oscillation(run: Oscillation, path: str | Path, *, t_on: float, t_off: float, title: str) -> None:
    """x and y against time with the input window shaded (the paper's Figs. 1-3)."""
    fig = Figure(figsize=(7, 3.5))
    ax = fig.add_subplot()
    ax.plot(run.t, run.x, label="x (membrane potential)")
    ax.plot(run.t, run.y, label="y (adjustment potential)")
    if t_off > t_on:
        ax.axvspan(t_on, t_off, color="0.9", label="sensory input on")
    ax.set(xlabel="t", ylabel="state", title=title)
    _save(fig, path)


def plot_sweep(s_values: np.ndarray, amplitudes: np.ndarray, threshold: float, path: str | Path) -> None:
    """Oscillation amplitude against s, with the stopping threshold +-s* marked."""
    fig = Figure(figsize=(7, 3.5))
    ax = fig.add_subplot()
    ax.plot(s_values, amplitudes, ".-", label="amplitude after settling (simulated)")
    ax.axvline(threshold, color="C3", ls="--", label=f"equilibrium stable from |s| = {threshold:.4g}")
    ax.axvline(-threshold, color="C3", ls="--")
    ax.set(xlabel="s", ylabel="amplitude of x", title="Eq. 2: one oscillator under constant input")
    _save(fig, path)
