"""``morphevo paper``: the ``tiny`` job end to end through the command (database, figures, report in
Chromium), killed mid-evolution and run again to exactly the uninterrupted result; job files and bad
input (exit 2 before any work, files untouched)."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import select

from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.job.estimate import estimate_job
from morphevo.job.settings import JOB_PRESET_NAMES, JobSettings, job_preset, load_job
from morphevo.physics import PHYSICS_PRESETS, recorded_physics
from morphevo.store.db import experiments, open_store, population_fitness
from morphevo.store.schema import SteeringRun
from morphevo.study.choose import chosen_agents
from morphevo.study.trajectories import read_steering_folder
from morphevo.study.verdicts import steering_verdicts
from tests.browser import check_page
from tests.conftest import committed_generations, result_rows

TINY = job_preset("tiny")
PRESET_FILES = Path(__file__).parents[1] / "src" / "morphevo" / "job" / "presets"


def command(out: Path, *options: str) -> list[str]:
    """``morphevo paper --preset tiny --out OUT`` as a process (the installed console script)."""
    script = Path(sys.executable).with_name("morphevo")
    found = str(script) if script.exists() else shutil.which("morphevo")
    assert found, "the morphevo command is not installed (pip install -e .)"
    return [found, "paper", "--preset", "tiny", "--out", str(out), "--workers", "2", *options]


def digests(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` by relative path -> SHA-256 of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The ``tiny`` job run once, uninterrupted: its folder, stdout and stderr."""
    out = tmp_path_factory.mktemp("paper") / "tiny"
    done = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return out, done.stdout, done.stderr


def test_the_tiny_job_stores_every_stage_draws_the_figures_and_reports_it(finished):
    out, stdout, stderr = finished
    gains = TINY.steering.gains
    assert "estimate from timing 2 random genome(s) here" in stderr and "on 2 workers" in stderr
    for line in (f"database:   {out / 'morphevo.sqlite'}", f"report:     {out / 'report.html'}"):
        assert line in stdout
    store = open_store(out / "morphevo.sqlite", create=False)
    with store.session() as session:
        stored = experiments(session)
        assert [e.name for e in stored] == TINY.names == ["tiny-pop10", "tiny-pop50"]
        for experiment, planned in zip(stored, TINY.experiments, strict=True):
            settings_ = planned.settings
            assert experiment.settings == settings_.to_dict() and experiment.seed == planned.seed
            fitness = population_fitness(session, experiment.id)
            every = [(r, g) for r in range(settings_.repetitions) for g in range(settings_.generations + 1)]
            assert [(r, g) for r, g, _, _ in fitness] == every
            chosen = chosen_agents(session, experiment.id)
            assert 1 <= len(chosen) <= TINY.selection.n
            steerable = [a for a in chosen if develop(genome_from_dict(a.individual.genome))[0].hinges]
            runs = session.scalars(
                select(SteeringRun).where(SteeringRun.individual_id.in_([a.individual_id for a in chosen]))
            )
            runs = list(runs)
            assert sorted((r.individual_id, r.gain) for r in runs) == sorted(
                (a.individual_id, g) for a in steerable for g in gains
            )
            assert {(r.input_hinge, r.physics, r.duration) for r in runs} == {
                (0, PHYSICS_PRESETS["default"].spec, 1.0)
            }
            best = max(high for _, g, high, _ in fitness if g == settings_.generations)
            assert f"{experiment.name}: best fitness {best:.3f} m" in stdout
            ids = ", ".join(str(a.individual_id) for a in chosen)
            assert f"chosen agents: {len(chosen)} (individuals {ids})" in stdout
            trajectories = out / "trajectories" / experiment.name
            assert f"trajectories: {trajectories}" in stdout
            robots = {p.name.split("_")[0] for p in trajectories.glob("*.csv")}
            failed = {r.individual_id for r in runs if r.failure is not None}
            assert robots == {str(a.individual_id) for a in steerable if a.individual_id not in failed}
            assert f"figures:      {out / experiment.name} (6 PNG files)" in stdout
            verdicts = [str(v.verdict) for v in steering_verdicts(read_steering_folder(trajectories))]
            counts = re.search(rf"{experiment.name}:.*?verdicts \(lateral\): ([^\n]*)", stdout, re.S)[1]
            assert counts == ", ".join(
                f"{verdicts.count(v)} {v}" for v in ("as intended", "swapped", "not bounded")
            )
            figures = {p.stem for p in (out / experiment.name).rglob("*.png")}
            assert figures == {
                "fitness",
                "chosen-bodies",
                "sensory-input",
                "paths",
                "correlations",
                "cascade",
            }
    store.close()
    page = out / "report.html"
    text = page.read_text(encoding="utf-8")
    assert all(name in text for name in TINY.names) and "Table I" in text and "verdicts" in text
    assert 'src="file' not in text and "http" not in text.split("<body>")[1]
    check = check_page(page, height=3000)
    assert check.console_errors == []
    assert check.images_total == len(list(out.rglob("*.png"))) == 12
    assert check.images_loaded == check.images_total


def test_a_job_killed_mid_evolution_and_run_again_equals_the_uninterrupted_job(finished, tmp_path):
    reference = finished[0] / "morphevo.sqlite"
    out = tmp_path / "tiny"
    database = out / "morphevo.sqlite"
    process = subprocess.Popen(command(out, "--quiet"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while committed_generations(database) == 0 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL
    total = sum(e.settings.repetitions * (e.settings.generations + 1) for e in TINY.experiments)
    assert 0 < committed_generations(database) < total

    again = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert committed_generations(database) == total
    assert result_rows(database) == result_rows(reference)

    # Once complete, the same command changes no result: every stage finds its work done.
    third = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert third.returncode == 0, third.stderr
    for name in TINY.names:
        assert f"evolution {name}: complete" in third.stderr
        assert f"selection {name}: kept the" in third.stderr
        assert re.search(rf"steering {name} .*: 0 runs simulated, \d+ already stored", third.stderr)
    assert "estimate" not in third.stderr
    assert result_rows(database) == result_rows(reference)


def test_ctrl_c_names_the_command_that_continues_the_job_and_frees_its_experiments(tmp_path):
    out = tmp_path / "tiny"
    database = out / "morphevo.sqlite"
    argv = command(out, "--quiet")
    process = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.monotonic() + 120
    while committed_generations(database) == 0 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole process group
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in stderr, stderr
    again = shlex.join(["morphevo", *argv[1:]])
    assert stderr.strip().endswith(
        f"interrupted: the work committed so far is kept; to continue, run: {again}"
    )
    with sqlite3.connect(database) as connection:
        assert connection.execute("select count(*) from writer_lock").fetchone() == (0,)


def test_a_job_on_a_dask_cluster_equals_the_job_on_local_processes(finished, tmp_path, capsys):
    from distributed import LocalCluster

    out = tmp_path / "dask"
    with LocalCluster(n_workers=1, processes=False, protocol="tcp", dashboard_address=None) as cluster:
        argv = ["paper", "--preset", "tiny", "--out", str(out), "--dask-scheduler", cluster.scheduler_address]
        assert main([*argv, "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # --quiet: the summary only, on stdout
    assert result_rows(out / "morphevo.sqlite") == result_rows(finished[0] / "morphevo.sqlite")


def test_every_preset_loads_and_the_paper_preset_is_the_papers_study():
    assert JOB_PRESET_NAMES == ("paper", "quick", "steerable", "tiny")
    for name in JOB_PRESET_NAMES:
        job = job_preset(name)
        assert job.name == name and JobSettings.from_dict(job.to_dict()) == job
        assert job.names == [f"{name}-{e.label}" for e in job.experiments] and len(job.names) == 2
        assert len({e.seed for e in job.experiments}) == 2
    paper = job_preset("paper")
    sizes = [(e.settings.population_size, e.settings.offspring_size) for e in paper.experiments]
    assert sizes == [(10, 5), (50, 25)]
    for e in paper.experiments:
        s = e.settings
        assert (s.generations, s.repetitions, s.physics, s.duration) == (150, 10, "paper", 30.0)
    assert (paper.selection.n, paper.selection.top, paper.selection.min_distance) == (10, 30, 0.5)
    assert paper.steering.gains == (-0.05, 0.0, 0.05) and paper.steering.duration == 30.0
    assert paper.physics == paper.steering_setup.physics == "paper" and paper.timing_sample > 0
    default = recorded_physics("default")  # the spec, recorded for good (docs/physics.md)
    assert TINY.physics == default and {e.settings.physics for e in TINY.experiments} == {default}


def test_seed_and_physics_change_every_experiment():
    other = TINY.with_seed(4)
    assert other.seed == 4 and all(
        a.seed != b.seed for a, b in zip(other.experiments, TINY.experiments, strict=True)
    )
    paper = TINY.with_physics("paper")
    assert {e.settings.physics for e in paper.experiments} == {
        "paper"
    } and paper.steering_setup.physics == "paper"
    assert paper.to_dict()["physics"] == "paper"
    assert [e.seed for e in paper.experiments] == [e.seed for e in TINY.experiments]


def test_the_estimate_scales_a_real_timing_to_the_remaining_work():
    job = dataclasses.replace(TINY, timing_sample=1)
    remaining = {"tiny-pop10": 14, "tiny-pop50": 4}
    estimate = estimate_job(job, remaining, np.random.default_rng(0))
    assert estimate.evaluations == 18 and estimate.steering_runs == 2 * 3 * 3
    speed = estimate.per_simulated_second[PHYSICS_PRESETS["default"].spec]
    assert speed > 0 and estimate.evolution_core_seconds == pytest.approx(18 * 0.6 * speed)
    assert estimate.steering_seconds == pytest.approx(18 * 1.0 * speed)
    assert "18 evaluations" in estimate.describe(2) and "on 2 workers" in estimate.describe(2)
    assert "divided by the cluster's cores" in estimate.describe(None)


_MIXED = 'overrides = { physics = "paper" }\n[[experiments]]\nlabel = "b"\nevolution = "tiny"\n'
_MIXED += 'overrides = { physics = "default" }'
BAD_JOBS = [
    ('evolution = "huge"', "experiments[0] (pop10): unknown preset 'huge'"),
    ("overrides = { population_size = 0 }", "experiments[0] (pop10): population_size must be >= 1, not 0"),
    ("overrides = { colour = 1 }", "experiments[0] (pop10): cannot override ['colour']"),
    ('overrides = { name = "x" }', "cannot override ['name']"),
    ('overrides = { physics = "fast" }', "unknown physics preset 'fast'"),
    (
        _MIXED,
        "a job runs in one physics, this one names ['default', 'paper']: set `physics = ...` once",
    ),
]


def _job_file(path: Path, experiment_line: str = "", steering: str = "") -> Path:
    path.write_text(
        'name = "mine"\nseed = 1\n[[experiments]]\nlabel = "pop10"\n'
        + (
            experiment_line
            if experiment_line.startswith("evolution")
            else f'evolution = "tiny"\n{experiment_line}'
        )
        + f"\n[steering]\n{steering}\n",
        encoding="utf-8",
    )
    return path


@pytest.mark.parametrize(("line", "message"), BAD_JOBS)
def test_a_bad_job_file_exits_2_naming_the_file_and_the_problem(tmp_path, capsys, line, message):
    config = _job_file(tmp_path / "job.toml", line)
    out = tmp_path / "out"
    assert main(["paper", "--config", str(config), "--out", str(out)]) == 2
    assert f"error: {config}: " in (err := capsys.readouterr().err) and message in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("steering", "message"),
    [
        ("gains = [0.0, 0.05]", "need 0, a negative and a positive gain"),
        ("gains = [-0.05, 0.05]", "need 0, a negative and a positive gain"),
        ("gains = [-0.05, 0, 0, 0.05]", "gain 0 is given twice"),
        ("duration = 0.3", "is not a positive multiple of 0.2 s"),
        ("input_hinge = -1", "input hinge must be a hinge index >= 0"),
        ("speed = 1", "steering: unknown key(s) ['speed']"),
    ],
)
def test_bad_steering_settings_exit_2(tmp_path, capsys, steering, message):
    config = _job_file(tmp_path / "job.toml", steering=steering)
    assert main(["paper", "--config", str(config), "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_bad_options_exit_2_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["paper", "--preset", "huge", "--out", str(out)]) == 2
    assert "unknown job preset 'huge' (presets: paper, quick, steerable, tiny)" in capsys.readouterr().err
    assert main(["paper", "--preset", "tiny", "--physics", "fast", "--out", str(out)]) == 2
    assert "unknown physics preset 'fast'" in capsys.readouterr().err
    assert main(["paper", "--config", str(tmp_path / "none.toml"), "--out", str(out)]) == 2
    assert "cannot read job file" in capsys.readouterr().err
    for argv in (["--workers", "0"], ["--seed", "-1"], ["--preset", "tiny", "--config", "x.toml"]):
        assert main(["paper", *argv, "--out", str(out)]) == 2
        assert capsys.readouterr().err.startswith("error: ")
    assert not out.exists()


def test_an_unwritable_output_folder_exits_2(tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("a file\n")
    for out, message in [
        (notes, f"{notes} exists and is not a folder"),
        (notes / "run", f"{notes} is not a folder"),
        (Path("/proc/morphevo-job"), "cannot write in /proc"),
    ]:
        assert main(["paper", "--preset", "tiny", "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
    assert notes.read_text() == "a file\n" and not Path("/proc/morphevo-job").exists()


def test_a_folder_of_another_job_or_seed_is_refused_and_left_untouched(finished, tmp_path, capsys):
    out = tmp_path / "copy"
    shutil.copytree(finished[0], out)
    before = digests(out)
    cases = [
        (["--preset", "quick"], "holds the job 'tiny' with other settings (name 'tiny' -> 'quick'"),
        (["--preset", "tiny", "--seed", "4"], "holds the job 'tiny' with other settings (seed 3 -> 4)"),
        (
            ["--preset", "tiny", "--physics", "paper"],
            f"other settings (physics '{recorded_physics('default')}' -> 'paper')",
        ),
    ]
    for options, message in cases:
        assert main(["paper", *options, "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
    # Without the job record the database itself tells another job or seed.
    (out / "job.json").unlink()
    assert main(["paper", "--preset", "quick", "--out", str(out)]) == 2
    assert "holds experiment(s) tiny-pop10, tiny-pop50, not of the job 'quick'" in capsys.readouterr().err
    assert main(["paper", "--preset", "tiny", "--seed", "4", "--out", str(out)]) == 2
    assert re.search(
        r"holds experiment 'tiny-pop10' with other settings \(seed \d+ -> \d+\)", capsys.readouterr().err
    )
    del before["job.json"]
    assert digests(out) == before
    (out / "job.json").write_text("{not json")
    assert main(["paper", "--preset", "tiny", "--out", str(out)]) == 2
    assert f"{out / 'job.json'} is not a job record" in capsys.readouterr().err
    (out / "job.json").unlink()
    (out / "morphevo.sqlite").write_text("not a database\n")
    assert main(["paper", "--preset", "tiny", "--out", str(out)]) == 2
    assert "is not an SQLite database" in capsys.readouterr().err
    assert (out / "morphevo.sqlite").read_text() == "not a database\n" and not (out / "job.json").exists()


# Values a mutated job may get in place of a valid one.
_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 2**64),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-1, 1), max_size=4),
    st.dictionaries(st.sampled_from(["n", "label", "physics", "x"]), st.integers(-1, 3), max_size=2),
)


def _paths(data, prefix=()):
    """Every (path, value) inside nested dicts and lists."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else []
    for key, value in items:
        yield (*prefix, key)
        yield from _paths(value, (*prefix, key))


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_a_mutated_job_is_refused_with_a_message_or_is_valid_and_round_trips(data):
    job = TINY.to_dict()
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(list(_paths(job))))
        parent = job
        for key in path[:-1]:
            parent = parent[key]
        action = data.draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[data.draw(st.sampled_from(["extra", "seed", "gains", "n", "overrides"]))] = data.draw(
                _VALUES
            )
        else:
            parent[path[-1]] = data.draw(_VALUES)
    try:
        loaded = JobSettings.from_dict(job)
    except MorphevoError as exc:
        assert str(exc).startswith("job: ")
        return
    assert JobSettings.from_dict(loaded.to_dict()) == loaded


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_a_corrupted_preset_file_raises_a_clear_error_or_loads(tmp_path_factory, data):
    text = (PRESET_FILES / "tiny.toml").read_text(encoding="utf-8")
    start = data.draw(st.integers(0, len(text)))
    end = data.draw(st.integers(start, min(len(text), start + 20)))
    text = text[:start] + data.draw(st.text(max_size=6)) + text[end:]
    path = tmp_path_factory.mktemp("corrupt") / "job.toml"
    path.write_text(text, encoding="utf-8")
    try:
        job = load_job(path)
    except MorphevoError as exc:
        assert str(path) in str(exc)
        return
    assert JobSettings.from_dict(job.to_dict()) == job


def test_a_job_file_of_an_earlier_version_reads_as_its_one_physics(tmp_path):
    """Physics per experiment and in [steering] (the form before one physics per job) is the same job."""
    old = TINY.to_dict()
    del old["physics"]
    for table in old["experiments"]:
        table["overrides"] = table.get("overrides", {}) | {"physics": "default"}
    old["steering"] = old["steering"] | {"physics": "default"}
    assert JobSettings.from_dict(old) == TINY
    old["steering"]["physics"] = "paper"
    with pytest.raises(MorphevoError, match=r"one physics, this one names \['default', 'paper'\]"):
        JobSettings.from_dict(old)


def test_presets_shows_every_job_presets_physics_as_the_job_record_has_it(capsys):
    assert main(["presets"]) == 0
    jobs = capsys.readouterr().out.split("job presets")[1].splitlines()
    for name in JOB_PRESET_NAMES:
        line = next(row for row in jobs if row.startswith(f"{name} "))
        assert line.split()[1] == job_preset(name).to_dict()["physics"]
    assert job_preset("quick").physics == recorded_physics("default")
    assert job_preset("paper").physics == "paper"
