"""Closed-loop simulation: trajectories, determinism, sensors, servos, failures, CSV files."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from morphevo.body.body import Body, BodyError
from morphevo.body.io import body_from_dict, standard_body, standard_body_names
from morphevo.body.modules import HINGE_RANGE
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.physics import CONTROL_RATE
from morphevo.sim.simulate import Simulator, simulate
from morphevo.sim.sine import SineBrain, random_sine_brain
from morphevo.sim.trajectory import Trajectory
from tests.conftest import ConstantBrain, body_trees, diverging_simulator


def _finite(trajectory: Trajectory) -> bool:
    samples = (trajectory.t, trajectory.x, trajectory.y, trajectory.z, trajectory.heading, trajectory.theta)
    return all(np.all(np.isfinite(a)) for a in samples)


@pytest.mark.parametrize("name", standard_body_names())
def test_every_standard_body_walks_30_seconds_finite_and_on_the_ground(name):
    body = standard_body(name)
    trajectory = simulate(body, random_sine_brain(body, np.random.default_rng(3)), duration=30.0)
    assert len(trajectory.t) == 151
    np.testing.assert_allclose(trajectory.t, np.arange(151) * 0.2)
    assert len(trajectory.tick_t) == 600 and np.all(np.isnan(trajectory.s))
    assert _finite(trajectory)
    # The core (0.15 m cube, centre 0.075 m above the floor at rest) neither sinks nor flies.
    assert trajectory.z[0] == pytest.approx(0.075)
    assert trajectory.z.min() > 0.06 and trajectory.z.max() < 0.2
    assert trajectory.fitness > 0.01  # the gait moves the core
    np.testing.assert_allclose(trajectory.theta, np.degrees(np.arctan2(trajectory.y, trajectory.x)))


@pytest.mark.parametrize("name", standard_body_names())
def test_the_same_seed_gives_the_same_trajectory(name):
    body = standard_body(name)
    first = simulate(body, random_sine_brain(body, np.random.default_rng(11)), duration=4.0)
    second = simulate(body, random_sine_brain(body, np.random.default_rng(11)), duration=4.0)
    other = simulate(body, random_sine_brain(body, np.random.default_rng(12)), duration=4.0)
    assert first == second
    assert not np.array_equal(first.x, other.x)


def test_a_simulator_runs_many_times_from_a_fresh_start():
    body = standard_body("gecko")
    simulator = Simulator(body)
    brain = random_sine_brain(body, np.random.default_rng(5))
    first = simulator.run(brain, duration=2.0)
    simulator.run(random_sine_brain(body, np.random.default_rng(6)), duration=2.0)
    assert simulator.run(brain, duration=2.0) == first


def _one_hinge(rotation: int) -> Body:
    return body_from_dict({"type": "core", "children": {"front": {"type": "hinge", "rotation": rotation}}})


@pytest.mark.parametrize("rotation", [0, 90])
@pytest.mark.parametrize("target", [0.5, -0.8])
def test_a_hinge_reaches_a_constant_target(rotation, target):
    brain = ConstantBrain([target])
    Simulator(_one_hinge(rotation)).run(brain, duration=1.0)
    assert brain.last.sensed[-1].hinge_positions[0] == pytest.approx(target, abs=0.02)


def test_a_target_beyond_the_range_stops_at_the_range():
    brain = ConstantBrain([3.0])
    Simulator(_one_hinge(90)).run(brain, duration=1.0)
    angle = brain.last.sensed[-1].hinge_positions[0]
    assert HINGE_RANGE - 0.03 < angle < HINGE_RANGE + 0.01


def test_sensors_at_rest_read_gravity_and_no_rotation():
    body = standard_body("spider")
    brain = ConstantBrain(np.zeros(len(body.hinges)))
    Simulator(body).run(brain, duration=1.0)
    sensed = brain.last.sensed
    assert [s.t for s in sensed] == pytest.approx(np.arange(20) / CONTROL_RATE)
    last = sensed[-1]
    np.testing.assert_allclose(last.accelerometer, [0.0, 0.0, 9.81], atol=0.02)
    np.testing.assert_allclose(last.gyro, np.zeros(3), atol=1e-3)
    np.testing.assert_allclose(last.orientation, [1.0, 0.0, 0.0, 0.0], atol=1e-3)
    assert last.hinge_positions.shape == (len(body.hinges),)


class _Sensing:
    """A sine brain whose controllers keep every Sensors they are given."""

    def __init__(self, brain) -> None:
        self.brain, self.sensed = brain, []

    @property
    def num_hinges(self) -> int:
        return self.brain.num_hinges

    def controller(self):
        inner, sensed = self.brain.controller(), self.sensed

        class Keeping:
            sensory_value = math.nan

            def control(self, sensors, dt):
                sensed.append(sensors)
                return inner.control(sensors, dt)

        return Keeping()


def test_sensors_give_the_core_position_at_the_tick():
    body = standard_body("spider")
    brain = _Sensing(random_sine_brain(body, np.random.default_rng(1)))
    at_tick = []
    trajectory = Simulator(body).run(brain, 2.0, observe=lambda data: at_tick.append(data.qpos[:3].copy()))
    positions = np.array([s.position for s in brain.sensed])
    assert positions.shape == (40, 3)
    np.testing.assert_array_equal(positions, at_tick[:-1])  # the core's free joint, before the tick
    np.testing.assert_array_equal(
        positions[::4], np.column_stack([trajectory.x, trajectory.y, trajectory.z])[:-1]
    )
    assert np.ptp(positions[:, :2], axis=0).max() > 1e-3  # it moves, and each tick has its own copy


def test_heading_is_the_yaw_of_the_core():
    body = standard_body("snake")
    simulator = Simulator(body)
    yaws = []

    def record(data):
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, data.qpos[3:7])  # the core's free joint
        yaws.append(math.atan2(rotation[3], rotation[0]))

    trajectory = simulator.run(
        random_sine_brain(body, np.random.default_rng(2)), duration=4.0, observe=record
    )
    assert len(yaws) == 4 * 20 + 1  # every tick and the end
    np.testing.assert_allclose(trajectory.heading, yaws[::4], atol=1e-9)
    assert np.ptp(trajectory.heading) > 0.01


def test_the_sensory_value_is_recorded_per_tick_and_per_sample_in_csv(tmp_path):
    body = standard_body("gecko")
    trajectory = simulate(body, ConstantBrain(np.zeros(len(body.hinges)), report_s=True), duration=1.0)
    np.testing.assert_allclose(trajectory.s, trajectory.tick_t)  # this controller reports s = t
    path = tmp_path / "traj.csv"
    trajectory.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,x,y,z,heading,theta,s"
    again = Trajectory.from_csv(path)
    for name in ("t", "x", "y", "z", "heading", "theta"):
        np.testing.assert_array_equal(getattr(again, name), getattr(trajectory, name))
    # The last sample (t = 1.0) carries the s of the last tick (t = 0.95).
    np.testing.assert_allclose(again.s, [0.0, 0.2, 0.4, 0.6, 0.8, 0.95])


def test_fitness_and_summary():
    body = standard_body("spider")
    trajectory = simulate(body, random_sine_brain(body, np.random.default_rng(0)), duration=2.0)
    dx, dy = trajectory.x[-1] - trajectory.x[0], trajectory.y[-1] - trajectory.y[0]
    assert trajectory.fitness == pytest.approx(math.hypot(dx, dy))
    summary = trajectory.summary()
    assert summary["fitness"] == trajectory.fitness and summary["samples"] == 11
    assert (summary["final_x"], summary["final_y"]) == (trajectory.x[-1], trajectory.y[-1])
    assert summary["final_heading"] == trajectory.heading[-1] and math.isnan(summary["mean_s"])


def test_diverging_physics_raises_an_evaluation_error_with_the_reason():
    body = standard_body("gecko")
    simulator = diverging_simulator(body)
    with pytest.raises(EvaluationError, match=r"physics diverged after t = .* s \(MuJoCo warning: bad q"):
        simulator.run(random_sine_brain(body, np.random.default_rng(0)), duration=1.0)


class _FailingController:
    sensory_value = math.nan

    def control(self, sensors, dt):
        if sensors.t >= 0.5:
            raise EvaluationError("oscillator state blew up")
        return np.zeros(1)


class _FailingBrain:
    num_hinges = 1

    def controller(self):
        return _FailingController()


def test_a_failing_controller_or_bad_targets_raise_an_evaluation_error():
    simulator = Simulator(_one_hinge(0))
    with pytest.raises(EvaluationError, match=r"controller failed at t = 0.50 s: oscillator state blew up"):
        simulator.run(_FailingBrain(), duration=1.0)
    with pytest.raises(EvaluationError, match="bad targets"):
        simulator.run(ConstantBrain([math.nan]), duration=1.0)


def test_bad_requests_are_morphevo_errors():
    simulator = Simulator(_one_hinge(0))
    with pytest.raises(MorphevoError, match="the brain drives 2 hinges, the body has 1"):
        simulator.run(ConstantBrain([0.0, 0.0]))
    with pytest.raises(MorphevoError, match=r"duration 0.3 s is not a positive multiple of 0.2 s"):
        simulator.run(ConstantBrain([0.0]), duration=0.3)
    with pytest.raises(MorphevoError, match="unknown physics preset"):
        Simulator(_one_hinge(0), physics="fast")


def test_sine_brains_are_seeded_and_stay_in_range():
    body = standard_body("spider")
    brain = random_sine_brain(body, np.random.default_rng(4))
    assert brain == random_sine_brain(body, np.random.default_rng(4)) and brain.num_hinges == 8
    assert all(0 <= p < 2 * math.pi for p in brain.phases)
    first, second = brain.controller(), brain.controller()
    outputs = [first.control(None, 0.05) for _ in range(40)]
    assert np.all(np.abs(outputs) <= HINGE_RANGE)
    np.testing.assert_array_equal(second.control(None, 0.05), outputs[0])  # fresh state per controller
    with pytest.raises(MorphevoError, match="amplitude"):
        SineBrain((0.0,), amplitude=2.0)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tree=body_trees(max_modules=20), seed=st.integers(0, 2**16))
def test_random_valid_bodies_simulate_and_invalid_ones_are_refused(tree, seed):
    try:
        body = body_from_dict(tree)
    except BodyError:
        return
    trajectory = simulate(body, random_sine_brain(body, np.random.default_rng(seed)), duration=0.4)
    assert len(trajectory.t) == 3 and _finite(trajectory)
    assert trajectory.z.min() > 0.0 and trajectory.z.max() < 0.5


@settings(max_examples=60, deadline=None)
@given(st.lists(st.text(alphabet="0123456789.,-e\nxyztheadingsa", max_size=40), max_size=6))
def test_malformed_csv_files_are_refused_naming_the_file(tmp_path_factory, lines):
    path = tmp_path_factory.mktemp("csv") / "traj.csv"
    path.write_text("\n".join(["t,x,y,z,heading,theta", *lines]))
    try:
        trajectory = Trajectory.from_csv(path)
    except MorphevoError as exc:
        assert str(path) in str(exc)
        return
    assert len(trajectory.t) >= 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty trajectory file"),
        ("t,x,y\n0,0,0\n", "missing column"),
        ("t,x,y,z,heading,theta\n", "no samples"),
        ("t,x,y,z,heading,theta\n0,0,0,0,0\n", "line 2 has 5 fields"),
        ("t,x,y,z,heading,theta\n0,0,0,0,zero,0\n", "line 2 holds a value that is not a number"),
        ("t,x,y,z,heading,theta\n0,0,0,0,0,0\n0,0,0,0,0,0\n", "t must increase"),
    ],
)
def test_bad_csv_files_name_the_file_and_the_problem(text, message, tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text(text)
    with pytest.raises(MorphevoError, match=message):
        Trajectory.from_csv(path)
    with pytest.raises(MorphevoError, match="cannot read trajectory"):
        Trajectory.from_csv(tmp_path / "missing.csv")
