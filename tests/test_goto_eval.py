"""``morphevo goto-eval`` on a real tiny store: runs stored, successes recomputed from the stored paths,
resumable (more replicates, an interrupted process), bad input refused with nothing stored; the figure
and the table from the store."""

from __future__ import annotations

import json
import math
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from morphevo.cli import main
from morphevo.goto.agent import Choice
from morphevo.goto.evaluate import DIRECTIONS, GotoDesign, compare, run_goto_eval
from morphevo.report.goto import evaluations, goto_section
from morphevo.store.db import open_store
from morphevo.store.schema import Calibration
from tests.conftest import EXPERIMENT, chosen_store, copy_store, digest

#: Short runs: D over 1 s, 1-s runs, every agent counted however little it moves.
SHORT = ["--duration", "1", "--distance-duration", "1", "--min-distance", "0", "--window", "0.5"]
GIVEN = ["--input-joint", "0", "--left-gain", "0.1"]


@pytest.fixture(scope="module")
def chosen(tmp_path_factory):
    return chosen_store(tmp_path_factory)


@pytest.fixture(scope="module")
def ids(chosen) -> list[int]:
    """The chosen agents' individual ids, by rank."""
    with sqlite3.connect(chosen) as connection:
        return [row[0] for row in connection.execute("SELECT individual_id FROM chosen_agent ORDER BY rank")]


def _one(ids) -> list[str]:
    """One agent, and one fixed gain: the fewest runs."""
    return ["--robot", str(ids[0]), "--fixed", "1"]


def _eval(db, *options, capsys=None) -> dict:
    code = main(
        ["goto-eval", "--db", str(db), "--experiment", EXPERIMENT, *SHORT, *GIVEN, "--quiet", *options]
    )
    assert code == 0
    return json.loads(capsys.readouterr().out)


def _runs(db) -> list[tuple]:
    """Every stored goto run as (individual, direction, gain, replicate, t, x, y, failure), sorted."""
    with sqlite3.connect(db) as connection:
        rows = connection.execute(
            "SELECT a.individual_id, r.direction, r.gain, r.replicate, r.t, r.x, r.y, r.failure "
            "FROM goto_run r JOIN goto_agent a ON a.id = r.agent_id"
        ).fetchall()
    return sorted(rows, key=lambda row: row[:4])


def _reached(x: bytes, y: bytes, target: tuple[float, float], radius: float) -> bool:
    """The stored path (float64 bytes) comes within ``radius`` of ``target``."""
    return np.hypot(np.frombuffer(x) - target[0], np.frombuffer(y) - target[1]).min() <= radius


def _agents(db) -> dict[int, float]:
    with sqlite3.connect(db) as connection:
        return dict(connection.execute("SELECT individual_id, distance FROM goto_agent").fetchall())


def test_goto_eval_stores_every_run_and_its_counts_follow_from_the_paths(chosen, ids, tmp_path, capsys):
    db = copy_store(chosen, tmp_path)
    two = ["--robot", str(ids[0]), "--robot", str(ids[1])]
    result = _eval(db, *two, "--replicates", "2", "--format", "json", capsys=capsys)
    agents = result["agents"]
    assert [a["robot"] for a in agents] == ids[:2]
    assert {"robot", "successes", "baseline_successes"} <= set(agents[0])
    assert result["cost"] == {"runs_per_agent": (8 + 1 + 2) * 2 + 1, "simulated_s_per_agent": 23.0}
    runs = _runs(db)
    assert len(runs) == len(agents) * (8 + 1 + 2) * 2 == result["ran"]
    distances = _agents(db)
    for agent in agents:
        robot, distance = agent["robot"], agent["distance"]
        assert distance == distances[robot] and 0 < distance <= 3.0
        own = [r for r in runs if r[0] == robot]
        targets = [
            (distance * math.cos(k * math.pi / 4), distance * math.sin(k * math.pi / 4)) for k in range(8)
        ]

        # The open loop: one run per replicate, judged against every target.
        open_loop = [r for r in own if r[1] == -1 and r[2] == 0.0]
        assert len(open_loop) == 2
        rates = [
            np.mean([_reached(r[5], r[6], target, 0.25 * distance) for r in open_loop]) for target in targets
        ]
        assert agent["baseline_successes"] == sum(rate >= 0.5 for rate in rates)
        # Feedback: one run per target and replicate, with the turning gain.
        feedback = [r for r in own if r[1] >= 0]
        assert {(r[1], r[3]) for r in feedback} == {(d, k) for d in range(8) for k in range(2)}
        assert {r[2] for r in feedback} == {0.1}
        rates = [
            np.mean([_reached(r[5], r[6], targets[r[1]], 0.25 * distance) for r in feedback if r[1] == d])
            for d in range(8)
        ]
        assert agent["successes"] == sum(rate >= 0.5 for rate in rates)
        assert {r[2] for r in own if r[1] == -1} == {0.0, -0.1, 0.1}
        # The paired comparison counts the (target, replicate) pairs only one controller reached.
        radius = 0.25 * distance
        pairs = [
            (_reached(f[5], f[6], targets[f[1]], radius), _reached(o[5], o[6], targets[f[1]], radius))
            for f in feedback
            for o in open_loop
            if o[3] == f[3]
        ]
        versus = agent["versus_open_loop"]
        assert versus["feedback_only"] == sum(a and not b for a, b in pairs)
        assert versus["open_loop_only"] == sum(b and not a for a, b in pairs)
    shares = [a["successes"] >= 6 for a in agents]
    assert result["share_6_of_8"] == pytest.approx(sum(shares) / len(agents))


def test_the_paired_comparison_against_the_open_loop():
    everything, nothing = np.ones((8, 2), dtype=bool), np.zeros((8, 2), dtype=bool)
    all_better = compare(everything, nothing)
    assert (all_better.difference, all_better.feedback_only, all_better.open_loop_only) == (1.0, 16, 0)
    assert all_better.p == pytest.approx(2 * 0.5**16)
    assert all_better.as_dict()["significant"]
    same = compare(everything, everything)
    assert (same.difference, same.p, same.low, same.high) == (0.0, 1.0, 0.0, 0.0)
    mixed = everything.copy()
    mixed[:3, 0] = False  # 3 pairs only the open loop reached
    worse = compare(mixed, everything)
    assert worse.difference == pytest.approx(-3 / 16) and worse.low < worse.difference < worse.high
    assert not worse.as_dict()["significant"]


def test_more_replicates_extend_and_an_interrupted_eval_resumes_to_the_same_rows(
    chosen, ids, tmp_path, capsys
):
    whole = copy_store(chosen, tmp_path / "whole")
    _eval(whole, *_one(ids), "--replicates", "2", "--format", "json", capsys=capsys)
    expected = _runs(whole)
    # One replicate first, then two: the second call runs only replicate 1.
    grown = copy_store(chosen, tmp_path / "grown")
    first = _eval(grown, *_one(ids), "--replicates", "1", "--format", "json", capsys=capsys)
    second = _eval(grown, *_one(ids), "--replicates", "2", "--format", "json", capsys=capsys)
    assert (second["ran"], second["already_stored"]) == (first["ran"], first["ran"])
    assert _runs(grown) == expected
    # A process killed midway keeps whole runs; the same command finishes the rest.
    killed = copy_store(chosen, tmp_path / "killed")
    command = [sys.executable, "-c", "import sys; from morphevo.cli import main; sys.exit(main())"]
    args = [
        "goto-eval",
        "--db",
        str(killed),
        "--experiment",
        EXPERIMENT,
        *SHORT,
        *GIVEN,
        *_one(ids),
        "--replicates",
        "2",
    ]
    process = subprocess.Popen([*command, *args, "--replicates", "2", "--quiet", "--threads", "1"])
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        try:
            if len(_runs(killed)) >= 3:
                break
        except sqlite3.OperationalError:  # the tables are not there yet
            pass
        time.sleep(0.05)
    process.kill()
    process.wait()
    assert 0 < len(_runs(killed)) < len(expected)
    again = _eval(killed, *_one(ids), "--replicates", "2", "--format", "json", capsys=capsys)
    assert again["already_stored"] > 0
    assert _runs(killed) == expected


def test_bad_input_is_refused_and_nothing_is_stored(chosen, tmp_path, capsys):
    db = copy_store(chosen, tmp_path)
    before = digest(db)
    base = ["goto-eval", "--db", str(db), "--experiment", EXPERIMENT, "--quiet"]
    cases = [
        ([], "no qualified calibration"),
        ([*GIVEN, "--duration", "0"], "'0' must be > 0"),
        ([*GIVEN, "--duration", "5000"], "above the limit"),
        ([*GIVEN, "--duration", "1.1"], "multiple"),
        ([*GIVEN, "--replicates", "1001"], "above the limit"),
        ([*GIVEN, "--robot", "99999"], "has no individual"),
        ([*GIVEN, "--fixed", "0"], "fixed gains"),
        (["--input-joint", "0"], "needs --left-gain"),
        (["--input-joint", "50", "--left-gain", "0.1"], "does not exist"),
    ]
    for options, message in cases:
        assert main([*base, *options]) == 2, options
        assert message in capsys.readouterr().err, options
    assert main(["goto-eval", "--db", str(db), "--experiment", "nope", *GIVEN]) == 2
    assert digest(db) == before


def test_the_calibrated_choice_is_used_and_uncalibrated_agents_are_left_out(chosen, ids, tmp_path, capsys):
    db = copy_store(chosen, tmp_path)
    store = open_store(db, create=False)
    try:
        with store.session() as session, session.begin():
            for qualified, robot in ((True, ids[0]), (False, ids[1])):
                session.add(
                    Calibration(
                        individual_id=robot,
                        dynamics="continuous",
                        physics="paper",
                        duration=30.0,
                        design="{}",
                        input_hinge=1,
                        gain=-0.2,
                        qualified=qualified,
                        candidates=[],
                    )
                )
    finally:
        store.close()
    base = ["goto-eval", "--db", str(db), "--experiment", EXPERIMENT, *SHORT, *_one(ids), "--quiet"]
    assert main([*base, "--format", "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    (agent,) = result["agents"]
    assert (agent["robot"], agent["input_hinge"], agent["left_gain"], agent["source"]) == (
        ids[0],
        1,
        -0.2,
        "calibrated",
    )
    assert (
        main(
            ["goto-eval", "--db", str(db), "--experiment", EXPERIMENT, *SHORT, "--quiet", "--format", "json"]
        )
        == 0
    )
    assert sorted(json.loads(capsys.readouterr().out)["uncalibrated"]) == sorted(ids[1:])
    before = digest(db)
    assert main([*base, "--robot", str(ids[1])]) == 2  # named, but only the paper's fallback is stored
    assert "no qualified calibration" in capsys.readouterr().err
    assert digest(db) == before


def test_the_report_section_is_made_from_the_store(chosen, ids, tmp_path):
    db = copy_store(chosen, tmp_path)
    store = open_store(db, create=False)
    try:
        design = GotoDesign(duration=1.0, distance_duration=1.0, min_distance=0.0)
        summary = run_goto_eval(
            store, EXPERIMENT, design=design, replicates=1, choice=Choice(0, 0.1, "given")
        )
        with store.session() as session:
            (evaluation,) = evaluations(session, 1)
            section = goto_section(session, evaluation, tmp_path / "figures")
    finally:
        store.close()
    (table,) = section.tables
    assert [row[0] for row in table.rows] == [r.robot for r in summary.results]
    assert all(row[4].endswith(f"of {DIRECTIONS}") for row in table.rows)
    (figure,) = section.figures
    assert figure.path.stat().st_size > 1000
