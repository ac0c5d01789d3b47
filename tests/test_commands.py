"""The command verdict: one-sample rates against SciPy, its false-positive rate on the generative null
model of trajectories (commands without effect, and commands that all turn one way), planted turns both
ways, and a real MuJoCo null."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from morphevo.analysis.commands import (
    CommandVerdict,
    command_verdicts,
    judge_command_values,
    judge_commands,
    one_sample,
)
from morphevo.analysis.significance import ALPHA
from morphevo.analysis.trajectories import read_steering_folder, write_run
from morphevo.errors import MorphevoError
from tests.conftest import measures_of
from tests.test_significance import null_agent, perturbed_runs

COMMANDS = (-1.0, 0.0, 1.0)


def test_one_sample_matches_scipy():
    values = [2.0, 3.5, 1.0, 4.2, 2.2]
    mean, low, high, p = one_sample(values)
    expected = stats.ttest_1samp(values, 0.0)
    interval = expected.confidence_interval(0.95)
    assert (mean, p) == pytest.approx((np.mean(values), expected.pvalue))
    assert (low, high) == pytest.approx((interval.low, interval.high))


def test_one_sample_without_spread_and_with_too_few_replicates():
    assert one_sample([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0, 0.0)
    assert one_sample([0.0, 0.0]) == (0.0, 0.0, 0.0, 1.0)
    with pytest.raises(MorphevoError, match=">= 2 replicates"):
        one_sample([1.0])
    with pytest.raises(MorphevoError, match="not finite"):
        one_sample([1.0, math.nan])


def simulated_robots(seed: int, robots: int, replicates: int, effects=None):
    """``robots`` simulated agents of the null model at the commands -1, 0, +1 (effects shift each)."""
    rng = np.random.default_rng(seed)
    found = {}
    for robot in range(robots):
        groups = null_agent(rng, len(COMMANDS), replicates, effects)
        found[str(robot)] = dict(zip(COMMANDS, groups, strict=True))
    return found


@pytest.mark.parametrize("replicates", [4, 8])
def test_false_positive_rate_of_commands_without_effect(replicates):
    # every command of an agent is the same distribution around the agent's own mean rate (N(0, 5)):
    # whichever way it circles, it circles that way under every command
    alone = [v for seed in range(200) for v in judge_commands(simulated_robots(seed, 1, replicates))]
    both = sum(v.verdict is CommandVerdict.BOTH_WAYS for v in alone)
    assert both / len(alone) <= ALPHA
    together = judge_commands(simulated_robots(300 + replicates, 10, replicates))
    assert all(v.verdict is not CommandVerdict.BOTH_WAYS for v in together)


def test_false_positive_rate_of_commands_that_all_turn_one_way():
    # the typical agent evolved for displacement: every command changes the gait, none to the right (the
    # straight command sits on the null's boundary, where the level is reached)
    rng = np.random.default_rng(5)
    robots = {}
    for robot in range(400):
        spread = math.exp(rng.uniform(*np.log((0.05, 5.0))))
        robots[str(robot)] = {
            c: rng.normal(mean, spread, 8) for c, mean in zip(COMMANDS, (0.0, 3.0, 8.0), strict=True)
        }
    alone = [judge_command_values({robot: values})[0] for robot, values in robots.items()]
    assert sum(v.verdict is CommandVerdict.BOTH_WAYS for v in alone) / len(alone) <= ALPHA
    assert sum(v.verdict is CommandVerdict.ONE_WAY and v.left == 1.0 for v in alone) >= 0.9 * len(alone)


def test_planted_turns_both_ways_are_found_whichever_command_is_straight():
    found = judge_command_values(
        {
            "paper": {-1.0: [-6.0, -5.0, -7.0, -6.5], 0.0: [0.3, -0.2, 0.1, 0.0], 1.0: [5.0, 6.0, 7.0, 5.5]},
            # gain 0 turns it right, both steered commands left of it: the feedback still turns it both ways
            "offset": {
                -1.0: [10.6, 12.2, 10.5, 11.0],
                0.0: [-2.9, -3.5, -4.5, -3.8],
                1.0: [-0.7, -1.6, -0.2, -0.6],
            },
            "one way": {-1.0: [10.6, 12.2, 10.5, 11.0], 0.0: [2.9, 3.5, 4.5, 3.8], 1.0: [0.7, 1.6, 0.2, 0.6]},
            "still": {-1.0: [0.0, 0.0], 0.0: [0.0, 0.0], 1.0: [0.0, 0.0]},
        }
    )
    verdicts = {v.robot_id: v for v in found}
    assert (verdicts["paper"].verdict, verdicts["paper"].left, verdicts["paper"].right) == (
        CommandVerdict.BOTH_WAYS,
        1.0,
        -1.0,
    )
    assert (verdicts["offset"].verdict, verdicts["offset"].left, verdicts["offset"].right) == (
        CommandVerdict.BOTH_WAYS,
        -1.0,
        0.0,
    )
    assert verdicts["one way"].verdict is CommandVerdict.ONE_WAY and verdicts["one way"].right is None
    assert verdicts["still"].verdict is CommandVerdict.NO_TURN and verdicts["still"].p == 1.0
    assert [r.command for r in verdicts["paper"].rates] == list(COMMANDS)


def test_the_minimum_effect_keeps_small_turns_out():
    tiny = {-1.0: [-0.5, -0.51, -0.49], 0.0: [0.0, 0.01, -0.01], 1.0: [0.5, 0.51, 0.49]}
    [result] = judge_command_values({"tiny": tiny})
    assert result.verdict is CommandVerdict.NO_TURN and (result.left, result.right) == (None, None)
    [planted] = judge_command_values({"tiny": tiny}, min_effect=0.4)
    assert planted.verdict is CommandVerdict.BOTH_WAYS


@settings(max_examples=40, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from((-2.0, -1.0, 0.0, 0.5, 1.0)),
        st.lists(st.floats(-40, 40, allow_nan=False), min_size=2, max_size=8),
        min_size=2,
    )
)
def test_mirroring_the_rates_swaps_the_sides(values):
    [verdict] = judge_command_values({"r": values})
    [mirrored] = judge_command_values({"r": {c: [-v for v in rates] for c, rates in values.items()}})
    assert (mirrored.verdict, mirrored.left, mirrored.right) == (verdict.verdict, verdict.right, verdict.left)
    assert mirrored.p == pytest.approx(verdict.p) and 0 <= verdict.p <= 1


def test_bad_groups_and_levels():
    with pytest.raises(MorphevoError, match="no robots"):
        judge_command_values({})
    with pytest.raises(MorphevoError, match=">= 2 commands"):
        judge_command_values({"7": {0.0: [1.0, 2.0]}})
    with pytest.raises(MorphevoError, match="alpha"):
        judge_command_values({"7": {0.0: [1.0, 2.0], 1.0: [1.0, 2.0]}}, alpha=0.0)


def test_real_mujoco_null_and_the_folder(tmp_path):
    robots = {}
    for name in ("spider", "snake"):
        runs = perturbed_runs(name, 9, 10.0)
        robots[name] = dict(zip(COMMANDS, (runs[:3], runs[3:6], runs[6:]), strict=True))
        for command, group in robots[name].items():
            for replicate, run in enumerate(group):
                arrays = {"t": run.t, "x": run.x, "y": run.y, "heading": run.heading}
                write_run(tmp_path, name, command, replicate=replicate, measures=measures_of(1), **arrays)
    verdicts = judge_commands(robots)
    assert all(v.verdict is not CommandVerdict.BOTH_WAYS for v in verdicts)
    from_folder = command_verdicts(read_steering_folder(tmp_path))
    assert {v.robot_id: (v.p, v.verdict) for v in from_folder} == {
        v.robot_id: (v.p, v.verdict) for v in verdicts
    }
