"""``morphevo evolve``, ``presets`` and ``plot fitness`` from the command line: bad input exits 2 before
any work and leaves files as they were; a run killed with SIGKILL resumes to the uninterrupted result."""

import os
import shlex
import signal
import subprocess
import sys
import time

import pytest

from morphevo.cli import main
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import PRESET_NAMES, preset
from tests.conftest import committed_generations, result_rows

TINY = ["--preset", "tiny", "--quiet"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A database holding one complete ``tiny`` run (seed 3), made through the command line."""
    path = tmp_path_factory.mktemp("cli") / "runs.sqlite"
    assert main(["evolve", *TINY, "--db", str(path), "--seed", "3", "--workers", "2"]) == 0
    return path


def test_presets_lists_every_preset(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    table = out.split("\n\n")[0].splitlines()[1:]
    rows = {row.split()[0]: row.split() for row in table[1:]}
    assert set(rows) == set(PRESET_NAMES)
    assert rows["paper-pop10"][1:8] == ["10", "5", "150", "10", "7600", "30", "off"]
    assert rows["paper-pop50"][1:6] == ["50", "25", "150", "10", "38000"]
    for name in ("targeted", "arrival"):
        assert " ".join(rows[f"{name}-amplitude-quick"]).endswith(
            f"{name}, evolved channel, s into the amplitude"
        )
    column = table[0].index("dynamics")  # every row's dynamics under its header, whatever the physics
    assert all(row[column:].split()[0] in ("continuous", "paper-code") for row in table[1:])


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--preset", "paper"],
            "unknown preset 'paper' (presets: arrival-amplitude-quick, arrival-ordered-quick, arrival-quick, "
            "paper-pop10, paper-pop50, quick, steerable-pop10, steerable-quick, targeted-amplitude-quick, "
            "targeted-pop10, targeted-quick, tiny)",
        ),
        (["--config", "missing.toml"], "missing.toml: cannot read settings file"),
        (["--preset", "tiny", "--name", "no spaces"], "name 'no spaces' must be"),
    ],
)
def test_bad_settings_exit_2_with_a_message_and_create_nothing(tmp_path, capsys, argv, message):
    db = tmp_path / "new.sqlite"
    assert main(["evolve", *argv, "--db", str(db)]) == 2
    assert message in capsys.readouterr().err
    assert not db.exists()


def test_an_invalid_config_file_names_the_file_and_the_key(tmp_path, capsys):
    config = tmp_path / "mine.toml"
    config.write_text(
        'name = "mine"\npopulation_size = 0\noffspring_size = 2\ngenerations = 1\nrepetitions = 1\n'
    )
    assert main(["evolve", "--config", str(config), "--db", str(tmp_path / "x.sqlite")]) == 2
    assert f"{config}: population_size must be >= 1, not 0" in capsys.readouterr().err
    config.write_text("name = \n")
    assert main(["evolve", "--config", str(config), "--db", str(tmp_path / "x.sqlite")]) == 2
    assert "not valid TOML" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--repetitions", "--generations", "--workers"])
@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_zero_negative_or_non_numeric_sizes_exit_2(tmp_path, capsys, option, value):
    assert main(["evolve", *TINY, "--db", str(tmp_path / "x.sqlite"), option, value]) == 2
    assert capsys.readouterr().err.startswith(f"error: argument {option}")


def test_bad_databases_exit_2_and_leave_the_file_untouched(tmp_path, capsys, finished):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a database\n")
    cases = [
        (notes, "is not an SQLite database"),
        (finished, "experiment 'tiny' (id 1) already exists"),
    ]
    for path, message in cases:
        before = path.read_bytes()
        assert main(["evolve", *TINY, "--db", str(path)]) == 2
        assert message in capsys.readouterr().err
        assert path.read_bytes() == before
    before = finished.read_bytes()
    assert main(["evolve", *TINY, "--db", str(finished), "--resume", "--generations", "1"]) == 2
    assert "cannot resume 'tiny' with fewer generations (2 -> 1)" in capsys.readouterr().err
    assert main(["evolve", *TINY, "--db", str(finished), "--resume", "--repetitions", "3"]) == 2
    assert "cannot resume 'tiny' with other settings (repetitions 2 -> 3)" in capsys.readouterr().err
    assert finished.read_bytes() == before
    assert main(["evolve", *TINY, "--db", "postgresql+psycopg://u:pw@127.0.0.1:1/none"]) == 2
    assert "cannot open database postgresql+psycopg://u:***@127.0.0.1:1/none" in capsys.readouterr().err


def test_a_dask_cluster_on_loopback_gives_the_same_results_as_local_processes(tmp_path, finished):
    from distributed import LocalCluster

    db = tmp_path / "dask.sqlite"
    with LocalCluster(
        processes=False,
        n_workers=1,
        threads_per_worker=2,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        argv = [
            "evolve",
            *TINY,
            "--db",
            str(db),
            "--seed",
            "3",
            "--dask-scheduler",
            cluster.scheduler_address,
        ]
        assert main(argv) == 0
    assert result_rows(db) == result_rows(finished)


def test_without_dask_the_option_is_a_clear_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if Dask were not installed
    assert (
        main(["evolve", *TINY, "--db", str(tmp_path / "x.sqlite"), "--dask-scheduler", "tcp://127.0.0.1:1"])
        == 2
    )
    assert "--dask-scheduler needs Dask distributed: pip install 'morphevo[dask]'" in capsys.readouterr().err
    assert not (tmp_path / "x.sqlite").exists()


def test_plot_fitness_writes_fig5(tmp_path, capsys, finished):
    out = tmp_path / "fig" / "fig5.png"
    assert main(["plot", "fitness", "--db", str(finished), "--out", str(out)]) == 0
    assert out.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    for experiment in ("1", "tiny"):
        out.unlink()
        assert (
            main(["plot", "fitness", "--db", str(finished), "--experiment", experiment, "--out", str(out)])
            == 0
        )
        assert out.exists()
    capsys.readouterr()
    assert main(["plot", "fitness", "--db", str(finished), "--experiment", "7", "--out", str(out)]) == 2
    assert "no experiment '7' in the store (experiments: 1 (tiny))" in capsys.readouterr().err
    assert main(["plot", "fitness", "--db", str(tmp_path / "none.sqlite"), "--out", str(out)]) == 2
    assert "no database at" in capsys.readouterr().err
    (tmp_path / "folder.png").mkdir()
    assert main(["plot", "fitness", "--db", str(finished), "--out", str(tmp_path / "folder.png")]) == 2
    assert f"{tmp_path / 'folder.png'} is a folder, not a picture" in capsys.readouterr().err
    assert main(["plot", "fitness", "--db", str(finished), "--out", str(tmp_path / "f.nope")]) == 2
    assert "f.nope: a picture must end in .png or .pdf or .svg" in capsys.readouterr().err


_MAIN = [sys.executable, "-c", "import sys; from morphevo.cli import main; sys.exit(main(sys.argv[1:]))"]


def _evolve_argv(db, generations: int) -> list[str]:
    return [
        "evolve",
        *TINY,
        "--generations",
        str(generations),
        "--db",
        str(db),
        "--seed",
        "11",
        "--workers",
        "2",
    ]


def _start_and_wait_for_a_commit(argv: list[str], db) -> subprocess.Popen:
    """``morphevo evolve`` in its own process group, once its first generation is committed."""
    process = subprocess.Popen([*_MAIN, *argv], stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while committed_generations(db) == 0 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    return process


def test_a_run_killed_mid_generation_resumes_to_exactly_the_uninterrupted_result(tmp_path):
    generations = 5
    reference = tmp_path / "reference.sqlite"
    run_experiment(
        preset("tiny").replace(generations=generations), str(reference), seed=11, workers=2, progress=False
    )

    killed = tmp_path / "killed.sqlite"
    argv = _evolve_argv(killed, generations)
    process = _start_and_wait_for_a_commit(argv, killed)
    total = 2 * (generations + 1)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL
    assert 0 < committed_generations(killed) < total

    resumed = subprocess.run([*_MAIN, *argv, "--resume"], stderr=subprocess.PIPE, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert committed_generations(killed) == total
    assert result_rows(killed) == result_rows(reference)


def test_ctrl_c_stops_the_run_and_its_workers_cleanly(tmp_path):
    db = tmp_path / "interrupted.sqlite"
    argv = _evolve_argv(db, 40)
    process = _start_and_wait_for_a_commit(argv, db)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    command = shlex.join(["morphevo", *argv, "--resume"])
    assert stderr.strip().endswith(
        f"interrupted: the work committed so far is kept; to continue, run: {command}"
    )
