"""The CPG brain: neighbourhood, validation, the controller's tick, boundedness, and closed-loop runs."""

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_array
from scipy.sparse.csgraph import shortest_path

from morphevo.body.io import body_from_dict, load_body
from morphevo.body.modules import HINGE_RANGE
from morphevo.brain.cpg import (
    DEFAULT_AMPLITUDE,
    DEFAULT_STEERING_STRENGTH,
    CpgBrain,
    CpgController,
    hinge_neighbourhood,
    random_cpg_brain,
)
from morphevo.brain.hopf import integrate
from morphevo.brain.sensor import sensory_signal
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.genome.grn import develop_body, random_body_genotype
from morphevo.sim.controller import Brain, Controller, Sensors
from morphevo.sim.simulate import Simulator

bodies = st.integers(0, 2**32 - 1).map(
    lambda seed: develop_body(random_body_genotype(np.random.default_rng(seed)))
)
seeds = st.integers(0, 2**32 - 1)

AT_REST = np.array([0.0, 0.0, 9.81])


def _hinge(**children):
    return {"type": "hinge", "children": children}


def _brick(**children):
    return {"type": "brick", "children": children}


# core/front: hinge a -> brick -> hinge c -> hinge d; core/back: hinge e (depth-first: a, c, d, e)
TEST_BODY = body_from_dict(
    {
        "type": "core",
        "children": {"front": _hinge(front=_brick(front=_hinge(front=_hinge()))), "back": _hinge()},
    }
)


def _sensors(t=0.0, accelerometer=AT_REST, n=0):
    accelerometer = np.asarray(accelerometer, dtype=float)
    return Sensors(t, accelerometer, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(n), np.zeros(3))


def _tree_distances(body):
    """Edge counts between every pair of modules, from scipy's shortest paths on the body tree."""
    edges = [(p.parent, p.index) for p in body.placements if p.parent is not None]
    rows, cols = zip(*edges, strict=True) if edges else ((), ())
    size = body.num_modules
    graph = csr_array((np.ones(len(rows)), (rows, cols)), shape=(size, size))
    return shortest_path(graph, directed=False, unweighted=True)


def test_neighbourhood_counts_hops_through_any_module_siblings_included():
    a_c_d_e = hinge_neighbourhood(TEST_BODY)
    expected = np.array(
        [
            [1, 1, 0, 1],  # a: c two hops (through the brick), d three, e two (a sibling through the core)
            [1, 1, 1, 0],  # c: d one hop, e four
            [0, 1, 1, 0],
            [1, 0, 0, 1],
        ],
        dtype=bool,
    )
    np.testing.assert_array_equal(a_c_d_e, expected)
    assert hinge_neighbourhood(TEST_BODY, hops=3)[0, 2]
    np.testing.assert_array_equal(hinge_neighbourhood(TEST_BODY, hops=0), np.eye(4, dtype=bool))


@settings(max_examples=25, deadline=None)
@given(bodies, st.integers(0, 4))
def test_neighbourhood_matches_tree_shortest_paths(body, hops):
    mask = hinge_neighbourhood(body, hops)
    index = [h.index for h in body.hinges]
    distances = _tree_distances(body)[np.ix_(index, index)]
    np.testing.assert_array_equal(mask, distances <= hops)
    assert mask.dtype == bool and np.all(mask == mask.T) and np.all(np.diag(mask))


@pytest.mark.parametrize("hops", [-1, 1.5, True, "2"])
def test_bad_hops_are_refused(hops):
    with pytest.raises(MorphevoError, match="hops"):
        hinge_neighbourhood(TEST_BODY, hops)


@settings(max_examples=20, deadline=None)
@given(bodies, seeds)
def test_random_brain_has_uniform_weights_on_the_neighbourhood_only(body, seed):
    brain = random_cpg_brain(body, np.random.default_rng(seed), sensory_gain=0.05)
    mask = hinge_neighbourhood(body)
    assert isinstance(brain, Brain) and brain.num_hinges == len(body.hinges)
    assert np.all(brain.weights[~mask] == 0)
    assert np.all(np.abs(brain.weights[mask]) <= 1) and np.all(brain.weights[mask] != 0)
    assert brain.sensory_gain == 0.05 and brain.input_hinge == 0
    assert random_cpg_brain(body, np.random.default_rng(seed), sensory_gain=0.05) == brain


def test_random_brains_from_different_seeds_differ():
    body = load_body("spider")
    first = random_cpg_brain(body, np.random.default_rng(1))
    assert random_cpg_brain(body, np.random.default_rng(2)) != first


@settings(max_examples=20, deadline=None)
@given(bodies, seeds)
def test_coupled_network_with_random_weights_stays_within_its_analytic_bound(body, seed):
    # d(R^2)/dt <= 2 [(max A^2 + mu) R^2 - R^4 / n] with R^2 = sum r_i^2 and mu the largest eigenvalue of
    # the weights' symmetric part, so R^2 never exceeds max(R(0)^2, n (max A^2 + max(mu, 0))).
    brain = random_cpg_brain(body, np.random.default_rng(seed))
    n = brain.num_hinges
    mu = max(float(np.linalg.eigvalsh((brain.weights + brain.weights.T) / 2).max()), 0.0)
    x, y = brain.start_state()
    bound = max(float(np.sum(x**2 + y**2)), n * (DEFAULT_AMPLITUDE**2 + mu))
    controller = brain.controller()
    largest = 0.0
    for tick in range(600):  # 30 s at 20 Hz
        targets = controller.control(_sensors(tick * 0.05, n=n), 0.05)
        x, y = controller.state
        largest = max(largest, float(np.sum(x**2 + y**2)))
        assert np.all(np.abs(targets) < HINGE_RANGE)
    assert largest <= bound * (1 + 1e-6)


@pytest.mark.parametrize("weight", [1.0, -1.0])
def test_extreme_weights_on_a_29_hinge_chain_stay_bounded_and_oscillate(weight):
    chain = {"type": "hinge", "children": {}}
    for _ in range(28):
        chain = _hinge(front=chain)
    body = body_from_dict({"type": "core", "children": {"front": chain}})
    mask = hinge_neighbourhood(body)
    brain = CpgBrain(np.where(mask, weight, 0.0))
    controller = brain.controller()
    targets = np.array([controller.control(_sensors(k * 0.05, n=29), 0.05) for k in range(600)])
    assert np.all(np.isfinite(targets)) and np.all(np.abs(targets) < HINGE_RANGE)
    swing = targets[-100:].max(axis=0) - targets[-100:].min(axis=0)
    assert np.all(swing > 0.1)  # every joint still moves in the last 5 s


def test_each_tick_integrates_eq_2_with_the_input_on_the_chosen_hinge_only_bit_for_bit():
    rng = np.random.default_rng(4)
    weights = np.where(hinge_neighbourhood(TEST_BODY), rng.uniform(-1, 1, (4, 4)), 0.0)
    brain = CpgBrain(weights, input_hinge=2, sensory_gain=0.05)
    controller = brain.controller()
    x, y = brain.start_state()
    omega, amplitude = brain.oscillator_omega, brain.oscillator_amplitude
    assert brain.input_lambda == DEFAULT_STEERING_STRENGTH * omega[2] * amplitude[2]
    readings = [[3.0, 4.0], [3.0, 4.0], [0.0, 0.0], [-2.0, 1.0], [-2.0, 1.0], [5.0, -0.5]]
    for tick, (fx, fy) in enumerate(readings):
        targets = controller.control(_sensors(tick * 0.05, [fx, fy, 9.81], n=4), 0.05)
        s = sensory_signal(fx, fy, 0.05)
        assert controller.sensory_value == s
        s_lambda = np.arange(4) == 2
        x, y = integrate(x, y, 0.05, 2, omega, amplitude, weights, s_lambda * (s * brain.input_lambda))
        np.testing.assert_array_equal(controller.state[0], x)
        np.testing.assert_array_equal(controller.state[1], y)
        np.testing.assert_array_equal(targets, np.tanh(x / amplitude) * HINGE_RANGE)


def test_without_coupling_the_sensory_input_reaches_only_the_input_hinge():
    pushed = CpgBrain(np.zeros((4, 4)), input_hinge=1, sensory_gain=0.05).controller()
    free = CpgBrain(np.zeros((4, 4))).controller()
    for tick in range(20):
        sensors = _sensors(tick * 0.05, [2.0, 5.0, 9.81], n=4)
        pushed.control(sensors, 0.05)
        free.control(sensors, 0.05)
    moved = np.abs(pushed.state[0] - free.state[0]) > 1e-6
    np.testing.assert_array_equal(moved, [False, True, False, False])
    assert free.sensory_value == 0.0 and pushed.sensory_value == sensory_signal(2.0, 5.0, 0.05)


def test_the_paper_channel_is_the_weighted_channel_with_v_the_unit_vector_bit_for_bit():
    weights = np.where(hinge_neighbourhood(TEST_BODY), np.random.default_rng(5).uniform(-1, 1, (4, 4)), 0.0)
    paper = CpgBrain(weights, input_hinge=2, sensory_gain=0.05)
    unit = dataclasses.replace(paper, input_weights=np.array([0.0, 0.0, 1.0, 0.0]))
    np.testing.assert_array_equal(paper.channel, unit.channel)
    readings = np.random.default_rng(6).normal(0, 3, (60, 3))
    a, b = paper.controller(), unit.controller()
    for k, reading in enumerate(readings):
        np.testing.assert_array_equal(
            a.control(_sensors(k * 0.05, reading, 4), 0.05), b.control(_sensors(k * 0.05, reading, 4), 0.05)
        )


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4), st.floats(-8, 8), st.floats(-8, 8))
def test_each_oscillator_receives_its_weight_of_the_input_bit_for_bit(v, fx, fy):
    weights = np.where(hinge_neighbourhood(TEST_BODY), np.random.default_rng(8).uniform(-1, 1, (4, 4)), 0.0)
    brain = CpgBrain(
        weights, sensory_gain=0.2, input_weights=np.array(v), omega=np.array([5.0, 6.0, 7.0, 8.0])
    )
    controller = brain.controller()
    x, y = brain.start_state()
    for tick in range(3):
        controller.control(_sensors(tick * 0.05, [fx, fy, 9.81], n=4), 0.05)
        s = sensory_signal(fx, fy, 0.2)
        s_lambda = np.array(v) * brain.oscillator_lambda * s
        x, y = integrate(x, y, 0.05, 2, brain.oscillator_omega, brain.oscillator_amplitude, weights, s_lambda)
        np.testing.assert_array_equal(controller.state[0], x)
        np.testing.assert_array_equal(controller.state[1], y)


@settings(max_examples=40, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(0.01, 100))
def test_the_saturation_bounds_what_enters_by_its_limit_and_keeps_small_signals(fx, limit):
    brain = CpgBrain(np.zeros((4, 4)), sensory_gain=1.0, sensory_limit=limit)
    controller = brain.controller()
    controller.control(_sensors(0.0, [fx, 2.0, 9.81], n=4), 0.05)
    s = sensory_signal(fx, 2.0, 1.0)
    assert controller.sensory_value == limit * math.tanh(s / limit)
    assert abs(controller.sensory_value) <= limit
    if abs(s) < 1e-3 * limit:
        assert controller.sensory_value == pytest.approx(s, rel=1e-6)


def test_a_controller_reports_nan_before_its_first_tick_and_is_a_controller():
    controller = random_cpg_brain(TEST_BODY, np.random.default_rng(0)).controller()
    assert isinstance(controller, Controller) and isinstance(controller, CpgController)
    assert math.isnan(controller.sensory_value)


def test_two_controllers_of_one_brain_share_no_state():
    brain = random_cpg_brain(load_body("spider"), np.random.default_rng(3), sensory_gain=0.05)
    readings = np.random.default_rng(9).normal(0, 3, (100, 3))
    first, second = brain.controller(), brain.controller()
    out_first = [first.control(_sensors(k * 0.05, r, n=8), 0.05) for k, r in enumerate(readings)]
    third = brain.controller()  # made after the first has run
    out_third = [third.control(_sensors(k * 0.05, r, n=8), 0.05) for k, r in enumerate(readings)]
    out_second = [second.control(_sensors(k * 0.05, r, n=8), 0.05) for k, r in enumerate(readings)]
    np.testing.assert_array_equal(out_first, out_second)
    np.testing.assert_array_equal(out_first, out_third)


def test_the_brain_is_frozen_data():
    brain = random_cpg_brain(TEST_BODY, np.random.default_rng(0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        brain.sensory_gain = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        brain.weights[0, 0] = 5.0
    changed = dataclasses.replace(brain, sensory_gain=-0.05, input_hinge=3)
    assert (changed.sensory_gain, changed.input_hinge) == (-0.05, 3) and changed != brain
    np.testing.assert_array_equal(changed.weights, brain.weights)


def test_a_state_that_blows_up_mid_run_raises_evaluation_error():
    brain = CpgBrain(np.zeros((2, 2)), sensory_gain=1e4)
    controller = brain.controller()
    for tick in range(10):
        controller.control(_sensors(tick * 0.05, n=2), 0.05)  # at rest: s = 0
    # The state overflows on the way: NumPy's warning of it is off, as the simulator has it.
    with np.errstate(all="ignore"), pytest.raises(EvaluationError, match=r"blew up at t = 0\.500 s"):
        controller.control(_sensors(0.5, [5.0, 5.0, 9.81], n=2), 0.05)


def test_a_non_finite_imu_reading_raises_evaluation_error():
    controller = CpgBrain(np.zeros((2, 2))).controller()
    with pytest.raises(EvaluationError, match="not finite"):
        controller.control(_sensors(accelerometer=[math.nan, 0.0, 9.81], n=2), 0.05)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"weights": np.zeros((2, 3))}, "square"),
        ({"weights": np.zeros(4)}, "square"),
        ({"weights": np.full((4, 4), math.nan)}, "finite"),
        ({"omega": 0.0}, "omega"),
        ({"omega": -2.0}, "omega"),
        ({"omega": np.array([1.0, 2.0, math.nan, 1.0])}, "oscillator 2"),
        ({"amplitude": -1.0}, "amplitude"),
        ({"amplitude": 0.0}, "amplitude"),
        ({"amplitude": np.ones(3)}, "amplitude"),
        ({"input_hinge": 4}, "input_hinge 4 does not exist"),
        ({"input_hinge": -1}, "does not exist"),
        ({"input_hinge": True}, "input_hinge"),
        ({"input_hinge": 1.0}, "input_hinge"),
        ({"sensory_gain": math.nan}, "sensory_gain"),
        ({"steering_strength": math.inf}, "steering_strength"),
        ({"dynamics": "euler"}, r"unknown dynamics 'euler' \(dynamics: continuous, paper-code\)"),
        ({"initial_state": np.zeros((4, 2))}, "initial_state"),
        ({"initial_state": np.full((2, 4), math.nan)}, "initial_state"),
        ({"max_step": 0.0}, "max_step"),
        ({"input_weights": np.ones(3)}, r"input_weights must be 4 finite numbers within \+-100"),
        ({"input_weights": np.array([0.0, math.nan, 0.0, 0.0])}, "input_weights"),
        ({"input_weights": np.array([0.0, 101.0, 0.0, 0.0])}, r"largest \|v\| 101"),
        ({"sensory_limit": 0.0}, "sensory_limit 0 is below the limit of 1e-06"),
        ({"sensory_limit": -1.0}, "sensory_limit -1 is below the limit"),
        ({"sensory_limit": math.inf}, "sensory_limit must be finite"),
        ({"sensory_limit": 1e7}, "sensory_limit 1e[+]07 is above the limit of 1e[+]06"),
        ({"carrier": "gps"}, r"unknown carrier 'gps' \(carriers: imu, imu-magnitude, command\)"),
    ],
)
def test_bad_brains_are_refused(changes, message):
    brain = CpgBrain(np.zeros((4, 4)))
    with pytest.raises(MorphevoError, match=message):
        dataclasses.replace(brain, **changes)


def test_per_oscillator_parameters_and_initial_state_are_used():
    state = np.array([[0.2, -0.3], [0.1, 0.4]])
    brain = CpgBrain(np.zeros((2, 2)), omega=[1.0, 3.0], amplitude=np.array([0.5, 2.0]), initial_state=state)
    np.testing.assert_array_equal(brain.omega, [1.0, 3.0])
    np.testing.assert_array_equal(np.stack(brain.start_state()), state)
    controller = brain.controller()
    controller.control(_sensors(n=2), 0.05)
    expected = integrate(*state, 0.05, 2, np.array([1.0, 3.0]), np.array([0.5, 2.0]), np.zeros((2, 2)), 0.0)
    np.testing.assert_allclose(np.stack(controller.state), np.stack(expected), rtol=0, atol=1e-15)


def test_a_body_without_hinges_gets_an_empty_brain_that_still_reports_s():
    brain = random_cpg_brain(body_from_dict({"type": "core"}), np.random.default_rng(0), sensory_gain=0.05)
    controller = brain.controller()
    assert brain.num_hinges == 0
    assert controller.control(_sensors(accelerometer=[1.0, 1.0, 9.8]), 0.05).shape == (0,)
    assert controller.sensory_value == sensory_signal(1.0, 1.0, 0.05)


# Closed loop in MuJoCo on a standard body.


@pytest.fixture(scope="module")
def spider():
    body = load_body("spider")
    return Simulator(body), random_cpg_brain(body, np.random.default_rng(0))


def test_gains_change_the_trajectory_and_s_stays_finite(spider):
    simulator, brain = spider
    runs = {g: simulator.run(dataclasses.replace(brain, sensory_gain=g), 10.0) for g in (-0.05, 0.0, 0.05)}
    for g, run in runs.items():
        assert np.all(np.isfinite(run.s)) and np.all(np.isfinite(run.x))
        final = f"final x, y {run.x[-1]:.3f}, {run.y[-1]:.3f}"
        print(f"gain {g:+.2f}: s in [{run.s.min():.3f}, {run.s.max():.3f}], {final}")
    assert np.all(runs[0.0].s == 0)
    assert runs[-0.05].s[0] == -runs[0.05].s[0]  # the same IMU reading at t = 0, opposite gains
    assert np.abs(runs[0.05].s).max() > 0.1 and np.abs(runs[-0.05].s).max() > 0.1
    for a, b in [(-0.05, 0.0), (0.0, 0.05), (-0.05, 0.05)]:
        assert math.hypot(runs[a].x[-1] - runs[b].x[-1], runs[a].y[-1] - runs[b].y[-1]) > 1e-3


def test_a_brain_simulated_twice_gives_identical_trajectories(spider):
    simulator, brain = spider
    brain = dataclasses.replace(brain, sensory_gain=0.05, input_hinge=3)
    first, second = simulator.run(brain, 4.0), simulator.run(brain, 4.0)
    for name in ("x", "y", "z", "heading", "s"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))


def test_a_blow_up_in_closed_loop_is_an_evaluation_error(spider):
    simulator, brain = spider
    with pytest.raises(EvaluationError, match="blew up") as failure:
        simulator.run(dataclasses.replace(brain, sensory_gain=1e3), 5.0)
    assert float(re.search(r"blew up at t = ([0-9.]+) s", str(failure.value)).group(1)) > 0
