"""The job's estimate: its work (the phenotype cache's share, steering, calibration), the projection of that
work at timed costs, and the evolved-like genomes shipped for the timing (real evaluations)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.job.estimate import (
    REUSE,
    REUSE_BLOCK,
    Costs,
    Sizes,
    cache_share,
    calibration_runs,
    estimate_job,
    evolved_sample,
    experiment_work,
    job_work,
    project,
)
from morphevo.job.settings import job_preset

TINY = job_preset("tiny")
PAPER = job_preset("paper")


def test_the_cache_share_follows_the_recorded_blocks_of_the_nearest_population_size():
    reuse = {(10, 5, "paper-code"): (0.1, 0.2, 0.4), (50, 25, "paper-code"): (0.5,)}
    pop10 = PAPER.experiments[0].settings
    assert cache_share(pop10, range(1, REUSE_BLOCK + 1), reuse) == pytest.approx(0.1)
    assert cache_share(pop10, range(1, 2 * REUSE_BLOCK + 1), reuse) == pytest.approx(0.15)
    assert cache_share(pop10, range(141, 151), reuse) == pytest.approx(0.4)  # the last block holds on
    assert cache_share(pop10.replace(population_size=16), range(1, 11), reuse) == pytest.approx(0.1)
    assert cache_share(pop10.replace(population_size=40), range(1, 11), reuse) == pytest.approx(0.5)
    assert cache_share(pop10.replace(dynamics="continuous"), range(1, 11), reuse) == 0.0
    assert cache_share(pop10, range(1, 1), reuse) == 0.0


def test_the_work_of_an_experiment_counts_what_is_left_and_what_the_cache_gives():
    reuse = {(10, 5, "paper-code"): (0.2,)}
    s = PAPER.experiments[0].settings  # 10 + 5, 150 generations, 10 repetitions
    sizes = Sizes((4, 12), 28)
    fresh = experiment_work(PAPER, s, s.repetitions * s.evaluations_until(s.generations), sizes, reuse)
    assert (fresh.first, fresh.offspring) == (100, 7500) and fresh.evaluations == 7600
    assert fresh.reused == pytest.approx(0.2 * 7500) and fresh.batches == 151
    assert fresh.seconds == 30.0 and fresh.share == pytest.approx(1500 / 7600)
    # Resumed after generation 99 of every repetition: generations 100-150 are left.
    left = s.repetitions * (s.evaluations_until(s.generations) - s.evaluations_until(99))
    resumed = experiment_work(PAPER, s, left, sizes, reuse)
    assert (resumed.first, resumed.offspring, resumed.batches) == (0, 51 * 5 * 10, 51)
    assert resumed.hinges == 28 and fresh.hinges == pytest.approx(28 - 20 * 12 / 150)
    assert experiment_work(PAPER, s, 0, sizes, reuse).evaluations == 0


def test_the_work_of_an_experiment_counts_the_most_re_scores_of_its_survivors():
    reuse = {(10, 5, "paper-code"): (0.2,)}
    s = PAPER.experiments[0].settings.replace(fitness_evaluations=3)  # 10 + 5, 150 generations, 10 reps
    sizes = Sizes((4, 12), 28)
    fresh = experiment_work(PAPER, s, s.repetitions * s.evaluations_until(s.generations), sizes, reuse)
    # Every generation after the first re-scores at most its 10 survivors: 150 x 10 per repetition.
    assert (fresh.first, fresh.offspring) == (100, 7500 + 10 * 1500)
    assert fresh.reused == pytest.approx(0.2 * 7500)  # the cache's share is of the offspring alone
    left = s.repetitions * (s.evaluations_until(s.generations) - s.evaluations_until(99))
    assert experiment_work(PAPER, s, left, sizes, reuse).offspring == 51 * 5 * 10 + 51 * 10 * 10
    twice = s.replace(fitness_evaluations=2, generations=2)  # at most one re-score per individual
    assert [twice.rescores_at_most(g) for g in range(3)] == [0, 10, 15]


def test_the_projection_spreads_each_batch_over_the_workers_and_adds_the_parent_in_series():
    reuse = {(10, 5, "paper-code"): (0.2,)}
    work = job_work(PAPER, {"paper-pop10": 7600, "paper-pop50": 0}, Sizes((5,), 25), reuse)
    e = work.experiments[0]
    assert (e.first_hinges, e.agent_hinges) == (5, 25) and e.hinges == pytest.approx(25 - 20 * 12 / 150)
    # 0.01 s per simulated s at 5 hinges, 0.02 at 25: linear between (the mean offspring body is smaller).
    costs = Costs(0.01, 0.02, steering=0.03, random_hinges=5, evolved_hinges=25, parent=0.005, experiment=4.0)
    assert costs.evaluation(15) == pytest.approx(0.015) and costs.steered(15) == pytest.approx(0.0225)
    got = project(work, costs, 2)
    evaluations = e.evaluations - e.reused
    task = (100 * 0.01 + (7500 - 1500) * costs.evaluation(e.hinges)) / evaluations * 30.0
    fixed = 7600 * 0.005 + 2 * 4.0  # the parent's keys, and each experiment's own seconds
    assert got.evolution == pytest.approx((evaluations + 151 / 2) * task / 2 + fixed)
    steering = sum(x.steering_seconds for x in work.experiments)
    assert got.steering == pytest.approx(steering * 0.03)  # the threads' cost per run, evolved bodies
    assert got.calibration == pytest.approx(work.calibration_seconds * 0.03)
    assert got.total == pytest.approx(got.evolution + got.steering + got.calibration)
    # Batches no larger than the workers take their longest evaluation each.
    one = project(work, costs, 1000)
    assert one.evolution == pytest.approx(151 * task + fixed)


def test_the_job_work_counts_every_steering_run_and_the_calibration_of_its_agents():
    remaining = {"tiny-pop10": 14, "tiny-pop50": 4}
    # After 2 generations 8 % of the bodies are evolved ones (MATURITY 25), the rest random: the
    # calibration's runs are expected over both sizes (they grow with the hinges).
    work = job_work(TINY, remaining, Sizes((1, 3), 27))
    agents = 2 * TINY.selection.n
    assert [e.evaluations for e in work.experiments] == [14, 4]
    sizes = work.experiments[0].agent_sizes
    assert [h for _, h in sizes] == [1, 3, 27] and [w for w, _ in sizes] == pytest.approx([0.46, 0.46, 0.08])
    assert work.experiments[0].agent_hinges == pytest.approx(0.92 * 2 + 0.08 * 27)
    assert work.steering_runs == agents * 3 * TINY.steering.replicates
    assert work.steering_seconds == work.steering_runs * TINY.steering.duration
    expected = (
        0.46 * calibration_runs(TINY, 1)
        + 0.46 * calibration_runs(TINY, 3)
        + 0.08 * calibration_runs(TINY, 27)
    )
    assert work.calibration_seconds == pytest.approx(agents * expected * TINY.calibration.duration)
    assert work.calibration_runs == round(agents * expected)


def test_the_estimate_times_real_evaluations_and_projects_the_work_left():
    job = dataclasses.replace(TINY, timing_sample=1)
    remaining = {"tiny-pop10": 14, "tiny-pop50": 4}
    estimate = estimate_job(job, remaining, np.random.default_rng(0), 2)
    c = estimate.costs
    assert c.random > 0 and c.evolved > 0 and c.steering > 0 and c.parent > 0 and c.experiment > 0
    assert c.evolved_hinges == evolved_sample()[0]["hinges"]
    assert estimate.projection == project(estimate.work, c, 2)
    text = estimate.describe(2)
    assert "on 2 workers" in text and "18 evaluations" in text and "1 random and 1 evolved-like" in text
    assert "a cluster divides it by its cores" in estimate_job(
        job, remaining, np.random.default_rng(0), None
    ).describe(None)


def test_the_shipped_evolved_genomes_develop_into_their_recorded_bodies():
    sample = evolved_sample()
    assert len(sample) >= 6
    for entry in sample:
        body, brain = develop(genome_from_dict(entry["genome"]), "paper-code")
        assert len(body.hinges) == entry["hinges"] == brain.num_hinges


def test_the_recorded_cache_shares_are_shares():
    assert REUSE and all(0 <= share < 1 for blocks in REUSE.values() for share in blocks)


def test_the_estimate_counts_the_calibration_runs_the_steering_runs_do_not_store():
    paper = job_preset("paper")
    design = paper.calibration.design
    kc, kh, s, t = design.calibration, design.held_out, design.screen, design.keep
    assert s and t  # the paper job screens
    # The steering runs hold hinge 0 at 0 and +-0.05 on every replicate: the screen adds the 7 other
    # hinges on its S replicates, the T kept (taken as hinges other than 0) the rest of Kc, and the
    # choice its Kh held-out runs.
    assert calibration_runs(paper, 8) == 7 * 2 * s + t * 2 * (kc - s) + 2 * kh
    # Steering runs of another duration share nothing: every run of the design is new.
    other = dataclasses.replace(paper, steering=dataclasses.replace(paper.steering, duration=20.0))
    assert calibration_runs(other, 8) == design.runs_per_agent(8) == kc + 16 * s + 2 * t * (kc - s) + 5 * kh
    # Unscreened, with two magnitudes: every hinge but 0's paper gain on all Kc replicates.
    plain = dataclasses.replace(
        paper.calibration, magnitudes=(0.05, 0.2), screen_replicates=0, kept_candidates=0
    )
    unscreened = dataclasses.replace(paper, calibration=plain)
    assert calibration_runs(unscreened, 8) == 2 * kc * (2 - 1) + 7 * 2 * 2 * kc + 2 * kh
    assert calibration_runs(dataclasses.replace(paper, calibration=None), 8) == 0
