"""The two CPG dynamics: the authors' per-tick map checked by hand, and the option through the system."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import body_from_dict, load_body
from morphevo.body.modules import HINGE_RANGE
from morphevo.brain.cpg import (
    DEFAULT_STEERING_STRENGTH,
    DYNAMICS,
    CpgBrain,
    check_dynamics,
    hinge_neighbourhood,
    random_cpg_brain,
)
from morphevo.brain.hopf import coupling_matrix, rk4_propagator
from morphevo.brain.sensor import sensory_signal
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import Evaluation, evaluate_genome
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.grn import develop_body, random_body_genotype
from morphevo.genome.serialize import genome_to_dict
from morphevo.sim.controller import Sensors
from morphevo.sim.simulate import Simulator

TICK = 0.05
UNKNOWN = r"unknown dynamics 'euler' \(dynamics: continuous, paper-code\)"


def _sensors(fx, fy, n, t=0.0):
    return Sensors(
        t, np.array([fx, fy, 9.81]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(n), np.zeros(3)
    )


# The authors' map written out with plain Python floats (no NumPy): a unit-step Euler update of each
# uncoupled oscillator with omega = A = 0.5 and s * 0.1 into the input hinge, then one classical RK4 step
# over the tick of dz/dt = L z, L holding the internal x-y and the antisymmetric external x-x weights.


def _hand_linear(weights):
    n = len(weights)
    entries = {}
    for i in range(n):
        entries[(i, n + i)] = weights[i][i]  # dx_i += w_ii y_i
        entries[(n + i, i)] = -weights[i][i]  # dy_i -= w_ii x_i
        for j in range(i + 1, n):
            if weights[i][j] != 0.0:
                entries[(i, j)] = weights[i][j]  # dx_i += w_ij x_j
                entries[(j, i)] = -weights[i][j]  # dx_j -= w_ij x_i
    return entries


def _times(entries, z):
    out = [0.0] * len(z)
    for (row, col), value in entries.items():
        out[row] += value * z[col]
    return out


def _hand_tick(z, weights, b):
    n = len(weights)
    stepped = list(z)
    for i in range(n):
        x, y = z[i], z[n + i]
        radial = 0.5**2 - x**2 - y**2
        stepped[i] = x + (-0.5 * y + x * radial + b[i])
        stepped[n + i] = y + (0.5 * x + y * radial - b[i])
    entries = _hand_linear(weights)
    k1 = _times(entries, stepped)
    k2 = _times(entries, [v + TICK / 2 * k for v, k in zip(stepped, k1, strict=True)])
    k3 = _times(entries, [v + TICK / 2 * k for v, k in zip(stepped, k2, strict=True)])
    k4 = _times(entries, [v + TICK * k for v, k in zip(stepped, k3, strict=True)])
    return [
        v + TICK / 6 * (a + 2 * (b2 + c) + d) for v, a, b2, c, d in zip(stepped, k1, k2, k3, k4, strict=True)
    ]


def test_one_tick_of_one_oscillator_matches_the_closed_form():
    # Start x = y = sqrt(2)/2 (radius 1, outside the limit cycle A = 0.5): radial = 0.25 - 1 = -0.75, so
    # the unit step gives x = sqrt(2)/2 (1 - 0.5 - 0.75) + b = -sqrt(2)/8 + b, y = sqrt(2)/2 (1 + 0.5 -
    # 0.75) - b = 3 sqrt(2)/8 - b. The internal weight w makes L a rotation; RK4 over h turns it by
    # c = 1 - t^2/2 + t^4/24, d = t - t^3/6 with t = w h: x' = c x + d y, y' = -d x + c y.
    w, gain = 0.8, 0.05
    brain = CpgBrain(np.array([[w]]), dynamics="paper-code", sensory_gain=gain)
    controller = brain.controller()
    targets = controller.control(_sensors(2.0, 2.0, 1), TICK)
    s = math.pi / 4 * 4.0 * gain  # Eq. 3 with Fx = Fy = 2: atan2 = pi/4, Fx + Fy = 4
    assert controller.sensory_value == pytest.approx(s, rel=1e-15)
    b = 0.1 * s
    x1, y1 = -math.sqrt(2) / 8 + b, 3 * math.sqrt(2) / 8 - b
    t = w * TICK
    c, d = 1 - t**2 / 2 + t**4 / 24, t - t**3 / 6
    x2, y2 = c * x1 + d * y1, -d * x1 + c * y1
    (x,), (y,) = controller.state
    assert (x, y) == pytest.approx((x2, y2), abs=1e-15)
    # By hand: s = 0.157080, b = 0.0157080, (x1, y1) = (-0.1610687, 0.5146221), c = 0.9992001,
    # d = 0.0399893: x2 = -0.1609399 + 0.0205794, y2 = 0.0064410 + 0.5142105.
    assert (x2, y2) == pytest.approx((-0.1403605, 0.5206515), abs=2e-7)
    assert targets[0] == pytest.approx(math.tanh(x2) * HINGE_RANGE, abs=1e-15)


def test_a_three_oscillator_network_follows_the_hand_computed_map_tick_by_tick():
    weights = [[0.3, -0.7, 0.5], [0.9, -0.4, 0.6], [-0.2, 0.8, 0.1]]
    brain = CpgBrain(np.array(weights), dynamics="paper-code", input_hinge=1, sensory_gain=0.05)
    controller = brain.controller()
    z = [math.sqrt(2) / 2] * 6
    readings = [(2.0, 2.0), (-1.0, 3.0), (0.5, -4.0), (3.0, 1.0), (0.0, 2.0), (-2.0, -1.0)]
    for tick, (fx, fy) in enumerate(readings):
        targets = controller.control(_sensors(fx, fy, 3, tick * TICK), TICK)
        s = sensory_signal(fx, fy, 0.05)
        z = _hand_tick(z, weights, [0.0, 0.1 * s, 0.0])
        x, y = controller.state
        np.testing.assert_allclose(np.concatenate((x, y)), z, rtol=0, atol=1e-14)
        np.testing.assert_allclose(targets, [math.tanh(v) * HINGE_RANGE for v in z[:3]], rtol=0, atol=1e-14)
    print("paper-code, 3 oscillators, state after 6 ticks:", [f"{v:.6f}" for v in z])


def test_the_propagator_is_rk4_multiplied_out():
    rng = np.random.default_rng(5)
    matrix = coupling_matrix(rng.uniform(-1, 1, (4, 4)))
    assert np.allclose(matrix, -matrix.T)  # internal and external weights enter antisymmetrically
    z = rng.normal(size=8)
    k1 = matrix @ z
    k2 = matrix @ (z + TICK / 2 * k1)
    k3 = matrix @ (z + TICK / 2 * k2)
    k4 = matrix @ (z + TICK * k3)
    staged = z + TICK / 6 * (k1 + 2 * (k2 + k3) + k4)
    np.testing.assert_allclose(rk4_propagator(matrix, TICK) @ z, staged, rtol=0, atol=1e-15)


def test_paper_code_uses_the_upper_triangle_and_the_diagonal_only():
    body = load_body("spider")
    brain = random_cpg_brain(body, np.random.default_rng(2), dynamics="paper-code", sensory_gain=0.05)
    lower = np.tril(np.ones((8, 8)), -1).astype(bool)
    other = dataclasses.replace(brain, weights=np.where(lower, 0.3, brain.weights))
    first, second = brain.controller(), other.controller()
    for tick in range(20):
        sensors = _sensors(1.0 + tick, 2.0, 8, tick * TICK)
        np.testing.assert_array_equal(first.control(sensors, TICK), second.control(sensors, TICK))
    continuous = [dataclasses.replace(b, dynamics="continuous").controller() for b in (brain, other)]
    out = [c.control(_sensors(1.0, 2.0, 8), TICK) for c in continuous]
    assert not np.array_equal(*out)


def test_each_dynamics_has_its_own_defaults_and_replace_switches_them():
    paper = CpgBrain(np.zeros((3, 3)), dynamics="paper-code")
    np.testing.assert_array_equal(paper.oscillator_omega, [0.5] * 3)
    np.testing.assert_array_equal(paper.oscillator_amplitude, [0.5] * 3)
    assert paper.input_lambda == 0.1  # the authors' lambda: 0.4 * 0.5 * 0.5
    np.testing.assert_array_equal(np.stack(paper.start_state()), np.full((2, 3), math.sqrt(2) / 2))
    continuous = dataclasses.replace(paper, dynamics="continuous")
    assert continuous.omega is None and continuous.dynamics == "continuous"
    np.testing.assert_array_equal(continuous.oscillator_omega, [2 * math.pi] * 3)
    np.testing.assert_array_equal(np.stack(continuous.start_state()), np.full((2, 3), 1 / math.sqrt(2)))
    assert continuous.input_lambda == pytest.approx(DEFAULT_STEERING_STRENGTH * 2 * math.pi, rel=1e-15)
    assert dataclasses.replace(continuous, dynamics="paper-code") == paper
    mine = CpgBrain(np.zeros((3, 3)), omega=1.5, amplitude=[0.5, 1.0, 2.0], steering_strength=0.2)
    switched = dataclasses.replace(mine, dynamics="paper-code", input_hinge=2)
    np.testing.assert_array_equal(switched.oscillator_omega, [1.5] * 3)
    assert switched.input_lambda == pytest.approx(0.2 * 1.5 * 2.0, rel=1e-15)


def test_the_steering_strength_scales_the_input_alone():
    base = CpgBrain(np.zeros((2, 2)), sensory_gain=0.05)
    doubled = dataclasses.replace(base, steering_strength=2 * DEFAULT_STEERING_STRENGTH)
    sensors = _sensors(3.0, 1.0, 2)
    pushed = [b.controller() for b in (base, doubled, dataclasses.replace(base, sensory_gain=0.1))]
    for controller in pushed:
        controller.control(sensors, TICK)
    np.testing.assert_array_equal(pushed[1].state[0], pushed[2].state[0])  # kappa * s: only the product
    assert not np.array_equal(pushed[0].state[0], pushed[1].state[0])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_networks_under_paper_code_stay_inside_the_units_stable_radius(seed):
    # A lone oscillator's unit step grows its radius R only beyond R = 1.45 (R' = R sqrt((1.25 - R^2)^2 +
    # 0.25)); the coupling's RK4 step of an antisymmetric L never grows the state's norm.
    rng = np.random.default_rng(seed)
    body = develop_body(random_body_genotype(rng))
    brain = random_cpg_brain(body, rng, dynamics="paper-code")
    controller, n = brain.controller(), brain.num_hinges
    largest = 0.0
    for tick in range(600):
        targets = controller.control(_sensors(0.0, 0.0, n, tick * TICK), TICK)
        x, y = controller.state
        largest = max(largest, float(np.hypot(x, y).max(initial=0.0)))
        assert np.all(np.abs(targets) < HINGE_RANGE)
    assert largest < 1.45


def test_unknown_dynamics_are_refused_everywhere():
    assert check_dynamics("paper-code") == "paper-code" and DYNAMICS == ("continuous", "paper-code")
    genome = random_genome(np.random.default_rng(0))
    for make in (
        lambda: check_dynamics("euler"),
        lambda: CpgBrain(np.zeros((1, 1)), dynamics="euler"),
        lambda: develop(genome, dynamics="euler"),
        lambda: preset("tiny").replace(dynamics="euler"),
    ):
        with pytest.raises(MorphevoError, match=UNKNOWN):
            make()


def test_develop_gives_the_same_weights_under_either_dynamics():
    genome = random_genome(np.random.default_rng(11))
    body, continuous = develop(genome)
    same_body, paper = develop(genome, dynamics="paper-code")
    assert same_body == body and continuous.dynamics == "continuous" and paper.dynamics == "paper-code"
    np.testing.assert_array_equal(paper.weights, continuous.weights)
    assert dataclasses.replace(continuous, dynamics="paper-code") == paper


def test_the_paper_presets_run_the_authors_dynamics_and_old_settings_read_as_continuous():
    assert preset("paper-pop10").dynamics == preset("paper-pop50").dynamics == "paper-code"
    assert preset("quick").dynamics == preset("tiny").dynamics == "continuous"
    stored = preset("tiny").to_dict()
    assert stored["dynamics"] == "continuous"
    del stored["dynamics"]  # an experiment stored before the field existed
    assert EvolutionSettings.from_dict(stored) == preset("tiny")


def test_an_evaluation_runs_the_experiments_dynamics():
    rng = np.random.default_rng(3)
    genome = next(g for g in (random_genome(rng) for _ in range(20)) if len(develop(g)[0].hinges) >= 2)
    data = genome_to_dict(genome)
    results = {d: Evaluation(evaluate_genome, "paper", 1.0, d)(data) for d in DYNAMICS}
    for dynamics, result in results.items():
        body, brain = develop(genome, dynamics)
        assert result.failure is None
        assert result.fitness == Simulator(body).run(brain, 1.0).summary()["fitness"]
    assert results["continuous"].fitness != results["paper-code"].fitness


def test_paper_code_in_closed_loop_moves_and_records_s():
    body = load_body("spider")
    brain = random_cpg_brain(body, np.random.default_rng(0), sensory_gain=0.05, dynamics="paper-code")
    run = Simulator(body).run(brain, 4.0)
    assert np.all(np.isfinite(run.x)) and np.all(np.isfinite(run.s)) and np.abs(run.s).max() > 0
    assert math.hypot(run.x[-1] - run.x[0], run.y[-1] - run.y[0]) > 0.01
    again = Simulator(body).run(brain, 4.0)
    np.testing.assert_array_equal(run.x, again.x)


def test_a_body_without_hinges_runs_either_dynamics():
    core = body_from_dict({"type": "core"})
    for dynamics in DYNAMICS:
        brain = random_cpg_brain(core, np.random.default_rng(0), dynamics=dynamics, sensory_gain=0.05)
        assert brain.input_lambda == 0.0 and hinge_neighbourhood(core).shape == (0, 0)
        assert brain.controller().control(_sensors(1.0, 1.0, 0), TICK).shape == (0,)
