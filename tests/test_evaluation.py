"""Evaluations: one genome in MuJoCo, and evaluators that survive crashing evaluations and dying workers.

The evaluation functions below are injected into real worker processes (they are real code, not mocks):
``score`` is a cheap deterministic fitness, the others crash, die or misbehave on purpose.
"""

import os
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.measures import compute_measures
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.evolve.evaluation import (
    Evaluation,
    EvaluationResult,
    ExecutorEvaluator,
    ProcessEvaluator,
    dask_executor,
    evaluate_genome,
)
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.sim.simulate import Simulator


def score(genome, physics, duration, dynamics="continuous"):
    """A plain, deterministic evaluation: the sum of the genes times the duration."""
    return EvaluationResult(fitness=sum(genome["genes"]) * duration, final_x=float(genome["id"]))


def slow_score(genome, physics, duration, dynamics="continuous"):
    """``score``, finishing in the reverse order of submission."""
    import time

    time.sleep(0.02 * (5 - genome["id"] % 5))
    return score(genome, physics, duration)


def die_once(markers, genome, physics, duration, dynamics="continuous"):
    """Kill the worker process the first time a genome marked ``die`` is evaluated."""
    marker = Path(markers) / str(genome["id"])
    if genome.get("die") and not marker.exists():
        marker.touch()
        os._exit(3)
    return score(genome, physics, duration)


def die_always(genome, physics, duration, dynamics="continuous"):
    """Kill the worker process whenever a genome marked ``die`` is evaluated."""
    if genome.get("die"):
        os._exit(3)
    return score(genome, physics, duration)


def crash(genome, physics, duration, dynamics="continuous"):
    """Raise for genomes marked ``die``: a diverging simulation, or a plain bug."""
    if genome.get("die"):
        raise EvaluationError("physics diverged at t = 0.40 s") if genome["id"] % 2 else KeyError("oops")
    return score(genome, physics, duration)


def misbehave(genome, physics, duration, dynamics="continuous"):
    """Return something that is not a result, a NaN fitness, or a result that cannot be sent back."""
    kind = genome["id"] % 3
    if kind == 0:
        return {"fitness": 1.0}
    if kind == 1:
        return EvaluationResult(fitness=float("nan"))
    return EvaluationResult(fitness=1.0, measures={"f": lambda: 0})


def genomes(n: int, die=()) -> list[dict]:
    return [{"id": i, "genes": [0.1 * i, 0.5], **({"die": True} if i in die else {})} for i in range(n)]


def expected(batch) -> list[EvaluationResult]:
    return [score(g, "paper", 1.0) for g in batch]


@pytest.fixture(scope="module")
def real_genome():
    return genome_to_dict(random_genome(np.random.default_rng(4)))


def test_evaluate_genome_develops_measures_and_simulates_with_s_zero(real_genome):
    result = evaluate_genome(real_genome, "paper", 1.0)
    body, brain = develop(genome_from_dict(real_genome))
    trajectory = Simulator(body, "paper").run(brain, 1.0)
    assert result.failure is None
    assert result.fitness == result.displacement == trajectory.fitness
    assert (result.final_x, result.final_y, result.heading) == (
        trajectory.x[-1],
        trajectory.y[-1],
        trajectory.heading[-1],
    )
    assert result.measures == compute_measures(body)
    assert evaluate_genome(real_genome, "paper", 1.0) == result


def test_a_failing_simulation_gives_fitness_zero_with_its_reason_and_keeps_the_measures(real_genome):
    result = evaluate_genome(real_genome, "paper", 0.3)
    assert result.fitness == 0.0 and result.final_x is None
    assert result.failure.startswith("MorphevoError: duration 0.3 s")
    assert result.measures == compute_measures(develop(genome_from_dict(real_genome))[0])


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_any_random_genome_evaluates_to_a_finite_fitness(seed):
    genome = genome_to_dict(random_genome(np.random.default_rng(seed)))
    result = evaluate_genome(genome, "paper", 0.2)
    assert np.isfinite(result.fitness) and result.fitness >= 0
    assert (result.failure is None) == (result.displacement is not None)
    assert set(result.measures) == set(compute_measures(develop(genome_from_dict(genome))[0]))


@settings(max_examples=30, deadline=None)
@given(
    genome=st.recursive(
        st.none() | st.floats() | st.text(max_size=3),
        lambda c: st.lists(c) | st.dictionaries(st.text(max_size=5), c),
    )
)
def test_a_malformed_genome_is_a_recorded_failure(genome):
    result = Evaluation(evaluate_genome, "paper", 0.2)(genome)
    assert result.fitness == 0.0 and result.failure.startswith("MorphevoError: ")


def test_any_exception_or_bad_return_of_an_evaluation_is_a_recorded_failure():
    batch = genomes(4, die={1, 2})
    results = [Evaluation(crash, "paper", 1.0)(g) for g in batch]
    assert [r.fitness for r in results] == [0.5, 0.0, 0.0, score(batch[3], "paper", 1.0).fitness]
    assert results[1].failure == "EvaluationError: physics diverged at t = 0.40 s"
    assert results[2].failure == "KeyError: 'oops'"
    misbehaving = [Evaluation(misbehave, "paper", 1.0)(g) for g in genomes(2)]
    assert misbehaving[0].failure == "the evaluation returned dict, not a result"
    assert misbehaving[1].failure == "ValueError: fitness must be finite, not nan"


@pytest.mark.parametrize("workers", [1, 3])
def test_results_come_back_in_order_whatever_the_workers(workers):
    batch = genomes(9)
    evaluator = ProcessEvaluator(Evaluation(slow_score, "paper", 1.0), workers)
    try:
        assert evaluator(batch) == expected(batch)
        assert evaluator(batch[::-1]) == expected(batch[::-1])
    finally:
        evaluator.close()


def test_a_dying_worker_is_replaced_and_its_evaluation_retried(tmp_path):
    batch = genomes(7, die={2, 5})
    evaluator = ProcessEvaluator(Evaluation(partial(die_once, str(tmp_path)), "paper", 1.0), 2)
    try:
        assert evaluator(batch) == expected(batch)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["2", "5"]
        assert evaluator(genomes(3)) == expected(genomes(3))
    finally:
        evaluator.close()


def test_an_evaluation_that_always_kills_its_worker_gets_zero_and_the_others_are_kept():
    batch = genomes(6, die={3})
    evaluator = ProcessEvaluator(Evaluation(die_always, "paper", 1.0), 2)
    try:
        results = evaluator(batch)
        assert results[3] == EvaluationResult(0.0, failure="the worker process died evaluating it, twice")
        assert results[:3] + results[4:] == expected(batch[:3] + batch[4:])
    finally:
        evaluator.close()


def test_a_result_that_cannot_be_sent_back_is_a_failure_not_a_crash():
    evaluator = ProcessEvaluator(Evaluation(misbehave, "paper", 1.0), 1)
    try:
        result = evaluator(genomes(3))[2]
    finally:
        evaluator.close()
    assert result.fitness == 0 and result.failure.startswith("the executor lost it:")


def test_any_executor_gives_the_same_results():
    batch = genomes(8, die={4})
    evaluation = Evaluation(crash, "paper", 1.0)
    local = ProcessEvaluator(evaluation, 2)
    try:
        reference = local(batch)
    finally:
        local.close()
    with ThreadPoolExecutor(3) as threads:
        assert ExecutorEvaluator(evaluation, threads)(batch) == reference
    assert reference[4].failure == "KeyError: 'oops'"


def test_a_broken_executor_of_the_caller_stops_the_run():
    with ProcessPoolExecutor(1) as pool:
        evaluator = ExecutorEvaluator(Evaluation(die_always, "paper", 1.0), pool)
        with pytest.raises(BrokenProcessPool):
            evaluator(genomes(3, die={0}))


def test_an_unreachable_dask_scheduler_is_a_clear_error():
    unreachable = r"cannot reach the Dask scheduler at 'tcp://127\.0\.0\.1:1'"
    with pytest.raises(MorphevoError, match=unreachable), dask_executor("tcp://127.0.0.1:1", timeout=1.0):
        pass
