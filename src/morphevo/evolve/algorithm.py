"""The paper's evolutionary algorithm: steady state (mu + lambda) with size-k tournaments, as ask / tell.

Plain data in, plain data out: ``ask`` turns a population into children (genomes and the serials of
their parents), the caller evaluates them however it likes, ``tell`` takes their fitness and returns the
next population. Every random draw comes from the ``numpy.random.Generator`` passed in (docs/paper-notes.md
section 6).

Tournaments follow the reference: contestants are drawn uniformly *with* replacement, the fittest wins
(ties broken uniformly at random), and winners already chosen are drawn again until enough distinct ones
are found. ``distinct_winners`` draws from exactly that distribution without the rejection loop, so it
needs one draw per winner and ends for any tournament size.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from morphevo.evolve.settings import EvolutionSettings

G = TypeVar("G")


@dataclass(frozen=True)
class Operators(Generic[G]):
    """The genome operators the algorithm calls; it never looks inside a genome."""

    random: Callable[[np.random.Generator], G]
    crossover: Callable[[G, G, np.random.Generator], G]
    mutate: Callable[[G, np.random.Generator], G]


@dataclass(frozen=True)
class Child(Generic[G]):
    """A new individual: its serial (birth order in the repetition), genome and parents' serials."""

    serial: int
    genome: G
    parents: tuple[int, ...]


@dataclass(frozen=True)
class Member(Generic[G]):
    """An evaluated individual in a population: its fitness, the mean of its ``scores`` scores so far."""

    serial: int
    genome: G
    fitness: float
    scores: int = 1


@dataclass(frozen=True)
class Population(Generic[G]):
    """The survivors of one generation, in selection order, and the serial the next child gets."""

    generation: int
    members: tuple[Member[G], ...]
    next_serial: int


def tournament_log_weights(n: int, k: int) -> np.ndarray:
    """Log of the chance that the contestant of rank r (0 = fittest) wins a size-k tournament, (n,).

    With contestants drawn with replacement, P(rank r wins) = ((n - r)^k - (n - r - 1)^k) / n^k; the
    constant n^k is dropped and the rest is computed in logs so that no k underflows.
    """
    a = np.arange(n, 0, -1, dtype=float)  # n - r
    with np.errstate(divide="ignore"):
        return k * np.log(a) + np.log(-np.expm1(k * np.log1p(-1.0 / a)))


def rank(fitness: Sequence[float], rng: np.random.Generator) -> np.ndarray:
    """Indices of ``fitness`` fittest first, ties in a uniformly random order."""
    values = np.asarray(fitness, dtype=float)
    return np.lexsort((rng.permutation(len(values)), -values))


def distinct_winners(
    ranked: np.ndarray, k: int, count: int, rng: np.random.Generator, taken: Sequence[int] = ()
) -> list[int]:
    """``count`` distinct winners of repeated size-k tournaments over ``ranked`` (from ``rank``).

    Winners in ``taken`` or already drawn are excluded, exactly as if such a tournament were run again.
    """
    n = len(ranked)
    log_weights = tournament_log_weights(n, k)
    available = np.ones(n, dtype=bool)
    position = {int(index): r for r, index in enumerate(ranked)}
    for index in taken:
        available[position[index]] = False
    if count > available.sum():
        raise ValueError(f"cannot draw {count} distinct winners from {int(available.sum())} contestants")
    winners = []
    for _ in range(count):
        logits = np.where(available, log_weights, -np.inf)
        p = np.exp(logits - logits.max())
        r = int(rng.choice(n, p=p / p.sum()))
        available[r] = False
        winners.append(int(ranked[r]))
    return winners


class SteadyState(Generic[G]):
    """Steady-state (mu + lambda) evolution (docs/paper-notes.md section 6).

    Each child has two distinct parents, each the winner of a tournament; it is their crossover with
    probability ``crossover_probability`` (else a copy of the first parent), then mutated with
    probability ``mutation_probability``. Survivors: ``population_size`` distinct tournament winners
    among parents and children, the fittest first when ``elitism`` is on. With ``fitness_evaluations``
    M > 1 the survivors with fewer than M scores are scored again alongside the next children
    (``to_rescore``, ``rescored``), so a lucky first score does not stand for the rest of the run.
    """

    def __init__(self, settings: EvolutionSettings, operators: Operators[G]) -> None:
        self.settings = settings
        self.operators = operators

    def ask(self, population: Population[G] | None, rng: np.random.Generator) -> list[Child[G]]:
        """The children to evaluate next: ``population_size`` random genomes when ``population`` is None."""
        s = self.settings
        if population is None:
            return [Child(serial, self.operators.random(rng), ()) for serial in range(s.population_size)]
        members = population.members
        ranked = rank([m.fitness for m in members], rng)
        children = []
        for i in range(s.offspring_size):
            first, second = (members[j] for j in distinct_winners(ranked, s.tournament_size, 2, rng))
            if rng.random() < s.crossover_probability:
                genome = self.operators.crossover(first.genome, second.genome, rng)
                parents: tuple[int, ...] = (first.serial, second.serial)
            else:
                genome, parents = first.genome, (first.serial,)
            if rng.random() < s.mutation_probability:
                genome = self.operators.mutate(genome, rng)
            children.append(Child(population.next_serial + i, genome, parents))
        return children

    def to_rescore(self, population: Population[G] | None) -> list[int]:
        """Indices of the members of ``population`` to score again with the next children: those with
        fewer than ``fitness_evaluations`` scores (none before the first population)."""
        if population is None:
            return []
        most = self.settings.fitness_evaluations
        return [i for i, member in enumerate(population.members) if member.scores < most]

    def rescored(
        self, population: Population[G], indices: Sequence[int], scores: Sequence[float]
    ) -> Population[G]:
        """``population`` with one more score for each member at ``indices`` (from ``to_rescore``): its
        fitness becomes the running mean f + (s - f) / (n + 1) of its n scores and the new one s."""
        if len(scores) != len(indices):
            raise ValueError(f"{len(scores)} scores for {len(indices)} members")
        _check_finite(scores)
        members = list(population.members)
        for i, score in zip(indices, scores, strict=True):
            m = members[i]
            fitness = m.fitness + (float(score) - m.fitness) / (m.scores + 1)
            members[i] = Member(m.serial, m.genome, fitness, m.scores + 1)
        return Population(population.generation, tuple(members), population.next_serial)

    def tell(
        self,
        population: Population[G] | None,
        children: Sequence[Child[G]],
        fitness: Sequence[float],
        rng: np.random.Generator,
    ) -> Population[G]:
        """The next population, given the fitness of the children ``ask`` returned, in their order."""
        if len(fitness) != len(children):
            raise ValueError(f"{len(fitness)} fitness values for {len(children)} children")
        _check_finite(fitness)
        born = tuple(Member(c.serial, c.genome, float(f)) for c, f in zip(children, fitness, strict=True))
        next_serial = max(c.serial for c in children) + 1
        if population is None:
            return Population(0, born, next_serial)
        pool = population.members + born
        ranked = rank([m.fitness for m in pool], rng)
        elite = [int(ranked[0])] if self.settings.elitism else []
        rest = distinct_winners(
            ranked, self.settings.tournament_size, self.settings.population_size - len(elite), rng, elite
        )
        survivors = tuple(pool[i] for i in elite + rest)
        return Population(population.generation + 1, survivors, next_serial)


def _check_finite(fitness: Sequence[float]) -> None:
    if not all(math.isfinite(f) for f in fitness):
        raise ValueError(f"fitness values must be finite: {list(fitness)}")
