"""Steering figures: each function saves a readable PNG of the data it is given and returns the Figure."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib import image as mpimg

from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.study.figures import (
    plot_cascade,
    plot_paths,
    plot_robot_correlations,
    plot_sensory_input,
    steering_figures,
)
from morphevo.study.statistics import correlation_cascade, robot_correlations
from morphevo.study.trajectories import read_steering_folder
from tests.conftest import PAPER_DATA, write_synthetic_folder


def picture(path) -> np.ndarray:
    """The PNG's pixels; it must show more than one colour."""
    pixels = mpimg.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 200 and pixels.shape[1] > 200
    assert np.unique(pixels.reshape(-1, pixels.shape[2]), axis=0).shape[0] > 10
    return pixels


@pytest.fixture
def synthetic(tmp_path):
    return read_steering_folder(write_synthetic_folder(tmp_path / "runs", with_s=True))


def test_paths_show_every_gain_of_every_robot(synthetic, tmp_path):
    fig = plot_paths(synthetic, tmp_path / "paths.png", title="synthetic")
    picture(tmp_path / "paths.png")
    assert len(fig.axes) == 2 * len(synthetic.robots)
    xy, angle = fig.axes[0], fig.axes[1]
    run = synthetic.robots["1"].runs[0.05]
    lines = [line for line in xy.get_lines() if len(line.get_xdata()) == len(run.x)]
    assert len(lines) == len(synthetic.gains)
    assert any(np.array_equal(line.get_xdata(), run.x) for line in lines)
    assert len(angle.get_lines()) == len(synthetic.gains)
    assert xy.get_title() == "robot 1"


def test_theta_lines_break_where_the_angle_wraps(tmp_path):
    data = read_steering_folder(PAPER_DATA / "pop10")
    fig = plot_paths(data, tmp_path / "paths.png")
    angle = fig.axes[1]  # robot 11297: its positive-gain theta crosses +-180
    plotted = [np.asarray(line.get_ydata(), dtype=float) for line in angle.get_lines()]
    assert any(np.isnan(y).any() for y in plotted)
    for y in plotted:
        finite_steps = np.abs(np.diff(y))
        assert np.nanmax(finite_steps) <= 180


def test_robot_correlation_bars_are_the_correlations(synthetic, tmp_path):
    fig = plot_robot_correlations(synthetic, tmp_path / "correlations.png", encoding="numeric")
    picture(tmp_path / "correlations.png")
    ax = fig.axes[0]
    heights = [patch.get_height() for patch in ax.patches]
    correlations = robot_correlations(synthetic)
    expected = [
        correlations[r][m]
        for m in ("final_x", "final_y", "final_theta", "final_heading")
        for r in correlations
    ]
    assert heights == pytest.approx(expected, nan_ok=True)


def test_cascade_figure_annotates_table_i(tmp_path):
    table = correlation_cascade(read_steering_folder(PAPER_DATA / "pop10"), "paper")
    fig = plot_cascade(table, tmp_path / "cascade.png")
    picture(tmp_path / "cascade.png")
    texts = {text.get_text() for text in fig.axes[0].texts}
    assert "0.886" in texts and "-0.804" in texts and len(texts) == 27


def test_sensory_input_figure_needs_s(synthetic, tmp_path):
    fig = plot_sensory_input(synthetic, tmp_path / "s.png")
    picture(tmp_path / "s.png")
    assert len(fig.axes) == len(synthetic.robots)
    with pytest.raises(MorphevoError, match="no 's' column"):
        plot_sensory_input(read_steering_folder(PAPER_DATA / "pop50"), tmp_path / "none.png")


def test_steering_figures_writes_every_file(synthetic, tmp_path):
    written = steering_figures(synthetic, tmp_path / "out", rng=np.random.default_rng(0))
    assert set(written) >= {"paths", "robot_correlations", "cascade", "sensory_input", "cascade_json"}
    for path in written.values():
        assert path.is_file() and path.stat().st_size > 0
    columns = json.loads(written["cascade_json"].read_text())["coverage"]
    assert list(columns) == ["final_x", "final_y", "final_theta", "final_heading"]


def test_steering_figures_command(tmp_path, capsys):
    assert main(["steering-figures", str(PAPER_DATA / "pop50"), "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out.split()
    assert str(tmp_path / "figs" / "paths.png") in printed
    assert not (tmp_path / "figs" / "sensory-input.png").exists()  # the published data carry no s
    picture(tmp_path / "figs" / "robot-correlations.png")
    assert main(["steering-figures", str(tmp_path / "missing"), "--out", str(tmp_path / "x")]) == 2
    assert "missing: does not exist" in capsys.readouterr().err
