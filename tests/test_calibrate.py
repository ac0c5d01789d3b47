"""Per-robot calibration: the choice rule on stated effects, and the whole command on a real store (one
small agent of the session's ``tiny`` experiment, chosen directly; 10.4-s runs, the shortest the
course turning rate measures)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import select

from morphevo.analysis.commands import judge_commands
from morphevo.analysis.significance import GainEffect
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.report.calibration import calibration_sections
from morphevo.steering.calibrate import Candidate, Design, choose, screen
from morphevo.steering.choose import chosen_agents
from morphevo.steering.steer import trajectory
from morphevo.store.db import final_individuals, find_experiment, open_store
from morphevo.store.schema import Calibration, ChosenAgent, SteeringRun
from tests.conftest import EXPERIMENT, copy_store, digest, result_rows, tiny_store

DURATION = "10.4"
ARGS = [
    "--experiment",
    EXPERIMENT,
    "--duration",
    DURATION,
    "--magnitudes",
    "0.05",
    "--calibration-replicates",
    "2",
    "--held-out-replicates",
    "2",
    "--screen-replicates",
    "0",
    "--threads",
    "2",
]


def _effect(gain: float, effect: float, p: float) -> GainEffect:
    return GainEffect(gain, effect, effect - 1, effect + 1, p, 4, 4)


def _candidate(hinge: int, plus: float, minus: float, p: float = 0.01, kept: float = 0.9) -> Candidate:
    return Candidate(hinge, 0.05, _effect(0.05, plus, p), _effect(-0.05, minus, p), kept)


def test_the_choice_is_the_largest_significant_steering_that_keeps_half_the_walk():
    found = [
        _candidate(0, 3.0, -1.5),  # steers, smaller |effect| 1.5
        _candidate(1, -4.0, 2.0),  # steers swapped: its left gain is -0.05, smaller |effect| 2
        _candidate(2, 9.0, -9.0, p=0.2),  # not significant
        _candidate(3, 9.0, -9.0, kept=0.4),  # keeps too little displacement
        _candidate(4, 9.0, 8.0),  # both signs turn left: no steering
        _candidate(5, 9.0, -0.3),  # one sign below the minimum effect
    ]
    assert [c.steers for c in found] == [True, True, False, False, False, False]
    best = choose(found)
    assert best is found[1] and best.left_gain == -0.05 and best.score == 2.0
    assert choose(found[2:]) is None


@pytest.mark.parametrize(
    ("design", "message"),
    [
        (dict(magnitudes=(0.05, -0.2)), "gain magnitudes must be > 0"),
        (dict(magnitudes=(0.05, 0.05)), "gain 0.05 is given twice"),
        (dict(magnitudes=tuple(range(1, 12))), "number of magnitudes 11 is above the limit of 10"),
        (dict(calibration=1), "calibration replicates must be >= 2, not 1"),
        (dict(held_out=1), "held-out replicates must be >= 2, not 1"),
        (dict(calibration=600, held_out=600), "replicates in all 1,200 is above the limit of 1,000"),
        (dict(calibration=3, screen=3, keep=1), "screen replicates 3 is above the limit of 2"),
        (dict(calibration=3, screen=2, keep=0), "kept candidates must be >= 1, not 0"),
        (dict(calibration=3, screen=1, keep=1), "screen replicates must be 0 .no screen. or >= 2, not 1"),
        (dict(calibration=3, keep=2), r"kept candidates \(2\) need screen replicates"),
    ],
)
def test_bad_designs_are_refused(design, message):
    with pytest.raises(MorphevoError, match=message):
        Design(**design)


def test_the_runs_per_agent_are_stated():
    assert Design((0.05, 0.2), 4, 4).runs_per_agent(8) == 4 * (1 + 2 * 8 * 2) + 5 * 4
    # Screened: 12 zero-gain runs, 16 candidates x 2 signs x 3, the 2 kept x 2 signs x 9 more.
    assert Design((0.05, 0.2), 12, 4, 3, 2).runs_per_agent(8) == 12 + 16 * 2 * 3 + 2 * 2 * 9 + 5 * 4
    assert Design((0.05,), 12, 4, 3, 5).calibration_runs(1) == 12 + 2 * 3 + 2 * 9  # keeps what there is


def test_the_screen_keeps_the_opposite_effects_that_rank_first():
    found = [
        _candidate(0, 3.0, -1.5),  # opposite, smaller |effect| 1.5
        _candidate(1, 9.0, 8.0),  # same direction: never kept
        _candidate(2, -4.0, 2.0, p=0.5),  # opposite, 2: no test in the screen
        _candidate(3, 0.5, -1.5),  # opposite, 0.5
    ]
    assert screen(found, 2) == [found[2], found[0]]
    assert screen(found, 10) == [found[2], found[0], found[3]]
    assert screen(found[1:2], 1) == []


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    """The ``tiny`` store with one agent chosen by hand: the first final individual with 2 hinges."""
    path = copy_store(tiny_store(tmp_path_factory), tmp_path_factory.mktemp("small"))
    store = open_store(path, create=False)
    try:
        with store.session() as session, session.begin():
            final = final_individuals(session, 1)
            pick = next(i for i in final if len(develop(genome_from_dict(i.genome))[0].hinges) == 2)
            session.add(ChosenAgent(experiment_id=1, individual_id=pick.id, rank=0, measures=pick.measures))
    finally:
        store.close()
    return path


@pytest.fixture(scope="module")
def calibrated(small, tmp_path_factory) -> tuple[Path, dict]:
    """``small`` calibrated once, uninterrupted, and the command's JSON."""
    path = copy_store(small, tmp_path_factory.mktemp("calibrated"))
    out = subprocess.run(
        [sys.executable, "-c", _CLI, "calibrate", "--db", str(path), *ARGS, "--format", "json"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return path, json.loads(out)


_CLI = "import sys; from morphevo.cli import main; sys.exit(main())"


def _stored(path: Path) -> tuple[list[SteeringRun], Calibration]:
    """Every steering run of the store and its one calibration."""
    store = open_store(path, create=False)
    try:
        with store.session() as session:
            runs = list(session.scalars(select(SteeringRun)))
            (choice,) = session.scalars(select(Calibration)).all()
    finally:
        store.close()
    return runs, choice


def test_calibrate_reports_every_agent_stores_its_choice_and_shares_zero_gain_runs(calibrated, capsys):
    path, report = calibrated
    (agent,) = report["agents"]
    assert {"robot", "input_hinge", "gain", "verdict"} <= set(agent)
    assert agent["verdict"] in ("as intended", "swapped", "no effect")
    assert agent["paper_protocol"]["input_hinge"] == 0 and agent["paper_protocol"]["gains"] == [0.05, -0.05]
    assert report["rate_paper_protocol"] in (0.0, 1.0) and report["rate_calibrated"] in (0.0, 1.0)
    assert report["design"]["calibration_replicates"] == [0, 1]
    assert report["design"]["held_out_replicates"] == [2, 3]
    # 2 hinges x 2 signs x 2 replicates + 2 zero-gain, then zero and the paper's (and the choice) held out.
    same = (agent["input_hinge"], abs(agent["gain"])) == (0, 0.05)
    assert report["runs_simulated"] == 2 * (1 + 2 * 2) + 2 * (3 if same else 5)
    runs, choice = _stored(path)
    assert len(runs) == report["runs_simulated"] and not any(r.failure for r in runs)
    assert {r.input_hinge for r in runs if r.gain == 0} == {0}  # zero-gain runs are shared by every hinge
    assert {(choice.input_hinge, choice.gain)} == {(agent["input_hinge"], agent["gain"])}
    assert len(choice.candidates) == 2  # hinges x magnitudes
    # The paper protocol's command verdict is that of its held-out runs: gain 0 and both gains as commands.
    held = {
        g: [trajectory(r) for r in runs if (r.input_hinge, r.gain) == (0, g) and r.replicate in (2, 3)]
        for g in (0.0, 0.05, -0.05)
    }
    [turns] = judge_commands({"agent": held})
    assert agent["paper_protocol"]["commands"] == str(turns.verdict)
    # Again: everything is stored, nothing runs, the same answer.
    before = digest(path)
    assert main(["calibrate", "--db", str(path), *ARGS, "--format", "json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["runs_simulated"] == 0 and again["agents"] == report["agents"]
    assert digest(path) == before


def test_a_screened_calibration_runs_every_candidate_on_the_screen_and_the_kept_on_all(
    small, tmp_path, capsys
):
    path = copy_store(small, tmp_path)
    screened = [*ARGS[: ARGS.index("--calibration-replicates")], "--calibration-replicates", "3"]
    screened += ["--held-out-replicates", "2", "--screen-replicates", "2", "--kept-candidates", "1"]
    screened += ["--threads", "2", "--format", "json"]
    assert main(["calibrate", "--db", str(path), *screened]) == 0
    report = json.loads(capsys.readouterr().out)
    (agent,) = report["agents"]
    runs, choice = _stored(path)
    screen_rows = [c for c in choice.candidates if c.get("stage") == "screen"]
    final = [c for c in choice.candidates if c.get("stage") is None]
    assert len(screen_rows) == 2 and len(final) <= 1  # both hinges screened, at most one kept
    steered = {(r.input_hinge, r.gain, r.replicate) for r in runs if r.gain != 0 and r.replicate < 3}
    kept = {(c["input_hinge"], c["magnitude"]) for c in final}
    expected = {(h, g, k) for h in (0, 1) for g in (0.05, -0.05) for k in (0, 1)}
    expected |= {(h, g, 2) for h, m in kept for g in (m, -m)}
    assert steered == expected
    if kept:  # the kept candidate's effects are over all 3 replicates, the screen's over the first 2
        (only,) = final
        (first,) = [c for c in screen_rows if c["input_hinge"] == only["input_hinge"]]
        assert (first["effect_plus"], first["effect_minus"]) != (only["effect_plus"], only["effect_minus"])
    if choice.qualified:
        assert (choice.input_hinge, abs(choice.gain)) in kept
    assert report["runs_simulated"] == len(runs)
    assert json.loads(choice.design) == {
        "magnitudes": [0.05],
        "calibration_replicates": 3,
        "screen_replicates": 2,
        "kept_candidates": 1,
    }
    assert agent["verdict"] in ("as intended", "swapped", "no effect", "failed")
    # The report reads the screened design back from what is stored.
    store = open_store(path, create=False)
    try:
        with store.session() as session:
            experiment = find_experiment(session, EXPERIMENT)
            sections, _ = calibration_sections(store, experiment, chosen_agents(session, experiment.id))
    finally:
        store.close()
    text = " ".join(p for section in sections for p in section.paragraphs)
    assert "calibration replicates 0-2 (every candidate on 0-1, the 1 best of them on all)" in text


def test_a_killed_calibration_resumes_to_the_very_rows_of_an_uninterrupted_one(small, calibrated, tmp_path):
    path = copy_store(small, tmp_path)
    command = [sys.executable, "-c", _CLI, "calibrate", "--db", str(path), *ARGS, "--quiet"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while process.poll() is None and len(result_rows(path)["steering_run"]) < 5:
            time.sleep(0.02)
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait()
    assert process.returncode == -signal.SIGKILL
    assert main(["calibrate", "--db", str(path), *ARGS, "--quiet"]) == 0
    assert result_rows(path) == result_rows(calibrated[0])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--duration", "10"], "duration 10 s is too short to calibrate: the course turning rate needs"),
        (["--duration", "1e9"], "duration 1e+09 s is above the limit of 3600 s"),
        (["--magnitudes", "0"], "gain magnitudes must be > 0"),
        (["--calibration-replicates", "1"], "calibration replicates must be >= 2"),
        (["--screen-replicates", "1"], "screen replicates must be 0 (no screen) or >= 2, not 1"),
        (["--screen-replicates", "2"], "screen replicates 2 is above the limit of 1"),
        (["--kept-candidates", "1"], "kept candidates (1) need screen replicates (>= 2)"),
        (["--dynamics", "nope"], "unknown CPG dynamics 'nope'"),
        (["--threads", "0"], "threads must be a whole number >= 1"),
        (["--experiment", "nope"], "no experiment 'nope' in the store"),
    ],
)
def test_bad_input_is_refused_and_the_store_untouched(small, tmp_path, capsys, args, message):
    path = copy_store(small, tmp_path)
    before = digest(path)
    assert main(["calibrate", "--db", str(path), *ARGS, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err
    assert digest(path) == before
