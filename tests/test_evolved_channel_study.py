"""An experiment that evolved its sensory channel through the whole study on a real SQLite store: steer
feeds s through the evolved channel (stored as ``EVOLVED_CHANNEL``), calibrate tries that channel only,
goto and goto-eval run without a calibration, the report shows it, and the targeted job runs every stage.
Bad settings of the targeted fitness are refused with nothing stored."""

from __future__ import annotations

import json
import sqlite3
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from morphevo.cli import main
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.goto.agent import load_stored_agent
from morphevo.steering.calibrate import Design, run_calibration
from morphevo.steering.choose import choose_agents
from morphevo.steering.steer import EVOLVED_CHANNEL, run_brain, run_steering
from morphevo.store.db import open_store
from tests.conftest import copy_store

NAME = "channel"
#: The targeted-quick evolution at test size: 6-s evaluations of 3 + 2 x 2 individuals, on the gecko.
SETTINGS = preset("targeted-quick").replace(
    name=NAME, population_size=3, offspring_size=2, generations=2, repetitions=1, duration=6.0, body="gecko"
)


@pytest.fixture(scope="module")
def chosen(tmp_path_factory) -> str:
    """A store with the experiment evolved and two agents chosen (do not write: copy)."""
    path = tmp_path_factory.mktemp("channel") / "c.db"
    with ThreadPoolExecutor(2) as pool:
        run_experiment(SETTINGS, str(path), seed=4, executor=pool, progress=False)
    store = open_store(path, create=False)
    try:
        choose_agents(store, NAME, n=2, top=5, min_distance=0.0)
    finally:
        store.close()
    return path


def _setups(db) -> set[int]:
    with sqlite3.connect(db) as connection:
        return {row[0] for row in connection.execute("SELECT DISTINCT input_hinge FROM steering_run")}


def test_steer_feeds_s_through_the_evolved_channel_unless_a_hinge_is_given(chosen, tmp_path):
    db = copy_store(chosen, tmp_path)
    store = open_store(db, create=False)
    try:
        summary = run_steering(store, NAME, (-0.2, 0.0, 0.2), replicates=2, duration=10.4)
        assert summary.setup.input_hinge == EVOLVED_CHANNEL and not summary.failures
        assert "the evolved channel" in summary.setup.describe()
        run_steering(store, NAME, (-0.2, 0.0, 0.2), input_hinge=1, duration=10.4)
    finally:
        store.close()
    assert _setups(db) == {EVOLVED_CHANNEL, 1}
    agent = load_stored_agent(f"sqlite:///{db}", NAME, "1", None)
    assert agent.choice.input_hinge == EVOLVED_CHANNEL and agent.choice.source == "evolved channel"
    assert agent.choice.left_gain == SETTINGS.fitness_gain and agent.cpg.carrier == SETTINGS.carrier
    channel = run_brain(agent.cpg, 4, 1, 0.2, 0, EVOLVED_CHANNEL)
    np.testing.assert_array_equal(channel.input_weights, agent.cpg.input_weights)
    paper = run_brain(agent.cpg, 4, 1, 0.2, 0, 1)
    assert paper.input_weights is None and paper.input_hinge == 1


def test_the_evolved_channel_needs_an_experiment_that_evolved_one(tmp_path, capsys):
    db = tmp_path / "plain.db"
    plain = preset("tiny").replace(name="plain")
    with ThreadPoolExecutor(2) as pool:
        run_experiment(plain, str(db), seed=1, executor=pool, progress=False)
    store = open_store(db, create=False)
    try:
        choose_agents(store, "plain", n=1, top=5, min_distance=0.0)
        with pytest.raises(Exception, match="did not evolve a sensory channel"):
            run_steering(store, "plain", input_hinge=EVOLVED_CHANNEL, duration=1.0)
    finally:
        store.close()


def test_calibrate_tries_the_evolved_channel_only(chosen, tmp_path):
    db = copy_store(chosen, tmp_path)
    store = open_store(db, create=False)
    try:
        result = run_calibration(store, NAME, Design((0.2,), 2, 2), duration=10.4)
    finally:
        store.close()
    assert result.agents and all(a.choice.input_hinge in (EVOLVED_CHANNEL, 0) for a in result.agents)
    for agent in result.agents:
        assert [c["input_hinge"] for c in agent.choice.candidates] in ([EVOLVED_CHANNEL], [])
    # candidates 2 x (1 + 2) runs, held out: zero gain, the paper's protocol and the choice
    assert _setups(db) <= {EVOLVED_CHANNEL, 0}


def test_goto_eval_runs_the_chosen_agents_without_a_calibration(chosen, tmp_path, capsys):
    db = copy_store(chosen, tmp_path)
    short = ["--duration", "2", "--distance-duration", "2", "--min-distance", "0", "--replicates", "1"]
    assert (
        main(["goto-eval", "--db", str(db), "--experiment", NAME, *short, "--format", "json", "--quiet"]) == 0
    )
    data = json.loads(capsys.readouterr().out)
    assert data["uncalibrated"] == [] and len(data["agents"]) == 2
    for agent in data["agents"]:
        assert agent["channel"] == "evolved" and agent["input_hinge"] == EVOLVED_CHANNEL
        assert agent["source"] == "evolved channel" and 0 <= agent["successes"] <= 8
        assert set(agent) >= {"robot", "successes", "baseline_successes"}
    assert data["share_6_of_8"] in (0.0, 0.5, 1.0)
    out = tmp_path / "to.csv"
    spec = f"sqlite:///{db}:{NAME}:{data['agents'][0]['robot']}"
    assert main(["goto", spec, "--target", "0.3", "0", "--duration", "2", "--out", str(out)]) == 0
    assert "replicate 0:" in capsys.readouterr().out
    assert len(out.read_text().splitlines()) == 1 + 11 and out.with_suffix(".png").stat().st_size > 0


def test_goto_eval_best_runs_each_repetitions_fittest_final_member(chosen, tmp_path, capsys):
    db = copy_store(chosen, tmp_path)
    with sqlite3.connect(db) as connection:
        fittest = connection.execute(
            "SELECT m.individual_id FROM population_member m JOIN generation g ON g.id = m.generation_id "
            'WHERE g."index" = (SELECT MAX("index") FROM generation) ORDER BY m.fitness DESC, m.slot'
        ).fetchone()[0]
    short = ["--duration", "2", "--distance-duration", "2", "--min-distance", "0", "--replicates", "1"]
    argv = ["goto-eval", "--db", str(db), "--experiment", NAME, *short, "--format", "json", "--quiet"]
    assert main([*argv, "--best"]) == 0
    assert [agent["robot"] for agent in json.loads(capsys.readouterr().out)["agents"]] == [fittest]
    assert main([*argv, "--best", "--robot", str(fittest)]) == 2
    assert "not allowed with argument --best" in capsys.readouterr().err


@pytest.mark.slow
def test_the_targeted_job_evolves_steers_and_sends_its_agents_to_targets(tmp_path, capsys):
    job = tmp_path / "job.toml"
    job.write_text(
        'name = "tq"\nseed = 3\nphysics = "default"\n'
        '[[experiments]]\nlabel = "targeted"\nevolution = "targeted-quick"\n'
        "overrides = { population_size = 3, offspring_size = 2, generations = 1, repetitions = 1, "
        "duration = 6.0 }\n"
        "[selection]\nn = 1\ntop = 30\nmin_distance = 0.1\n"
        "[steering]\ngains = [-0.2, 0.0, 0.2]\nduration = 10.4\nreplicates = 2\n"
        "[goto]\nreplicates = 1\nduration = 4.0\n"
    )
    out = tmp_path / "out"
    assert main(["paper", "--config", str(job), "--out", str(out), "--quiet", "--workers", "1"]) == 0
    printed = capsys.readouterr().out
    assert "goto: directions reached of 8 by feedback" in printed
    record = json.loads((out / "job.json").read_text())
    assert record["name"] == "tq" and [e["label"] for e in record["experiments"]] == ["targeted"]
    assert _setups(out / "morphevo.sqlite") == {EVOLVED_CHANNEL}
    report = (out / "report.html").read_text()
    assert "the evolved channel" in report and "goto" in report.lower()
    assert main(["goto-eval", "--db", str(out / "morphevo.sqlite"), "--experiment", "tq-targeted",
                 "--duration", "4", "--replicates", "1", "--format", "json", "--quiet"]) == 0  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    assert data["agents"] and data["uncalibrated"] == [] and "share_6_of_8" in data


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ('fitness = "arrive"', "unknown fitness 'arrive'"),
        ('channel = "everywhere"', "unknown channel 'everywhere'"),
        ("fitness_distance = 0.0", "fitness_distance must be a number of m in (0, 1000]"),
        ("fitness_distance = -2.0", "fitness_distance must be a number of m in (0, 1000]"),
        ("fitness_targets = 0", "fitness_targets must be >= 1, not 0"),
        ("sensory_limit = 0.0", "sensory_limit 0 is below the limit of 1e-06"),
        ("sensory_limit = 1e9", "sensory_limit 1e+09 is above the limit of 1e+06"),
        ('carrier = "gps"', "unknown carrier 'gps'"),
        ('body = "horse"', "horse: cannot read body, genome or phenotype file"),
        ("body = 3", "body must be a standard body's name or a body, not int"),
    ],
)
def test_bad_targeted_settings_exit_2_and_store_nothing(tmp_path, capsys, lines, message):
    base = {k: v for k, v in preset("targeted-quick").to_dict().items() if v is not None}
    base |= {"name": "bad", "generations": 1, "repetitions": 1}
    text = (
        "".join(f"{k} = {json.dumps(v)}\n" for k, v in base.items() if f"{k} =" not in lines) + lines + "\n"
    )
    config = tmp_path / "bad.toml"
    config.write_text(text)
    db = tmp_path / "s.db"
    assert main(["evolve", "--config", str(config), "--db", str(db), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not db.exists()
