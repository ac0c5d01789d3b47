"""Steering runs (docs/paper-notes.md section 9) on a real store: stored, resumable, exported into the
analysis.

Every run is a real MuJoCo simulation of a chosen agent of the session's ``tiny`` experiment
(``tests.conftest.tiny_store``), 1 s long (0.2 s where only the bookkeeping is tested).
"""

from __future__ import annotations

import dataclasses
import math
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import delete, select, update

from morphevo.analysis.statistics import correlation_cascade
from morphevo.analysis.trajectories import read_steering_folder
from morphevo.analysis.verdicts import steering_verdicts
from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli import main
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.sim.simulate import Simulator
from morphevo.steering import steer
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.steering.steer import run_steering
from morphevo.store.db import find_experiment, open_store
from morphevo.store.schema import Individual, SteeringRun
from tests.conftest import (
    DURATION,
    EXPERIMENT,
    GAINS,
    chosen_store,
    copy_store,
    digest,
    result_rows,
    steered_store,
    tiny_store,
)


@pytest.fixture(scope="module")
def chosen(tmp_path_factory):
    return chosen_store(tmp_path_factory)


@pytest.fixture(scope="module")
def steered(tmp_path_factory):
    return steered_store(tmp_path_factory)


@pytest.fixture
def store_of(tmp_path):
    """Open a private copy of a store; closed after the test."""
    opened = []

    def open_copy(source: Path, name: str = "study.db"):
        opened.append(open_store(copy_store(source, tmp_path, name), create=False))
        return opened[-1]

    yield open_copy
    for store in opened:
        store.close()


def _runs(store) -> list[SteeringRun]:
    with store.session() as session:
        return list(session.scalars(select(SteeringRun).order_by(SteeringRun.id)))


def _agents(store):
    with store.session() as session:
        return chosen_agents(session, 1)


def test_every_agent_is_run_with_every_gain(steered, store_of):
    store = store_of(steered)
    agents, runs = _agents(store), _runs(store)
    assert len(agents) >= 3 and len(runs) == len(agents) * len(GAINS)
    expected = {(a.individual_id, g) for a in agents for g in GAINS}
    assert {(r.individual_id, r.gain) for r in runs} == expected
    agent_of = {a.individual_id: a.id for a in agents}
    for run in runs:
        assert (run.failure, run.input_hinge, run.physics, run.duration) == (None, 0, "paper", DURATION)
        assert run.chosen_agent_id == agent_of[run.individual_id]
        assert np.allclose(run.t, np.arange(6) / 5) and len(run.tick_t) == len(run.s) == 20
        assert run.fitness == math.hypot(run.x[-1] - run.x[0], run.y[-1] - run.y[0])
        # Eq. 3 scales s by the gain: no input at 0, some input otherwise.
        assert np.all(run.s == 0) if run.gain == 0 else np.any(run.s != 0)
    # A stored run is the simulation itself: the same run simulated directly gives the same numbers.
    run = next(r for r in runs if r.gain == 0.05)
    with store.session() as session:
        body, brain = develop(genome_from_dict(session.get(Individual, run.individual_id).genome))
    again = Simulator(body, "paper").run(dataclasses.replace(brain, sensory_gain=0.05), DURATION)
    assert np.array_equal(again.x, run.x) and np.array_equal(again.s, run.s)
    # The input changes the path.
    same_robot = {r.gain: r for r in runs if r.individual_id == run.individual_id}
    assert not np.array_equal(same_robot[0.05].x, same_robot[0.0].x)


def test_one_model_per_body_across_gains(chosen, store_of, monkeypatch):
    built = []

    class CountingSimulator(Simulator):
        def __init__(self, body, physics="paper"):
            built.append(body)
            super().__init__(body, physics)

    monkeypatch.setattr(steer, "Simulator", CountingSimulator)
    store = store_of(chosen)
    sweep = (-1.0, -0.5, 0.0, 0.5, 1.0)
    summary = run_steering(store, EXPERIMENT, sweep, duration=0.2)
    agents = _agents(store)
    assert len(built) == len(agents) and summary.ran == len(agents) * len(sweep)
    assert summary.failures == [] and summary.already_stored == 0


def test_rerun_skips_stored_runs_and_an_interrupted_steer_resumes(steered, store_of):
    store = store_of(steered)
    total = len(_runs(store))
    summary = run_steering(store, EXPERIMENT, GAINS, duration=DURATION)
    assert (summary.ran, summary.already_stored) == (0, total)
    # Each run is committed alone, so an interrupted steer leaves whole runs: drop the last four.
    dropped = _runs(store)[-4:]
    with store.session() as session, session.begin():
        session.execute(delete(SteeringRun).where(SteeringRun.id.in_([r.id for r in dropped])))
    summary = run_steering(store, EXPERIMENT, GAINS, duration=DURATION)
    assert (summary.ran, summary.already_stored) == (4, total - 4)
    runs = _runs(store)
    assert len(runs) == len({(r.individual_id, r.gain) for r in runs}) == total
    resumed = {(r.individual_id, r.gain): r for r in runs[-4:]}
    for old in dropped:
        new = resumed[(old.individual_id, old.gain)]
        assert np.array_equal(new.x, old.x) and np.array_equal(new.s, old.s) and new.fitness == old.fitness


def test_export_reads_back_and_the_analysis_runs_on_it(steered, tmp_path, capsys):
    db = copy_store(steered, tmp_path)
    folder = tmp_path / "trajectories"
    args = ["steer", "--db", str(db), "--experiment", EXPERIMENT, "--duration", "1", "--export", str(folder)]
    assert main([*args, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "0 runs simulated" in out and f"to {folder}" in out
    data = read_steering_folder(folder)
    store = open_store(db, create=False)
    agents, runs = _agents(store), {(r.individual_id, r.gain): r for r in _runs(store)}
    store.close()
    assert set(data.robots) == {str(a.individual_id) for a in agents} and data.gains == GAINS
    assert data.has_heading and data.has_s
    for agent in agents:
        robot = data.robots[str(agent.individual_id)]
        assert robot.measures == {name: agent.individual.measures[name] for name in PAPER_MEASURES}
        for gain in GAINS:
            stored, read = runs[(agent.individual_id, gain)], robot.runs[gain]
            assert np.array_equal(read.x, stored.x) and np.array_equal(read.heading, stored.heading)
            assert np.array_equal(read.t, stored.t)
            # s at each 5 Hz sample: the latest 20 Hz tick at or before it.
            assert np.array_equal(read.s, stored.s[[0, 4, 8, 12, 16, 19]])
    table = correlation_cascade(data, rng=np.random.default_rng(0), n_bootstrap=50)
    assert all(cell.n_robots + cell.n_dropped == len(agents) for cell in table.cells["coverage"].values())
    assert len(steering_verdicts(data)) == len(agents)
    assert main(["cascade", str(folder), "--bootstrap", "20"]) == 0
    assert "attachment_length_max" in capsys.readouterr().out
    # Exporting again into the same folder overwrites its own files.
    assert main([*args, "--quiet"]) == 0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    negative=st.lists(
        st.floats(-1.0, 0.0, exclude_max=True).filter(bool), min_size=1, max_size=2, unique=True
    ),
    positive=st.lists(
        st.floats(0.0, 1.0, exclude_min=True).filter(bool), min_size=1, max_size=2, unique=True
    ),
    order=st.randoms(use_true_random=False),
)
def test_any_finite_gains_round_trip_through_steer_export_and_read(
    chosen, tmp_path_factory, negative, positive, order
):
    gains = [*dict.fromkeys([*negative, 0.0, *positive])]  # distinct, in order
    order.shuffle(gains)
    folder = tmp_path_factory.mktemp("round-trip")
    store = open_store(copy_store(chosen, folder), create=False)
    try:
        choose_agents(store, EXPERIMENT, n=1, replace=True)
        summary = run_steering(store, EXPERIMENT, gains, duration=0.2, export=folder / "out")
    finally:
        store.close()
    assert summary.ran == len(gains) and summary.failures == [] and summary.export is not None
    data = read_steering_folder(folder / "out")
    assert data.gains == tuple(sorted(gains))
    (robot,) = data.robots.values()
    assert all(len(run.x) == 2 and run.gain == gain for gain, run in robot.runs.items())


def test_a_body_without_hinges_is_skipped_with_a_note(chosen, store_of, tmp_path):
    store = store_of(chosen)
    agents = _agents(store)
    lone = agents[0].individual_id
    genome = dict(agents[0].individual.genome, body={"genes": [0.9]})  # a lone core: no gene
    with store.session() as session, session.begin():
        session.execute(update(Individual).where(Individual.id == lone).values(genome=genome))
    summary = run_steering(store, EXPERIMENT, GAINS, duration=0.2, export=tmp_path / "out")
    assert any(f"individual {lone} skipped: its body has no hinge" in note for note in summary.notes)
    assert summary.ran == (len(agents) - 1) * len(GAINS)
    assert lone not in {r.individual_id for r in _runs(store)}
    assert summary.export is not None and lone not in summary.export.robots
    assert any(f"individual {lone} left out: no run stored" in note for note in summary.export.notes)


def test_a_failing_run_is_stored_with_its_reason_and_retried_only_when_asked(chosen, store_of, tmp_path):
    store = store_of(chosen)
    n = len(_agents(store))
    summary = run_steering(store, EXPERIMENT, (0.0, 1e6), duration=0.2, export=tmp_path / "out")
    assert summary.ran == 2 * n and len(summary.failures) == n
    failed = [r for r in _runs(store) if r.gain == 1e6]
    assert len(failed) == n
    assert all("CPG state blew up" in r.failure and r.fitness == 0 and r.x is None for r in failed)
    assert all(r.failure is None for r in _runs(store) if r.gain == 0)
    assert summary.export.robots == [] and all("failed at gain(s) 1e+06" in m for m in summary.export.notes)
    again = run_steering(store, EXPERIMENT, (0.0, 1e6), duration=0.2)
    assert (again.ran, again.already_stored, again.failed_before) == (0, 2 * n, n)
    assert again.failures == summary.failures  # still reported as failed
    retried = run_steering(store, EXPERIMENT, (0.0, 1e6), duration=0.2, retry_failed=True)
    assert (retried.ran, retried.retried, retried.already_stored) == (n, n, n)
    assert retried.failures == summary.failures and len(_runs(store)) == 2 * n


def test_replace_keeps_the_runs_and_steer_reuses_them(steered, store_of):
    store = store_of(steered)
    total = len(_runs(store))
    first = _agents(store)[0].individual_id
    choose_agents(store, EXPERIMENT, n=1, replace=True)
    runs = _runs(store)
    assert len(runs) == total and all(r.chosen_agent_id is None for r in runs)
    (agent,) = _agents(store)
    assert agent.individual_id == first  # the most diverse comes first in any choice
    summary = run_steering(store, EXPERIMENT, GAINS, duration=DURATION)
    assert (summary.ran, summary.already_stored) == (0, len(GAINS))
    linked = [r for r in _runs(store) if r.chosen_agent_id is not None]
    assert {r.individual_id for r in linked} == {first} and {r.chosen_agent_id for r in linked} == {agent.id}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--experiment", "nope"], "no experiment 'nope' in the store"),
        (["--gains", "0", "nan"], "gain nan is not finite"),
        (["--gains", "inf", "0"], "gain inf is not finite"),
        (["--gains", "0.05", "0", "0.05"], "gain 0.05 is given twice"),
        (["--input-joint", "999"], "input hinge 999 does not exist in the bodies of individual(s) "),
        (["--input-joint", "-1"], "input hinge must be a hinge index >= 0"),
        (["--duration", "0.3"], "duration 0.3 s is not a positive multiple of 0.2 s"),
        (["--physics", "moon"], "unknown physics preset 'moon'"),
        (["--replicates", "0"], "replicates must be >= 1, not 0"),
        (["--replicates", "1001"], "replicates 1,001 is above the limit of 1,000 (docs/limits.md)"),
        (["--gains", "-0.05", "0.05"], "the gains -0.05 0.05 lack 0: the analysis compares"),
        (["--gains", *(str(g / 1000) for g in range(101))], "number of gains 101 is above the limit of 100"),
        (["--dynamics", "nope"], "unknown CPG dynamics 'nope' (known: continuous, paper-code)"),
        (["--dynamics", "continuous-lambda0.1"], "labels the runs of an older morphevo"),
        (["--duration", "1e9"], "duration 1e+09 s is above the limit of 3600 s (docs/limits.md)"),
        (["--duration", "3600.2"], "duration 3600.2 s is above the limit of 3600 s"),
        (["--threads", "0"], "threads must be a whole number >= 1, not 0"),
        (["--threads", "1025"], "threads 1,025 is above the limit of 1,024"),
        (["--gains", "0", "1e308"], "gain 1e+308 is above the limit of 1e+06"),
        (["--export", "{file}"], "cannot use {file} as the export folder: {file} exists and is not a folder"),
        (["--export", "{file}/x"], "cannot use {file}/x as the export folder: {file} is not a folder"),
        (["--export", "/proc/x"], "cannot write in /proc (for the export folder /proc/x)"),
    ],
)
def test_bad_input_is_refused_and_the_store_untouched(chosen, tmp_path, capsys, args, message):
    db = copy_store(chosen, tmp_path)
    before = digest(db)
    file = tmp_path / "spider.json"
    file.write_text("{}")
    args = [a.format(file=file) for a in args]
    base = ["steer", "--db", str(db), "--experiment", EXPERIMENT, "--duration", "0.2", "--quiet"]
    assert main([*base, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message.format(file=file) in err and "Traceback" not in err
    assert digest(db) == before and file.read_text() == "{}"


def test_steer_before_select_and_into_a_foreign_folder_are_refused(
    chosen, tmp_path, tmp_path_factory, store_of, capsys
):
    db = copy_store(tiny_store(tmp_path_factory), tmp_path, "evolved.db")
    before = digest(db)
    assert main(["steer", "--db", str(db), "--experiment", EXPERIMENT]) == 2
    assert "has no chosen agents: run `morphevo select --experiment study` first" in capsys.readouterr().err
    assert digest(db) == before
    db = copy_store(chosen, tmp_path)
    before = digest(db)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "20339_0_input_xy_theta_morphMeasures.csv").write_text("x\n")
    assert (
        main(["steer", "--db", str(db), "--experiment", EXPERIMENT, "--export", str(tmp_path / "out")]) == 2
    )
    assert "already holds other trajectory files (20339_0_input" in capsys.readouterr().err
    assert digest(db) == before
    # argparse: not a number at all
    assert main(["steer", "--db", str(db), "--experiment", EXPERIMENT, "--gains", "abc"]) == 2
    assert _runs(store_of(db, "after.db")) == []


def test_replicates_are_paired_perturbed_runs_batched_bit_for_bit(chosen, store_of):
    store = store_of(chosen)
    summary = run_steering(store, EXPERIMENT, GAINS, replicates=3, duration=0.4, threads=2)
    agents, runs = _agents(store), _runs(store)
    assert summary.ran == len(runs) == len(agents) * len(GAINS) * 3 and summary.failures == []
    assert {(r.dynamics, r.replicate) for r in runs} == {("continuous", k) for k in range(3)}
    # Committed in the stated order: agent by rank, then replicate, then gain as given.
    order = [(a.individual_id, k, g) for a in agents for k in range(3) for g in GAINS]
    assert [(r.individual_id, r.replicate, r.gain) for r in runs] == order
    with store.session() as session:
        seed = find_experiment(session, EXPERIMENT).seed
    for agent in agents:
        body, brain = develop(genome_from_dict(agent.individual.genome))
        simulator = Simulator(body, "paper")
        own = {(r.gain, r.replicate): r for r in runs if r.individual_id == agent.individual_id}
        for (gain, replicate), run in own.items():
            # One run alone, from the stated noise model, gives the stored (batched) run bit for bit.
            alone = simulator.run(steer.run_brain(brain, seed, agent.individual_id, gain, replicate, 0), 0.4)
            assert np.array_equal(alone.x, run.x) and np.array_equal(alone.s, run.s)
            assert alone.fitness == run.fitness
        # Replicate 0 is the unperturbed run; the others start elsewhere and go elsewhere.
        plain = simulator.run(dataclasses.replace(brain, sensory_gain=0.05), 0.4)
        assert np.array_equal(plain.x, own[(0.05, 0)].x)
        assert len({own[(0.0, k)].x.tobytes() for k in range(3)}) == 3


def test_more_replicates_later_add_only_the_new_ones(steered, store_of):
    store = store_of(steered)
    before = {r.id: r for r in _runs(store)}
    summary = run_steering(store, EXPERIMENT, GAINS, replicates=2, duration=DURATION)
    assert (summary.ran, summary.already_stored) == (len(before), len(before))
    after = _runs(store)
    assert all(np.array_equal(before[r.id].x, r.x) for r in after if r.id in before)
    assert sorted(r.replicate for r in after if r.id not in before) == [1] * len(before)


def _count(path: Path) -> int:
    with sqlite3.connect(path, timeout=60) as connection:
        count = connection.execute("SELECT count(*) FROM steering_run").fetchone()[0]
    connection.close()
    return count


def test_a_killed_steer_resumes_to_the_very_rows_of_an_uninterrupted_one(chosen, tmp_path):
    """SIGKILL a real ``morphevo steer`` process once some runs are committed, then run it again."""
    whole, killed = copy_store(chosen, tmp_path / "whole"), copy_store(chosen, tmp_path / "killed")
    args = ["--experiment", EXPERIMENT, "--replicates", "3", "--duration", "1", "--threads", "2", "--quiet"]
    assert main(["steer", "--db", str(whole), *args]) == 0
    total = _count(whole)
    cli = "import sys; from morphevo.cli import main; sys.exit(main())"
    command = [sys.executable, "-c", cli, "steer", "--db", str(killed), *args]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while _count(killed) < 4 and process.poll() is None:
            time.sleep(0.01)
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait()
    assert process.returncode == -signal.SIGKILL
    assert 4 <= _count(killed) < total
    assert main(["steer", "--db", str(killed), *args]) == 0
    assert result_rows(killed) == result_rows(whole)


def test_a_failed_run_is_listed_as_failed_every_time_and_retry_failed_runs_it_again(
    steered, tmp_path, capsys
):
    db = copy_store(steered, tmp_path)
    store = open_store(db, create=False)
    victim = _runs(store)[1]
    store.close()
    # A run that failed for a reason of its day (memory, a bug since fixed): no trajectory, fitness 0.
    with sqlite3.connect(db) as connection:
        connection.execute(
            "UPDATE steering_run SET failure = 'MemoryError: out of memory', fitness = 0, t = NULL, "
            "x = NULL, y = NULL, z = NULL, heading = NULL, tick_t = NULL, s = NULL WHERE id = ?",
            (victim.id,),
        )
    connection.close()
    args = ["steer", "--db", str(db), "--experiment", EXPERIMENT, "--duration", "1", "--quiet"]
    for _ in range(2):
        assert main(args) == 0
        out = capsys.readouterr().out
        assert "0 runs simulated" in out and ", 1 failed" in out
        assert f"failed: individual {victim.individual_id}, gain {victim.gain:g}: MemoryError" in out
        assert "1 failed runs were stored before: --retry-failed runs them again" in out
    assert main([*args, "--retry-failed"]) == 0
    out = capsys.readouterr().out
    assert "1 runs simulated (1 of them failed before)" in out and ", 0 failed" in out
    store = open_store(db, create=False)
    (again,) = [r for r in _runs(store) if r.id == victim.id]  # the same row, now a success
    store.close()
    assert again.failure is None and np.array_equal(again.x, victim.x) and again.fitness == victim.fitness
    assert len(result_rows(db)["steering_run"]) == len(result_rows(steered)["steering_run"])


def test_replicates_export_as_the_folder_layout_and_read_back(chosen, store_of, tmp_path):
    store = store_of(chosen)
    summary = run_steering(store, EXPERIMENT, GAINS, replicates=2, duration=0.2, export=tmp_path / "out")
    agents, runs = _agents(store), {(r.individual_id, r.gain, r.replicate): r for r in _runs(store)}
    assert summary.export is not None and len(summary.export.files) == len(runs)
    data = read_steering_folder(tmp_path / "out")
    assert data.replicates == 2 and set(data.robots) == {str(a.individual_id) for a in agents}
    for agent in agents:
        robot = data.robots[str(agent.individual_id)]
        for gain in GAINS:
            assert robot.runs[gain] is robot.replicates[gain][0]
            for k, read in enumerate(robot.replicates[gain]):
                assert np.array_equal(read.x, runs[(agent.individual_id, gain, k)].x)
