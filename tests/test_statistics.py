"""Per-robot correlations and the correlation cascade (Table I), on the published data and synthetic runs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import stats

from morphevo.analysis.statistics import (
    cascade_to_csv,
    cascade_to_json,
    cascade_to_markdown,
    correlation_cascade,
    final_values,
    gain_codes,
    pearson,
    robot_correlations,
)
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli import main
from morphevo.errors import MorphevoError
from tests.conftest import PAPER_DATA, measures_of, write_robot, write_synthetic_folder

# Table I of the paper (the paper, "TABLE I: Correlation cascade analysis"), copied as
# published: rows = measures, columns = input vs final X, final Y, final theta.
PUBLISHED_TABLE_I = {
    "attachment_length_max": (0.8859, 0.2340, 0.5719),
    "attachment_length_mean": (0.7969, 0.3783, 0.5792),
    "attachment_length_std": (-0.1223, -0.3345, -0.2987),
    "joint_brick_ratio": (0.4444, 0.4147, 0.0632),
    "symmetry_incl_sum": (-0.4396, 0.0272, -0.6077),
    "symmetry_excl_sum": (-0.6416, -0.1788, -0.6607),
    "coverage": (0.2777, 0.3490, 0.3870),
    "branching": (-0.7407, 0.4493, -0.8044),
    "surface": (0.1774, 0.2956, 0.3423),
}


def cascade_json(capsys, *args: str) -> dict:
    assert main(["cascade", *args, "--format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_paper_encoding_reproduces_table_i(capsys):
    table = cascade_json(capsys, str(PAPER_DATA / "pop10"), "--encoding", "paper")
    assert list(table) == list(PUBLISHED_TABLE_I)
    for measure, published in PUBLISHED_TABLE_I.items():
        ours = (table[measure]["final_x"], table[measure]["final_y"], table[measure]["final_theta"])
        assert ours == pytest.approx(published, abs=1e-4), measure


def test_numeric_encoding_gives_the_corrected_table(capsys):
    table = cascade_json(capsys, str(PAPER_DATA / "pop10"))
    # docs/paper-notes.md section 9: with the true gains attachment_length_max vs final X is 0.597, not 0.886.
    assert table["attachment_length_max"]["final_x"] == pytest.approx(0.597, abs=5e-4)
    differences = [
        abs(table[m][metric] - published)
        for m, row in PUBLISHED_TABLE_I.items()
        for metric, published in zip(("final_x", "final_y", "final_theta"), row, strict=True)
    ]
    assert sum(d > 0.05 for d in differences) >= 20


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=3, max_size=12))
@example(pairs=[(0.0, 0.0), (0.0, 8.550577438042751e-160), (1.0, 0.0)])  # once underflowed
def test_pearson_agrees_with_scipy(pairs):
    a, b = np.array(pairs).T
    ours = pearson(a, b)
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        assert math.isnan(ours)
    elif np.std(a) > 1e-6 * np.abs(a).max() and np.std(b) > 1e-6 * np.abs(b).max():
        assert ours == pytest.approx(stats.pearsonr(a, b)[0], abs=1e-9)


def test_constant_values_are_undefined():
    assert math.isnan(pearson([0.1, 0.1, 0.1], [1, 2, 3]))  # mean of 0.1s is not exactly 0.1
    assert math.isnan(pearson([1.0], [2.0]))


def test_per_robot_correlations_follow_the_turn(tmp_path):
    data = read_steering_folder(write_synthetic_folder(tmp_path))
    correlations = robot_correlations(data)
    # Robot 1 starts along +x; a positive gain turns it left, so its final y and heading grow with the gain.
    assert correlations["1"]["final_y"] > 0.99 and correlations["1"]["final_heading"] > 0.99
    # Robot 2's roles are swapped: more gain, more right turn.
    assert correlations["2"]["final_heading"] < -0.9


def test_numeric_theta_does_not_jump_across_180(tmp_path):
    # Zero gain heads along -x (theta near 180); the positive gain ends just across the +-180 line.
    measures = measures_of(0)
    write_robot(tmp_path, "5", {-0.05: -0.01, 0.0: 0.0, 0.05: 0.01}, measures, heading0=math.pi - 0.02)
    data = read_steering_folder(tmp_path)
    raw = [data.robots["5"].runs[g].theta[-1] for g in data.gains]
    assert raw[0] > 0 > raw[2]  # published theta: a jump of about 360 degrees between the gains
    numeric = final_values(data.robots["5"], data.gains, "numeric")["final_theta"]
    assert numeric[1] == 0 and numeric[0] < 0 < numeric[2] and np.ptp(numeric) < 20
    paper = final_values(data.robots["5"], data.gains, "paper")["final_theta"]
    assert np.all((paper >= 0) & (paper < 360))


def test_robots_with_undefined_correlation_are_dropped_and_counted(tmp_path):
    write_synthetic_folder(tmp_path)
    write_robot(tmp_path, "4", {-0.05: 0.0, 0.0: 0.0, 0.05: 0.0}, measures_of(4), speed=0.0)
    data = read_steering_folder(tmp_path)
    assert all(math.isnan(r) for r in robot_correlations(data)["4"].values())
    table = correlation_cascade(data)
    cell = table.cells["coverage"]["final_x"]
    assert (cell.n_robots, cell.n_dropped) == (3, 1)
    kept = ["1", "2", "3"]
    expected = pearson(
        [data.robots[r].measures["coverage"] for r in kept],
        [robot_correlations(data)[r]["final_x"] for r in kept],
    )
    assert cell.r == expected
    assert "3 robots (1 dropped)" in cascade_to_markdown(table)


def test_bootstrap_is_seeded_and_brackets_the_estimate():
    data = read_steering_folder(PAPER_DATA / "pop10")
    first = correlation_cascade(data, rng=np.random.default_rng(7), n_bootstrap=300)
    again = correlation_cascade(data, rng=np.random.default_rng(7), n_bootstrap=300)
    other = correlation_cascade(data, rng=np.random.default_rng(8), n_bootstrap=300)
    assert cascade_to_csv(first) == cascade_to_csv(again) != cascade_to_csv(other)
    for measure in PAPER_MEASURES:
        for metric, cell in first.cells[measure].items():
            assert -1 <= cell.ci_low <= cell.ci_high <= 1, (measure, metric)
    assert first.cells["branching"]["final_x"].ci_high < 0  # the one clearly negative value of the table
    plain = correlation_cascade(data)
    assert math.isnan(plain.cells["branching"]["final_x"].ci_low) and plain.n_bootstrap == 0


def test_heading_column_adds_a_final_heading_metric(tmp_path):
    data = read_steering_folder(write_synthetic_folder(tmp_path))
    table = correlation_cascade(data)
    assert table.metrics == ("final_x", "final_y", "final_theta", "final_heading")
    assert set(json.loads(cascade_to_json(table))["surface"]) == set(table.metrics)


def test_paper_encoding_needs_the_papers_gains(tmp_path, capsys):
    write_robot(tmp_path, "1", {-0.1: -0.1, 0.0: 0.0, 0.1: 0.1}, measures_of(1))
    write_robot(tmp_path, "2", {-0.1: 0.1, 0.0: 0.0, 0.1: -0.1}, measures_of(2))
    assert main(["cascade", str(tmp_path), "--encoding", "paper"]) == 2
    assert "knows only the gains" in capsys.readouterr().err
    assert list(gain_codes((-0.05, 0.0, 0.05), "paper")) == [1.0, 0.0, 2.0]
    with pytest.raises(MorphevoError):
        correlation_cascade(read_steering_folder(tmp_path), confidence=1.5)


def test_markdown_and_csv_outputs(capsys):
    assert main(["cascade", str(PAPER_DATA / "pop10"), "--encoding", "paper", "--bootstrap", "50"]) == 0
    markdown = capsys.readouterr().out
    assert "| attachment_length_max | 0.8859 [" in markdown and "8 robots (0 dropped)" in markdown
    assert main(["cascade", str(PAPER_DATA / "pop50"), "--format", "csv", "--bootstrap", "50"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "measure,metric,r,ci_low,ci_high,n_robots,n_dropped,encoding" and len(lines) == 28
    assert lines[1].startswith("attachment_length_max,final_x,") and lines[1].endswith(",9,0,numeric")
