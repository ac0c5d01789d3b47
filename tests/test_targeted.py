"""The targeted fitness (docs/evolution.md, "Targeted locomotion"): its score on synthetic paths and on
real MuJoCo runs of agents that ignore where they are sent, the runs an evaluation makes, evolution on a
fixed standard body, and the command line."""

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.body.measures import compute_measures
from morphevo.brain.cpg import random_cpg_brain
from morphevo.brain.feedback import FeedbackBrain
from morphevo.cli import main
from morphevo.evolve.evaluation import evaluate_genome
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.evolve.targeted import progress, target_bearings, target_points, targeted_score
from morphevo.genome.genome import random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.sim.batch import run_batch
from morphevo.sim.course import course_turning_rate
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.store.db import open_store
from morphevo.store.schema import Individual

TARGETED = Fitness("targeted", gain=0.2, targets=3, distance=1.0, seed=4)


def _path(end_x: float, end_y: float, start=(0.0, 0.0)) -> Trajectory:
    """A straight 2-s path from ``start`` to (end_x, end_y), sampled at 5 Hz."""
    t = np.linspace(0.0, 2.0, 11)
    x, y = (np.linspace(a, b, 11) for a, b in zip(start, (end_x, end_y), strict=True))
    zeros = np.zeros_like(t)
    return Trajectory(t, x, y, zeros, zeros, np.degrees(np.arctan2(y, x)), np.arange(40) * 0.05, np.zeros(40))


@given(
    st.integers(2, 12),
    st.floats(0, 2 * math.pi),
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-3, 3),
    st.floats(0.1, 10),
)
@example(3, 0.0, 0.0, 0.0, 1.0, 0.1)  # three capped progresses of 0.1 average to 0.1 + 1 ulp
def test_a_path_that_ignores_the_target_scores_at_most_zero_and_progress_toward_it_counts(
    count, start, dx, dy, a, distance
):
    bearings = target_bearings(np.random.default_rng(0), count) + start
    same = [_path(dx, dy) for _ in bearings]  # straight, the same whatever the target
    tolerance = 1e-9 * (1 + math.hypot(dx, dy))
    assert targeted_score(same, bearings, distance) <= tolerance
    if math.hypot(dx, dy) <= distance:  # it ends within D of the start: exactly 0
        assert abs(targeted_score(same, bearings, distance)) < tolerance
    # toward each target by a, plus the drift (dx, dy) of every run: uncapped, the drift cancels
    toward = [_path(dx + a * math.cos(b), dy + a * math.sin(b)) for b in bearings]
    assert targeted_score(toward, bearings, 1e6) == pytest.approx(a, abs=1e-9 * (1 + abs(dx) + abs(dy)))
    assert targeted_score(toward, bearings, distance) <= min(distance, targeted_score(toward, bearings, 1e6))


def test_progress_past_the_target_counts_up_to_its_distance():
    bearings = [0.0, 2 * math.pi / 3, 4 * math.pi / 3]
    beyond = [_path(3.0 * math.cos(b), 3.0 * math.sin(b)) for b in bearings]  # 3 m toward each target
    assert targeted_score(beyond, bearings, 1.0) == pytest.approx(1.0)
    straight = [_path(3.0, 0.0)] * 3  # 3 m toward the first target whatever the target: -1/3 m
    assert targeted_score(straight, bearings, 1.0) == pytest.approx((1.0 - 1.5 - 1.5) / 3)


def test_progress_is_the_final_displacement_projected_on_the_bearing():
    assert progress(_path(3.0, 4.0, start=(1.0, 1.0)), 0.0) == pytest.approx(2.0)
    assert progress(_path(3.0, 4.0, start=(1.0, 1.0)), math.pi / 2) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="2 runs for 3 targets"):
        targeted_score([_path(1, 0)] * 2, [0.0, 1.0, 2.0], 1.0)


def test_the_bearings_are_evenly_spread_from_one_seeded_draw():
    bearings = target_bearings(np.random.default_rng(7), 4)
    np.testing.assert_allclose(np.diff(bearings), math.pi / 2)
    assert 0 <= bearings[0] < 2 * math.pi
    points = target_points(bearings, 2.0)
    assert all(math.hypot(*p) == pytest.approx(2.0) for p in points)


@pytest.fixture(scope="module")
def deaf_runs():
    """Two spider CPGs whose channel listens nowhere (v = 0: the feedback's gain cannot reach them), one
    walking nearly straight and one circling, each sent toward the three targets of ``TARGETED``."""
    spider = standard_body("spider")
    simulator = Simulator(spider, "RK4@5ms")
    genome = genome_to_dict(random_genome(np.random.default_rng(1)))
    found = {}
    for seed in range(40):
        cpg = random_cpg_brain(spider, np.random.default_rng(seed))
        deaf = cpg.__class__(cpg.weights, input_weights=np.zeros(8))
        (zero,) = run_batch(simulator, [deaf], 10.0)
        rate, walked = course_turning_rate(zero), math.hypot(zero.x[-1], zero.y[-1])
        kind = "straight" if abs(rate) < 3 else "circling" if abs(rate) > 10 else None
        if kind and walked > 0.2 and kind not in found:
            runs = run_batch(simulator, TARGETED.brains(deaf, genome), 10.0)
            found[kind] = (rate, walked, runs, genome)
        if len(found) == 2:
            return found
    raise AssertionError(f"no straight and circling walker among 40 random spider CPGs: {list(found)}")


@pytest.mark.parametrize("kind", ["straight", "circling"])
def test_an_agent_that_ignores_where_it_is_sent_scores_zero_in_real_mujoco(deaf_runs, kind):
    _, walked, runs, genome = deaf_runs[kind]
    assert all(np.array_equal(run.x, runs[0].x) for run in runs)  # one path, whatever the target
    assert abs(TARGETED.score(runs, genome)) < 1e-12 * walked
    # while each target alone sees it progress or retreat by up to the distance it walked
    progresses = [progress(run, b) for run, b in zip(runs, TARGETED.bearings(genome, 0), strict=True)]
    assert max(abs(p) for p in progresses) > 0.2 * walked


def test_an_evaluation_runs_the_feedback_toward_each_target_of_each_replicate():
    fitness = Fitness("targeted", gain=0.3, targets=4, distance=2.5, replicates=2, seed=9, sensory_limit=1.5)
    genome = genome_to_dict(random_genome(np.random.default_rng(2), with_channel=True))
    cpg = random_cpg_brain(standard_body("gecko"), np.random.default_rng(2))
    brains = fitness.brains(cpg, genome)
    assert len(brains) == fitness.runs == 8 and all(isinstance(b, FeedbackBrain) for b in brains)
    assert {b.left_gain for b in brains} == {0.3} and {b.cpg.sensory_limit for b in brains} == {1.5}
    for replicate in (0, 1):
        own = brains[4 * replicate : 4 * replicate + 4]
        bearings = fitness.bearings(genome, replicate)
        np.testing.assert_allclose([b.target for b in own], target_points(bearings, 2.5))
    assert brains[0].cpg.initial_state is None and brains[4].cpg.initial_state is not None  # replicate 1
    assert not np.allclose(fitness.bearings(genome, 0), fitness.bearings(genome, 1))
    other = genome_to_dict(random_genome(np.random.default_rng(3), with_channel=True))
    assert not np.allclose(fitness.bearings(genome, 0), fitness.bearings(other, 0))
    np.testing.assert_array_equal(fitness.bearings(genome, 0), fitness.bearings(dict(genome), 0))
    assert fitness.describe_run(5) == "target 1, replicate 1" and fitness.summary_run == 0


def test_a_targeted_evaluation_on_a_fixed_body_is_deterministic_and_measures_that_body():
    genome = genome_to_dict(random_genome(np.random.default_rng(11), with_channel=True))
    first = evaluate_genome(genome, "RK4@5ms", 6.0, "continuous", TARGETED, body="gecko")
    again = evaluate_genome(genome, "RK4@5ms", 6.0, "continuous", TARGETED, body="gecko")
    assert first == again and first.failure is None
    assert first.measures == compute_measures(standard_body("gecko"))


def test_an_evolution_on_a_fixed_body_keeps_the_body_and_evolves_the_channel(tmp_path):
    fixed = preset("targeted-quick").replace(
        name="fixed", population_size=3, offspring_size=2, generations=1, repetitions=1, duration=6.0
    )
    db = f"sqlite:///{tmp_path / 'e.sqlite'}"
    run_experiment(fixed.replace(body="spider"), db, seed=5, workers=1, progress=False)
    store = open_store(db)
    with store.session() as session:
        individuals = session.query(Individual).all()
    store.close()
    spider = compute_measures(standard_body("spider"))
    assert len(individuals) == 5 and all(i.measures == spider for i in individuals)
    assert all(i.genome["version"] == 2 and i.genome["brain"]["channel"] for i in individuals)
    assert all(i.failure is None for i in individuals)


def test_evolve_refuses_a_body_that_is_neither_standard_nor_a_file(tmp_path, capsys):
    db = tmp_path / "b.sqlite"
    assert main(["evolve", "--preset", "targeted-quick", "--body", "horse", "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert "--body: horse: cannot read body" in err and "standard bodies: gecko, snake, spider" in err
    assert not db.exists()
