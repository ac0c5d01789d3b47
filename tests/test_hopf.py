"""Hopf oscillators (paper Eq. 1, 2), their RK4 integrator and the stopping threshold of one oscillator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from morphevo.brain.demo import (
    equilibrium,
    is_stopped,
    limit_cycle_amplitude,
    run_oscillator,
    stopping_threshold,
)
from morphevo.brain.hopf import hopf_derivative, hopf_jacobian, integrate, oscillator_parameters
from morphevo.errors import MorphevoError

TWO_PI = 2 * math.pi


def _settle_and_record(omega, amplitude, b, x0, y0, settle, periods):
    """Run one oscillator under constant input b for ``settle``, then record ``periods`` periods of it.

    The RK4 step resolves a period in 100 steps and stays well inside the stability limit set by the
    radial term (about 3 r^2).
    """
    dt = min(TWO_PI / omega / 100, 0.1 / max(amplitude**2, x0**2 + y0**2))
    params = (omega, amplitude, np.zeros((1, 1)), b)
    x, y = integrate(np.array([x0]), np.array([y0]), settle, math.ceil(settle / dt), *params)
    xs, ys = [], []
    for _ in range(math.ceil(periods * TWO_PI / omega / dt)):
        x, y = integrate(x, y, dt, 1, *params)
        xs.append(x[0])
        ys.append(y[0])
    return np.array(xs), np.array(ys), dt


def _angular_frequency(xs, dt):
    """2 pi over the mean time between upward crossings of x through its mean."""
    centred = xs - xs.mean()
    ups = np.nonzero((centred[:-1] < 0) & (centred[1:] >= 0))[0]
    # interpolate the crossing instants within their steps
    instants = (ups + centred[ups] / (centred[ups] - centred[ups + 1])) * dt
    return TWO_PI / np.diff(instants).mean()


def test_derivative_matches_a_hand_computation_of_eq_2():
    # Oscillator 0: r^2 = 1 = A^2, so the radial term vanishes; oscillator 1: A^2 - r^2 = 1 - 5 = -4.
    # weights[j, i] = w_ji: w_00 = 0.5 (self), w_01 = 0.25 (0 into 1), w_10 = -1 (1 into 0), w_11 = 0.
    x, y = np.array([1.0, 2.0]), np.array([0.0, 1.0])
    weights = np.array([[0.5, 0.25], [-1.0, 0.0]])
    dx, dy = hopf_derivative(x, y, np.array([1.0, 2.0]), 1.0, weights, np.array([0.1, 0.0]))
    # dx0 = -1*0 + 1*0 + (0.5*1 + -1*2) + 0.1;  dy0 = 1*1 + 0*0 - 0.1
    # dx1 = -2*1 + 2*(-4) + (0.25*1 + 0*2);     dy1 = 2*2 + 1*(-4)
    np.testing.assert_allclose(dx, [-1.4, -9.75], rtol=0, atol=1e-15)
    np.testing.assert_allclose(dy, [0.9, 0.0], rtol=0, atol=1e-15)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_coupling_is_the_sum_over_j_of_w_ji_x_j(n, seed):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=n), rng.normal(size=n)
    omega, amplitude = rng.uniform(0.5, 5, n), rng.uniform(0.1, 2, n)
    weights, s_lambda = rng.uniform(-1, 1, (n, n)), rng.normal(size=n)
    dx, dy = hopf_derivative(x, y, omega, amplitude, weights, s_lambda)
    for i in range(n):
        radial = amplitude[i] ** 2 - x[i] ** 2 - y[i] ** 2
        coupling = sum(weights[j, i] * x[j] for j in range(n))
        assert dx[i] == pytest.approx(-omega[i] * y[i] + x[i] * radial + coupling + s_lambda[i], abs=1e-12)
        assert dy[i] == pytest.approx(omega[i] * x[i] + y[i] * radial - s_lambda[i], abs=1e-12)


@settings(max_examples=15, deadline=None)
@given(
    omega=st.floats(0.5, 10.0),
    amplitude=st.floats(0.7, 2.0),
    radius=st.floats(1e-3, 4.0),
    angle=st.floats(0.0, TWO_PI),
)
def test_an_uncoupled_oscillator_converges_to_radius_a_and_frequency_omega(omega, amplitude, radius, angle):
    # growth from a small radius takes ln(A / r0) / A^2; the last stretch closes in at 2 A^2
    settle = (abs(math.log(amplitude / radius)) + 8) / amplitude**2 + TWO_PI / omega
    x0, y0 = radius * math.cos(angle), radius * math.sin(angle)
    xs, ys, dt = _settle_and_record(omega, amplitude, 0.0, x0, y0, settle, periods=3)
    assert np.hypot(xs, ys) == pytest.approx(amplitude, rel=0.01)
    assert _angular_frequency(xs, dt) == pytest.approx(omega, rel=0.01)


def test_rk4_converges_at_fourth_order():
    rng = np.random.default_rng(5)
    n = 4
    omega, amplitude = rng.uniform(3, 8, n), rng.uniform(0.5, 1.5, n)
    weights, s_lambda = rng.uniform(-1, 1, (n, n)), np.array([0.2, 0, 0, 0])
    x0, y0 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)

    def rhs(_t, z):
        return np.concatenate(hopf_derivative(z[:n], z[n:], omega, amplitude, weights, s_lambda))

    duration = 2.0
    exact = solve_ivp(rhs, (0, duration), np.concatenate([x0, y0]), method="DOP853", rtol=1e-13, atol=1e-13)
    errors = []
    for steps in (20, 40, 80, 160):
        x, y = integrate(x0, y0, duration, steps, omega, amplitude, weights, s_lambda)
        errors.append(np.abs(np.concatenate([x, y]) - exact.y[:, -1]).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 12) & (ratios < 20)), ratios  # 2^4 = 16


def _staged_rk4(x, y, duration, substeps, omega, amplitude, weights, s_lambda):
    """Classical RK4 written out on ``hopf_derivative``: the oracle for ``integrate``'s in-place kernel."""
    h = duration / substeps
    half, sixth = 0.5 * h, h / 6.0
    params = (omega, amplitude, weights, s_lambda)
    for _ in range(substeps):
        k1x, k1y = hopf_derivative(x, y, *params)
        k2x, k2y = hopf_derivative(x + half * k1x, y + half * k1y, *params)
        k3x, k3y = hopf_derivative(x + half * k2x, y + half * k2y, *params)
        k4x, k4y = hopf_derivative(x + h * k3x, y + h * k3y, *params)
        x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    return x, y


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 30), st.integers(0, 2**32 - 1), st.integers(1, 3), st.booleans())
def test_the_in_place_kernel_gives_the_bits_of_the_staged_rk4(n, seed, substeps, coupled):
    rng = np.random.default_rng(seed)
    omega, amplitude = rng.uniform(0.1, 8, n), rng.uniform(0.1, 2, n)
    weights = rng.uniform(-1, 1, (n, n)) * (rng.random((n, n)) < 0.5) if coupled else None
    s_lambda = np.where(np.arange(n) == rng.integers(0, max(n, 1)), rng.normal(0, 2), 0.0)
    x, y = rng.normal(0, 0.7, n), rng.normal(0, 0.7, n)
    for _ in range(20):  # 20 ticks: every result feeds the next, as in a controller
        expected = _staged_rk4(x, y, 0.05, substeps, omega, amplitude, weights, s_lambda)
        x, y = integrate(x, y, 0.05, substeps, omega, amplitude, weights, s_lambda)
        np.testing.assert_array_equal(x, expected[0])
        np.testing.assert_array_equal(y, expected[1])
    assert np.isfinite(x).all() and np.isfinite(y).all()


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_small_constant_input_shifts_the_oscillation_but_keeps_its_frequency(s):
    omega, amplitude = TWO_PI, 1.0
    free_x, free_y, dt = _settle_and_record(omega, amplitude, 0.0, 0.1, 0.1, settle=15, periods=10)
    xs, ys, _ = _settle_and_record(omega, amplitude, s * 0.1, 0.1, 0.1, settle=15, periods=10)
    assert abs(free_x.mean()) < 1e-3 and abs(free_y.mean()) < 1e-3
    # the centre moves by about s * lambda / omega in x and y, in the direction of s
    assert np.sign(xs.mean()) == np.sign(ys.mean()) == np.sign(s)
    assert 0.005 < abs(xs.mean()) < 0.05 and 0.005 < abs(ys.mean()) < 0.05
    assert _angular_frequency(xs, dt) == pytest.approx(omega, rel=0.01)
    assert (xs.max() - xs.min()) / 2 == pytest.approx(amplitude, rel=0.02)


@pytest.mark.parametrize("omega, amplitude", [(0.122, 0.31415 / 2), (TWO_PI, 1.0), (0.5, 0.5)])
def test_stopping_threshold_is_the_hopf_bifurcation_of_eq_2(omega, amplitude):
    # the equilibrium loses stability where r*^2 = A^2 / 2: |s*| = (A / 2) sqrt(A^4 / 4 + omega^2) / lambda
    threshold = stopping_threshold(omega, amplitude, lam=0.1)
    closed_form = amplitude / 2 * math.sqrt(amplitude**4 / 4 + omega**2) / 0.1
    assert threshold == pytest.approx(closed_form, rel=1e-9)
    assert stopping_threshold(omega, amplitude, lam=-0.2) == pytest.approx(threshold / 2, rel=1e-9)
    assert not is_stopped(omega, amplitude, 0.999 * threshold * 0.1)
    assert is_stopped(omega, amplitude, 1.001 * threshold * 0.1)


def test_large_input_stops_the_oscillation_at_the_equilibrium_and_smaller_input_does_not():
    omega, amplitude = TWO_PI, 1.0
    threshold = stopping_threshold(omega, amplitude)
    for sign in (1, -1):
        b = sign * 2 * threshold * 0.1
        xs, ys, _ = _settle_and_record(omega, amplitude, b, 0.1, 0.1, settle=20, periods=2)
        assert xs.max() - xs.min() < 1e-6 and ys.max() - ys.min() < 1e-6
        np.testing.assert_allclose([xs[-1], ys[-1]], equilibrium(omega, amplitude, b), atol=1e-9)
        xs, _, _ = _settle_and_record(omega, amplitude, sign * 0.5 * threshold * 0.1, 0.1, 0.1, 20, 2)
        assert (xs.max() - xs.min()) / 2 > 0.3 * amplitude


def test_equilibrium_solves_eq_2_and_the_jacobian_matches_finite_differences():
    omega, amplitude, b = 0.9, 0.7, 0.3
    x, y = equilibrium(omega, amplitude, b)
    dx, dy = hopf_derivative(np.array([x]), np.array([y]), omega, amplitude, np.zeros((1, 1)), b)
    assert abs(dx[0]) < 1e-12 and abs(dy[0]) < 1e-12
    rng = np.random.default_rng(2)
    n, h = 3, 1e-6
    x, y = rng.normal(size=n), rng.normal(size=n)
    omega, amplitude, weights = rng.uniform(1, 3, n), rng.uniform(0.2, 1, n), rng.uniform(-1, 1, (n, n))
    state = np.concatenate([x, y])
    numeric = np.empty((2 * n, 2 * n))
    for k in range(2 * n):
        step = np.zeros(2 * n)
        step[k] = h
        up = np.concatenate(hopf_derivative(*np.split(state + step, 2), omega, amplitude, weights, 0.0))
        down = np.concatenate(hopf_derivative(*np.split(state - step, 2), omega, amplitude, weights, 0.0))
        numeric[:, k] = (up - down) / (2 * h)
    np.testing.assert_allclose(hopf_jacobian(x, y, omega, amplitude, weights), numeric, atol=1e-7)


def test_simulated_amplitude_shrinks_to_zero_at_the_threshold():
    omega, amplitude = 0.122, 0.31415 / 2
    threshold = stopping_threshold(omega, amplitude)
    s_values = threshold * np.array([0.0, 0.5, 0.9, 1.1, 1.5, -1.5, -0.5])
    amplitudes = limit_cycle_amplitude(s_values, omega, amplitude)
    assert amplitudes[0] == pytest.approx(amplitude, rel=0.01)
    assert amplitudes[0] > amplitudes[1] > amplitudes[2] > 0.2 * amplitude
    assert np.all(amplitudes[[3, 4, 5]] < 1e-3 * amplitude)
    assert amplitudes[6] == pytest.approx(amplitudes[1], rel=1e-3)


def test_the_paper_fig_2_input_already_stops_the_paper_fig_1_oscillator():
    # the paper shows s = +-0.1 still oscillating; Eq. 2 with its Fig. 1 parameters stops from 0.0963
    assert stopping_threshold(0.122, 0.31415 / 2) < 0.1


def test_run_oscillator_applies_input_only_in_its_window():
    free = run_oscillator(TWO_PI, 1.0, 0.5, 0.5, s=0.0, t_on=1.0, t_off=2.0, duration=3.0, dt=0.01)
    driven = run_oscillator(TWO_PI, 1.0, 0.5, 0.5, s=5.0, t_on=1.0, t_off=2.0, duration=3.0, dt=0.01)
    assert len(free.t) == 301 and free.t[-1] == pytest.approx(3.0)
    before = free.t <= 1.0
    np.testing.assert_array_equal(free.x[before], driven.x[before])
    assert np.abs(free.x[free.t > 1.05] - driven.x[free.t > 1.05]).max() > 0.01


@pytest.mark.parametrize(
    "omega, amplitude, message",
    [
        (0.0, 1.0, "omega"),
        (-1.0, 1.0, "omega"),
        (math.nan, 1.0, "omega"),
        (1.0, -0.1, "amplitude"),
        (1.0, math.inf, "amplitude"),
        ([1.0, 2.0], 1.0, "omega"),
        (1.0, [[1.0, 1.0, 1.0]], "amplitude"),
    ],
)
def test_bad_oscillator_parameters_are_refused(omega, amplitude, message):
    with pytest.raises(MorphevoError, match=message):
        oscillator_parameters(omega, amplitude, 3)


def test_bad_sweep_and_run_parameters_are_refused():
    with pytest.raises(MorphevoError, match="amplitude"):
        stopping_threshold(1.0, 0.0)
    with pytest.raises(MorphevoError, match="lam"):
        stopping_threshold(1.0, 1.0, lam=0.0)
    with pytest.raises(MorphevoError, match="one equilibrium"):
        stopping_threshold(0.1, 1.0)
    with pytest.raises(MorphevoError, match="t_off"):
        run_oscillator(1.0, 1.0, 0.1, 0.1, t_on=5.0, t_off=1.0)
    with pytest.raises(MorphevoError, match="dt"):
        run_oscillator(1.0, 1.0, 0.1, 0.1, dt=0.0)
    with pytest.raises(MorphevoError, match="x0"):
        run_oscillator(1.0, 1.0, math.nan, 0.1)
