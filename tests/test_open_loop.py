"""The open loop: a CPG at sensory gain 0 plans its targets and MuJoCo's rollout steps through them in C;
the trajectory and every failure are those of the closed loop, bit for bit (real MuJoCo)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import CpgBrain, random_cpg_brain
from morphevo.errors import EvaluationError
from morphevo.genome.genome import develop, random_genome
from morphevo.physics import CONTROL_RATE
from morphevo.sim.simulate import _CHUNK_STEPS, Simulator
from tests.conftest import diverging_simulator

FIELDS = ("t", "x", "y", "z", "heading", "theta", "tick_t")


class ClosedLoop:
    """A brain's controller without its plan: the simulator has to call it tick by tick."""

    def __init__(self, brain) -> None:
        self.brain = brain
        self.num_hinges = brain.num_hinges

    def controller(self):
        inner = self.brain.controller()

        class Closed:
            control = inner.control

            @property
            def sensory_value(self) -> float:
                return inner.sensory_value

        return Closed()


def outcome(simulator: Simulator, brain, duration: float):
    try:
        return simulator.run(brain, duration)
    except EvaluationError as exc:
        return str(exc)


def assert_same(open_loop, closed_loop) -> None:
    assert type(open_loop) is type(closed_loop)
    if isinstance(open_loop, str):
        assert open_loop == closed_loop
        return
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(open_loop, name), getattr(closed_loop, name), strict=True)
    assert np.all(open_loop.s == 0) and np.all(closed_loop.s == 0)


def test_the_controller_plans_only_at_gain_zero_and_its_plan_is_its_ticks():
    body = standard_body("spider")
    brain = random_cpg_brain(body, np.random.default_rng(1), dynamics="paper-code")
    targets, failure = brain.controller().plan(40, 1 / CONTROL_RATE)
    assert failure is None and targets.shape == (40, len(body.hinges))
    assert dataclasses.replace(brain, sensory_gain=0.05).controller().plan(40, 0.05) is None
    assert Simulator(body).run(brain, 2.0).s.tolist() == [0.0] * 40


@pytest.mark.parametrize("physics", ["paper", "RK4@5ms"])
@pytest.mark.parametrize("dynamics", ["continuous", "paper-code"])
@pytest.mark.parametrize("name", ["spider", "snake", "gecko"])
def test_open_and_closed_loop_give_the_same_bits(name, dynamics, physics):
    body = standard_body(name)
    brain = random_cpg_brain(body, np.random.default_rng(2), dynamics=dynamics)
    simulator = Simulator(body, physics)
    assert_same(outcome(simulator, brain, 4.0), outcome(simulator, ClosedLoop(brain), 4.0))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), dynamics=st.sampled_from(["continuous", "paper-code"]))
def test_any_genome_runs_the_same_open_and_closed_loop(seed, dynamics):
    body, brain = develop(random_genome(np.random.default_rng(seed)), dynamics)
    simulator = Simulator(body, "RK4@5ms")
    assert_same(outcome(simulator, brain, 2.0), outcome(simulator, ClosedLoop(brain), 2.0))


def test_a_run_longer_than_one_rollout_is_the_closed_loop_across_its_chunks():
    body = standard_body("spider")
    brain = random_cpg_brain(body, np.random.default_rng(5), dynamics="paper-code")
    simulator = Simulator(body, "paper")
    duration = 16.8
    assert duration * 1000 > _CHUNK_STEPS  # two rollout calls, the second from the first's state
    assert_same(outcome(simulator, brain, duration), outcome(simulator, ClosedLoop(brain), duration))


def test_diverging_physics_fails_open_loop_with_the_closed_loops_message():
    body = standard_body("gecko")
    simulator = diverging_simulator(body)  # MuJoCo warns, the rollout stops there, the run is stepped again
    brain = random_cpg_brain(body, np.random.default_rng(6), dynamics="paper-code")
    open_loop, closed_loop = outcome(simulator, brain, 2.0), outcome(simulator, ClosedLoop(brain), 2.0)
    assert isinstance(open_loop, str) and open_loop.startswith("physics diverged after t = ")
    assert open_loop == closed_loop == outcome(simulator, brain, 2.0)  # and again after the fallback


def test_a_state_that_blows_up_fails_at_the_same_tick_after_the_same_physics():
    body = standard_body("spider")
    n = len(body.hinges)
    brain = CpgBrain(np.full((n, n), 40.0), dynamics="paper-code")  # a coupling that explodes
    simulator = Simulator(body)
    open_loop, closed_loop = outcome(simulator, brain, 6.0), outcome(simulator, ClosedLoop(brain), 6.0)
    assert isinstance(open_loop, str) and "controller failed at t = " in open_loop and "blew up" in open_loop
    assert open_loop == closed_loop
    assert not open_loop.startswith("controller failed at t = 0.00 s")  # physics ran before it


class PlanningController:
    """Plans constant targets with a NaN row at ``bad`` (a real controller, as a plugin would write)."""

    sensory_value = math.nan

    def __init__(self, n: int, bad: int) -> None:
        self.n, self.bad = n, bad

    def plan(self, ticks: int, dt: float):
        targets = np.full((ticks, self.n), 0.3)
        targets[self.bad] = math.nan
        return targets, None

    def control(self, sensors, dt):
        tick = round(sensors.t / dt)
        return np.full(self.n, math.nan if tick == self.bad else 0.3)


class PlanningBrain:
    def __init__(self, n: int, bad: int) -> None:
        self.num_hinges, self.bad = n, bad

    def controller(self) -> PlanningController:
        return PlanningController(self.num_hinges, self.bad)


def test_bad_planned_targets_fail_where_the_closed_loop_fails():
    body = standard_body("spider")
    brain = PlanningBrain(len(body.hinges), bad=13)
    simulator = Simulator(body)
    open_loop, closed_loop = outcome(simulator, brain, 2.0), outcome(simulator, ClosedLoop(brain), 2.0)
    assert open_loop == closed_loop and open_loop.startswith("controller returned bad targets at t = 0.65 s")


def test_an_observed_run_is_closed_loop_and_the_same():
    body = standard_body("gecko")
    brain = random_cpg_brain(body, np.random.default_rng(3), dynamics="continuous")
    simulator = Simulator(body)
    seen: list[float] = []
    observed = simulator.run(brain, 2.0, lambda data: seen.append(data.time))
    assert len(seen) == 41
    assert_same(observed, simulator.run(brain, 2.0))
