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

``HopfNetwork`` steps n oscillators in place (what a controller runs every tick): RK4 with the bits of
``integrate``, and the authors' map on the state z = (x_1..x_n, y_1..y_n) as one (2n,) vector: a
unit-step Euler update of the uncoupled Eq. 2, then one RK4 step of the linear coupling dz/dt = L z
(``coupling_matrix``), which for a linear system is the fixed matrix ``rk4_propagator``.
"""

from __future__ import annotations

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.limits import MAX_OSCILLATOR_PARAMETER, MIN_OSCILLATOR_PARAMETER, check_number


def oscillator_parameters(
    omega: np.ndarray | float, amplitude: np.ndarray | float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Validate omega_i and A_i (floats or (n,) arrays) in [``MIN_OSCILLATOR_PARAMETER``,
    ``MAX_OSCILLATOR_PARAMETER``] (docs/limits.md) and return them as read-only (n,) arrays."""
    out = []
    for name, value in (("omega", omega), ("amplitude", amplitude)):
        try:
            array = np.array(np.broadcast_to(np.asarray(value, dtype=float), (n,)))
        except (TypeError, ValueError, OverflowError):
            shape = np.shape(value)
            raise MorphevoError(f"{name} must be a number or {n} numbers, not shape {shape}") from None
        for i, number in enumerate(array.tolist()):
            where = f"{name} of oscillator {i}" if n > 1 else name
            check_number(where, number, MIN_OSCILLATOR_PARAMETER, MAX_OSCILLATOR_PARAMETER)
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


_multiply, _subtract, _add, _copyto, _dot = np.multiply, np.subtract, np.add, np.copyto, np.dot


def _derivative(
    z: np.ndarray,
    swapped: np.ndarray,
    x: np.ndarray,
    out: np.ndarray,
    out_x: np.ndarray,
    square: np.ndarray,
    square_x: np.ndarray,
    square_y: np.ndarray,
    radial: np.ndarray,
    radial_x: np.ndarray,
    radial_y: np.ndarray,
    a2: np.ndarray,
    rotation: np.ndarray,
    product: np.ndarray,
    inputs: np.ndarray,
    weights: np.ndarray | None,
    coupling: np.ndarray,
) -> None:
    """``out`` = (dx/dt, dy/dt) of Eq. 2 at ``z`` = (x, y), with the operations of ``hopf_derivative``:
    radial = (A^2 - x^2) - y^2, dx = ((-omega y + x radial) + s lambda) + x @ W, dy = (omega x +
    y radial) + (-s lambda). ``swapped`` = (y, x); the other arrays are views and scratch of
    ``HopfNetwork`` (the arguments are all positional locals: a tick calls this 8 times)."""
    _multiply(z, z, square)
    _subtract(a2, square_x, radial_x)
    _subtract(radial_x, square_y, radial_x)
    _copyto(radial_y, radial_x)
    _multiply(swapped, rotation, out)
    _multiply(z, radial, product)
    _add(out, product, out)
    _add(out, inputs, out)
    if weights is not None:
        _dot(x, weights, coupling)
        _add(out_x, coupling, out_x)


class HopfNetwork:
    """n oscillators of Eq. 2 stepped in place, every buffer and view made once: what a controller runs at
    every tick, about a hundred NumPy calls on small contiguous arrays (classical RK4, two substeps).

    ``state`` is the (2, n) state, rows x and y (write it with ``load``); ``inputs`` the (2, n) input,
    rows +s lambda and -s lambda per oscillator (write it in place). ``rk4`` is classical RK4 on
    ``hopf_derivative`` made of the same floating-point operations in the same order, so it gives the
    same bits; ``unit_step`` and ``apply`` are the authors' two updates (docs/cpg.md).

    A state that enters the derivative is kept as rows (y, x, y), so that both (x, y) and (y, x) are
    contiguous (``sync`` copies y into row 0 after (x, y) changed).
    """

    def __init__(self, omega: np.ndarray, amplitude: np.ndarray, weights: np.ndarray | None) -> None:
        n = len(omega)
        self._coupled = weights is not None
        self._main, self._stage = np.zeros((3, n)), np.zeros((3, n))
        self.state = self._main[1:]
        self.inputs = np.zeros((2, n))
        self._k = np.zeros((4, 2, n))
        self._sum, self._product, self._two = np.zeros((2, n)), np.zeros((2, n)), np.full((2, n), 2.0)
        self._linear = np.zeros(2 * n)
        self._flat = self.state.reshape(-1)  # the state as (x_1..x_n, y_1..y_n), a view
        square, radial = np.zeros((2, n)), np.zeros((2, n))
        scratch = (square, *square, radial, *radial, amplitude * amplitude, np.stack((-omega, omega)))
        scratch += (self._product, self.inputs, weights, np.zeros(n))
        self._arguments = [
            (rows[1:], rows[:2], rows[1], self._k[i], self._k[i][0], *scratch)
            for i, rows in enumerate((self._main, self._stage, self._stage, self._stage))
        ]
        self._steps: dict[float, tuple[np.ndarray, ...]] = {}

    def load(self, state: np.ndarray) -> None:
        """Set the (2, n) state (rows x, y)."""
        self.state[:] = state
        self._main[0] = self._main[2]

    def rk4(self, duration: float, substeps: int) -> None:
        """Advance the state by ``duration`` in ``substeps`` equal RK4 steps, the input held: per step
        k1..k4 at z, z + h/2 k1, z + h/2 k2, z + h k3; z + h/6 (((k1 + 2 k2) + 2 k3) + k4)."""
        h = duration / substeps
        steps = self._steps.get(h)
        if steps is None:
            steps = self._steps[h] = tuple(np.full(self.state.shape, v) for v in (0.5 * h, h, h / 6.0))
        half, full, sixth = steps
        (k1, k2, k3, k4), total, product, two = self._k, self._sum, self._product, self._two
        state, stage, main_y, main_first = self.state, self._stage[1:], self._main[2], self._main[0]
        stage_y, stage_first = self._stage[2], self._stage[0]
        at_z, at_k1, at_k2, at_k3 = self._arguments
        stages = ((k1, half, at_k1), (k2, half, at_k2), (k3, full, at_k3))
        for _ in range(substeps):
            _derivative(*at_z)
            for k, step, arguments in stages:  # the stage z + step k, then the next k there
                _multiply(k, step, product)
                _add(state, product, stage)
                _copyto(stage_first, stage_y)
                _derivative(*arguments)
            _multiply(k2, two, total)
            _add(k1, total, total)
            _multiply(k3, two, product)
            _add(total, product, total)
            _add(total, k4, total)
            _multiply(total, sixth, total)
            _add(state, total, state)
            _copyto(main_first, main_y)

    def unit_step(self) -> None:
        """The authors' oscillator update: z <- z + f(z), f the uncoupled Eq. 2 (no dt), for a network
        made without weights (the authors couple the oscillators in a separate linear step)."""
        if self._coupled:
            raise MorphevoError("the unit step is of uncoupled oscillators: make the network without weights")
        _derivative(*self._arguments[0])
        _add(self.state, self._k[0], self.state)
        _copyto(self._main[0], self._main[2])

    def apply(self, matrix: np.ndarray) -> None:
        """z <- matrix @ z on the state as one (2n,) vector (x_1..x_n, y_1..y_n)."""
        _dot(matrix, self._flat, self._linear)
        _copyto(self._flat, self._linear)
        _copyto(self._main[0], self._main[2])


def _network(
    x: np.ndarray,
    y: np.ndarray,
    omega: np.ndarray | float,
    amplitude: np.ndarray | float,
    weights: np.ndarray | None,
    s_lambda: np.ndarray | float,
) -> HopfNetwork:
    """A network loaded with (x, y) and the input s * lambda (numbers or (n,) arrays broadcast)."""
    z = np.stack(np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float)))
    n = z.shape[1]
    omega, amplitude, s_lambda = (
        np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (omega, amplitude, s_lambda)
    )
    network = HopfNetwork(omega, amplitude, weights)
    network.load(z)
    network.inputs[0] = s_lambda
    np.negative(s_lambda, out=network.inputs[1])
    return network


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

    s is held constant over the whole ``duration`` (one control tick). Returns new (x, y).
    """
    network = _network(x, y, omega, amplitude, weights, s_lambda)
    network.rk4(duration, substeps)
    return network.state[0].copy(), network.state[1].copy()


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
