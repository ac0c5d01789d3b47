"""Dose-response: effect on the turning rate and displacement kept against the gain, figure and command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from matplotlib.image import imread

from morphevo.analysis.dose import displacement_kept, dose_response, plot_dose_response
from morphevo.analysis.trajectories import read_steering_folder, write_run
from morphevo.cli import main
from morphevo.errors import MorphevoError
from tests.conftest import PAPER_DATA, arc, measures_of

GAINS = (-0.1, -0.05, 0.0, 0.05, 0.1)


def planted(gain: float, replicate: int) -> tuple[float, float]:
    """Robot 7 turns 60 deg/s per unit gain and slows by 4 |gain|; replicate k adds 0.2 k deg/s and
    0.002 k m/s. Turn rate (rad/s) and speed (m/s)."""
    return math.radians(60 * gain + 0.2 * replicate), 0.1 * (1 - 4 * abs(gain)) + 0.002 * replicate


def chord(turn: float, speed: float, duration: float = 30.0) -> float:
    """Start-to-end distance of an arc: 2 (v / w) |sin(w T / 2)|."""
    return abs(2 * speed / turn * math.sin(turn * duration / 2)) if turn else speed * duration


def write_dose_folder(folder, replicates: int = 4):
    for gain in GAINS:
        for replicate in range(replicates):
            t, x, y, heading = arc(*planted(gain, replicate))
            arrays = {"t": t, "x": x, "y": y, "heading": heading}
            write_run(folder, "7", gain, replicate=replicate, measures=measures_of(7), **arrays)
    return folder


def test_dose_response_of_a_planted_steering(tmp_path):
    [result] = dose_response(read_steering_folder(write_dose_folder(tmp_path)))
    assert result.robot_id == "7" and [p.gain for p in result.points] == list(GAINS)
    for point in result.points:
        assert point.effect == pytest.approx(60 * point.gain, abs=0.05)
        assert point.effect_low <= point.effect <= point.effect_high
        moved = [chord(*planted(point.gain, k)) for k in range(4)]
        assert point.kept == pytest.approx(
            np.mean(moved) / np.mean([chord(*planted(0.0, k)) for k in range(4)])
        )
        assert point.kept_low <= point.kept <= point.kept_high
    zero = result.points[2]
    assert (zero.effect, zero.p, zero.kept, zero.kept_low, zero.kept_high) == (0.0, 1.0, 1.0, 1.0, 1.0)
    assert result.points[0].p < 1e-6


def test_displacement_kept_and_its_interval():
    steered, zero = [0.4, 0.6, 0.5], [1.0, 1.2, 0.8, 1.0]
    ratio, low, high = displacement_kept(steered, zero)
    assert ratio == pytest.approx(0.5)
    assert low < 0.5 < high and math.log(high / ratio) == pytest.approx(
        math.log(ratio / low)
    )  # symmetric in log
    assert displacement_kept([0.0, 0.0], [1.0, 1.0])[0] == 0.0
    assert math.isnan(displacement_kept([1.0, 1.0], [0.0, 0.0])[0])
    with pytest.raises(MorphevoError, match=">= 2 replicates"):
        displacement_kept([1.0], [1.0, 1.0])


def test_figure_and_command(tmp_path, capsys):
    folder = write_dose_folder(tmp_path / "runs")
    results = dose_response(read_steering_folder(folder))
    figure = plot_dose_response(results, tmp_path / "dose.png", "planted")
    assert imread(tmp_path / "dose.png").shape[2] in (3, 4)
    left, right = figure.axes
    assert "turning rate" in left.get_ylabel() and "displacement kept" in right.get_ylabel()
    assert "robot 7" in [t.get_text() for t in left.get_legend().get_texts()]
    out = tmp_path / "fig" / "dose.png"
    assert main(["dose-response", str(folder), "--out", str(out), "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert out.is_file() and document["robots"][0]["robot"] == "7"
    points = document["robots"][0]["points"]
    assert [p["gain"] for p in points] == list(GAINS) and points[-1]["effect"] == pytest.approx(6.0, abs=0.05)
    assert main(["dose-response", str(folder)]) == 0
    assert "| 7 | 0.1 | +6.00 [" in capsys.readouterr().out


def test_one_run_per_gain_has_no_dose_response(capsys):
    assert main(["dose-response", str(PAPER_DATA / "pop10")]) == 2
    assert "a dose-response needs replicates" in capsys.readouterr().err


def test_plot_of_many_robots_keeps_them_apart(tmp_path):
    folder = tmp_path / "runs"
    for robot in range(10):
        for gain in (-0.05, 0.0, 0.05):
            for replicate in range(2):
                t, x, y, heading = arc(math.radians(robot * gain + 0.1 * replicate))
                arrays = {"t": t, "x": x, "y": y, "heading": heading}
                write_run(folder, robot, gain, replicate=replicate, measures=measures_of(robot), **arrays)
    figure = plot_dose_response(dose_response(read_steering_folder(folder)), tmp_path / "many.png")
    effects, kept = ([bars.lines[0] for bars in axes.containers] for axes in figure.axes)
    assert len({(line.get_color(), line.get_marker()) for line in effects}) == len(effects) == 10
    assert len({line.get_xdata()[0] for line in effects}) == 10  # side by side, not on top of each other
    assert np.isfinite([line.get_ydata() for line in kept]).all()
    legend = [text.get_text() for text in figure.axes[0].get_legend().get_texts()]
    assert [f"robot {robot}" for robot in range(10)] == [
        label for label in legend if label.startswith("robot")
    ]
