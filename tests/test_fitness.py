"""The steerable fitness and robust evaluation (``morphevo.evolve.fitness``): the formula and its bounds,
the formula on real runs of a body steered by construction and of one that is not, the runs an
evaluation makes, determinism, and the settings that choose it."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import evaluate_genome
from morphevo.evolve.fitness import (
    DISPLACEMENT,
    STEERING_SCALE,
    Fitness,
    aggregate,
    noise_rng,
    separation,
    steerable_score,
    steering_factor,
)
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.job.settings import JobSettings, job_preset
from morphevo.sim.batch import run_batch
from morphevo.sim.course import course_turning_rate
from morphevo.sim.simulate import Simulator

RATES = st.floats(-72, 72)
"""Course turning rates: +-36 deg/s at most (half a turn per 5-s window), differences +-72."""


@given(st.floats(0, 100), RATES, RATES, RATES)
def test_the_steerable_score_lies_between_0_and_the_displacement(d0, left, zero, right):
    score = steerable_score(d0, left, zero, right)
    assert 0 <= score <= d0
    assert score == pytest.approx(d0 * steering_factor(separation(left, zero, right)))


@given(RATES, RATES, RATES, st.floats(0.01, 10))
def test_the_score_rewards_both_opposite_effects_and_is_mirror_symmetric(left, zero, right, more):
    m = separation(left, zero, right)
    assert m == min(left - zero, zero - right)
    # turning further left at +g, or further right at -g, never lowers it
    assert separation(left + more, zero, right) >= m and separation(left, zero, right - more) >= m
    # the mirror image of a robot (every rate negated) with its gains exchanged is as steerable
    assert separation(-right, -zero, -left) == pytest.approx(m)


@given(st.floats(0, 100), RATES, RATES, RATES, st.floats(0, 20))
def test_a_threshold_lowers_the_score_of_every_body_and_keeps_it_bounded(d0, left, zero, right, m0):
    score = steerable_score(d0, left, zero, right, threshold=m0)
    assert 0 <= score <= steerable_score(d0, left, zero, right) <= d0
    m = separation(left, zero, right)
    assert steering_factor(m, m0) == pytest.approx(steering_factor(m - m0))


def test_the_steering_factor_is_bounded_increasing_and_one_half_without_steering():
    factor = np.array([steering_factor(v) for v in np.linspace(-72, 72, 577)])
    assert (factor >= 0).all() and (factor <= 1).all() and (np.diff(factor) >= 0).all()
    assert (np.diff(factor[200:-200]) > 0).all()  # strictly within +-36 deg/s
    assert steering_factor(0.0) == 0.5
    assert steering_factor(STEERING_SCALE) == pytest.approx((1 + math.tanh(1)) / 2)
    # selection pressure at m = 0 already: 1 deg/s more separation is ~20 % more fitness
    assert steering_factor(1.0) / steering_factor(0.0) == pytest.approx(
        1 + math.tanh(1 / STEERING_SCALE), 1e-9
    )


def test_replicate_scores_are_aggregated_by_their_mean_or_a_quantile():
    scores = [1.0, 2.0, 3.0, 10.0]
    assert aggregate(scores, "mean") == 4.0
    assert aggregate(scores, 0.5) == 2.5
    assert aggregate(scores, 0.0) == 1.0 and aggregate(scores, 1.0) == 10.0
    assert aggregate(scores, 0.25) == pytest.approx(1.75)


# --- real runs: a body steered by construction, and one that is not -------------------------------------


@dataclasses.dataclass(frozen=True)
class BentSnakeBrain:
    """A serpentine sine gait whose even hinges are bent by -``bend`` x ``gain``: on the standard snake a
    negative bend turns the course left, so a positive gain steers left by construction."""

    gain: float
    bend: float = 8.0
    num_hinges: int = 8

    def controller(self):
        return _BentSnake(self)


class _BentSnake:
    sensory_value = math.nan

    def __init__(self, brain: BentSnakeBrain) -> None:
        even = np.arange(brain.num_hinges) % 2 == 0
        self.offset = -brain.bend * brain.gain * even
        self.phases = np.arange(brain.num_hinges, dtype=float)
        self.t = 0.0

    def control(self, sensors, dt):
        self.t += dt
        return 0.8 * np.sin(2 * math.pi * self.t + self.phases) + self.offset


@pytest.fixture(scope="module")
def snake_runs():
    """The standard snake's 10-s runs at gains -0.05, 0, +0.05 of the bent gait, in RK4 at 5 ms: a
    physics named for good, not the moving ``default`` (the direction a bent gait turns is the
    outcome of a chaotic run, and the scoring is what this tests)."""
    brains = [BentSnakeBrain(g) for g in (-0.05, 0.0, 0.05)]
    return run_batch(Simulator(standard_body("snake"), "RK4@5ms"), brains, 10.0)


def test_a_body_steered_by_construction_scores_above_half_its_displacement(snake_runs):
    right, zero, left = snake_runs
    rates = [course_turning_rate(run) for run in (left, zero, right)]
    assert rates[0] > rates[1] + 2 > rates[2] + 4  # +g turns left of the zero-gain run, -g right of it
    steerable = Fitness("steerable")
    score = steerable.score(snake_runs, {})
    assert score == steerable_score(zero.fitness, *rates)
    assert 0.5 * zero.fitness < score < zero.fitness
    m = separation(*rates)
    assert Fitness("steerable", threshold=m).score(snake_runs, {}) == pytest.approx(0.5 * zero.fitness)
    # the same runs with the gains' roles exchanged: a swapped body scores below half
    assert steerable.score([left, zero, right], {}) < 0.5 * zero.fitness
    # the displacement fitness of the zero-gain run is Eq. 4, whatever the steering
    assert DISPLACEMENT.score([zero], {}) == zero.fitness


def test_a_body_the_input_does_not_reach_scores_exactly_half_its_displacement(snake_runs):
    _, zero, _ = snake_runs  # a brain that ignores s runs the zero-gain run at every gain
    assert Fitness("steerable").score([zero, zero, zero], {}) == 0.5 * zero.fitness


# --- the runs of an evaluation ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def agent():
    """A small random genome's data and phenotype (seed 18: 2 hinges, 4 mm in 10 s), authors' dynamics."""
    genome = genome_to_dict(random_genome(np.random.default_rng(18)))
    body, brain = develop(random_genome(np.random.default_rng(18)), "paper-code")
    return genome, body, brain


def test_replicate_0_is_the_unperturbed_run_and_each_replicate_is_paired_across_gains(agent):
    genome, _, brain = agent
    fitness = Fitness("steerable", gain=0.2, input_hinge=1, replicates=3, seed=11)
    brains = fitness.brains(brain, genome)
    assert len(brains) == fitness.runs == 9
    assert [b.sensory_gain for b in brains] == [-0.2, 0.0, 0.2] * 3
    assert all(b.input_hinge == 1 for b in brains)
    starts = [np.array(b.start_state()) for b in brains]
    assert all(np.array_equal(s, np.array(brain.start_state())) for s in starts[:3])
    for r in (1, 2):
        own = starts[3 * r : 3 * r + 3]
        assert all(np.array_equal(own[0], s) for s in own)  # the same perturbation at every gain
        offset = own[0] - np.array(brain.start_state())
        assert 0 < np.abs(offset).max() < 1e-2  # sigma = 1e-3 x the amplitude
    assert not np.array_equal(starts[3], starts[6])
    # the displacement fitness runs gain 0 only, at the brain's own input hinge
    plain = Fitness(replicates=2, seed=11).brains(brain, genome)
    assert [b.sensory_gain for b in plain] == [0.0, 0.0] and plain[0] == brain


def test_the_noise_depends_on_the_seed_the_genome_and_the_replicate_only(agent):
    genome, *_ = agent
    draw = noise_rng(3, genome, 1).standard_normal(4)
    assert np.array_equal(draw, noise_rng(3, dict(reversed(genome.items())), 1).standard_normal(4))
    for other in (noise_rng(4, genome, 1), noise_rng(3, genome, 2)):
        assert not np.array_equal(draw, other.standard_normal(4))
    changed = {
        **genome,
        "brain": {**genome["brain"], "next_innovation": genome["brain"]["next_innovation"] + 1},
    }
    assert not np.array_equal(draw, noise_rng(3, changed, 1).standard_normal(4))


def test_an_evaluation_is_deterministic_and_its_summary_is_the_unperturbed_zero_gain_run(agent):
    genome, *_ = agent
    fitness = Fitness("steerable", replicates=2, seed=5)
    result = evaluate_genome(genome, "default", 10.0, "paper-code", fitness)
    assert result.failure is None
    assert evaluate_genome(genome, "default", 10.0, "paper-code", fitness) == result
    plain = evaluate_genome(genome, "default", 10.0, "paper-code")
    assert (result.displacement, result.final_x, result.heading) == (
        plain.fitness,
        plain.final_x,
        plain.heading,
    )
    assert result.fitness > 0
    # another experiment's seed draws other perturbations of replicate 1: another fitness
    other = evaluate_genome(genome, "default", 10.0, "paper-code", dataclasses.replace(fitness, seed=6))
    assert other.fitness != result.fitness and other.displacement == result.displacement


def test_a_body_without_the_input_hinge_scores_0_with_the_reason(agent):
    genome, body, _ = agent
    fitness = Fitness("steerable", input_hinge=len(body.hinges))
    result = evaluate_genome(genome, "default", 10.0, "paper-code", fitness)
    assert result.fitness == 0 and result.measures is not None
    assert f"input_hinge {len(body.hinges)} does not exist" in result.failure


# --- settings --------------------------------------------------------------------------------------------


def test_the_steerable_presets_and_their_cost():
    quick = preset("steerable-quick")
    assert (quick.fitness, quick.fitness_gain, quick.fitness_input_hinge, quick.duration) == (
        "steerable",
        0.05,
        0,
        10.0,
    )
    assert quick.simulated_seconds_per_evaluation == 30.0
    pop10 = preset("steerable-pop10")
    assert pop10.replace(name="paper-pop10", fitness="displacement") == preset("paper-pop10")
    robust = quick.replace(fitness_replicates=4, fitness_statistic=0.25)
    assert robust.simulated_seconds_per_evaluation == 120.0
    assert robust.fitness_function(9) == Fitness("steerable", 0.05, 0, 4, 0.25, 9, quick.fitness_threshold)
    assert EvolutionSettings.from_dict(robust.to_dict()) == robust


def test_settings_stored_before_the_fitness_option_mean_displacement():
    old = {k: v for k, v in preset("quick").to_dict().items() if not k.startswith("fitness")}
    assert EvolutionSettings.from_dict(old).fitness_function(0) == DISPLACEMENT


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (
            {"fitness": "speed"},
            "unknown fitness 'speed' (fitness: displacement, steerable, targeted, arrival)",
        ),
        ({"fitness": "steerable", "fitness_gain": 0}, "fitness_gain must be a finite number > 0, not 0"),
        ({"fitness": "steerable", "fitness_gain": -0.05}, "fitness_gain must be a finite number > 0"),
        ({"fitness": "steerable", "fitness_gain": math.inf}, "fitness_gain must be a finite number > 0"),
        ({"fitness": "steerable", "fitness_gain": "big"}, "fitness_gain must be a finite number > 0"),
        ({"fitness": "steerable", "fitness_gain": 1e308}, "fitness_gain 1e+308 is above the limit"),
        ({"fitness_gain": 0.2}, 'fitness_gain = 0.2: not a setting of fitness "displacement"'),
        ({"fitness_input_hinge": 2}, 'fitness_input_hinge = 2: not a setting of fitness "displacement"'),
        ({"fitness_threshold": 5}, 'fitness_threshold = 5.0: not a setting of fitness "displacement"'),
        ({"fitness": "steerable", "fitness_threshold": -1}, "fitness_threshold must be a finite number"),
        (
            {"fitness": "steerable", "fitness_input_hinge": 29},
            "fitness_input_hinge 29 is above the limit of 28",
        ),
        ({"fitness": "steerable", "duration": 9.8}, 'fitness "steerable" needs a duration of at least 10 s'),
        ({"fitness": "targeted", "duration": 4.8}, 'fitness "targeted" needs a duration of at least 5 s'),
        ({"fitness": "targeted", "fitness_targets": 0}, "fitness_targets must be >= 1, not 0"),
        ({"fitness": "targeted", "fitness_targets": 361}, "fitness_targets 361 is above the limit of 360"),
        (
            {"fitness": "targeted", "fitness_distance": 0},
            "fitness_distance must be a number of m in (0, 1000]",
        ),
        ({"fitness": "targeted", "fitness_distance": -1.0}, "fitness_distance must be a number of m"),
        ({"fitness": "targeted", "fitness_distance": math.nan}, "fitness_distance must be a number of m"),
        (
            {"fitness": "targeted", "fitness_threshold": 5},
            'fitness_threshold = 5.0: not a setting of fitness "targeted"',
        ),
        (
            {"fitness": "steerable", "fitness_targets": 4},
            'fitness_targets = 4: not a setting of fitness "steerable"',
        ),
        ({"fitness_distance": 2.0}, 'fitness_distance = 2.0: not a setting of fitness "displacement"'),
        ({"sensory_limit": 0}, "sensory_limit 0 is below the limit of 1e-06 (docs/limits.md)"),
        ({"sensory_limit": math.inf}, "sensory_limit must be finite"),
        ({"sensory_limit": True}, "sensory_limit must be a number"),
        ({"channel": "all"}, "unknown channel 'all' (channel: paper, evolved)"),
        ({"body": "horse"}, "body 'horse' is not a standard body"),
        ({"fitness_replicates": 0}, "fitness_replicates must be >= 1, not 0"),
        ({"fitness_replicates": 1.5}, "fitness_replicates must be a whole number"),
        ({"fitness_statistic": "median"}, 'fitness_statistic must be "mean" or a quantile in [0, 1]'),
        ({"fitness_statistic": 1.5}, 'fitness_statistic must be "mean" or a quantile in [0, 1]'),
    ],
)
def test_bad_fitness_settings_are_refused(changes, message):
    with pytest.raises(MorphevoError) as error:
        preset("quick").replace(**changes)
    assert message in str(error.value)


def test_the_steerable_job_evolves_both_fitnesses_alike_and_steers_with_replicates():
    job = job_preset("steerable")
    steerable, displacement = (e.settings for e in job.experiments)
    assert (steerable.fitness, displacement.fitness) == ("steerable", "displacement")
    same = {"name": "x", "fitness": "displacement"}
    assert steerable.replace(**same) == displacement.replace(**same)
    assert steerable.simulated_seconds_per_evaluation == 3 * displacement.simulated_seconds_per_evaluation
    assert job.steering.replicates == 8 and job.steering.gains == (-0.05, 0.0, 0.05)
    assert job.steering.input_hinge == steerable.fitness_input_hinge
    data = job.to_dict()
    data["steering"]["replicates"] = 0
    with pytest.raises(MorphevoError, match="steering replicates must be >= 1, not 0"):
        JobSettings.from_dict(data)
