"""The feedback law of goto (goto/control.py) on synthetic sensor sequences, and in real MuJoCo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.brain.sensor import sensory_signal
from morphevo.errors import MorphevoError
from morphevo.goto.control import (
    DEFAULT_LAW,
    FeedbackBrain,
    FeedbackLaw,
    bearing_error,
    choose_command,
    time_to_align,
    wrap_angle,
)
from morphevo.physics import CONTROL_RATE
from morphevo.sim.controller import Sensors
from morphevo.sim.simulate import Simulator

DT = 1.0 / CONTROL_RATE
#: A tilted core's IMU reading: a fixed s per unit gain of Eq. 3 (atan2(1, 2) * 3 = 1.39).
FX, FY = 2.0, 1.0
UNIT_S = sensory_signal(FX, FY, 1.0)


def _brain(target=(0.0, 1.0), left_gain=0.05, law=DEFAULT_LAW) -> FeedbackBrain:
    body = standard_body("spider")
    return FeedbackBrain(random_cpg_brain(body, np.random.default_rng(3)), target, left_gain, law)


def _sensors(t: float, x: float, y: float, n: int = 8) -> Sensors:
    return Sensors(
        t=t,
        accelerometer=np.array([FX, FY, 9.81]),
        gyro=np.zeros(3),
        orientation=np.array([1.0, 0.0, 0.0, 0.0]),
        hinge_positions=np.zeros(n),
        position=np.array([x, y, 0.1]),
    )


def _walk_straight(brain: FeedbackBrain, seconds: float, heading: float = 0.0, speed: float = 0.05):
    """Feed the controller a core walking a straight line; the gain and s chosen at each tick."""
    controller = brain.controller()
    gains, s = [], []
    for tick in range(round(seconds * CONTROL_RATE)):
        t = tick * DT
        controller.control(_sensors(t, speed * t * math.cos(heading), speed * t * math.sin(heading)), DT)
        gains.append(controller.gain)
        s.append(controller.sensory_value)
    return np.array(gains), np.array(s)


def test_bearing_error_is_positive_for_a_target_on_the_left():
    assert bearing_error(np.zeros(2), np.array([1.0, 0.0]), np.array([1.0, 5.0])) == pytest.approx(
        math.pi / 2
    )
    assert bearing_error(np.zeros(2), np.array([1.0, 0.0]), np.array([1.0, -5.0])) == pytest.approx(
        -math.pi / 2
    )
    assert bearing_error(np.zeros(2), np.array([1.0, 0.0]), np.array([9.0, 0.0])) == pytest.approx(0.0)


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_wrap_angle_lands_in_minus_pi_to_pi(angle):
    wrapped = wrap_angle(angle)
    assert -math.pi <= wrapped < math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)


def test_time_to_align_goes_the_short_way_or_round():
    assert time_to_align(90.0, 10.0) == pytest.approx(9.0)
    assert time_to_align(-90.0, -10.0) == pytest.approx(9.0)
    assert time_to_align(-90.0, 10.0) == pytest.approx(27.0)  # turning left, target on the right
    assert time_to_align(90.0, 0.1) == math.inf


def test_choose_command_with_the_promised_rates_and_with_a_learned_drift():
    law = FeedbackLaw()
    promised = np.array([-5.0, 0.0, 5.0])
    assert choose_command(90.0, promised, law) == 1
    assert choose_command(-90.0, promised, law) == -1
    assert choose_command(4.0, promised, law) == 0  # nearly on target: the straightest command
    drifting = np.array([5.0, 15.0, 25.0])  # every command turns left
    assert choose_command(-90.0, drifting, law) == 1  # the long way, at the fastest rate
    assert choose_command(10.0, drifting, law) == -1  # on target: the least turning


@given(st.floats(-179.0, 179.0), st.floats(0.5, 100.0))
def test_with_symmetric_rates_a_command_turns_toward_the_target(error, authority):
    law = FeedbackLaw()
    command = choose_command(error, np.array([-authority, 0.0, authority]), law)
    if abs(error) > law.aligned:
        assert command == (1 if error > 0 else -1)


@pytest.mark.parametrize(("target", "expected"), [((0.0, 5.0), 1), ((0.0, -5.0), -1), ((9.0, 0.1), 0)])
def test_the_controller_sets_the_gain_of_eq3_toward_the_target(target, expected):
    """Walking along +x: a target on the left gives the left gain, on the right its opposite, ahead 0;
    s is Eq. 3's with that gain."""
    left_gain = 0.05
    brain = _brain(target, left_gain, FeedbackLaw(magnitude=2.0))
    gains, s = _walk_straight(brain, seconds=4.0)
    settled = round(DEFAULT_LAW.dwell * CONTROL_RATE)
    assert gains[settled:] == pytest.approx(expected * 2.0 * left_gain)
    assert s[settled:] == pytest.approx(expected * 2.0 * left_gain * UNIT_S)
    assert gains[0] == 0.0  # no course yet: open loop


def test_the_sign_of_the_left_gain_is_the_agents():
    """A calibrated agent whose left gain is negative gets a negative gain for a target on the left."""
    gains, _ = _walk_straight(_brain((0.0, 5.0), -0.2), seconds=4.0)
    assert gains[-1] == pytest.approx(-0.2)


def test_a_core_that_does_not_move_keeps_the_last_choice():
    controller = _brain((0.0, 5.0)).controller()
    for tick in range(100):
        controller.control(_sensors(tick * DT, 0.0, 0.0), DT)
    assert controller.gain == 0.0


def _unicycle(target, drift: float, authority: float, law=DEFAULT_LAW, speed: float = 0.05, seconds=60.0):
    """A synthetic robot walking at ``speed`` whose course turns at ``drift`` + ``authority`` x the command
    (deg/s, left positive), with a gait wobble; its closest approach to ``target`` and its controller."""
    controller = _brain(target, left_gain=0.05, law=law).controller()
    x = y = heading = 0.0
    closest = math.hypot(*target)
    for tick in range(round(seconds * CONTROL_RATE)):
        t = tick * DT
        wobble = 0.01 * math.sin(2 * math.pi * t)
        controller.control(_sensors(t, x - wobble * math.sin(heading), y + wobble * math.cos(heading)), DT)
        command = controller.gain / 0.05
        heading += math.radians(drift + authority * command) * DT
        x, y = x + speed * math.cos(heading) * DT, y + speed * math.sin(heading) * DT
        closest = min(closest, math.hypot(target[0] - x, target[1] - y))
    return closest, controller


TARGETS = [(1.5 * math.cos(k * math.pi / 4), 1.5 * math.sin(k * math.pi / 4)) for k in range(8)]


def _reached(drift: float, authority: float, law=DEFAULT_LAW) -> int:
    return sum(_unicycle(target, drift, authority, law)[0] <= 0.25 * 1.5 for target in TARGETS)


def test_a_robot_that_turns_with_the_gain_reaches_targets_in_every_direction():
    """The law closes the loop: a robot whose course follows the command (20 deg/s) gets within 0.25 D
    of a target at D = 1.5 m in all 8 directions within 60 s; open loop it walks along +x."""
    assert _reached(0.0, 20.0) == 8
    assert _reached(0.0, 0.0) == 1


def test_the_law_learns_a_drift_the_calibration_did_not_promise():
    """A gait that drifts left as fast as the gain can turn it (every command turns left or not at all):
    learning each command's rate reaches more targets than trusting the promise (tau = 600 s)."""
    _, controller = _unicycle(TARGETS[4], drift=10.0, authority=10.0)
    assert controller.rates[2] == pytest.approx(20.0, abs=4.0)  # the left command, as learned
    learning, trusting = _reached(10.0, 10.0), _reached(10.0, 10.0, FeedbackLaw(tau=600.0))
    assert learning >= 6 and learning > trusting


def test_bad_laws_and_targets_are_refused():
    with pytest.raises(MorphevoError, match="window"):
        FeedbackLaw(window=0.0)
    with pytest.raises(MorphevoError, match="aligned"):
        FeedbackLaw(aligned=200.0)
    with pytest.raises(MorphevoError, match="tau"):
        FeedbackLaw(tau=math.nan)
    with pytest.raises(MorphevoError, match="target"):
        _brain((0.0, math.nan))
    with pytest.raises(MorphevoError, match="left gain"):
        _brain((1.0, 0.0), left_gain=0.0)


def test_a_goto_run_in_mujoco_steers_and_repeats_exactly():
    """A 4-s real run: the feedback feeds s into the CPG (the gait differs from the open loop's) and a
    second run is bit for bit the first."""
    body = standard_body("spider")
    brain = _brain((0.0, 1.0), left_gain=0.3)
    simulator = Simulator(body)
    first = simulator.run(brain, 4.0)
    again = simulator.run(brain, 4.0)
    np.testing.assert_array_equal(first.x, again.x)
    np.testing.assert_array_equal(first.s, again.s)
    assert np.isfinite(first.s).all()
    open_loop = simulator.run(brain.cpg, 4.0)
    assert not np.array_equal(first.x, open_loop.x)  # the feedback changed the gait
    assert first.s[0] == 0.0 and np.any(first.s != 0)
