"""``morphevo cpg-demo``, ``morphevo cpg-sweep`` and ``morphevo simulate --controller cpg``."""

import csv
import math
import subprocess
import sys

import numpy as np
import pytest

from morphevo.brain.demo import run_oscillator, stopping_threshold
from morphevo.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_cpg_demo_writes_the_oscillation_and_its_plot(tmp_path, capsys):
    out_csv, out_png = tmp_path / "osc.csv", tmp_path / "osc.png"
    argv = ["cpg-demo", "--omega", "6.283", "--amplitude", "1", "--s", "-0.1", "--duration", "20"]
    assert main([*argv, "--dt", "0.02", "--out-csv", str(out_csv), "--out-png", str(out_png)]) == 0
    assert "1001 samples" in capsys.readouterr().out
    rows = _rows(out_csv)
    assert list(rows[0]) == ["t", "x", "y"] and len(rows) == 1001
    expected = run_oscillator(6.283, 1.0, 0.1, 0.1, s=-0.1, duration=20.0, dt=0.02)
    np.testing.assert_allclose([float(r["x"]) for r in rows], expected.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose([float(r["t"]) for r in rows], expected.t, rtol=1e-9, atol=1e-12)
    assert out_png.read_bytes().startswith(PNG_MAGIC)


def test_cpg_demo_defaults_to_the_papers_fig_1_oscillator(tmp_path):
    out_csv = tmp_path / "fig1.csv"
    assert main(["cpg-demo", "--out-csv", str(out_csv)]) == 0
    rows = _rows(out_csv)
    assert (float(rows[0]["x"]), float(rows[0]["y"])) == (0.1, 0.1)
    assert float(rows[-1]["t"]) == pytest.approx(30.0) and len(rows) == 3001


def test_cpg_sweep_reports_the_threshold_and_the_amplitude_vanishes_beyond_it(tmp_path, capsys):
    out_csv, out_png = tmp_path / "sweep.csv", tmp_path / "sweep.png"
    argv = ["cpg-sweep", "--points", "9", "--out-png", str(out_png), "--out-csv", str(out_csv)]
    assert main(argv) == 0
    threshold = stopping_threshold(0.122, 0.31415 / 2, 0.1)
    out = capsys.readouterr().out
    assert f"|s| = {threshold:.6g}" in out and "7.4" in out
    rows = _rows(out_csv)
    s = np.array([float(r["s"]) for r in rows])
    amplitude = np.array([float(r["amplitude"]) for r in rows])
    np.testing.assert_allclose(s, np.linspace(-2 * threshold, 2 * threshold, 9))
    assert np.all(amplitude[np.abs(s) > 1.2 * threshold] < 1e-4)
    assert np.all(amplitude[np.abs(s) < 0.8 * threshold] > 0.05)
    assert out_png.read_bytes().startswith(PNG_MAGIC)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["cpg-demo", "--omega", "0"], "omega"),
        (["cpg-demo", "--omega", "-0.5"], "omega"),
        (["cpg-demo", "--amplitude", "-1"], "amplitude"),
        (["cpg-demo", "--t-on", "10", "--t-off", "5"], "t_off"),
        (["cpg-demo", "--dt", "0"], "dt"),
        (["cpg-sweep", "--lam", "0"], "lam"),
        (["cpg-sweep", "--amplitude", "0"], "amplitude"),
    ],
)
def test_bad_oscillator_options_exit_2_with_a_message(tmp_path, capsys, argv, message):
    out = (
        ["--out-csv", str(tmp_path / "f.csv")]
        if argv[0] == "cpg-demo"
        else ["--out-png", str(tmp_path / "f.png")]
    )
    assert main([*argv, *out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err


def test_an_unwritable_output_exits_2(tmp_path, capsys):
    assert main(["cpg-demo", "--out-csv", str(tmp_path / "missing" / "f.csv")]) == 2
    assert "cannot write" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["nan", "inf", "abc"])
def test_non_numbers_are_refused_by_the_parser_with_exit_2(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as exit_:
        main(["cpg-sweep", "--omega", value, "--out-png", str(tmp_path / "f.png")])
    assert exit_.value.code == 2 and "--omega" in capsys.readouterr().err


def test_a_bad_option_exits_2_without_a_traceback_from_a_subprocess(tmp_path):
    command = [sys.executable, "-c", "import sys; from morphevo.cli import main; sys.exit(main())"]
    result = subprocess.run(
        [*command, "cpg-demo", "--amplitude", "-2", "--out-csv", str(tmp_path / "f.csv")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert "error: amplitude" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "f.csv").exists()


def test_simulate_with_a_cpg_brain_writes_s(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    argv = ["simulate", "spider", "--controller", "cpg", "--gain", "0.05", "--input-joint", "2"]
    assert main([*argv, "--duration", "2", "--seed", "4", "--out", str(out)]) == 0
    rows = _rows(out)
    s = np.array([float(r["s"]) for r in rows])
    assert len(rows) == 11 and np.all(np.isfinite(s[1:])) and np.abs(s).max() > 0
    assert math.hypot(float(rows[-1]["x"]), float(rows[-1]["y"])) > 0


def test_simulate_with_a_hinge_that_does_not_exist_exits_2(tmp_path, capsys):
    argv = [
        "simulate",
        "spider",
        "--controller",
        "cpg",
        "--input-joint",
        "8",
        "--out",
        str(tmp_path / "t.csv"),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "input_hinge 8 does not exist" in err and "8 hinge" in err


def _window_mean_x(rows, t_on, t_off):
    """Mean of x over whole 0.6 s periods inside [t_on, t_off) (the paper-code oscillator's 12 ticks)."""
    t = np.array([float(r["t"]) for r in rows])
    x = np.array([float(r["x"]) for r in rows])
    inside = x[(t >= t_on + 1.0) & (t < t_off - 1e-9)]
    return inside[: len(inside) // 12 * 12].mean()


def test_cpg_demo_runs_the_authors_map_with_fig_2s_input_window(tmp_path, capsys):
    runs = {}
    for s in (0.1, 0.0, -0.1):
        out_csv = tmp_path / f"fig2_{s}.csv"
        assert main(["cpg-demo", "--dynamics", "paper-code", "--s", str(s), "--out-csv", str(out_csv)]) == 0
        runs[s] = _rows(out_csv)
    assert "601 samples" in capsys.readouterr().out  # one row per 0.05 s tick over 30 s
    rows = runs[0.1]
    assert (float(rows[0]["x"]), float(rows[0]["y"])) == pytest.approx((math.sqrt(2) / 2,) * 2, abs=1e-9)
    # First tick by hand (no input yet): x = -sqrt(2)/8, y = 3 sqrt(2)/8 (see test_cpg_dynamics).
    assert (float(rows[1]["x"]), float(rows[1]["y"])) == pytest.approx((-0.1767767, 0.5303301), abs=1e-7)
    expected = run_oscillator(
        0.5, 0.5, math.sqrt(2) / 2, math.sqrt(2) / 2, s=0.1, dt=0.05, dynamics="paper-code"
    )
    np.testing.assert_allclose([float(r["x"]) for r in rows], expected.x, rtol=1e-9, atol=1e-12)
    shift = {s: _window_mean_x(r, 6.0, 14.0) - _window_mean_x(runs[0.0], 6.0, 14.0) for s, r in runs.items()}
    print(f"paper-code, Fig. 2 window: mean x shifted by {shift[0.1]:+.4f} (s = +0.1), {shift[-0.1]:+.4f}")
    assert shift[0.1] > 0.005 and shift[-0.1] < -0.005
    assert shift[0.1] == pytest.approx(-shift[-0.1], rel=0.2)
    x = np.array([float(r["x"]) for r in rows])
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    assert set(np.diff(up)) <= {12}  # the frequency is kept in and out of the window: 12 ticks a period


@pytest.mark.parametrize("command", ["cpg-demo", "simulate"])
def test_an_unknown_dynamics_exits_2(tmp_path, capsys, command):
    out = ["--out-csv", str(tmp_path / "f.csv")] if command == "cpg-demo" else ["spider", "--out", "t.csv"]
    with pytest.raises(SystemExit) as exit_:
        main([command, "--dynamics", "euler", *out])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--dynamics" in err and "paper-code" in err and "Traceback" not in err
    assert not (tmp_path / "f.csv").exists()


def test_simulate_runs_the_chosen_dynamics(tmp_path):
    from morphevo.body.io import load_body
    from morphevo.brain.cpg import random_cpg_brain
    from morphevo.sim.simulate import Simulator

    finals = {}
    for dynamics in ("continuous", "paper-code"):
        out = tmp_path / f"{dynamics}.csv"
        argv = ["simulate", "spider", "--controller", "cpg", "--gain", "0.05", "--dynamics", dynamics]
        assert main([*argv, "--duration", "2", "--seed", "4", "--out", str(out)]) == 0
        finals[dynamics] = float(_rows(out)[-1]["x"])
        brain = random_cpg_brain(
            load_body("spider"), np.random.default_rng(4), sensory_gain=0.05, dynamics=dynamics
        )
        assert finals[dynamics] == pytest.approx(
            Simulator(load_body("spider")).run(brain, 2.0).x[-1], abs=1e-9
        )
    assert finals["continuous"] != finals["paper-code"]
