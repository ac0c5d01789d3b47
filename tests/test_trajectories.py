"""Trajectory folders: reading the published data, writing our own, and clear errors for bad folders."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from morphevo.analysis.trajectories import read_steering_folder, run_file_name, write_run
from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli import main
from morphevo.errors import MorphevoError
from tests.conftest import PAPER_DATA, arc, measures_of, write_synthetic_folder

GAINS = (-0.05, 0.0, 0.05)


def copy_published(tmp_path: Path, population: str = "pop10") -> Path:
    folder = tmp_path / population
    shutil.copytree(PAPER_DATA / population, folder)
    return folder


def error_of(folder: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``morphevo cascade`` on a bad folder: it must exit 2 with a one-line error, no traceback."""
    assert main(["cascade", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    return err


def test_published_folders_load_with_their_layout():
    pop10 = read_steering_folder(PAPER_DATA / "pop10")
    pop50 = read_steering_folder(PAPER_DATA / "pop50")
    assert len(pop10.robots) == 8 and len(pop50.robots) == 9
    assert pop10.gains == GAINS == pop50.gains
    assert list(pop10.robots)[:2] == ["11297", "13556"]  # numeric order, not string order
    assert list(pop50.robots)[-1] == "101690"
    assert not pop10.has_heading and not pop10.has_s
    run = pop10.robots["20339"].runs[0.05]
    assert len(run.x) == 151 and run.t[0] == 0 and run.t[-1] == pytest.approx(30.0)
    np.testing.assert_allclose(run.theta, np.degrees(np.arctan2(run.y, run.x)), atol=1e-9)
    assert set(run.run_values) == {
        "energy_used_mean",
        "energy_used_max",
        "efficiency_mean",
        "efficiency_max",
        "fitness",
    }


def test_published_measures_match_the_worked_example():
    # docs/paper-notes.md section 7: robot 20339 is a straight chain of 29 hinges (n = 30, grid 32 x 3).
    measures = read_steering_folder(PAPER_DATA / "pop10").robots["20339"].measures
    assert measures["attachment_length_max"] == 1.0 and measures["attachment_length_std"] == 0.0
    assert measures["joint_brick_ratio"] == 1.0 and measures["branching"] == 0.0
    assert measures["coverage"] == pytest.approx(0.3125)
    assert measures["symmetry_incl_sum"] == pytest.approx(1.5142857)
    assert measures["surface"] == pytest.approx(0.3893130)


def test_writer_round_trip_of_one_run(tmp_path):
    write_synthetic_folder(tmp_path, with_s=True)
    data = read_steering_folder(tmp_path)
    assert list(data.robots) == ["1", "2", "3"] and data.gains == GAINS
    assert data.has_heading and data.has_s
    t, x, y, heading = arc(0.05)
    run = data.robots["1"].runs[0.05]
    assert np.array_equal(run.t, t) and np.array_equal(run.x, x) and np.array_equal(run.y, y)
    assert np.array_equal(run.heading, heading)
    assert np.array_equal(run.s, 0.05 * np.sin(t))
    assert np.array_equal(run.theta, np.degrees(np.arctan2(y, x)))
    assert data.robots["2"].measures == measures_of(2)
    assert (tmp_path / "1_-0.05_input_xy_theta_morphMeasures.csv").is_file()
    assert (tmp_path / "1_0_input_xy_theta_morphMeasures.csv").is_file()


def test_file_names_follow_the_published_layout():
    assert run_file_name("20339", 0.0) == "20339_0_input_xy_theta_morphMeasures.csv"
    assert run_file_name("20339", -0.0) == "20339_0_input_xy_theta_morphMeasures.csv"
    assert run_file_name("20339", -0.05) == "20339_-0.05_input_xy_theta_morphMeasures.csv"
    assert run_file_name("7", 0.05) == "7_0.05_input_xy_theta_morphMeasures.csv"


def test_replicates_have_their_own_file_names():
    assert run_file_name("20339", 0.0, 0) == "20339_0_input_xy_theta_morphMeasures.csv"
    assert run_file_name("20339", -0.05, 1) == "20339_-0.05_rep1_input_xy_theta_morphMeasures.csv"
    assert run_file_name("7", 0.05, replicate=12) == "7_0.05_rep12_input_xy_theta_morphMeasures.csv"
    for bad in (-1, True, 1.0):
        with pytest.raises(MorphevoError, match="replicate must be a whole number >= 0"):
            run_file_name("7", 0.05, bad)


def test_published_folders_have_one_replicate():
    data = read_steering_folder(PAPER_DATA / "pop50")
    assert data.replicates == 1
    for robot in data.robots.values():
        assert all(robot.replicates[gain] == (run,) for gain, run in robot.runs.items())


def write_replicated(folder: Path, count: int) -> Path:
    """Robots 1 and 2 at the paper's gains, ``count`` replicates each (replicate k a little faster)."""
    for robot_id in ("1", "2"):
        for gain in GAINS:
            for replicate in range(count):
                t, x, y, heading = arc(gain, speed=0.1 + 0.01 * replicate)
                arrays = {"t": t, "x": x, "y": y, "heading": heading}
                write_run(folder, robot_id, gain, replicate=replicate, measures=measures_of(1), **arrays)
    return folder


def test_replicated_folder_reads_every_replicate(tmp_path):
    data = read_steering_folder(write_replicated(tmp_path, 3))
    assert data.replicates == 3 and data.gains == GAINS
    assert (tmp_path / "2_0.05_rep2_input_xy_theta_morphMeasures.csv").is_file()
    runs = data.robots["2"].replicates[0.05]
    assert [run.replicate for run in runs] == [0, 1, 2] and runs[0] is data.robots["2"].runs[0.05]
    assert np.array_equal(runs[2].x, arc(0.05, speed=0.12)[1])


def test_replicate_names_and_gaps_are_refused(tmp_path, capsys):
    folder = write_replicated(tmp_path, 3)
    (folder / "1_0_rep1_input_xy_theta_morphMeasures.csv").unlink()
    err = error_of(folder, capsys)
    assert "robot 1 lacks replicate(s)" in err and "1_0_rep1_input_xy_theta_morphMeasures.csv" in err
    (folder / "1_0_rep1_input_xy_theta_morphMeasures.csv").write_text("x\n")
    (folder / "1_0_rep1_input_xy_theta_morphMeasures.csv").rename(
        folder / "1_0_rep01_input_xy_theta_morphMeasures.csv"
    )
    assert "without leading zeros" in error_of(folder, capsys)
    (folder / "1_0_rep01_input_xy_theta_morphMeasures.csv").rename(
        folder / "1_0_rep0_input_xy_theta_morphMeasures.csv"
    )
    assert "replicate 0 has no _rep part" in error_of(folder, capsys)


@pytest.mark.parametrize(
    ("change", "arguments"),
    [
        ("measures", {"measures": {"coverage": 0.5}}),
        ("robot id", {"robot_id": "a_b"}),
        ("length", {"x": np.zeros(3)}),
        ("finite", {"y": np.full(151, np.nan)}),
        ("order", {"t": np.zeros(151)}),
        ("replicate", {"replicate": -1}),
    ],
)
def test_writer_rejects_bad_arrays(tmp_path, change, arguments):
    t, x, y, heading = arc(0.0)
    kwargs = {"robot_id": "9", "t": t, "x": x, "y": y, "heading": heading, "measures": measures_of(9)}
    kwargs.update(arguments)
    robot_id = kwargs.pop("robot_id")
    with pytest.raises(MorphevoError):
        write_run(tmp_path, robot_id, 0.0, **kwargs)
    assert not list(tmp_path.iterdir())


def test_missing_gain_names_the_missing_file(tmp_path, capsys):
    folder = copy_published(tmp_path)
    (folder / "13556_0.05_input_xy_theta_morphMeasures.csv").unlink()
    err = error_of(folder, capsys)
    assert "robot 13556 lacks a gain" in err and "13556_0.05_input_xy_theta_morphMeasures.csv" in err


def test_folder_without_the_zero_gain_is_refused(tmp_path, capsys):
    folder = copy_published(tmp_path)
    for path in folder.glob("*_0_input_xy_theta_morphMeasures.csv"):
        path.unlink()
    assert "need a zero gain" in error_of(folder, capsys)


def test_measures_that_differ_between_one_robots_files(tmp_path, capsys):
    folder = copy_published(tmp_path)
    path = folder / "20338_0.05_input_xy_theta_morphMeasures.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    column = header.index("coverage")
    rows = [line.split(",") for line in lines[1:]]
    for row in rows:
        row[column] = "0.123"
    path.write_text("\n".join([lines[0], *(",".join(row) for row in rows)]) + "\n")
    err = error_of(folder, capsys)
    assert path.name in err and "coverage" in err and "differ" in err


def test_lengths_that_differ(tmp_path, capsys):
    folder = copy_published(tmp_path)
    path = folder / "18071_-0.05_input_xy_theta_morphMeasures.csv"
    path.write_text("\n".join(path.read_text().splitlines()[:-5]) + "\n")
    err = error_of(folder, capsys)
    assert path.name in err and "146 samples" in err


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda text: "", "empty file"),
        (lambda text: text.splitlines()[0] + "\n", "no samples"),
        (lambda text: text.replace("x,y,theta", "x,why,theta", 1), "missing column(s) ['y']"),
        (lambda text: text.replace("\n", "\nabc,", 2).replace("\nabc,", "\n", 1), "fields"),
        (lambda text: text.replace("0.0,0.0,0.0", "0.0,zero,0.0", 1), "'zero' is not a number"),
        (lambda text: text.replace("0.0,0.0,0.0", "0.0,inf,0.0", 1), "is not finite"),
        (lambda text: text.replace("x,y,theta", "x,x,theta", 1), "more than once"),
    ],
)
def test_malformed_csv_names_the_file(tmp_path, capsys, corrupt, message):
    folder = copy_published(tmp_path)
    path = folder / "20339_0_input_xy_theta_morphMeasures.csv"
    path.write_text(corrupt(path.read_text()))
    err = error_of(folder, capsys)
    assert path.name in err and message in err


def test_bad_names_and_folders(tmp_path, capsys):
    assert "nowhere: does not exist" in error_of(tmp_path / "nowhere", capsys)
    (tmp_path / "a-file").write_text("x\n")
    assert "a-file: not a folder" in error_of(tmp_path / "a-file", capsys)
    (tmp_path / "a-file").unlink()
    assert "no *_input_xy_theta_morphMeasures.csv files" in error_of(tmp_path, capsys)
    (tmp_path / "1_zero_input_xy_theta_morphMeasures.csv").write_text("x\n")
    assert "is not a finite number" in error_of(tmp_path, capsys)
    (tmp_path / "1_zero_input_xy_theta_morphMeasures.csv").unlink()
    (tmp_path / "1_2_3_input_xy_theta_morphMeasures.csv").write_text("x\n")
    assert "name is not <robot id>_<gain>" in error_of(tmp_path, capsys)


def test_two_files_for_one_gain(tmp_path, capsys):
    folder = write_synthetic_folder(tmp_path)
    shutil.copy(
        folder / "1_0_input_xy_theta_morphMeasures.csv", folder / "1_0.0_input_xy_theta_morphMeasures.csv"
    )
    err = error_of(folder, capsys)
    assert "a second file for robot 1, gain 0 and replicate 0" in err and "1_0_input" in err


def test_heading_present_in_some_files_only(tmp_path, capsys):
    folder = write_synthetic_folder(tmp_path)
    published = PAPER_DATA / "pop10" / "20339_0.05_input_xy_theta_morphMeasures.csv"
    shutil.copy(published, folder / "3_0.05_input_xy_theta_morphMeasures.csv")
    assert "3_0.05_input_xy_theta_morphMeasures.csv" in error_of(folder, capsys)


_finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, width=64)
_gain = st.floats(min_value=-10, max_value=10, allow_nan=False).filter(lambda g: g != 0)


@st.composite
def steering_folders(draw, min_replicates: int = 1, max_replicates: int = 3):
    """Random small folders: robots -> gains -> one array set per replicate, plus whether s is recorded."""
    negative = draw(st.lists(_gain.map(lambda g: -abs(g)), min_size=1, max_size=2, unique=True))
    positive = draw(st.lists(_gain.map(abs), min_size=1, max_size=2, unique=True))
    gains = sorted({*negative, 0.0, *positive})
    n = draw(st.integers(1, 6))
    count = draw(st.integers(min_replicates, max_replicates))
    robot_ids = draw(
        st.lists(st.from_regex(r"[A-Za-z0-9-]{1,6}", fullmatch=True), min_size=1, max_size=3, unique=True)
    )
    with_s = draw(st.booleans())
    robots = {}
    for robot_id in robot_ids:
        measures = dict(zip(PAPER_MEASURES, draw(st.lists(_finite, min_size=9, max_size=9)), strict=True))
        runs = {}
        for gain in gains:
            runs[gain] = []
            for _ in range(count):
                steps = draw(st.lists(st.floats(0.01, 10), min_size=n - 1, max_size=n - 1))
                arrays = {
                    name: np.array(draw(st.lists(_finite, min_size=n, max_size=n)))
                    for name in ("x", "y", "heading", *(["s"] if with_s else []))
                }
                runs[gain].append({"t": np.concatenate([[0.0], np.cumsum(steps)]), **arrays})
        robots[robot_id] = (measures, runs)
    return robots


def _write(folder: Path, robots) -> None:
    for robot_id, (measures, runs) in robots.items():
        for gain, replicates in runs.items():
            for replicate, arrays in enumerate(replicates):
                write_run(folder, robot_id, gain, replicate=replicate, measures=measures, **arrays)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(robots=steering_folders())
def test_written_folders_round_trip(tmp_path_factory, robots):
    folder = tmp_path_factory.mktemp("round-trip")
    _write(folder, robots)
    data = read_steering_folder(folder)
    assert set(data.robots) == set(robots)
    count = len(next(iter(robots.values()))[1][0.0])
    assert data.replicates == count
    for robot_id, (measures, runs) in robots.items():
        loaded = data.robots[robot_id]
        assert loaded.measures == measures and tuple(loaded.runs) == data.gains == tuple(sorted(runs))
        assert tuple(loaded.replicates) == data.gains
        for gain, replicates in runs.items():
            assert len(loaded.replicates[gain]) == count and loaded.replicates[gain][0] is loaded.runs[gain]
            for replicate, (run, arrays) in enumerate(zip(loaded.replicates[gain], replicates, strict=True)):
                assert run.replicate == replicate and run.gain == gain
                for name, values in arrays.items():
                    assert np.array_equal(getattr(run, name), values), name
                assert np.array_equal(run.theta, np.degrees(np.arctan2(arrays["y"], arrays["x"])))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(robots=steering_folders(min_replicates=2), which=st.integers(0, 1000))
def test_any_missing_file_of_a_replicated_folder_is_named(tmp_path_factory, robots, which):
    folder = tmp_path_factory.mktemp("missing")
    _write(folder, robots)
    files = sorted(folder.iterdir())
    path = files[which % len(files)]
    path.unlink()
    with pytest.raises(MorphevoError, match=re.escape(str(path))):
        read_steering_folder(folder)


_corruptions = st.sampled_from(["truncate", "byte", "drop line", "insert"])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    robots=steering_folders(),
    how=_corruptions,
    where=st.floats(0, 1, exclude_max=True),
    junk=st.binary(min_size=1, max_size=8),
    which=st.integers(0, 100),
)
def test_corrupted_files_give_morphevo_errors_only(tmp_path_factory, robots, how, where, junk, which):
    folder = tmp_path_factory.mktemp("corrupt")
    _write(folder, robots)
    files = sorted(folder.iterdir())
    path = files[which % len(files)]
    content = path.read_bytes()
    at = int(where * len(content))
    if how == "truncate":
        content = content[:at]
    elif how == "byte":
        content = content[:at] + junk[:1] + content[at + 1 :]
    elif how == "drop line":
        lines = content.split(b"\n")
        del lines[int(where * len(lines))]
        content = b"\n".join(lines)
    else:
        content = content[:at] + junk + content[at:]
    path.write_bytes(content)
    try:
        read_steering_folder(folder)
    except MorphevoError as exc:
        assert str(folder) in str(exc)
