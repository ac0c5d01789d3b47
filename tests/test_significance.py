"""The statistical steering verdict: the measure on known paths, Welch and Holm against SciPy and by
hand, the false-positive rate on a generative null model of trajectories and on real MuJoCo replicates,
a body that barely moves, and planted effects."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from morphevo.analysis.significance import (
    ALPHA,
    SteeringVerdict,
    course_turning_rate,
    holm,
    judge,
    judge_values,
    steering_significance,
    welch,
)
from morphevo.analysis.trajectories import Trajectory, read_steering_folder, write_run
from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.brain.perturb import replicate_brain
from morphevo.errors import MorphevoError
from morphevo.sim.simulate import Simulator
from tests.conftest import arc, measures_of

DT = 0.2  # 5-Hz samples


def track(x: np.ndarray, y: np.ndarray) -> Trajectory:
    t = np.arange(len(x)) * DT
    return Trajectory(gain=0.0, t=t, x=np.asarray(x, float), y=np.asarray(y, float), theta=np.zeros(len(x)))


def gait_path(
    turn_deg_s: float, speed: float = 0.05, wiggle: float = 0.01, n: int = 151, heading0: float = 0.3
):
    """A path at constant speed and turn rate with a 1-Hz side-to-side undulation of ``wiggle`` m."""
    t, x, y, heading = arc(math.radians(turn_deg_s), speed, heading0, n)
    side = wiggle * np.sin(2 * math.pi * t)
    return x - side * np.sin(heading), y + side * np.cos(heading)


@pytest.mark.parametrize("turn", [-20.0, -3.0, 0.0, 2.0, 10.0])
def test_turning_rate_of_an_undulating_arc(turn):
    assert course_turning_rate(track(*gait_path(turn))) == pytest.approx(turn, abs=0.05)


def test_a_body_that_barely_moves_has_no_course():
    rng = np.random.default_rng(0)
    x, y = rng.normal(0, 1e-16, (2, 151))
    assert course_turning_rate(track(x, y)) == 0.0
    x, y = gait_path(10.0, speed=0.001, wiggle=0.0)  # 1 mm/s: below MIN_SPEED
    assert course_turning_rate(track(x, y)) == 0.0


def test_a_run_too_short_for_two_windows_is_refused():
    x, y = gait_path(5.0, n=50)
    with pytest.raises(MorphevoError, match="too short for the course turning rate"):
        course_turning_rate(track(x, y))


_angle = st.floats(-math.pi, math.pi)
_offset = st.floats(-100, 100)


@settings(max_examples=40, deadline=None)
@given(
    turn=st.floats(-20, 20),
    speed=st.floats(0.005, 0.2),
    wiggle=st.floats(0, 0.02),
    rotation=_angle,
    dx=_offset,
    dy=_offset,
    noise_seed=st.integers(0, 2**32 - 1),
)
def test_the_rate_does_not_depend_on_where_the_robot_goes(turn, speed, wiggle, rotation, dx, dy, noise_seed):
    x, y = gait_path(turn, speed, wiggle)
    x, y = (
        a + b
        for a, b in zip((x, y), np.random.default_rng(noise_seed).normal(0, 1e-3, (2, 151)), strict=True)
    )
    rate = course_turning_rate(track(x, y))
    c, s = math.cos(rotation), math.sin(rotation)
    moved = track(c * x - s * y + dx, s * x + c * y + dy)
    assert course_turning_rate(moved) == pytest.approx(rate, abs=1e-6)
    assert course_turning_rate(track(x, -y)) == pytest.approx(-rate, abs=1e-9)  # a mirror turns the other way


def test_welch_matches_scipy():
    rng = np.random.default_rng(1)
    a, b = rng.normal(1.0, 2.0, 6), rng.normal(0.0, 0.5, 9)
    effect, low, high, p = welch(a, b, 0.95)
    reference = stats.ttest_ind(a, b, equal_var=False)
    interval = reference.confidence_interval(0.95)
    assert effect == pytest.approx(a.mean() - b.mean())
    assert p == pytest.approx(reference.pvalue) and (low, high) == pytest.approx(
        (interval.low, interval.high)
    )


def test_welch_without_spread_and_with_too_few_replicates():
    assert welch([2.0, 2.0], [2.0, 2.0]) == (0.0, 0.0, 0.0, 1.0)
    assert welch([1e-16, 1e-16], [0.0, 0.0])[3] == 0.0  # exact, but tiny: the minimum effect decides
    with pytest.raises(MorphevoError, match=">= 2 replicates"):
        welch([1.0], [1.0, 2.0])


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 = 0.02, 0.03, 0.06, 0.04; running maximum; back in order
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])


# The generative null model: per agent a mean turning rate, per replicate a rate around it, along the
# run a course that wanders (a random walk), on an undulating gait. Its spreads cover those of the real
# replicates (docs/steering-analysis.md: the null spread of the course turning rate over zero-gain
# replicates of the moving agents was 0.07-4.9 deg/s, 1.6 for the chaotic spider and snake).
NULL_SPREADS = (0.05, 5.0)


def null_agent(
    rng: np.random.Generator, groups: int, replicates: int, effects=None
) -> list[list[Trajectory]]:
    """``groups`` lists of ``replicates`` runs of one simulated agent; effects[g] shifts group g's rate."""
    mean = rng.normal(0, 5.0)
    spread = math.exp(rng.uniform(*np.log(NULL_SPREADS)))
    speed, wiggle = rng.uniform(0.01, 0.1), rng.uniform(0, 0.02)
    runs = []
    for group in range(groups):
        shift = 0.0 if effects is None else effects[group]
        own = []
        for _ in range(replicates):
            turn = mean + shift + rng.normal(0, spread)
            wander = np.cumsum(rng.normal(0, 0.02, 151))  # rad: a slowly wandering course
            t = np.arange(151) * DT
            heading = rng.uniform(-math.pi, math.pi) + math.radians(turn) * t + wander - wander.mean()
            side = wiggle * np.sin(2 * math.pi * t + rng.uniform(0, 2 * math.pi))
            x = np.concatenate([[0], np.cumsum(speed * DT * np.cos(heading[:-1]))]) - side * np.sin(heading)
            y = np.concatenate([[0], np.cumsum(speed * DT * np.sin(heading[:-1]))]) + side * np.cos(heading)
            own.append(track(x, y))
        runs.append(own)
    return runs


def simulated_folders(seed: int, folders: int, agents: int, replicates: int, effects=None):
    """Verdicts of ``folders`` groups of ``agents`` simulated agents at gains 0, -0.05, +0.05."""
    rng = np.random.default_rng(seed)
    for _ in range(folders):
        robots = {}
        for agent in range(agents):
            zero, negative, positive = null_agent(rng, 3, replicates, effects)
            robots[str(agent)] = {0.0: zero, -0.05: negative, 0.05: positive}
        yield judge(robots)


@pytest.mark.parametrize("replicates", [4, 8])
def test_false_positive_rate_of_gain_zero_against_gain_zero(replicates):
    verdicts = [v for folder in simulated_folders(replicates, 40, 10, replicates) for v in folder]
    steered = sum(v.verdict is not SteeringVerdict.NO_EFFECT for v in verdicts) / len(verdicts)
    rejected = [e.p < ALPHA for v in verdicts for e in v.effects]
    assert steered <= 0.05
    assert np.mean(rejected) <= ALPHA + 3 * math.sqrt(ALPHA * (1 - ALPHA) / len(rejected))  # 800 tests
    alone = [v for folder in simulated_folders(10 + replicates, 200, 1, replicates) for v in folder]
    assert sum(v.verdict is not SteeringVerdict.NO_EFFECT for v in alone) / len(alone) <= 0.05  # no Holm help


def test_planted_effects_are_detected_with_their_direction():
    verdicts = [v for folder in simulated_folders(3, 3, 10, 8, effects=(0.0, -8.0, 8.0)) for v in folder]
    assert sum(v.verdict is SteeringVerdict.AS_INTENDED for v in verdicts) >= 0.9 * len(verdicts)
    swapped = [v for folder in simulated_folders(4, 1, 10, 8, effects=(0.0, 8.0, -8.0)) for v in folder]
    assert sum(v.verdict is SteeringVerdict.SWAPPED for v in swapped) >= 9
    one_sided = [v for folder in simulated_folders(5, 1, 10, 8, effects=(0.0, 8.0, 8.0)) for v in folder]
    assert all(v.verdict is SteeringVerdict.NO_EFFECT for v in one_sided)  # both gains turn left


def test_differences_of_1e_16_are_no_effect():
    rng = np.random.default_rng(6)
    values = {
        0.0: rng.normal(0, 1e-17, 8),
        -0.05: rng.normal(-1e-16, 1e-17, 8),
        0.05: rng.normal(1e-16, 1e-17, 8),
    }
    [result] = judge_values({"still": values})
    assert result.p_adjusted < 1e-6 and result.verdict is SteeringVerdict.NO_EFFECT
    [planted] = judge_values({"still": values}, min_effect=0.0)
    assert planted.verdict is SteeringVerdict.AS_INTENDED  # only the minimum effect keeps it out


def test_a_real_robot_that_barely_moves_is_no_effect():
    x, y = gait_path(0.0, speed=0.0, wiggle=1e-16)
    rng = np.random.default_rng(7)
    runs = [track(x + rng.normal(0, 1e-16, 151), y) for _ in range(12)]
    [result] = judge({"still": {0.0: runs[:4], -0.05: runs[4:8], 0.05: runs[8:]}})
    assert result.p == 1.0 and result.verdict is SteeringVerdict.NO_EFFECT


def test_bad_levels_and_groups():
    values = {0.0: [0.0, 1.0], 0.05: [1.0, 2.0]}
    with pytest.raises(MorphevoError, match="alpha"):
        judge_values({"1": values}, alpha=1.5)
    with pytest.raises(MorphevoError, match="minimum effect"):
        judge_values({"1": values}, min_effect=-1.0)
    with pytest.raises(MorphevoError, match="no zero-gain replicates"):
        judge_values({"1": {0.05: [1.0, 2.0]}})
    with pytest.raises(MorphevoError, match="no robots"):
        judge_values({})


def perturbed_runs(name: str, replicates: int, duration: float) -> list[Trajectory]:
    """Real MuJoCo runs at gain 0 of a standard body under the replicates' noise model (brain.perturb)."""
    body = standard_body(name)
    brain = random_cpg_brain(body, np.random.default_rng(3))
    simulator = Simulator(body)
    runs = []
    for replicate in range(replicates):
        run = simulator.run(replicate_brain(brain, 0, 0, replicate), duration)
        runs.append(Trajectory(gain=0.0, t=run.t, x=run.x, y=run.y, theta=run.theta, heading=run.heading))
    return runs


def test_real_mujoco_null_gain_zero_against_gain_zero(tmp_path):
    robots = {}
    for name in ("spider", "snake"):
        runs = perturbed_runs(name, 9, 10.0)
        assert len({round(float(r.x[-1]), 9) for r in runs}) == 9  # the perturbation changes every run
        robots[name] = {0.0: runs[:3], -0.05: runs[3:6], 0.05: runs[6:]}
        for gain, group in robots[name].items():
            for replicate, run in enumerate(group):
                arrays = {"t": run.t, "x": run.x, "y": run.y, "heading": run.heading}
                write_run(tmp_path, name, gain, replicate=replicate, measures=measures_of(1), **arrays)
    verdicts = judge(robots)
    assert [v.verdict for v in verdicts] == [SteeringVerdict.NO_EFFECT] * 2
    from_folder = steering_significance(read_steering_folder(tmp_path))
    assert {v.robot_id: v.p for v in from_folder} == {v.robot_id: v.p for v in verdicts}
