"""The arrival fitness's ordering term (docs/evolution.md, "The ordering term"): the ordering score O
of three course turning rates, its form on both sides of 0 (B) and both at once (min(O, B)), the
paired runs at -g and +g beside each zero-gain run, the score min(F, tanh(O / O_s)) on synthetic
paths, real MuJoCo runs of an agent that ignores its input (O = 0, B <= 0, score <= 0) and of a genome
(never above its score without the term), and the refused settings."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import develop_genome, evaluate_genome, phenotype_key
from morphevo.evolve.fitness import ORDERING_FORMS, Fitness, ordered_sides, ordering, separation, sides
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.genome.genome import random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.sim.batch import run_batch
from morphevo.sim.course import course_turning_rate
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.store.db import open_store
from morphevo.store.schema import Individual

ORDERED = Fitness(
    "arrival", gain=1.0, targets=3, replicates=2, statistic=0.0, seed=4, carrier="command", ordering=5.0
)
GENOME = genome_to_dict(random_genome(np.random.default_rng(2), with_channel=True))
GECKO_CPG = random_cpg_brain(standard_body("gecko"), np.random.default_rng(2))

rates = st.floats(-90, 90, allow_nan=False)


@given(rates, rates, rates, rates)
def test_the_ordering_score_is_positive_only_when_gain_zero_lies_between_the_commands(
    left, zero, right, shift
):
    o = ordering(left, zero, right)
    assert (o > 0) == (min(left, right) < zero < max(left, right))
    assert o == ordering(right, zero, left)  # whichever command turns it left
    assert o == pytest.approx(ordering(-left, -zero, -right))  # a mirrored body orders as well
    assert o == pytest.approx(ordering(left + shift, zero + shift, right + shift), abs=1e-9)  # a drift
    assert o >= separation(left, zero, right)
    if (left - zero) * (right - zero) >= 0:  # both commands turn it the same side of gain 0's course
        assert o <= 0


@given(rates, rates, rates, st.floats(0, 90))
def test_the_both_sides_score_is_positive_only_when_one_command_turns_left_and_another_right(
    left, zero, right, shift
):
    b, three = sides(left, zero, right), (left, zero, right)
    assert (b > 0) == (max(three) > 0 > min(three))
    assert b == sides(right, zero, left) == sides(zero, left, right)  # whichever command turns which way
    assert b == pytest.approx(sides(-left, -zero, -right))  # a mirrored body
    assert b <= max(three) and b <= -min(three)
    # unlike O, a drift matters: once every command turns the course left, the feedback cannot turn right
    assert sides(*(r + shift + abs(min(three)) for r in three)) <= 0


@given(rates, rates, rates)
def test_the_ordered_both_sides_score_is_positive_only_when_the_commands_straddle_both_courses(
    left, zero, right
):
    both = ordered_sides(left, zero, right)
    assert both == min(ordering(left, zero, right), sides(left, zero, right))
    # the commands order around gain 0's course and turn it to opposite sides of straight
    straddle = min(left, right) < min(zero, 0.0) and max(zero, 0.0) < max(left, right)
    assert (both > 0) == straddle
    assert both == ordered_sides(right, zero, left)  # whichever command turns it left
    assert both == pytest.approx(ordered_sides(-left, -zero, -right))  # a mirrored body
    if both > 0:  # then the two commands are the extremes: the smallest turn or separation
        assert both == pytest.approx(min(abs(left), abs(right), abs(left - zero), abs(right - zero)))


def test_the_forms_part_where_the_agents_measured_by_the_feedback_did():
    # course turning rates (deg/s) at -1, 0, +1 of two evolved geckos that reach 3 and 0 of 8 targets:
    # every command turns them left, yet O > 0
    for right, zero, left in ((4.6, 8.6, 17.5), (0.0, 2.7, 13.4)):
        assert ordering(left, zero, right) > 0 >= sides(left, zero, right)
    # one that reaches 7-8 of 8 with -1 straight and +1 left of a course turning right: O < 0 < B
    assert sides(15.3, -3.4, 0.1) == pytest.approx(3.4) and ordering(15.3, -3.4, 0.1) < 0
    # a steerable agent (-1 right, +1 left of gain 0's course) that reaches 8 of 8: the separation of
    # -1 from gain 0 (9.9 deg/s) is the smallest of the four
    assert ordered_sides(23.5, -8.2, -18.1) == pytest.approx(9.9)
    # the forms' table: every measure the settings accept, and no other
    assert {"ordered": ordering, "both-sides": sides, "ordered-both-sides": ordered_sides} == ORDERING_FORMS


def _arc(rate_deg: float, seconds: float = 20.0, speed: float = 0.05) -> Trajectory:
    """A path at constant speed whose course turns at ``rate_deg`` deg/s (left positive), 5 Hz."""
    t = np.arange(int(seconds * 5) + 1) * 0.2
    w = math.radians(rate_deg)
    # sin(w t) / w and (1 - cos(w t)) / w = 2 sin^2(w t / 2) / w, written with sinc: exact at w = 0
    x = speed * t * np.sinc(w * t / math.pi)
    y = speed * t * np.sin(w * t / 2) * np.sinc(w * t / (2 * math.pi))
    zeros = np.zeros_like(t)
    ticks = 4 * t.size
    return Trajectory(t, x, y, zeros, zeros, zeros, np.arange(ticks) * 0.05, np.zeros(ticks))


def test_each_replicate_runs_the_commands_from_its_zero_gain_start():
    zero = ORDERED.distance_brains(GECKO_CPG, GENOME)
    paired = ORDERED.ordering_brains(zero)
    assert ORDERED.ordering_gains == (-1.0, 1.0)
    assert [b.sensory_gain for b in paired] == [-1.0, 1.0, -1.0, 1.0]
    for i, start in enumerate(zero):
        for brain in paired[2 * i : 2 * i + 2]:
            assert dataclasses.replace(brain, sensory_gain=0.0) == start  # the same start, perturbed alike
    assert zero[1].initial_state is not None and not np.array_equal(
        zero[0].start_state()[0], zero[1].start_state()[0]
    )
    assert ORDERED.simulated_seconds(40.0) == 6 * 40.0 + 3 * 2 * 20.0
    plain = dataclasses.replace(ORDERED, ordering=0.0)
    assert plain.ordering_brains(zero) == [] and plain.simulated_seconds(40.0) == 280.0
    assert ORDERED.describe_short_run(1) == "zero-gain run, replicate 1"
    assert ORDERED.describe_short_run(3) == "ordering run at gain +1, replicate 0"
    assert ORDERED.describe_short_run(4) == "ordering run at gain -1, replicate 1"


@given(st.floats(-20, 20), st.floats(-20, 20), st.floats(-20, 20), st.floats(-20, 20))
def test_the_orders_come_from_the_runs_course_turning_rates(left0, right0, left1, right1):
    zero = [_arc(2.0), _arc(-3.0)]
    paired = [_arc(right0), _arc(left0), _arc(right1), _arc(left1)]
    expected = [ordering(left0, 2.0, right0), ordering(left1, -3.0, right1)]
    assert ORDERED.ordering_scores(zero, paired) == pytest.approx(expected, abs=1e-6)
    with pytest.raises(ValueError, match="ordering runs"):
        ORDERED.ordering_scores(zero, paired[:2])
    both = dataclasses.replace(ORDERED, ordering_form="both-sides")
    expected = [sides(left0, 2.0, right0), sides(left1, -3.0, right1)]
    assert both.ordering_scores(zero, paired) == pytest.approx(expected, abs=1e-6)
    strict = dataclasses.replace(ORDERED, ordering_form="ordered-both-sides")
    expected = [ordered_sides(left0, 2.0, right0), ordered_sides(left1, -3.0, right1)]
    assert strict.ordering_scores(zero, paired) == pytest.approx(expected, abs=1e-6)


@given(st.floats(-30, 30), st.floats(-30, 30))
def test_a_sent_replicate_scores_the_lesser_of_arriving_and_ordering(order0, order1):
    distances = [1.0, 1.5]
    runs = [_arc(0.0, speed=0.0)] * 6  # runs that stand still: F = 0 per replicate
    arriving = [_straight_to(b.target) for b in ORDERED.brains(GECKO_CPG, GENOME, distances)]  # F = 1
    orders = [order0, order1]
    ordered = [min(1.0, math.tanh(o / 5.0)) for o in orders]
    assert ORDERED.score(arriving, GENOME, distances, orders) == pytest.approx(min(ordered))
    assert ORDERED.score(runs, GENOME, distances, orders) == pytest.approx(min(0.0, *ordered))
    mean = dataclasses.replace(ORDERED, statistic="mean")
    assert mean.score(arriving, GENOME, distances, orders) == pytest.approx(np.mean(ordered))
    # an agent whose commands do not turn it to opposite sides (O <= 0) scores at most 0, arriving or not
    if max(orders) <= 0:
        assert ORDERED.score(arriving, GENOME, distances, orders) <= 0
    with pytest.raises(ValueError, match="ordering scores"):
        ORDERED.score(arriving, GENOME, distances)
    with pytest.raises(ValueError, match="ordering scores"):
        dataclasses.replace(ORDERED, ordering=0.0).score(arriving, GENOME, distances, orders)


def test_a_replicate_that_is_not_sent_keeps_its_unsent_score():
    walk = dataclasses.replace(ORDERED, walk=0.5, statistic="mean")
    arriving = [_straight_to(b.target) for b in walk.brains(GECKO_CPG, GENOME, [0.2, 1.5])]
    assert walk.score(arriving, GENOME, [0.2, 1.5], [30.0, 30.0]) == pytest.approx(
        ((0.2 / 0.5 - 1) + math.tanh(6.0)) / 2
    )


def _straight_to(end: tuple[float, float], samples: int = 201) -> Trajectory:
    t = np.arange(samples) * 0.2
    x, y = np.linspace(0, end[0], samples), np.linspace(0, end[1], samples)
    zeros = np.zeros_like(t)
    ticks = 4 * samples
    return Trajectory(t, x, y, zeros, zeros, zeros, np.arange(ticks) * 0.05, np.zeros(ticks))


def test_an_agent_that_ignores_its_input_orders_nothing_in_real_mujoco():
    gecko = standard_body("gecko")
    simulator = Simulator(gecko, "RK4@5ms")
    cpg = random_cpg_brain(gecko, np.random.default_rng(1))
    deaf = cpg.__class__(cpg.weights, input_weights=np.zeros(cpg.weights.shape[0]), carrier="command")
    fitness = dataclasses.replace(ORDERED, replicates=1)
    starts = fitness.distance_brains(deaf, GENOME)
    zero = run_batch(simulator, starts, 11.0)
    paired = run_batch(simulator, fitness.ordering_brains(starts), 11.0)
    assert all(np.array_equal(run.x, zero[0].x) for run in paired)  # one path at every command
    assert fitness.ordering_scores(zero, paired) == [0.0]
    both = dataclasses.replace(fitness, ordering_form="both-sides")  # no command turns it the other way
    assert both.ordering_scores(zero, paired) == [-abs(course_turning_rate(zero[0]))]
    strict = dataclasses.replace(fitness, ordering_form="ordered-both-sides")
    assert strict.ordering_scores(zero, paired) == [-abs(course_turning_rate(zero[0]))]  # as B
    distance = max(zero[0].fitness, 0.05)
    runs = run_batch(simulator, fitness.brains(deaf, GENOME, [distance]), 11.0)
    assert fitness.score(runs, GENOME, [distance], [0.0]) <= 0.0


@pytest.mark.parametrize("form", list(ORDERING_FORMS))
def test_the_term_never_raises_a_genome_above_its_arrival_score_in_real_mujoco(form):
    genome = genome_to_dict(random_genome(np.random.default_rng(11), with_channel=True))
    fitness = Fitness("arrival", gain=1.0, targets=2, seed=3, carrier="command", sensory_entry="amplitude")
    ordered = dataclasses.replace(fitness, ordering=5.0, ordering_form=form)
    plain = evaluate_genome(genome, "RK4@5ms", 22.0, "continuous", fitness, body="gecko")
    first = evaluate_genome(genome, "RK4@5ms", 22.0, "continuous", ordered, body="gecko")
    assert first == evaluate_genome(genome, "RK4@5ms", 22.0, "continuous", ordered, body="gecko")
    assert first.failure is None and plain.failure is None
    assert first.fitness <= plain.fitness and first.displacement == plain.displacement
    # the measured O decides the score: recompute it from the runs the evaluation made
    _, cpg = develop_genome(genome, "continuous", "gecko")
    simulator = Simulator(standard_body("gecko"), "RK4@5ms")
    starts = ordered.distance_brains(cpg, genome)
    zero = run_batch(simulator, starts, 11.0)
    paired = run_batch(simulator, ordered.ordering_brains(starts), 11.0)
    (o,) = ordered.ordering_scores(zero, paired)
    assert first.fitness == pytest.approx(min(plain.fitness, math.tanh(o / 5.0)))
    measure = ORDERING_FORMS[form]
    assert o == measure(*(course_turning_rate(r) for r in (paired[1], zero[0], paired[0])))
    key = phenotype_key(genome, "RK4@5ms", 22.0, "continuous", ordered, body="gecko")
    assert key != phenotype_key(genome, "RK4@5ms", 22.0, "continuous", fitness, body="gecko")
    for other in set(ORDERING_FORMS) - {form}:
        changed = dataclasses.replace(ordered, ordering_form=other)
        assert key != phenotype_key(genome, "RK4@5ms", 22.0, "continuous", changed, body="gecko")


@pytest.mark.parametrize("value", [-1.0, 90.5, math.nan, math.inf, True, "5", None], ids=lambda v: repr(v))
def test_a_bad_ordering_scale_is_refused(value):
    with pytest.raises(MorphevoError, match=r"fitness_ordering must be 0 or a number of deg/s in \(0, 90\]"):
        preset("arrival-quick").replace(fitness_ordering=value)


@pytest.mark.parametrize("name", ["quick", "steerable-quick", "targeted-quick"])
def test_only_the_arrival_fitness_has_an_ordering_term(name):
    with pytest.raises(MorphevoError, match=r'fitness_ordering = 5\.0: not a setting of fitness "'):
        preset(name).replace(fitness_ordering=5.0)
    assert preset("arrival-ordered-quick").fitness_function(1).ordering == 5.0
    assert preset("arrival-ordered-quick").simulated_seconds_per_evaluation == 360.0
    # its short runs of half the duration need two windows of the course turning rate: 20 s at least
    assert preset("arrival-ordered-quick").replace(duration=20.0).duration == 20.0
    with pytest.raises(
        MorphevoError, match=r'fitness "arrival" needs a duration of at least 20 s \(its ordering'
    ):
        preset("arrival-ordered-quick").replace(duration=19.8)
    assert preset("arrival-quick").replace(duration=10.0).duration == 10.0


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (
            {"fitness_ordering_form": "left"},
            r"unknown fitness_ordering_form 'left' \(fitness_ordering_form: ",
        ),
        ({"fitness_ordering_form": 1}, "unknown fitness_ordering_form 1"),
        ({"fitness_ordering_form": None}, "unknown fitness_ordering_form None"),
        (
            {"fitness_ordering": 0.0, "fitness_ordering_form": "both-sides"},
            r"fitness_ordering_form = 'both-sides' needs an ordering scale \(fitness_ordering > 0\)",
        ),
    ],
    ids=["unknown", "number", "none", "no-scale"],
)
def test_a_bad_ordering_form_is_refused(settings, message):
    with pytest.raises(MorphevoError, match=message):
        preset("arrival-ordered-quick").replace(**settings)
    with pytest.raises(MorphevoError, match="needs an ordering scale"):
        preset("quick").replace(fitness_ordering_form="both-sides")


def test_the_ordering_form_is_kept_with_the_settings_and_defaults_to_ordered():
    both = preset("arrival-ordered-quick").replace(fitness_ordering_form="both-sides")
    assert type(both).from_dict(both.to_dict()) == both
    assert both.fitness_function(1).ordering_form == "both-sides"
    earlier = {
        k: v for k, v in preset("arrival-ordered-quick").to_dict().items() if k != "fitness_ordering_form"
    }
    assert type(both).from_dict(earlier).fitness_ordering_form == "ordered"  # a settings file of before


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("fitness_ordering = 5.0", "fitness_ordering = -2"),
        ("fitness_ordering = 5.0", 'fitness_ordering = 5.0\nfitness_ordering_form = "sideways"'),
        ("fitness_ordering = 5.0", 'fitness_ordering = 0\nfitness_ordering_form = "both-sides"'),
    ],
    ids=["scale", "form", "form-without-scale"],
)
def test_evolve_refuses_a_bad_ordering_term_and_stores_nothing(tmp_path, capsys, old, new):
    from importlib.resources import files

    text = (files("morphevo.evolve") / "presets" / "arrival-ordered-quick.toml").read_text(encoding="utf-8")
    config = tmp_path / "bad.toml"
    config.write_text(text.replace(old, new))
    db = tmp_path / "bad.sqlite"
    assert main(["evolve", "--config", str(config), "--db", str(db), "--body", "gecko", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "fitness_ordering" in err and "Traceback" not in err
    assert not db.exists()


def test_an_ordered_evolution_stores_the_scores_its_genomes_get_again(tmp_path):
    settings = preset("arrival-ordered-quick").replace(
        name="ord",
        population_size=3,
        offspring_size=2,
        generations=1,
        repetitions=1,
        duration=20.0,
        body="gecko",
    )
    db = tmp_path / "o.sqlite"
    run_experiment(settings, f"sqlite:///{db}", seed=5, workers=1, progress=False)
    store = open_store(f"sqlite:///{db}")
    with store.session() as session:
        individuals = session.query(Individual).order_by(Individual.id).all()
        stored = [(i.genome, i.fitness, i.failure) for i in individuals]
    store.close()
    assert len(stored) == 5 and all(failure is None for _, _, failure in stored)
    fitness = settings.fitness_function(seed=5)
    for genome, score, _ in stored[:2]:
        again = evaluate_genome(genome, settings.physics, 20.0, settings.dynamics, fitness, "gecko")
        assert again.fitness == score and -1 <= score <= 1
