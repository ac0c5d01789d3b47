"""The arrival fitness (docs/evolution.md, "Arrival"): its closeness and score on synthetic paths, the
runs of an evaluation (a zero-gain run measures the agent's own distance, then feedback toward targets
at it), the walk that replicates must walk to be sent, real MuJoCo runs of agents that ignore where they
are sent, an evolution and its goto evaluation, and the refused settings."""

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.brain.feedback import FeedbackBrain
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import develop_genome, evaluate_genome, phenotype_key
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.evolve.targeted import (
    ARRIVAL_RADIUS,
    MAX_OWN_DISTANCE,
    arrival_score,
    closeness,
    own_distance,
    target_points,
)
from morphevo.genome.genome import random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.sim.batch import run_batch
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.store.db import open_store
from morphevo.store.schema import Individual

ARRIVAL = Fitness("arrival", gain=1.5, targets=3, replicates=2, statistic=0.0, seed=4, carrier="command")


def _path(xs, ys) -> Trajectory:
    """A path through the points (xs, ys), one 5-Hz sample each."""
    x, y = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    t = np.arange(x.size) * 0.2
    zeros = np.zeros_like(t)
    ticks = 4 * x.size
    return Trajectory(t, x, y, zeros, zeros, zeros, np.arange(ticks) * 0.05, np.zeros(ticks))


def _straight(end: tuple[float, float], samples: int = 41) -> Trajectory:
    return _path(np.linspace(0, end[0], samples), np.linspace(0, end[1], samples))


coordinates = st.floats(-4, 4, allow_nan=False)


@given(
    st.integers(2, 12),
    st.floats(0, 2 * math.pi),
    st.floats(0.05, 3.0),
    st.lists(st.tuples(coordinates, coordinates), min_size=1, max_size=30),
)
def test_a_path_that_does_not_depend_on_the_target_scores_zero(count, start, distance, points):
    bearings = start + 2 * math.pi * np.arange(count) / count
    targets = target_points(bearings, distance)
    path = _path([0.0, *(p[0] for p in points)], [0.0, *(p[1] for p in points)])  # any path from the start
    assert arrival_score([path] * count, targets, distance) == pytest.approx(0.0, abs=1e-12)


@given(st.integers(2, 4), st.floats(0, 2 * math.pi), st.floats(0.05, 3.0), st.floats(0.0, 1.0))
def test_runs_that_arrive_each_at_their_own_target_score_one(count, start, distance, past):
    targets = target_points(start + 2 * math.pi * np.arange(count) / count, distance)
    # straight to its own target and up to rho D beyond (still inside the disc), nowhere near the others
    runs = [_straight((x * (1 + past * ARRIVAL_RADIUS), y * (1 + past * ARRIVAL_RADIUS))) for x, y in targets]
    assert arrival_score(runs, targets, distance) == pytest.approx(1.0)
    # and the score is antisymmetric: each run sent to the next target scores -1/(N - 1) of it
    shifted = runs[1:] + runs[:1]
    assert arrival_score(shifted, targets, distance) == pytest.approx(-1.0 / (count - 1))


def test_closeness_is_one_in_the_disc_zero_no_nearer_than_the_start_and_linear_between():
    target = (2.0, 0.0)
    assert closeness(_straight((2.0 - 0.5 * 0.99, 0.0)), target, 2.0) == 1.0  # within rho D = 0.5 m
    assert closeness(_straight((-1.0, 0.0)), target, 2.0) == 0.0  # walked away: the start is nearest
    assert closeness(_straight((0.0, 0.0), samples=2), target, 2.0) == 0.0  # stood still
    halfway = closeness(_path(np.linspace(0, 1.25, 126), np.zeros(126)), target, 2.0)  # 0.75 m short
    assert halfway == pytest.approx((2.0 - 0.75) / (0.75 * 2.0))
    assert own_distance(_straight((30.0, 0.0))) == MAX_OWN_DISTANCE
    with pytest.raises(ValueError, match="at least 2"):
        arrival_score([_straight((1, 0))], [(1.0, 0.0)], 1.0)


def test_an_evaluation_measures_the_own_distance_at_gain_zero_then_sends_the_feedback_there():
    genome = genome_to_dict(random_genome(np.random.default_rng(2), with_channel=True))
    cpg = random_cpg_brain(standard_body("gecko"), np.random.default_rng(2))
    zero = ARRIVAL.distance_brains(cpg, genome)
    assert len(zero) == 2 and all(b.sensory_gain == 0 for b in zero) and zero[1].initial_state is not None
    brains = ARRIVAL.brains(cpg, genome, [0.8, 1.7])
    assert len(brains) == ARRIVAL.runs == 6 and all(isinstance(b, FeedbackBrain) for b in brains)
    for replicate, distance in ((0, 0.8), (1, 1.7)):
        own = brains[3 * replicate : 3 * replicate + 3]
        expected = target_points(ARRIVAL.bearings(genome, replicate), distance)
        np.testing.assert_allclose([b.target for b in own], expected)
    # a replicate that does not walk (D below 0.05 m) runs no feedback and scores 0
    assert len(ARRIVAL.brains(cpg, genome, [0.01, 1.7])) == 3
    assert ARRIVAL.describe_run(1, [0.01, 1.7]) == "target 1, replicate 1"
    runs = [_straight(b.target) for b in ARRIVAL.brains(cpg, genome, [0.01, 1.7])]  # each arrives
    assert ARRIVAL.score(runs, genome, [0.01, 1.7]) == 0.0  # the worse replicate: the one that stood
    mean = dataclasses.replace(ARRIVAL, statistic="mean")
    assert mean.score(runs, genome, [0.01, 1.7]) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="own distances"):
        ARRIVAL.brains(cpg, genome)
    assert ARRIVAL.distance_duration(40.0) == 20.0 and ARRIVAL.distance_duration(5.0) == 2.4
    assert ARRIVAL.simulated_seconds(40.0) == 6 * 40.0 + 2 * 20.0


WALK = dataclasses.replace(ARRIVAL, walk=0.5)
#: A genome (its bearings) and a gecko CPG for the runs of a fitness on synthetic paths.
GENOME = genome_to_dict(random_genome(np.random.default_rng(2), with_channel=True))
GECKO_CPG = random_cpg_brain(standard_body("gecko"), np.random.default_rng(2))


@settings(deadline=None)
@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0))
def test_with_a_walk_a_replicate_short_of_it_is_not_sent_and_scores_its_share_of_it_less_one(d0, d1):
    genome, cpg = GENOME, GECKO_CPG
    mean = dataclasses.replace(WALK, statistic="mean")
    sent = [d for d in (d0, d1) if d >= 0.5]
    brains = mean.brains(cpg, genome, [d0, d1])
    assert len(brains) == 3 * len(sent)
    # the paths do not depend on where the agent is sent: a sent replicate scores 0
    runs = [_straight((0.3, -0.2))] * len(brains)
    expected = [0.0 if d >= 0.5 else d / 0.5 - 1 for d in (d0, d1)]
    assert mean.score(runs, genome, [d0, d1]) == pytest.approx(np.mean(expected), abs=1e-12)
    assert WALK.score(runs, genome, [d0, d1]) == pytest.approx(min(expected), abs=1e-12)
    # so whoever walks W and ignores where it is sent beats every body that walks less, by how far
    assert all(-1 <= WALK.unsent_score(d) < 0 for d in (d0, d1) if d < 0.5)
    assert (d0 <= d1 < 0.5) <= (WALK.unsent_score(d0) <= WALK.unsent_score(d1))


def test_without_a_walk_the_arrival_fitness_is_unchanged():
    assert Fitness("arrival").walk == 0 and ARRIVAL.least_distance == 0.05 and WALK.least_distance == 0.5
    assert ARRIVAL.unsent_score(0.01) == 0.0 and WALK.unsent_score(0.1) == pytest.approx(-0.8)


def test_a_body_that_walks_less_than_the_walk_scores_its_share_of_it_in_real_mujoco():
    genome = genome_to_dict(random_genome(np.random.default_rng(11), with_channel=True))
    fitness = Fitness("arrival", gain=1.5, targets=2, seed=3, carrier="command", walk=3.0)
    result = evaluate_genome(genome, "RK4@5ms", 10.0, "continuous", fitness, body="spider")
    assert result.failure is None and result.displacement < 3.0  # 5 s: no spider walks 3 m
    assert result.fitness == pytest.approx(result.displacement / 3.0 - 1.0)
    # the walk is part of the phenotype key: the same genome under another walk is another result
    key = phenotype_key(genome, "RK4@5ms", 10.0, "continuous", fitness, body="spider")
    other = dataclasses.replace(fitness, walk=2.0)
    assert key != phenotype_key(genome, "RK4@5ms", 10.0, "continuous", other, body="spider")


@pytest.fixture(scope="module")
def deaf_gecko():
    """A gecko CPG whose channel listens nowhere (v = 0) that walks, and a genome to draw bearings from."""
    gecko = standard_body("gecko")
    simulator = Simulator(gecko, "RK4@5ms")
    genome = genome_to_dict(random_genome(np.random.default_rng(1), with_channel=True))
    for seed in range(40):
        cpg = random_cpg_brain(gecko, np.random.default_rng(seed))
        deaf = cpg.__class__(cpg.weights, input_weights=np.zeros(cpg.weights.shape[0]), carrier="command")
        (zero,) = run_batch(simulator, [deaf], 5.0)
        if own_distance(zero) > 0.2:
            return simulator, deaf, genome, own_distance(zero)
    raise AssertionError("no walking gecko among 40 random CPGs")


def test_an_agent_that_ignores_where_it_is_sent_scores_zero_in_real_mujoco(deaf_gecko):
    simulator, deaf, genome, distance = deaf_gecko
    fitness = Fitness("arrival", gain=1.5, targets=3, seed=4, carrier="command")
    runs = run_batch(simulator, fitness.brains(deaf, genome, [distance]), 10.0)
    assert all(np.array_equal(run.x, runs[0].x) for run in runs)  # one path, whatever the target
    assert fitness.score(runs, genome, [distance]) == pytest.approx(0.0, abs=1e-12)
    targets = target_points(fitness.bearings(genome, 0), distance)
    assert max(closeness(runs[0], t, distance) for t in targets) > 0  # while it comes nearer to one


def test_an_arrival_evaluation_is_deterministic_and_its_summary_is_the_zero_gain_run():
    genome = genome_to_dict(random_genome(np.random.default_rng(11), with_channel=True))
    fitness = Fitness("arrival", gain=1.5, targets=2, seed=3, carrier="command")
    first = evaluate_genome(genome, "RK4@5ms", 10.0, "continuous", fitness, body="spider")
    again = evaluate_genome(genome, "RK4@5ms", 10.0, "continuous", fitness, body="spider")
    assert first == again and first.failure is None and -1 <= first.fitness <= 1
    simulator = Simulator(standard_body("spider"), "RK4@5ms")
    _, brain = develop_genome(genome, "continuous", "spider")
    (zero,) = run_batch(simulator, fitness.distance_brains(brain, genome), 5.0)
    assert first.displacement == zero.fitness  # the behaviour summary: the 5-s zero-gain run
    key = phenotype_key(genome, "RK4@5ms", 10.0, "continuous", fitness, body="spider")
    assert key is not None and key != phenotype_key(genome, "RK4@5ms", 10.0, "continuous", fitness, "gecko")
    # another GRN on the fixed body: the same brains at gain 0, but other bearings, so other runs
    regrown = genome | {"body": genome_to_dict(random_genome(np.random.default_rng(12)))["body"]}
    _, same = develop_genome(regrown, "continuous", "spider")
    assert all(
        np.array_equal(a.weights, b.weights)
        for a, b in zip(
            fitness.distance_brains(same, regrown), fitness.distance_brains(brain, genome), strict=True
        )
    )
    assert phenotype_key(regrown, "RK4@5ms", 10.0, "continuous", fitness, body="spider") != key


def test_an_arrival_evolution_stores_its_individuals_and_goto_eval_runs_on_them(tmp_path, capsys):
    settings = preset("arrival-quick").replace(
        name="arr", population_size=3, offspring_size=2, generations=1, repetitions=1, duration=10.0
    )
    db = tmp_path / "a.sqlite"
    run_experiment(settings.replace(body="spider"), f"sqlite:///{db}", seed=5, workers=1, progress=False)
    store = open_store(f"sqlite:///{db}")
    with store.session() as session:
        individuals = session.query(Individual).order_by(Individual.id).all()
        robot = max(individuals, key=lambda i: i.fitness).id
        assert len(individuals) == 5 and all(i.failure is None for i in individuals)
        assert all(-1 <= i.fitness <= 1 for i in individuals)
    store.close()
    argv = ["goto-eval", "--db", str(db), "--experiment", "arr", "--robot", str(robot), "--duration", "10"]
    assert main([*argv, "--replicates", "1", "--format", "json", "--quiet"]) == 0
    (agent,) = json.loads(capsys.readouterr().out)["agents"]
    assert agent["robot"] == robot and agent["channel"] == "evolved" and agent["left_gain"] == 1.5


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"fitness_distance": 2.0}, 'fitness_distance = 2.0: not a setting of fitness "arrival"'),
        ({"fitness_targets": 1}, "fitness_targets must be"),
        ({"duration": 8.0}, 'fitness "arrival" needs a duration of at least 10 s'),
        ({"fitness_threshold": 1.0}, "not a setting of fitness"),
        ({"fitness_walk": 0.01}, r"fitness_walk must be 0 or a number of m in \[0.05, 3\], not 0.01"),
        ({"fitness_walk": 3.5}, "fitness_walk must be 0 or"),
        ({"fitness_walk": -1.0}, "fitness_walk must be 0 or"),
        ({"fitness_walk": True}, "fitness_walk must be 0 or"),
        ({"fitness_walk": "far"}, "fitness_walk must be 0 or"),
        ({"fitness_walk": math.nan}, "fitness_walk must be 0 or"),
    ],
)
def test_settings_an_arrival_fitness_cannot_use_are_refused(change, message):
    with pytest.raises(MorphevoError, match=message):
        preset("arrival-quick").replace(**change)


@pytest.mark.parametrize("name", ["targeted-quick", "quick", "steerable-quick"])
def test_only_the_arrival_fitness_has_a_walk(name):
    with pytest.raises(MorphevoError, match=r"fitness_walk = 0\.5: not a setting of fitness"):
        preset(name).replace(fitness_walk=0.5)
    assert preset("arrival-quick").replace(fitness_walk=0.5).fitness_function(1).walk == 0.5


def test_evolve_refuses_a_bad_arrival_config_and_stores_nothing(tmp_path, capsys):
    config = tmp_path / "bad.toml"
    base = [line for line in _preset_text().splitlines() if not line.startswith("fitness_targets")]
    config.write_text("\n".join([*base, "fitness_targets = 1"]) + "\n")
    db = tmp_path / "bad.sqlite"
    assert main(["evolve", "--config", str(config), "--db", str(db), "--quiet"]) == 2
    assert "fitness_targets" in capsys.readouterr().err and not db.exists()
    config.write_text("\n".join([*base, "fitness_walk = 9"]) + "\n")
    assert main(["evolve", "--config", str(config), "--db", str(db), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "fitness_walk" in err and "Traceback" not in err and not db.exists()


def _preset_text() -> str:
    from importlib.resources import files

    return (files("morphevo.evolve") / "presets" / "arrival-quick.toml").read_text(encoding="utf-8")
