"""Coupled Hopf oscillators with sensory input (paper Eq. 1, 2) and the fixed-step RK4 that integrates them.

For n oscillators with state (x_i, y_i), intrinsic frequency omega_i and amplitude A_i (Eq. 2; Eq. 1 is
the case s = 0)::

    dx_i/dt = -omega_i y_i + x_i (A_i^2 - x_i^2 - y_i^2) + sum_j w_ji x_j + s_i lambda
    dy_i/dt =  omega_i x_i + y_i (A_i^2 - x_i^2 - y_i^2) - s_i lambda

``weights[j, i]`` is w_ji, the weight from oscillator j into oscillator i; entries outside the
neighbourhood are zero. The diagonal w_ii (the CPPN queried with one coordinate twice) enters the sum
as ``w_ii x_i``, a linear self-excitation of x_i. ``s_lambda`` is s * lambda per oscillator (zero for
those without input). All arrays have shape (n,) (scalars broadcast), ``weights`` (n, n), or ``None``
for n independent, uncoupled oscillators.
"""

from __future__ import annotations

import numpy as np

from morphevo.errors import MorphevoError


def oscillator_parameters(
    omega: np.ndarray | float, amplitude: np.ndarray | float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Validate omega_i > 0 and A_i >= 0 (floats or (n,) arrays) and return them as read-only (n,) arrays."""
    out = []
    for name, value, low_ok in (("omega", omega, False), ("amplitude", amplitude, True)):
        try:
            array = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
        except (TypeError, ValueError):
            shape = np.shape(value)
            raise MorphevoError(f"{name} must be a number or {n} numbers, not shape {shape}") from None
        bad = ~np.isfinite(array) | (array < 0 if low_ok else array <= 0)
        if bad.any():
            i = int(np.argmax(bad))
            rule = ">= 0" if low_ok else "> 0"
            raise MorphevoError(f"{name} must be finite and {rule}; oscillator {i} has {float(array[i])}")
        array.setflags(write=False)
        out.append(array)
    return out[0], out[1]


def hopf_derivative(
    x: np.ndarray,
    y: np.ndarray,
    omega: np.ndarray | float,
    amplitude: np.ndarray | float,
    weights: np.ndarray | None,
    s_lambda: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray]:
    """The right-hand side (dx/dt, dy/dt) of Eq. 2, each (n,)."""
    radial = amplitude * amplitude - x * x - y * y
    dx = -omega * y + x * radial + s_lambda
    if weights is not None:
        dx += x @ weights
    dy = omega * x + y * radial - s_lambda
    return dx, dy


def hopf_jacobian(
    x: np.ndarray,
    y: np.ndarray,
    omega: np.ndarray | float,
    amplitude: np.ndarray | float,
    weights: np.ndarray,
) -> np.ndarray:
    """The (2n, 2n) Jacobian of Eq. 2 with respect to the state (x_1..x_n, y_1..y_n); s does not enter."""
    n = len(x)
    radial = amplitude * amplitude - x * x - y * y
    omega = np.broadcast_to(omega, (n,))
    jacobian = np.zeros((2 * n, 2 * n))
    jacobian[:n, :n] = weights.T + np.diag(radial - 2 * x * x)
    jacobian[:n, n:] = np.diag(-omega - 2 * x * y)
    jacobian[n:, :n] = np.diag(omega - 2 * x * y)
    jacobian[n:, n:] = np.diag(radial - 2 * y * y)
    return jacobian


def integrate(
    x: np.ndarray,
    y: np.ndarray,
    duration: float,
    substeps: int,
    omega: np.ndarray | float,
    amplitude: np.ndarray | float,
    weights: np.ndarray | None,
    s_lambda: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray]:
    """Advance Eq. 2 by ``duration`` in ``substeps`` equal classical fourth-order Runge-Kutta steps.

    s is held constant over the whole ``duration`` (one control tick).
    """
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
