"""The body commands: simulate, export-mjcf, draw, video, view, bodies; bad input ends with exit 2."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import imageio_ffmpeg
import matplotlib.image
import mujoco
import numpy as np
import pytest
from matplotlib.figure import Figure

from morphevo.body.draw import draw_body
from morphevo.body.io import standard_body, standard_body_names
from morphevo.body.mjcf import layout
from morphevo.cli import main
from morphevo.sim.trajectory import Trajectory


def _morphevo(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-c", "import sys; from morphevo.cli import main; sys.exit(main())", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


def test_simulate_writes_the_trajectory_csv(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    assert main(["simulate", "spider", "--seed", "3", "--duration", "2", "--out", str(out)]) == 0
    assert "fitness" in capsys.readouterr().out
    rows = list(csv.reader(out.open()))
    assert rows[0] == ["t", "x", "y", "z", "heading", "theta"]  # a sine brain reports no s
    assert len(rows) == 1 + 11
    trajectory = Trajectory.from_csv(out)
    assert trajectory.t[-1] == 2.0 and trajectory.fitness > 0
    again = tmp_path / "again.csv"
    main(["simulate", "spider", "--seed", "3", "--duration", "2", "--out", str(again)])
    assert again.read_text() == out.read_text()


_BAD_BODIES = [
    ("this is not json", "not valid JSON"),
    ({"type": "core", "children": {"front": {"type": "wheel"}}}, "core/front: unknown module type 'wheel'"),
    ({"type": "core", "children": {"up": {"type": "brick"}}}, "core: a core has no face 'up'"),
    (
        {"type": "core", "children": {"front": {"type": "brick", "children": {"right": {"type": "brick",
         "children": {"right": {"type": "brick"}}}}}}},
        "core/front/right/right: brick overlaps core in grid cell (1, 1)",
    ),
    (
        {"type": "core", "children": {"back": {"type": "brick", "rotation": 270, "children": {
            "right": {"type": "brick"}}}}},
        "core/back/right: brick leaves the core's horizontal plane",
    ),
]  # fmt: skip


def _write(tmp_path, content) -> str:
    path = tmp_path / "body.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return str(path)


@pytest.mark.parametrize(("content", "message"), _BAD_BODIES)
def test_simulate_refuses_a_bad_body_file_with_exit_2(tmp_path, capsys, content, message):
    path = _write(tmp_path, content)
    assert main(["simulate", path, "--duration", "0.2", "--out", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: ") and message in err
    assert not (tmp_path / "t.csv").exists()


def test_the_installed_command_refuses_a_bad_body_file_without_a_traceback(tmp_path):
    content, message = _BAD_BODIES[3]
    path = _write(tmp_path, content)
    result = _morphevo("simulate", path, "--out", str(tmp_path / "t.csv"))
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: {path}: ") and message in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "octopus", "--out", "t.csv"], "standard bodies: "),
        (["simulate", "gecko", "--duration", "0.3", "--out", "t.csv"], "not a positive multiple of 0.2 s"),
        (
            ["simulate", "gecko", "--duration", "0.2", "--out", "no/such/dir/t.csv"],
            "cannot write no/such/dir/t.csv: the folder no/such/dir does not exist",
        ),
        (["export-mjcf", "gecko", "--out", "no/such/dir/g.xml"], "cannot write"),
        (["video", "gecko", "--out", "walk.avi"], "a video must end in .mp4 or .gif"),
        (["video", "gecko", "--width", "33", "--out", "w.mp4"], "an MP4 (H.264, 4:2:0) needs an even width"),
        (["video", "gecko", "--duration", "0.3", "--out", "w.mp4"], "not a positive multiple of 0.2 s"),
        (["video", "gecko", "--width", "1921", "--out", "w.mp4"], "1,921 is above the limit of 1,920"),
    ],
)
def test_bad_options_end_with_exit_2_and_a_message(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing written, not even an empty video


def test_an_unknown_physics_preset_is_an_argparse_error(capsys):
    assert main(["simulate", "gecko", "--physics", "fast", "--out", "t.csv"]) == 2
    assert capsys.readouterr().err.startswith("error: argument --physics: invalid choice: 'fast'")


def test_export_mjcf_writes_xml_that_mujoco_loads(tmp_path):
    out = tmp_path / "spider.xml"
    assert main(["export-mjcf", "spider", "--out", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nu == len(standard_body("spider").hinges)


def test_draw_writes_a_top_view_png(tmp_path):
    out = tmp_path / "gecko.png"
    assert main(["draw", "gecko", "--out", str(out)]) == 0
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 300 and image.shape[1] > 300 and image.std() > 0.05


def test_draw_body_draws_every_box_and_marks_each_hinge_axis_by_kind():
    figure = Figure()
    axes = figure.subplots(1, len(standard_body_names()))
    for ax, name in zip(axes, standard_body_names(), strict=True):
        body = standard_body(name)
        draw_body(body, ax, title=name, legend=False)
        assert len(ax.patches) == len(layout(body).parts)
        lifting = sum(not h.bends_in_plane for h in body.hinges)
        bars = [line for line in ax.lines if len(line.get_xdata()) == 2]
        circles = [line for line in ax.lines if line.get_marker() == "o"]
        assert len(bars) == lifting and len(circles) == len(body.hinges) - lifting
        assert [t.get_text() for t in ax.texts] == [str(i) for i in range(len(body.hinges))]
        assert ax.get_title() == name


def test_draw_render_writes_an_offscreen_mujoco_picture(tmp_path, offscreen_gl):
    out = tmp_path / "render.png"
    assert main(["draw", "spider", "--render", "--width", "160", "--height", "120", "--out", str(out)]) == 0
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (120, 160)
    red = (image[..., 0] > 0.6) & (image[..., 1] < 0.35)  # the core's colour is in the picture
    assert red.sum() > 20


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_video_writes_one_frame_per_control_tick(tmp_path, offscreen_gl, suffix):
    out = tmp_path / f"walk{suffix}"
    args = ["video", "gecko", "--duration", "0.4", "--width", "96", "--height", "64", "--out", str(out)]
    assert main(args) == 0
    frames = imageio_ffmpeg.read_frames(str(out))  # decoded by the wheel's FFmpeg: no ffprobe needed
    meta = next(frames)
    pictures = np.stack([np.frombuffer(f, np.uint8).reshape(64, 96, 3) for f in frames])
    assert meta["size"] == (96, 64) and len(pictures) == 9  # 0.4 s at 20 fps and the final state
    red = (pictures[..., 0] > 150) & (pictures[..., 1] < 90)  # the core, in every frame
    assert red.sum(axis=(1, 2)).min() > 10
    assert np.abs(np.diff(pictures.astype(int), axis=0)).max() > 0  # the gecko moves


def test_view_without_a_display_says_so_with_exit_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "gecko"]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "morphevo video" in err


def test_bodies_lists_the_standard_bodies(capsys):
    assert main(["bodies"]) == 0
    out = capsys.readouterr().out
    for name in standard_body_names():
        assert name in out


def test_simulate_a_genome_uses_its_own_brain(tmp_path, capsys):
    genome = tmp_path / "genome.json"
    assert main(["random-genome", "--seed", "1", "--out", str(genome)]) == 0
    out = tmp_path / "traj.csv"
    assert main(["simulate", str(genome), "--duration", "1", "--out", str(out)]) == 0
    trajectory = Trajectory.from_csv(out)
    assert len(trajectory.t) == 6 and np.all(np.isfinite(trajectory.x))
