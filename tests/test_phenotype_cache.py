"""The phenotype cache: genomes that develop into one body and brain are simulated once, and an evolution
with the cache stores exactly what one without it stores (real MuJoCo, real SQLite)."""

from concurrent.futures import ThreadPoolExecutor
from functools import partial

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from morphevo.evolve.evaluation import (
    Evaluation,
    EvaluationResult,
    ExecutorEvaluator,
    PhenotypeCache,
    evaluate_genome,
    phenotype_key,
)
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.run import GENOME_OPERATORS, run_experiment
from morphevo.evolve.settings import preset
from tests.conftest import result_rows

DURATION = 1.0
KEY = partial(phenotype_key, physics="paper", duration=DURATION, dynamics="paper-code")


def neutral_pair(seed: int) -> tuple[dict, dict]:
    """A random genome and a mutant of it that differs as a genome and develops into the same phenotype."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        genome = GENOME_OPERATORS.random(rng)
        for _ in range(10):
            mutant = GENOME_OPERATORS.mutate(genome, rng)
            if mutant != genome and KEY(mutant) == KEY(genome):
                return genome, mutant
    raise AssertionError("no neutral mutation in 1,000 tries")


class Counting:
    """``evaluate_genome`` that counts its calls (thread-safe enough: one list append per call)."""

    def __init__(self, fail_first: int = 0) -> None:
        self.calls: list[dict] = []
        self._fail_first = fail_first

    def __call__(self, genome, physics, duration, dynamics="continuous"):
        self.calls.append(genome)
        if len(self.calls) <= self._fail_first:
            return EvaluationResult.failed("the executor lost it (on purpose)")
        return evaluate_genome(genome, physics, duration, dynamics)


def cached(counting: Counting, executor) -> PhenotypeCache:
    evaluation = Evaluation(counting, "paper", DURATION, "paper-code")
    return PhenotypeCache(ExecutorEvaluator(evaluation, executor), KEY)


def test_a_neutral_mutant_has_the_key_and_the_evaluation_of_its_parent_and_others_differ():
    genome, mutant = neutral_pair(1)
    assert evaluate_genome(genome, "paper", DURATION, "paper-code") == evaluate_genome(
        mutant, "paper", DURATION, "paper-code"
    )
    other = GENOME_OPERATORS.random(np.random.default_rng(99))
    assert KEY(other) != KEY(genome)
    assert KEY(genome, duration=2 * DURATION) != KEY(genome)
    assert KEY(genome, physics="RK4@5ms") != KEY(genome)
    assert KEY(genome, dynamics="continuous") != KEY(genome)
    assert KEY({"not": "a genome"}) is None


def test_replicate_noise_drawn_from_the_genome_keeps_twins_apart():
    """The robust fitness perturbs each genome's replicates from a draw seeded by the genome itself, so
    two genomes of one phenotype run different brains: different keys, both simulated."""
    genome, mutant = neutral_pair(2)
    robust = Fitness(replicates=2, seed=3)
    assert KEY(genome, fitness=robust) != KEY(mutant, fitness=robust)


def test_each_phenotype_is_simulated_once_and_gets_what_a_simulation_gives():
    genome, mutant = neutral_pair(3)
    other = GENOME_OPERATORS.random(np.random.default_rng(7))
    counting = Counting()
    with ThreadPoolExecutor(2) as executor:
        cache = cached(counting, executor)
        first = cache([genome, other, mutant, genome])
        assert len(counting.calls) == 2 and cache.reused == 2
        again = cache([mutant, other])
        assert len(counting.calls) == 2 and cache.reused == 4
    alone = [evaluate_genome(g, "paper", DURATION, "paper-code") for g in (genome, other, mutant, genome)]
    assert first == alone and again == [alone[2], alone[1]]
    assert first[0].failure is None


def test_a_failure_is_not_reused_the_twin_and_later_calls_evaluate_it_again():
    genome, mutant = neutral_pair(4)
    counting = Counting(fail_first=1)
    with ThreadPoolExecutor(1) as executor:
        cache = cached(counting, executor)
        first = cache([genome, mutant])
        assert first[0].failure is not None and first[1].failure is None
        assert len(counting.calls) == 2 and cache.reused == 0
        assert cache([genome]) == [first[1]] and len(counting.calls) == 2 and cache.reused == 1


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_the_key_of_any_genome_is_a_digest_or_none_never_an_exception(seed):
    rng = np.random.default_rng(seed)
    genome = GENOME_OPERATORS.mutate(GENOME_OPERATORS.random(rng), rng)
    key = KEY(genome)
    assert key is None or (len(key) == 64 and key == KEY(genome))


@pytest.mark.timeout(300)
def test_an_evolution_with_the_cache_stores_exactly_what_one_without_it_stores(tmp_path):
    settings_ = preset("tiny").replace(generations=12, dynamics="paper-code")
    with_cache, without = tmp_path / "cache.sqlite", tmp_path / "plain.sqlite"
    run_experiment(settings_, str(with_cache), seed=4, workers=2, progress=False)
    plain = partial(evaluate_genome, fitness=settings_.fitness_function(4))
    run_experiment(settings_, str(without), seed=4, workers=2, progress=False, evaluate=plain)
    rows = result_rows(with_cache)
    assert rows == result_rows(without)
    keys = [
        phenotype_key(row[4], settings_.physics, settings_.duration, settings_.dynamics)
        for row in rows["individual"]
    ]
    assert len(set(keys)) < len(keys)  # twins were met, so the cache had work to do
