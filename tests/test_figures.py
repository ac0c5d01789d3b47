"""Steering figures: each function saves a readable PNG of the data it is given and returns the Figure."""

from __future__ import annotations

import json

import matplotlib.colors
import numpy as np
import pytest
from matplotlib import image as mpimg

from morphevo.analysis.statistics import correlation_cascade, robot_correlations
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.body.modules import ActiveHinge, Brick, Core
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.report.figures import (
    DPI,
    GAIN_STYLES,
    METRIC_STYLES,
    MIN_ROBOTS_FOR_INTERVAL,
    plot_cascade,
    plot_paths,
    plot_robot_correlations,
    plot_sensory_input,
    steering_figures,
    two_robot_share,
)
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
    assert xy.get_title() == "robot 1: path"
    # Every panel has a legend; the path's names every gain, the start and the end markers.
    assert all(ax.get_legend() is not None for ax in fig.axes)
    labels = [t.get_text() for t in xy.get_legend().get_texts()]
    assert labels == [f"gain {g:g}" for g in synthetic.gains] + ["start", "end (gain's colour)"]
    starts = [line for line in xy.get_lines() if line.get_marker() == "+"]
    assert len(starts) == 1 and starts[0].get_xdata()[0] == run.x[0]
    assert fig.get_size_inches()[0] * DPI <= 1100  # shown at full size in the report


def test_theta_lines_break_where_the_angle_wraps(tmp_path):
    data = read_steering_folder(PAPER_DATA / "pop10")
    fig = plot_paths(data, tmp_path / "paths.png")
    angle = fig.axes[1]  # robot 11297: its positive-gain theta crosses +-180
    plotted = [np.asarray(line.get_ydata(), dtype=float) for line in angle.get_lines()]
    assert any(np.isnan(y).any() for y in plotted)
    for y in plotted:
        finite_steps = np.abs(np.diff(y))
        assert np.nanmax(finite_steps) <= 180


# Machado, Oliveira and Fernandes (2009): simulated dichromacy (severity 1) on linear RGB.
_DICHROMACY = {
    "protanopia": [
        [0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]
    ],
    "deuteranopia": [
        [0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]
    ],
    "tritanopia": [
        [1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]
    ],
}  # fmt: skip


def _lab(rgb: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (D65) of linear RGB rows."""
    xyz = rgb @ np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]).T
    f = np.cbrt(np.clip(xyz / [0.95047, 1.0, 1.08883], 0, None))
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], axis=1)


def _least_difference(colours) -> float:
    """The smallest CIE76 colour difference of any two colours, seen normally or with any dichromacy."""
    srgb = np.array([matplotlib.colors.to_rgb(c) for c in colours])
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    views = [linear, *(np.clip(linear @ np.array(m).T, 0, 1) for m in _DICHROMACY.values())]
    lab = [_lab(v) for v in views]
    pairs = [(i, j) for i in range(len(colours)) for j in range(i + 1, len(colours))]
    return min(float(np.linalg.norm(v[i] - v[j])) for v in lab for i, j in pairs)


def test_colours_are_told_apart_with_colour_blindness():
    # 20 CIE76 units: plainly different colours, for lines as for patches.
    assert _least_difference([colour for colour, _ in GAIN_STYLES.values()]) > 20
    assert _least_difference([colour for colour, _ in METRIC_STYLES.values()]) > 20
    assert _least_difference([Core.COLOR, Brick.COLOR, ActiveHinge.COLOR]) > 20
    # Red against green is not (deuteranopia): this check can fail.
    assert _least_difference(["#D62728", "#2CA02C"]) < 20
    # Line styles tell the gains apart without colour too.
    assert len({style for _, style in GAIN_STYLES.values()}) == len(GAIN_STYLES)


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
    # With intervals over 8 robots (>= 6) nothing is flagged; over 3 robots every interval is.
    table = correlation_cascade(
        read_steering_folder(PAPER_DATA / "pop10"), "paper", rng=np.random.default_rng(0)
    )
    texts = [text.get_text() for text in plot_cascade(table, tmp_path / "c8.png").axes[0].texts]
    assert all("[" in t and not t.endswith("†") for t in texts if t != "n/a")


def test_small_intervals_are_flagged(synthetic, tmp_path):
    assert len(synthetic.robots) < MIN_ROBOTS_FOR_INTERVAL
    assert two_robot_share(5) > 0.05 > 0.025 > two_robot_share(MIN_ROBOTS_FOR_INTERVAL)
    table = correlation_cascade(synthetic, rng=np.random.default_rng(0))
    fig = plot_cascade(table, tmp_path / "cascade.png")
    texts = [text.get_text() for text in fig.axes[0].texts]
    assert all(t.endswith("]†") for t in texts if "[" in t) and any("[" in t for t in texts)
    assert "uninformative" in fig.get_supxlabel()


def test_sensory_input_figure_needs_s(synthetic, tmp_path):
    fig = plot_sensory_input(synthetic, tmp_path / "s.png")
    picture(tmp_path / "s.png")
    assert len(fig.axes) == len(synthetic.robots)
    for ax in fig.axes:
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels == [f"gain {g:g}" for g in synthetic.gains] + ["mean of s", "mean ± std"]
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
