"""The steady-state (mu + lambda) algorithm on plain data: a vector genome and a plain fitness function."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2_contingency

from morphevo.evolve.algorithm import (
    Member,
    Operators,
    Population,
    SteadyState,
    distinct_winners,
    rank,
    tournament_log_weights,
)
from morphevo.evolve.settings import preset

Vector = tuple[float, ...]
TARGET = np.linspace(0.1, 0.9, 8)

#: Genome operators on 8-vectors in [0, 1]: uniform random, uniform crossover, one Gaussian perturbation.
VECTOR_OPERATORS: Operators[Vector] = Operators(
    random=lambda rng: tuple(rng.random(8)),
    crossover=lambda a, b, rng: tuple(np.where(rng.random(8) < 0.5, a, b)),
    mutate=lambda g, rng: tuple(np.clip(np.asarray(g) + rng.normal(0, 0.1, 8) * (rng.random(8) < 0.3), 0, 1)),
)


def closeness(genome: Vector) -> float:
    """A plain fitness: larger the nearer the genome is to TARGET."""
    return float(1.0 / (1.0 + np.sum((np.asarray(genome) - TARGET) ** 2)))


def evolve(settings, seed: int) -> list[Population[Vector]]:
    """Every population of one repetition, ask / tell with ``closeness`` as the evaluation."""
    algorithm = SteadyState(settings, VECTOR_OPERATORS)
    population, history = None, []
    for generation in range(settings.generations + 1):
        rng = np.random.default_rng([seed, generation])
        children = algorithm.ask(population, rng)
        population = algorithm.tell(population, children, [closeness(c.genome) for c in children], rng)
        history.append(population)
    return history


PAPER = preset("paper-pop10").replace(generations=40)


def test_evolution_improves_fitness_on_a_plain_problem():
    history = evolve(PAPER, seed=3)
    first = np.mean([m.fitness for m in history[0].members])
    last = np.mean([m.fitness for m in history[-1].members])
    assert last > first + 0.1
    assert max(m.fitness for m in history[-1].members) > max(m.fitness for m in history[0].members)


def test_ask_gives_children_of_two_distinct_members_with_fresh_serials():
    algorithm = SteadyState(PAPER, VECTOR_OPERATORS)
    rng = np.random.default_rng(0)
    initial = algorithm.ask(None, rng)
    assert [c.serial for c in initial] == list(range(10)) and all(c.parents == () for c in initial)
    population = algorithm.tell(None, initial, [closeness(c.genome) for c in initial], rng)
    assert population.generation == 0 and population.next_serial == 10
    children = algorithm.ask(population, rng)
    assert [c.serial for c in children] == list(range(10, 15))
    serials = {m.serial for m in population.members}
    for child in children:
        assert len(child.parents) == 2 and child.parents[0] != child.parents[1]
        assert set(child.parents) <= serials


def test_same_seed_same_run_other_seed_other_run():
    short = PAPER.replace(generations=5)
    assert evolve(short, 1) == evolve(short, 1)
    assert evolve(short, 1) != evolve(short, 2)


def test_elitism_keeps_the_best_and_the_paper_algorithm_may_lose_it():
    elitist = evolve(PAPER.replace(elitism=True, generations=30), seed=5)
    best = [max(m.fitness for m in p.members) for p in elitist]
    assert all(later >= earlier for earlier, later in itertools.pairwise(best))
    # Size-1 tournaments pick survivors uniformly: without elitism the best is often dropped.
    kept = {True: 0, False: 0}
    for elitism in (True, False):
        algorithm = SteadyState(
            PAPER.replace(population_size=2, offspring_size=8, tournament_size=1, elitism=elitism),
            VECTOR_OPERATORS,
        )
        for seed in range(40):
            rng = np.random.default_rng(seed)
            initial = algorithm.ask(None, rng)
            population = algorithm.tell(None, initial, [closeness(c.genome) for c in initial], rng)
            children = algorithm.ask(population, rng)
            fitness = [closeness(c.genome) for c in children]
            survivors = algorithm.tell(population, children, fitness, rng)
            best = max(max(fitness), *(m.fitness for m in population.members))
            kept[elitism] += best in [m.fitness for m in survivors.members]
    assert kept[True] == 40
    assert kept[False] < 30


def test_without_crossover_a_child_has_one_parent():
    algorithm = SteadyState(PAPER.replace(crossover_probability=0.0), VECTOR_OPERATORS)
    rng = np.random.default_rng(1)
    initial = algorithm.ask(None, rng)
    population = algorithm.tell(None, initial, [closeness(c.genome) for c in initial], rng)
    by_serial = {m.serial: m.genome for m in population.members}
    no_mutation = SteadyState(
        PAPER.replace(crossover_probability=0.0, mutation_probability=0.0), VECTOR_OPERATORS
    )
    for child in no_mutation.ask(population, rng):
        assert len(child.parents) == 1 and child.genome == by_serial[child.parents[0]]
    assert all(len(c.parents) == 1 for c in algorithm.ask(population, rng))


def test_tournament_weights_are_the_winning_chances_of_a_tournament_with_replacement():
    n, k = 7, 4
    weights = np.exp(tournament_log_weights(n, k))
    exact = [((n - r) ** k - (n - r - 1) ** k) / n**k for r in range(n)]
    np.testing.assert_allclose(weights / weights.sum(), exact, rtol=1e-12)
    assert np.all(np.isfinite(tournament_log_weights(5, 100_000)))


def test_distinct_winners_follow_the_rejection_loop_of_repeated_tournaments():
    """Chi-square of ``distinct_winners`` against literally re-running tournaments until distinct."""
    fitness = np.array([0.3, 0.9, 0.1, 0.9, 0.5, 0.0])
    n, k, count, trials = len(fitness), 4, 3, 3000
    rng = np.random.default_rng(11)

    def literal() -> tuple[int, ...]:
        chosen: list[int] = []
        while len(chosen) < count:
            contestants = rng.integers(0, n, size=k)
            best = contestants[fitness[contestants] == fitness[contestants].max()]
            winner = int(rng.choice(best))
            if winner not in chosen:
                chosen.append(winner)
        return tuple(chosen)

    def fast() -> tuple[int, ...]:
        return tuple(distinct_winners(rank(fitness, rng), k, count, rng))

    counts: dict[tuple[int, ...], list[int]] = {}
    for _ in range(trials):
        counts.setdefault(literal(), [0, 0])[0] += 1
        counts.setdefault(fast(), [0, 0])[1] += 1
    table = np.array([c for c in counts.values() if sum(c) >= 10]).T
    _, p, _, _ = chi2_contingency(table)
    assert p > 0.001


@settings(max_examples=60, deadline=None)
@given(
    mu=st.integers(2, 12),
    lam=st.integers(1, 12),
    k=st.integers(1, 12),
    elitism=st.booleans(),
    fitness=st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.0]), min_size=24, max_size=24),
    seed=st.integers(0, 2**32 - 1),
)
def test_survivors_are_mu_distinct_members_of_parents_and_children(mu, lam, k, elitism, fitness, seed):
    settings_ = PAPER.replace(population_size=mu, offspring_size=lam, tournament_size=k, elitism=elitism)
    algorithm = SteadyState(settings_, VECTOR_OPERATORS)
    rng = np.random.default_rng(seed)
    initial = algorithm.ask(None, rng)
    population = algorithm.tell(None, initial, fitness[:mu], rng)
    children = algorithm.ask(population, rng)
    survivors = algorithm.tell(population, children, fitness[mu : mu + lam], rng)
    pool = {m.serial: m for m in population.members} | {
        c.serial: Member(c.serial, c.genome, f) for c, f in zip(children, fitness[mu:], strict=False)
    }
    serials = [m.serial for m in survivors.members]
    assert len(serials) == mu == len(set(serials))
    assert all(pool[m.serial] == m for m in survivors.members)
    assert survivors.generation == 1 and survivors.next_serial == mu + lam
    if elitism:
        assert survivors.members[0].fitness == max(m.fitness for m in pool.values())


def test_tell_refuses_a_wrong_number_of_fitness_values_or_nan():
    algorithm = SteadyState(PAPER, VECTOR_OPERATORS)
    rng = np.random.default_rng(0)
    children = algorithm.ask(None, rng)
    with pytest.raises(ValueError, match="10 children"):
        algorithm.tell(None, children, [1.0] * 9, rng)
    with pytest.raises(ValueError, match="finite"):
        algorithm.tell(None, children, [float("nan")] * 10, rng)
