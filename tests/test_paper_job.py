"""``morphevo paper``: the ``tiny`` job end to end through the command (database, figures, report in
Chromium), killed mid-evolution and run again to exactly the uninterrupted result; job files and bad
input (exit 2 before any work, files untouched)."""

from __future__ import annotations

import hashlib
import html
import json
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

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import select

from morphevo.analysis.commands import CommandVerdict, command_verdicts
from morphevo.analysis.significance import SteeringVerdict, steering_significance
from morphevo.analysis.trajectories import read_steering_folder, run_file_name
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.job.estimate import calibration_runs
from morphevo.job.settings import JOB_PRESET_NAMES, JobSettings, job_preset, load_job
from morphevo.physics import PHYSICS_PRESETS, recorded_physics
from morphevo.report.replicates import effect_cell
from morphevo.steering.choose import chosen_agents
from morphevo.store.db import experiments, open_store, population_fitness
from morphevo.store.schema import Calibration, SteeringRun
from tests.browser import check_page
from tests.conftest import committed_generations, result_rows
from tests.html_check import check_said_once

TINY = job_preset("tiny")
VERDICT_WORDS = [str(v) for v in SteeringVerdict]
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


FIGURES = {"fitness", "chosen-bodies", "sensory-input", "paths", "correlations", "cascade", "dose-response"}


def _calibration_json(database: Path, name: str, tmp_path: Path) -> dict:
    """``morphevo calibrate`` on a copy of the job's store with the job's calibration: everything is
    stored, so it simulates nothing and answers what the job found."""
    copy = tmp_path / f"{name}.sqlite"
    shutil.copy(database, copy)
    c = TINY.calibration
    argv = ["calibrate", "--db", str(copy), "--experiment", name, "--duration", f"{c.duration:g}"]
    argv += ["--magnitudes", *(f"{m:g}" for m in c.magnitudes), "--format", "json", "--quiet"]
    argv += ["--calibration-replicates", str(c.calibration_replicates)]
    argv += ["--held-out-replicates", str(c.held_out_replicates), "--physics", TINY.physics]
    argv += ["--screen-replicates", str(c.screen_replicates), "--kept-candidates", str(c.kept_candidates)]
    done = subprocess.run([*command(tmp_path)[:1], *argv], capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def test_the_tiny_job_stores_every_stage_draws_the_figures_and_reports_it(finished, tmp_path):
    out, stdout, stderr = finished
    gains, replicates = TINY.steering.gains, TINY.steering.replicates
    assert re.search(r"estimate: \d+ s on 2 workers \(evolution \d+ s: ", stderr)
    assert "from timing 2 random and 2 evolved-like genome(s) here" in stderr
    for line in (f"database:   {out / 'morphevo.sqlite'}", f"report:     {out / 'report.html'}"):
        assert line in stdout
    page = out / "report.html"
    text = page.read_text(encoding="utf-8")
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
            bodies = {a.individual_id: develop(genome_from_dict(a.individual.genome))[0] for a in chosen}
            steerable = [i for i, body in bodies.items() if body.hinges]
            runs = list(session.scalars(select(SteeringRun).where(SteeringRun.individual_id.in_(bodies))))
            assert {(r.physics, r.duration) for r in runs} == {
                (PHYSICS_PRESETS["default"].spec, TINY.steering.duration)
            }
            # Steering: every gain in every replicate at hinge 0; calibration: +-0.05 at every other
            # hinge on the calibration replicates (its zero-gain runs are those of hinge 0).
            c = TINY.calibration
            assert replicates == c.calibration_replicates + c.held_out_replicates  # all of hinge 0 shared
            expected = {(i, 0, g, k) for i in steerable for g in gains for k in range(replicates)}
            expected |= {
                (i, h, sign * m, k)
                for i in steerable
                for h in range(1, len(bodies[i].hinges))
                for m in c.magnitudes
                for sign in (1, -1)
                for k in range(c.calibration_replicates)
            }
            choices = session.scalars(select(Calibration).where(Calibration.individual_id.in_(bodies))).all()
            assert sorted(choice.individual_id for choice in choices) == sorted(steerable)
            for choice in choices:  # the held-out runs of a calibrated choice at another hinge or gain
                expected |= {
                    (choice.individual_id, choice.input_hinge, g, k)
                    for g in (choice.gain, -choice.gain)
                    for k in range(c.calibration_replicates, replicates)
                }
            assert {(r.individual_id, r.input_hinge, r.gain, r.replicate) for r in runs} == expected
            # What the calibration added to the steering runs is what the estimate counts for the body.
            steered = {(i, 0, g, k) for i in steerable for g in gains for k in range(replicates)}
            for choice in choices:
                added = {key for key in expected - steered if key[0] == choice.individual_id}
                papers = choice.input_hinge == 0 and abs(choice.gain) == 0.05
                most = calibration_runs(TINY, len(bodies[choice.individual_id].hinges))
                assert len(added) == most - (2 * c.held_out_replicates if papers else 0)
            best = max(high for _, g, high, _ in fitness if g == settings_.generations)
            assert f"{experiment.name}: best fitness {best:.3f} m" in stdout
            ids = ", ".join(str(a.individual_id) for a in chosen)
            assert f"chosen agents: {len(chosen)} (individuals {ids})" in stdout
            trajectories = out / "trajectories" / experiment.name
            assert f"trajectories: {trajectories}" in stdout
            files = {p.name for p in trajectories.glob("*.csv")}
            failed = {r.individual_id for r in runs if r.failure is not None}
            kept = [i for i in steerable if i not in failed]
            assert files == {run_file_name(i, g, k) for i in kept for g in gains for k in range(replicates)}
            assert f"figures:      {out / experiment.name} ({len(FIGURES)} PNG files)" in stdout
            # The printed verdicts are the statistical verdicts of the exported folder, as the report's.
            judged = steering_significance(read_steering_folder(trajectories))
            counts = ", ".join(f"{sum(str(v.verdict) == w for v in judged)} {w}" for w in VERDICT_WORDS)
            block = stdout.split(f"{experiment.name}: best fitness")[1].split("\n  figures:")[0]
            assert f"verdicts (statistical, {replicates} replicates): {counts}" in block
            turns = {v.robot_id: v for v in command_verdicts(read_steering_folder(trajectories))}
            found = [str(v.verdict) for v in turns.values()]
            words = ", ".join(f"{found.count(w)} {w}" for w in CommandVerdict)
            assert f"command verdicts: {words}" in block
            steering = text.split('<h3 id="steering-verdicts">')[1].split("<h3")[0]
            counted = [r for r in _rows(steering) if r[0] == experiment.name][-1]  # the command verdicts'
            assert counted[2:] == [str(found.count(w)) for w in CommandVerdict]
            rows = _rows(_part(text, experiment.name, "verdicts over replicates"))
            for result in judged:
                (row,) = (r for r in rows if r[0] == result.robot_id)
                assert row[1] == str(result.verdict) and row[-2] == effect_cell(result.effects[-1])
                assert row[4] == str(turns[result.robot_id].verdict)
            # The calibration the job printed and reported is what `morphevo calibrate` answers.
            answer = _calibration_json(out / "morphevo.sqlite", experiment.name, tmp_path)
            assert answer["runs_simulated"] == 0 and len(answer["agents"]) == len(steerable)
            n = len(answer["agents"])
            paper = round(answer["rate_paper_protocol"] * n)
            calibrated = round(answer["rate_calibrated"] * n)
            assert f"paper protocol {paper} of {n}, calibrated {calibrated} of {n}" in block
            (rates,) = (r for r in _rows(_summary_part(text, "Calibration")) if r[0] == experiment.name)
            assert rates[4:6] == [
                f"{paper} of {n} ({paper / n:.0%})",
                f"{calibrated} of {n} ({calibrated / n:.0%})",
            ]
            rows = _rows(_part(text, experiment.name, "calibration, "))
            for agent in answer["agents"]:
                choice, held_out = (r for r in rows if r[0] == str(agent["robot"]))
                assert [choice[1], *choice[3:5]] == [
                    str(agent["hinges"]),
                    str(agent["input_hinge"]),
                    f"{agent['gain']:+g}",
                ]
                assert held_out[1] == agent["paper_protocol"]["verdict"] and held_out[5] == agent["verdict"]
            figures = {p.stem for p in (out / experiment.name).rglob("*.png")}
            assert figures == FIGURES
    store.close()
    assert all(name in text for name in TINY.names) and "Table I" in text
    for part in ("verdicts (one run per gain)", "verdicts over replicates", "dose-response", "calibration"):
        assert part in text
    assert 'src="file' not in text and "http" not in text.split("<body>")[1]
    check_said_once(text)  # every word defined once, in the glossary; no explanation said twice
    check = check_page(page, height=3000)
    assert check.console_errors == []
    assert check.images_total == len(list(out.rglob("*.png"))) == 2 * len(FIGURES) + 1  # + the summary's
    assert check.images_loaded == check.images_total


def _part(text: str, experiment: str, title: str) -> str:
    """The report's level-3 part of ``experiment`` whose title starts with ``title``."""
    rest = text.split(f'<h2 id="experiment-{experiment}">')[1]
    return re.split(f'<h3 id="[^"]*">{re.escape(title)}', rest, maxsplit=1)[1].split("<h3")[0].split("<h2")[0]


def _summary_part(text: str, title: str) -> str:
    """The summary's level-3 part ``title``."""
    return text.split(f'<h3 id="{title.lower()}">{title}</h3>')[1].split("<h")[0]


def _rows(part: str) -> list[list[str]]:
    """The body rows of the tables in ``part``, each as its cells' text (links reduced to their words)."""
    rows = [
        [html.unescape(re.sub(r"<[^>]+>", "", cell)) for cell in re.findall(r"<td[^>]*>(.*?)</td>", row)]
        for row in re.findall(r"<tr>(.*?)</tr>", part)
    ]
    return [row for row in rows if row]


def _calibration_runs(path: Path) -> int:
    """Calibration candidate runs (input hinges other than 0) stored so far in an SQLite file another
    process may be writing (0 before any)."""
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as connection:
            return connection.execute("select count(*) from steering_run where input_hinge > 0").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _kill_when(process: subprocess.Popen, ready) -> None:
    deadline = time.monotonic() + 240
    while not ready() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL


def test_a_job_killed_mid_evolution_and_mid_calibration_and_run_again_equals_the_uninterrupted_job(
    finished, tmp_path
):
    reference = finished[0] / "morphevo.sqlite"
    calibration = result_rows(reference)["calibration"]
    candidates = _calibration_runs(reference)
    assert candidates > 1 and calibration  # the tiny job calibrates a body with several hinges
    out = tmp_path / "tiny"
    database = out / "morphevo.sqlite"

    def started() -> subprocess.Popen:
        return subprocess.Popen(command(out, "--quiet"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    _kill_when(started(), lambda: committed_generations(database) > 0)
    total = sum(e.settings.repetitions * (e.settings.generations + 1) for e in TINY.experiments)
    assert 0 < committed_generations(database) < total
    # Run again, killed as the calibration has stored its first candidate run.
    _kill_when(started(), lambda: _calibration_runs(database) > 0)
    assert committed_generations(database) == total
    assert 0 < _calibration_runs(database) < candidates and result_rows(database)["calibration"] == []

    again = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert result_rows(database) == result_rows(reference)

    # Once complete, the same command changes no result: every stage finds its work done.
    third = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert third.returncode == 0, third.stderr
    for name in TINY.names:
        assert f"evolution {name}: complete" in third.stderr
        assert f"selection {name}: kept the" in third.stderr
        assert re.search(rf"steering {name} .*: 0 runs simulated, \d+ already stored", third.stderr)
        assert re.search(rf"calibration {name} .*: 0 runs simulated, \d+ already stored", third.stderr)
    assert "estimate" not in third.stderr
    assert result_rows(database) == result_rows(reference)


def _evolution_only_job(path: Path) -> Path:
    """The ``tiny`` job file with one 1-s steering run per gain and no calibration: the same evolution
    and choice of agents, for a test of the evolution's executor."""
    text = (PRESET_FILES / "tiny.toml").read_text(encoding="utf-8").split("[steering]")[0]
    path.write_text(text + "[steering]\nduration = 1.0\n", encoding="utf-8")
    return path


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
    config = _evolution_only_job(tmp_path / "tiny.toml")
    with LocalCluster(n_workers=1, processes=False, protocol="tcp", dashboard_address=None) as cluster:
        argv = ["paper", "--config", str(config), "--out", str(out)]
        assert main([*argv, "--dask-scheduler", cluster.scheduler_address, "--quiet"]) == 0
    assert capsys.readouterr().err == ""  # --quiet: the summary only, on stdout
    rows, reference = result_rows(out / "morphevo.sqlite"), result_rows(finished[0] / "morphevo.sqlite")
    evolved = ("experiment", "repetition", "generation", "individual", "population_member", "chosen_agent")
    assert all(rows[table] == reference[table] for table in evolved)


def test_every_preset_loads_and_the_paper_preset_is_the_papers_study():
    assert JOB_PRESET_NAMES == ("paper", "quick", "steerable", "targeted-quick", "tiny")
    for name in JOB_PRESET_NAMES:
        job = job_preset(name)
        assert job.name == name and JobSettings.from_dict(job.to_dict()) == job
        assert job.names == [f"{name}-{e.label}" for e in job.experiments]
        experiments = 1 if name == "targeted-quick" else 2
        assert len({e.seed for e in job.experiments}) == len(job.names) == experiments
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
    # The paper's protocol in replicates, calibrated; every hinge-0 run is shared by both stages.
    for job in (paper, job_preset("quick"), TINY):
        c = job.calibration
        assert c is not None and job.steering.replicates == c.calibration_replicates + c.held_out_replicates
        assert c.duration == job.steering.duration
    assert paper.steering.replicates == 26 and paper.calibration.magnitudes == (0.05,)
    assert paper.calibration.held_out_replicates == 14 and paper.calibration.duration == 30.0
    assert (paper.calibration.screen_replicates, paper.calibration.kept_candidates) == (3, 2)
    assert {e.settings.dynamics for e in (*paper.experiments, *job_preset("quick").experiments)} == {
        "paper-code"
    }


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


def _job_file(path: Path, experiment_line: str = "", steering: str = "", calibration: str = "") -> Path:
    path.write_text(
        'name = "mine"\nseed = 1\n[[experiments]]\nlabel = "pop10"\n'
        + (
            experiment_line
            if experiment_line.startswith("evolution")
            else f'evolution = "tiny"\n{experiment_line}'
        )
        + f"\n[steering]\n{steering}\n"
        + (f"[calibration]\n{calibration}\n" if calibration else ""),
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
        ('input_hinge = ""', "input hinge must be a hinge index >= 0, not ''"),
        ("input_hinge = 1.5", "input hinge must be a hinge index >= 0, not 1.5"),
        ("speed = 1", "steering: unknown key(s) ['speed']"),
        ("replicates = 0", "steering replicates must be >= 1, not 0"),
        ("replicates = 2.5", "steering replicates must be a whole number, not 2.5"),
        ("replicates = 1001\nduration = 30.0", "steering replicates 1,001 is above the limit of 1,000"),
        (
            "replicates = 4\nduration = 10.0",
            "duration 10 s is too short for the statistical verdict of 4 replicates: the course turning "
            "rate needs at least 10.2 s",
        ),
    ],
)
def test_bad_steering_settings_exit_2(tmp_path, capsys, steering, message):
    config = _job_file(tmp_path / "job.toml", steering=steering)
    assert main(["paper", "--config", str(config), "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("calibration", "message"),
    [
        ("magnitudes = [0.05, -0.1]", "calibration: gain magnitudes must be > 0"),
        ("magnitudes = [0.05, 0.05]", "calibration: gain 0.05 is given twice"),
        ('magnitudes = "0.05"', "calibration: magnitudes must be a list of numbers"),
        ("magnitudes = []", "calibration: no gains given"),
        ("calibration_replicates = 1", "calibration: calibration replicates must be >= 2, not 1"),
        ("held_out_replicates = 0", "calibration: held-out replicates must be >= 2, not 0"),
        ("held_out_replicates = 999", "calibration: replicates in all 1,011 is above the limit of 1,000"),
        ("duration = 10.0", "calibration: duration 10 s is too short to calibrate"),
        ("duration = 10.3", "calibration: duration 10.3 s is not a positive multiple of 0.2 s"),
        ("duration = 4000.0", "calibration: duration 4000 s is above the limit of 3600 s"),
        ("speed = 1", "calibration: unknown key(s) ['speed']"),
    ],
)
def test_bad_calibration_settings_exit_2(tmp_path, capsys, calibration, message):
    config = _job_file(tmp_path / "job.toml", calibration=calibration)
    assert main(["paper", "--config", str(config), "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_a_job_file_calibrates_only_with_a_calibration_table(tmp_path):
    plain = load_job(_job_file(tmp_path / "plain.toml"))
    assert plain.calibration is None and "calibration" not in plain.to_dict()
    assert plain.steering.replicates == 1  # the paper's protocol: one run per gain
    calibrated = load_job(_job_file(tmp_path / "mine.toml", calibration="magnitudes = [0.2, 0.05]"))
    assert calibrated.calibration.magnitudes == (0.05, 0.2) and calibrated.calibration.duration == 30.0
    assert JobSettings.from_dict(calibrated.to_dict()) == calibrated
    with pytest.raises(MorphevoError, match="job: calibration must be a table, not 3"):
        JobSettings.from_dict(TINY.to_dict() | {"calibration": 3})


def test_bad_options_exit_2_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["paper", "--preset", "huge", "--out", str(out)]) == 2
    presets = "paper, quick, steerable, targeted-quick, tiny"
    assert f"unknown job preset 'huge' (presets: {presets})" in capsys.readouterr().err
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
        (["--preset", "tiny", "--seed", "4"], "holds the job 'tiny' with other settings (seed 9 -> 4)"),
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
