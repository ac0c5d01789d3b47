"""Batched runs of one body: the same trajectories as runs one by one, failures reported per run."""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.genome.genome import develop, random_genome
from morphevo.sim.batch import iter_batch, run_batch
from morphevo.sim.simulate import Simulator
from morphevo.sim.sine import random_sine_brain
from morphevo.sim.trajectory import Trajectory
from tests.conftest import ConstantBrain, ConstantController


class _FailingController:
    """Holds the hinges at 0, then fails at ``at`` seconds."""

    sensory_value = math.nan

    def __init__(self, hinges: int, at: float) -> None:
        self.hinges, self.at = hinges, at

    def control(self, sensors, dt):
        if sensors.t >= self.at:
            raise EvaluationError("oscillator state blew up")
        return np.zeros(self.hinges)


@dataclasses.dataclass
class _FailingBrain:
    num_hinges: int
    at: float

    def controller(self):
        return _FailingController(self.num_hinges, self.at)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), threads=st.integers(2, 3))
def test_a_batch_gives_bit_for_bit_the_runs_one_by_one(seed, threads):
    # A random genome's body and CPG brain, steered at several gains (paper Eq. 3), as a steering study does.
    body, brain = develop(random_genome(np.random.default_rng(seed)))
    brains = [dataclasses.replace(brain, sensory_gain=gain) for gain in (-0.05, 0.0, 0.05, 0.1)]
    simulator = Simulator(body)
    alone = [simulator.run(b, duration=1.0) for b in brains]
    batch = run_batch(simulator, brains, duration=1.0, threads=threads)
    assert all(isinstance(t, Trajectory) for t in batch)
    assert batch == alone
    # The simulator's own data is still usable alone afterwards.
    assert simulator.run(brains[0], duration=1.0) == alone[0]


def test_runs_with_different_gains_differ_and_share_one_model():
    body = standard_body("spider")
    simulator = Simulator(body)
    brains = [random_sine_brain(body, np.random.default_rng(seed)) for seed in range(3)]
    first, second, third = run_batch(simulator, brains, duration=1.0, threads=3)
    assert not np.array_equal(first.x, second.x) and not np.array_equal(second.x, third.x)
    # Changing the shared model changes every run of the next batch: the model is not copied.
    simulator.model.actuator_gainprm[:, 0] = 0.0
    simulator.model.actuator_biasprm[:, 1] = 0.0
    limp = run_batch(simulator, brains, duration=1.0, threads=3)
    assert all(not np.array_equal(a.x, b.x) for a, b in zip(limp, (first, second, third), strict=True))


def test_a_failed_run_is_reported_in_its_place_and_the_others_finish():
    body = standard_body("gecko")
    simulator = Simulator(body)
    hinges = len(body.hinges)
    good = [random_sine_brain(body, np.random.default_rng(seed)) for seed in range(3)]
    brains = [good[0], _FailingBrain(hinges, at=0.5), good[1], ConstantBrain([math.nan] * hinges), good[2]]
    outcomes = run_batch(simulator, brains, duration=1.0, threads=2)
    assert isinstance(outcomes[1], EvaluationError)
    assert "controller failed at t = 0.50 s: oscillator state blew up" in str(outcomes[1])
    assert isinstance(outcomes[3], EvaluationError) and "bad targets" in str(outcomes[3])
    assert [outcomes[0], outcomes[2], outcomes[4]] == [simulator.run(b, duration=1.0) for b in good]


def test_bad_requests_are_morphevo_errors():
    body = standard_body("snake")
    simulator = Simulator(body)
    brain = random_sine_brain(body, np.random.default_rng(0))
    with pytest.raises(MorphevoError, match=r"brain 1 drives 2 hinges, the body has \d+"):
        run_batch(simulator, [brain, ConstantBrain([0.0, 0.0])])
    for threads in (0, -1, 1.5, True):
        with pytest.raises(MorphevoError, match="threads must be a whole number >= 1"):
            run_batch(simulator, [brain], threads=threads)
    with pytest.raises(MorphevoError, match=r"duration 0\.3 s is not a positive multiple of 0\.2 s"):
        run_batch(simulator, [brain, brain], duration=0.3, threads=2)
    assert run_batch(simulator, []) == []


class _GatedController(ConstantController):
    """Holds constant targets, but its first tick waits up to ``wait`` s for ``gate``."""

    def __init__(self, targets, gate: threading.Event, wait: float) -> None:
        super().__init__(targets, report_s=False)
        self.gate, self.wait = gate, wait

    def control(self, sensors, dt):
        if not self.sensed:
            self.gate.wait(self.wait)
        return super().control(sensors, dt)


class _GatedBrain(ConstantBrain):
    def __init__(self, targets, gate: threading.Event, wait: float) -> None:
        super().__init__(targets)
        self.gate, self.wait = gate, wait

    def controller(self):
        self.last = _GatedController(self.targets, self.gate, self.wait)
        return self.last


def test_outcomes_come_in_order_and_closing_early_cancels_the_runs_not_started():
    body = standard_body("spider")
    simulator, alone = Simulator(body), Simulator(body)
    hinges = len(body.hinges)
    brains = [random_sine_brain(body, np.random.default_rng(seed)) for seed in range(4)]
    assert list(iter_batch(simulator, brains, duration=1.0, threads=2)) == [alone.run(b, 1.0) for b in brains]
    # The first run ends at once; the next two hold both threads for a second, so the rest wait.
    gate = threading.Event()
    first = ConstantBrain(np.zeros(hinges))
    held = [_GatedBrain(np.full(hinges, 0.1 * k), gate, wait=1.0) for k in range(2)]
    waiting = [ConstantBrain(np.full(hinges, 0.3)) for _ in range(5)]
    outcomes = iter_batch(simulator, [first, *held, *waiting], duration=0.2, threads=2)
    assert next(outcomes) == alone.run(first, 0.2)
    outcomes.close()  # cancels the runs not started, waits for the two held ones
    assert all(brain.last is not None for brain in held)
    assert all(brain.last is None for brain in waiting)
    assert not [t for t in threading.enumerate() if t.name.startswith("morphevo-run")]
