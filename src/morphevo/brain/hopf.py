"""Coupled Hopf oscillators with sensory input (paper Eq. 1, 2): the fixed-step RK4 that integrates them
(``continuous`` dynamics) and the authors' per-tick map (``paper-code`` dynamics, docs/cpg.md).

For n oscillators with state (x_i, y_i), intrinsic frequency omega_i and amplitude A_i (Eq. 2; Eq. 1 is
the case s = 0)::

    dx_i/dt = -omega_i y_i + x_i (A_i^2 - x_i^2 - y_i^2) + sum_j w_ji x_j + s_i lambda
    dy_i/dt =  omega_i x_i + y_i (A_i^2 - x_i^2 - y_i^2) - s_i lambda

``weights[j, i]`` is w_ji, the weight from oscillator j into oscillator i; entries outside the
neighbourhood are zero. The diagonal w_ii (the CPPN queried with one coordinate twice) enters the sum
as ``w_ii x_i``, a linear self-excitation of x_i. ``s_lambda`` is s * lambda per oscillator (zero for
those without input). All arrays have shape (n,) (scalars broadcast), ``weights`` (n, n), or ``None``
for n independent, uncoupled oscillators.

The authors' map works on the state z = (x_1..x_n, y_1..y_n) as one (2n,) vector: a unit-step Euler
update of the uncoupled Eq. 2 (``hopf_unit_step``), then one RK4 step of the linear coupling
dz/dt = L z (``coupling_matrix``), which for a linear system is the fixed matrix ``rk4_propagator``.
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


def hopf_unit_step(z: np.ndarray, omega: np.ndarray, amplitude: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The authors' oscillator update: z + f(z), f the uncoupled Eq. 2 (step 1, no dt), as a new (2n,).

    ``z`` = (x, y) stacked, (2n,); ``omega``, ``amplitude``, ``b`` = s lambda (the input), each (n,).
    """
    n = len(omega)
    x, y = z[:n], z[n:]
    radial = amplitude * amplitude - x * x - y * y
    return np.concatenate((x + (-omega * y + x * radial + b), y + (omega * x + y * radial - b)))


def coupling_matrix(weights: np.ndarray) -> np.ndarray:
    """The authors' linear coupling L, (2n, 2n) on z = (x, y), from the CPPN's weights (n, n).

    The diagonal w_ii is oscillator i's internal weight between x_i and y_i: dx_i += w_ii y_i,
    dy_i -= w_ii x_i. A pair a < b has one external weight w = ``weights[a, b]`` (the CPPN queried with
    hinge a's cell first), entering antisymmetrically: dx_a += w x_b, dx_b -= w x_a. ``weights[b, a]``
    is not used.
    """
    n = len(weights)
    upper = np.triu(weights, 1)
    matrix = np.zeros((2 * n, 2 * n))
    matrix[:n, :n] = upper - upper.T
    index = np.arange(n)
    internal = np.diagonal(weights)
    matrix[index, n + index] = internal
    matrix[n + index, index] = -internal
    return matrix


def rk4_propagator(matrix: np.ndarray, h: float) -> np.ndarray:
    """One classical RK4 step of dz/dt = L z over ``h`` as a matrix P (z -> P z):
    P = I + hL + (hL)^2/2 + (hL)^3/6 + (hL)^4/24, the stages k1..k4 of RK4 multiplied out."""
    step = h * matrix
    identity = np.eye(len(matrix))
    inner = identity + step / 4
    for order in (3, 2, 1):
        inner = identity + step @ inner / order
    return inner
