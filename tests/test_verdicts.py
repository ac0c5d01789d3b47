"""Computed steering verdicts: synthetic paths with a known answer, and the paper's stated robots."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from morphevo.analysis.trajectories import Trajectory, read_steering_folder, write_run
from morphevo.analysis.verdicts import (
    CRITERIA,
    Verdict,
    classify,
    coin_probabilities,
    course,
    lateral_deviation,
    multinomial_p,
    steering_verdicts,
)
from morphevo.cli import main
from tests.conftest import PAPER_DATA, arc, measures_of, write_robot, write_synthetic_folder


def test_classify_the_signs_of_the_deviations():
    assert classify({-0.05: -0.2, 0.05: 0.1}) is Verdict.AS_INTENDED
    assert classify({-0.05: 0.2, 0.05: -0.1}) is Verdict.SWAPPED
    assert classify({-0.05: -0.2, 0.05: -0.1}) is Verdict.NOT_BOUNDED
    assert classify({-0.05: 0.0, 0.05: 0.1}) is Verdict.NOT_BOUNDED
    assert classify({-0.05: math.nan, 0.05: 0.1}) is Verdict.NOT_BOUNDED
    assert classify({-0.1: -0.3, -0.05: -0.1, 0.05: 0.1, 0.1: 0.2}) is Verdict.AS_INTENDED
    assert classify({-0.1: -0.3, -0.05: 0.1, 0.05: 0.1, 0.1: 0.2}) is Verdict.NOT_BOUNDED


@pytest.mark.parametrize("criterion", CRITERIA)
def test_synthetic_robots_get_their_verdict_under_every_criterion(tmp_path, criterion):
    data = read_steering_folder(write_synthetic_folder(tmp_path))
    verdicts = {v.robot_id: v for v in steering_verdicts(data, criterion)}
    assert verdicts["1"].verdict is Verdict.AS_INTENDED
    assert verdicts["2"].verdict is Verdict.SWAPPED
    assert verdicts["3"].verdict is Verdict.NOT_BOUNDED  # every gain turns further left than the zero gain
    assert set(verdicts["1"].deviations) == {-0.05, 0.05}


def run_of(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> Trajectory:
    return Trajectory(gain=0.0, t=t, x=x, y=y, theta=np.degrees(np.arctan2(y, x)))


def test_lateral_deviation_is_a_signed_distance_from_the_line_of_travel():
    t, x, y, _ = arc(0.0, speed=0.1, heading0=math.pi / 2)  # zero gain: straight up the y axis, 15 m
    zero = run_of(t, x, y)
    left = run_of(t, x - 0.4, y)  # ends 0.4 m towards -x: left of travel along +y
    right = run_of(t, x + 0.25, y * 0.5)
    assert lateral_deviation(zero, left) == pytest.approx(0.4)
    assert lateral_deviation(zero, right) == pytest.approx(-0.25)
    assert math.isnan(lateral_deviation(run_of(t, x * 0, y * 0), left))


def test_course_is_the_direction_over_the_last_five_seconds():
    t, x, y, _ = arc(0.0, heading0=math.radians(30))
    x[-26:] = x[-26]  # the last 5 s go straight along +y
    y[-25:] = y[-26] + 0.1 * (t[-25:] - t[-26])
    assert course(run_of(t, x, y)) == pytest.approx(90.0)
    assert course(run_of(t, x, y), window_s=30.0) == pytest.approx(math.degrees(math.atan2(y[-1], x[-1])))


def test_a_robot_that_does_not_move_is_not_bounded(tmp_path):
    write_synthetic_folder(tmp_path)
    write_robot(tmp_path, "4", {-0.05: 0.0, 0.0: 0.0, 0.05: 0.0}, measures_of(4), speed=0.0)
    for criterion in ("lateral", "course"):
        verdict = steering_verdicts(read_steering_folder(tmp_path), criterion)[-1]
        assert verdict.robot_id == "4" and verdict.verdict is Verdict.NOT_BOUNDED
        assert all(math.isnan(d) for d in verdict.deviations.values())


def test_published_robots_the_paper_names():
    pop10 = {v.robot_id: v for v in steering_verdicts(read_steering_folder(PAPER_DATA / "pop10"))}
    pop50 = {v.robot_id: v for v in steering_verdicts(read_steering_folder(PAPER_DATA / "pop50"))}
    # The paper (section IV-A): 20339, 20338 as intended, 13556 swapped (pop 10); 79061 as intended (pop 50).
    assert pop10["20339"].verdict is Verdict.AS_INTENDED
    assert pop10["13556"].verdict is Verdict.SWAPPED
    assert pop50["79061"].verdict is Verdict.AS_INTENDED
    # 20338 disagrees (docs/steering-analysis.md): its positive-gain run ends 5 cm right of the zero path.
    assert pop10["20338"].verdict is Verdict.SWAPPED
    assert pop10["20338"].deviations[0.05] == pytest.approx(-0.052, abs=1e-3)


def test_verdicts_command_formats(tmp_path, capsys):
    write_synthetic_folder(tmp_path)
    assert main(["verdicts", str(tmp_path), "--format", "json", "--criterion", "heading"]) == 0
    document = json.loads(capsys.readouterr().out)
    rows = document["robots"]
    assert document["replicates"] == 1 and document["criterion"] == "heading"
    assert [row["verdict"] for row in rows] == ["as intended", "swapped", "not bounded"]
    assert rows[0]["deviation_0.05"] > 0 > rows[0]["deviation_-0.05"] and rows[0]["paper"] == "not named"
    assert main(["verdicts", str(PAPER_DATA / "pop10"), "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "robot,verdict,deviation_-0.05,deviation_0.05,paper" and len(lines) == 9
    assert any(line.startswith("20339,as intended,") and line.endswith(",as intended") for line in lines)
    assert main(["verdicts", str(PAPER_DATA / "pop50")]) == 0
    assert "| 79061 | as intended | -5.250 | +2.064 | as intended |" in capsys.readouterr().out


def test_heading_criterion_needs_a_heading_column(capsys):
    assert main(["verdicts", str(PAPER_DATA / "pop10"), "--criterion", "heading"]) == 2
    err = capsys.readouterr().err
    assert "pop10" in err and "'heading' column" in err


def test_the_chance_test_of_the_published_data(capsys):
    # docs/steering-analysis.md: pop10 1 / 3 / 4 and pop50 1 / 3 / 5 (as intended / swapped / not bounded).
    for population, counts, p in (("pop10", (1, 3, 4), 0.7334), ("pop50", (1, 3, 5), 0.7539)):
        assert main(["verdicts", str(PAPER_DATA / population), "--format", "json"]) == 0
        chance = json.loads(capsys.readouterr().out)["chance"]
        assert tuple(chance["counts"].values()) == counts and chance["p"] == pytest.approx(p, abs=1e-4)
        n = sum(counts)
        assert list(chance["expected"].values()) == pytest.approx([n / 4, n / 4, n / 2])
    assert main(["verdicts", str(PAPER_DATA / "pop10"), "--chance"]) == 0
    assert "4 not bounded (expected 4.00); p = 0.733" in capsys.readouterr().out


def test_exact_multinomial_p_values():
    # docs/steering-analysis.md, "The chance test": 2 / 7 / 8 of 17 against 1/4, 1/4, 1/2 gives
    # p = 0.24; the paper's 4 / 2 / 12 of 18, 0.32
    assert multinomial_p([2, 7, 8], [0.25, 0.25, 0.5]) == pytest.approx(0.2371, abs=1e-4)
    assert multinomial_p([4, 2, 12], [0.25, 0.25, 0.5]) == pytest.approx(0.3218, abs=1e-4)
    assert multinomial_p([1, 1, 2], [0.25, 0.25, 0.5]) == pytest.approx(1.0)  # the most probable outcome
    assert coin_probabilities(3)[Verdict.AS_INTENDED] == 0.125


@settings(max_examples=40, deadline=None)
@given(
    counts=st.lists(st.integers(0, 6), min_size=3, max_size=3),
    weights=st.lists(st.floats(0.05, 1), min_size=3, max_size=3),
)
def test_multinomial_p_is_the_sum_over_no_more_probable_outcomes(counts, weights):
    probabilities = np.array(weights) / sum(weights)
    n = sum(counts)
    observed = stats.multinomial.pmf(counts, n, probabilities)
    outcomes = [(a, b, n - a - b) for a in range(n + 1) for b in range(n + 1 - a)]
    pmf = np.array([stats.multinomial.pmf(o, n, probabilities) for o in outcomes])
    expected = pmf[pmf <= observed * (1 + 1e-7)].sum()
    assert multinomial_p(counts, probabilities) == pytest.approx(min(1.0, expected), rel=1e-6, abs=1e-12)


def test_replicated_folder_gets_the_significance_verdict(tmp_path, capsys):
    # robot 1 turns left at +3 deg/s per +0.05 and right at -0.05, robot 2 the reverse, robot 3 not at all;
    # replicate k adds k * 0.3 deg/s to every gain: the spread between replicates.
    for robot_id, sign in (("1", 1.0), ("2", -1.0), ("3", 0.0)):
        for gain in (-0.05, 0.0, 0.05):
            for replicate in range(4):
                turn = math.radians(sign * 3.0 * np.sign(gain) + 0.3 * replicate)
                t, x, y, heading = arc(turn)
                arrays = {"t": t, "x": x, "y": y, "heading": heading}
                write_run(tmp_path, robot_id, gain, replicate=replicate, measures=measures_of(1), **arrays)
    assert main(["verdicts", str(tmp_path), "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["replicates"] == 4 and document["alpha"] == 0.05 and "chance" not in document
    robots = document["robots"]
    assert [(r["robot"], r["verdict"]) for r in robots] == [
        ("1", "as intended"),
        ("2", "swapped"),
        ("3", "no effect"),
    ]
    effects = {e["gain"]: e for e in robots[0]["effects"]}
    assert effects[0.05]["effect"] == pytest.approx(3.0, abs=0.05) and effects[-0.05][
        "effect"
    ] == pytest.approx(-3.0, abs=0.05)
    assert effects[0.05]["low"] < 3.0 < effects[0.05]["high"] or effects[0.05]["low"] == effects[0.05]["high"]
    assert main(["verdicts", str(tmp_path), "--min-effect", "5"]) == 0
    assert "| 1 | no effect |" in capsys.readouterr().out  # 3 deg/s is below a minimum effect of 5
    assert main(["verdicts", str(tmp_path), "--single-run", "--chance", "--format", "json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert [r["verdict"] for r in single["robots"]] == ["as intended", "swapped", "not bounded"] and single[
        "chance"
    ]
    assert main(["verdicts", str(tmp_path), "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith(
        "robot,verdict,effect_-0.05,low_-0.05,high_-0.05,p_-0.05,effect_0.05"
    )
    # the command verdict: robots 1 and 2 turn both ways (their left command +0.05 and -0.05), robot 3
    # turns at 0-0.9 deg/s under every gain
    assert main(["verdicts", str(tmp_path), "--commands", "--format", "json"]) == 0
    commands = json.loads(capsys.readouterr().out)
    assert [(r["robot"], r["verdict"], r["left"], r["right"]) for r in commands["robots"]] == [
        ("1", "turns both ways", 0.05, -0.05),
        ("2", "turns both ways", -0.05, 0.05),
        ("3", "no turn", None, None),
    ]
    rates = {r["command"]: r for r in commands["robots"][0]["rates"]}
    assert rates[0.05]["rate"] == pytest.approx(3.45, abs=0.05) and rates[0.0]["n"] == 4
    assert main(["verdicts", str(tmp_path), "--commands", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("robot,verdict,left,right,rate_-0.05,low_-0.05,high_-0.05")
    assert main(["verdicts", str(tmp_path), "--commands", "--min-effect", "4"]) == 0
    shown = capsys.readouterr().out
    assert "| 1 | no turn | none | none |" in shown and "minimum effect 4 deg/s" in shown


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--chance"], "--chance: options of the single-run verdict"),
        (["--criterion", "heading"], "--criterion: options of the single-run verdict"),
        (["--gains", "0.2"], "are not steered gains of this folder"),
        (["--gains", "0"], "are not steered gains of this folder"),
        (["--alpha", "0"], "alpha must be in (0, 1)"),
        (["--min-effect", "nan"], "minimum effect must be a finite number"),
        (["--single-run", "--gains", "0.05"], "--gains: options of the statistical verdict"),
        (["--single-run", "--alpha", "0.1", "--min-effect", "2"], "--alpha, --min-effect: options of the"),
        (["--commands", "--single-run"], "--commands: the command verdict needs replicates"),
        (["--commands", "--gains", "0.05"], "--gains: the command verdict takes every gain"),
        (["--commands", "--alpha", "1"], "alpha must be in (0, 1)"),
    ],
)
def test_bad_verdict_options(tmp_path, capsys, arguments, message):
    for gain in (-0.05, 0.0, 0.05):
        for replicate in range(2):
            t, x, y, heading = arc(0.01 * replicate)
            arrays = {"t": t, "x": x, "y": y, "heading": heading}
            write_run(tmp_path, "1", gain, replicate=replicate, measures=measures_of(1), **arrays)
    assert main(["verdicts", str(tmp_path), *arguments]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
    assert main(["verdicts", str(PAPER_DATA / "pop10"), "--chance", "--format", "csv"]) == 2
    assert "printed with --format markdown or json" in capsys.readouterr().err
    assert main(["verdicts", str(PAPER_DATA / "pop10"), "--commands"]) == 2
    assert "needs replicates" in capsys.readouterr().err
