"""Computed steering verdicts: synthetic paths with a known answer, and the paper's stated robots."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from morphevo.cli import main
from morphevo.study.trajectories import Trajectory, read_steering_folder
from morphevo.study.verdicts import (
    CRITERIA,
    Verdict,
    classify,
    course,
    lateral_deviation,
    steering_verdicts,
)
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
    rows = json.loads(capsys.readouterr().out)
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
