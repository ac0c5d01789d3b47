"""Run an experiment: all repetitions of the steady-state algorithm, evaluated in parallel, stored, resumable.

The repetitions advance together: one batch holds the next generation of every unfinished repetition,
so even the paper's 5 offspring per generation keep many workers busy. Generation g of repetition r
draws from its own ``numpy.random.Generator`` (``SeedSequence(seed, spawn_key=(r, g))``), so results
depend on neither the number of workers nor where a run was interrupted. With ``fitness_evaluations``
the survivors scored again run in the same batch as the children (docs/evolution.md, "Re-scoring
survivors"). Genomes travel as their ``morphevo.genome.serialize`` dicts, the very form stored and
read back on resume.
"""

from __future__ import annotations

import dataclasses
import time
from concurrent.futures import Executor
from functools import partial

import numpy as np
from tqdm import tqdm

from morphevo.body.body import Body
from morphevo.body.io import body_of
from morphevo.errors import MorphevoError
from morphevo.evolve.algorithm import Child, Operators, Population, SteadyState
from morphevo.evolve.evaluation import (
    EvaluateFunction,
    Evaluation,
    ExecutorEvaluator,
    GenomeData,
    PhenotypeCache,
    ProcessEvaluator,
    evaluate_genome,
    phenotype_key,
)
from morphevo.evolve.initial import initial_children, initial_genomes
from morphevo.evolve.persistence import (
    check_seed,
    load_populations,
    open_experiment,
    save_generation,
    stored_experiment,
)
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome import genome as genomes
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.store.db import Store, open_store
from morphevo.store.lock import check_unlocked, writing
from morphevo.store.schema import Experiment


def _random(rng: np.random.Generator) -> GenomeData:
    return genome_to_dict(genomes.random_genome(rng))


def _random_with_channel(rng: np.random.Generator) -> GenomeData:
    return genome_to_dict(genomes.random_genome(rng, with_channel=True))


def _crossover(first: GenomeData, second: GenomeData, rng: np.random.Generator) -> GenomeData:
    return genome_to_dict(genomes.crossover(genome_from_dict(first), genome_from_dict(second), rng))


def _mutate(genome: GenomeData, rng: np.random.Generator, body_probability: float = 1.0) -> GenomeData:
    # The algorithm already decided to mutate (mutation_probability): mutate for sure.
    mutated = genomes.mutate(
        genome_from_dict(genome), rng, probability=1.0, body_probability=body_probability
    )
    return genome_to_dict(mutated)


#: The genome operators on the serialised form; with the sensory channel, random genomes get the CPPN's
#: channel output (mutation and crossover keep what a genome has).
GENOME_OPERATORS: Operators[GenomeData] = Operators(random=_random, crossover=_crossover, mutate=_mutate)
CHANNEL_OPERATORS: Operators[GenomeData] = Operators(
    random=_random_with_channel, crossover=_crossover, mutate=_mutate
)


def _random_tree(bodies: tuple[Body, ...], with_channel: bool, rng: np.random.Generator) -> GenomeData:
    body = bodies[int(rng.integers(len(bodies)))]
    return genome_to_dict(genomes.tree_genome(body, rng, with_channel=with_channel))


def genome_operators(settings: EvolutionSettings) -> Operators[GenomeData]:
    """The operators of an experiment: ``CHANNEL_OPERATORS`` when its channel is evolved; with
    ``body_mutation_probability`` below 1 a mutation changes the body that often only; with
    ``initial_bodies``, random genomes are tree genomes of one of them (uniform) with a random brain."""
    operators = CHANNEL_OPERATORS if settings.channel == "evolved" else GENOME_OPERATORS
    if settings.body_mutation_probability < 1.0:
        mutate = partial(_mutate, body_probability=settings.body_mutation_probability)
        operators = dataclasses.replace(operators, mutate=mutate)
    if settings.initial_bodies is None:
        return operators
    bodies = tuple(body_of(body) for body in settings.initial_bodies)
    random = partial(_random_tree, bodies, settings.channel == "evolved")
    return dataclasses.replace(operators, random=random)


def generation_rng(seed: int, repetition: int, generation: int) -> np.random.Generator:
    """The random generator of one generation of one repetition."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(repetition, generation)))


def run_experiment(
    settings: EvolutionSettings,
    db_url: str,
    *,
    seed: int | None,
    workers: int | None = None,
    executor: Executor | None = None,
    resume: bool = False,
    progress: bool = True,
    evaluate: EvaluateFunction | None = None,
) -> int:
    """Run (or with ``resume`` continue) the experiment ``settings.name`` into the store at ``db_url``.

    ``seed`` None draws a fresh seed for a new experiment and takes the stored one on resume.
    Evaluations run on ``executor`` when given (e.g. Dask's), else on ``workers`` local processes (one
    per core by default); ``evaluate`` is what each runs (default: ``evaluate_genome`` with the settings'
    fitness, ``EvolutionSettings.fitness_function``; a function given replaces that fitness, and gets
    ``rescore=n`` for the n-th re-score of a survivor under ``fitness_evaluations``). Returns
    the experiment id. Bad input (the store, a name already taken, resuming with other settings) raises
    ``MorphevoError`` before any evaluation, and so does another process writing the experiment
    (``store.lock``).
    """
    check_seed(seed)  # before the store is created
    store = open_store(db_url)
    try:
        try:  # refusals first, writing nothing (not even the lock)
            check_unlocked(store, settings.name)
            with store.session() as session:
                stored_experiment(session, settings, seed, resume, store.url)
                initial = initial_genomes(session, settings)
        except MorphevoError:  # e.g. "already exists": a writer that started meanwhile is the reason
            check_unlocked(store, settings.name)
            raise
        with writing(store, settings.name):
            with store.transaction() as session:
                experiment = open_experiment(session, settings, seed, resume, store.url)
                populations = load_populations(session, experiment.id)
            fitness = settings.fitness_function(experiment.seed)
            own = partial(evaluate_genome, fitness=fitness, body=settings.body)
            evaluation = Evaluation(evaluate or own, settings.physics, settings.duration, settings.dynamics)
            evaluator: Evaluator = (
                ExecutorEvaluator(evaluation, executor) if executor else ProcessEvaluator(evaluation, workers)
            )
            if evaluate is None:  # a phenotype evaluated before is not simulated again
                key = partial(
                    phenotype_key,
                    physics=settings.physics,
                    duration=settings.duration,
                    dynamics=settings.dynamics,
                    fitness=fitness,
                    body=settings.body,
                )
                evaluator = PhenotypeCache(evaluator, key)
            try:
                _evolve(store, experiment, settings, populations, initial, evaluator, progress)
            finally:
                evaluator.close()
            return experiment.id
    finally:
        store.close()


#: (repetition, generation, its generator, children, indices of the members scored again).
Batch = list[tuple[int, int, np.random.Generator, list[Child[GenomeData]], list[int]]]
Populations = dict[int, Population[GenomeData]]
#: The genomes that start each repetition (``morphevo.evolve.initial``), none for random ones.
Initial = dict[int, list[GenomeData]]
Evaluator = ProcessEvaluator | ExecutorEvaluator | PhenotypeCache


def _evolve(
    store: Store,
    experiment: Experiment,
    settings: EvolutionSettings,
    populations: Populations,
    initial: Initial,
    evaluator: Evaluator,
    progress: bool,
) -> None:
    """Advance every repetition to the last generation, one batch of generations at a time."""
    algorithm = SteadyState(settings, genome_operators(settings))
    done = sum(settings.evaluations_until(p.generation) for p in populations.values())
    bar = tqdm(
        total=settings.repetitions * settings.evaluations_until(settings.generations),
        initial=done,
        unit="eval",
        desc=settings.name,
        disable=not progress,
        dynamic_ncols=True,
    )
    rescored = 0
    with bar:
        while batch := _next_batch(algorithm, experiment.seed, settings, populations, initial):
            genomes: list[GenomeData] = []
            numbers: list[int] = []
            for r, _, _, children, again in batch:
                members = populations[r].members if again else ()
                genomes += [child.genome for child in children] + [members[i].genome for i in again]
                numbers += [0] * len(children) + [members[i].scores for i in again]
            started = time.perf_counter()
            results = evaluator(genomes, numbers)
            seconds = time.perf_counter() - started
            for r, _, rng, children, again in batch:
                own, results = results[: len(children)], results[len(children) :]
                scored, results = results[: len(again)], results[len(again) :]
                population = populations.get(r)
                rescores = [(population.members[i], x) for i, x in zip(again, scored, strict=True)]
                if again:
                    population = algorithm.rescored(population, again, [x.fitness for x in scored])
                populations[r] = algorithm.tell(population, children, [x.fitness for x in own], rng)
                with store.transaction() as session:
                    how = evaluator.describe()
                    save_generation(
                        session, experiment.id, r, children, own, populations[r], seconds, how, rescores
                    )
                bar.update(len(children))
                rescored += len(again)
            _show(bar, batch, populations, settings, getattr(evaluator, "reused", 0), rescored)


def _next_batch(
    algorithm: SteadyState[GenomeData],
    seed: int,
    settings: EvolutionSettings,
    populations: Populations,
    initial: Initial,
) -> Batch:
    """(repetition, generation, its generator, children, members to score again) of every unfinished
    repetition, in commit order; a repetition's first children are its ``initial`` genomes when it has
    them, else random ones.

    Commits go by generation, then repetition, so every run writes its rows in one order.
    """
    batch = []
    for r in range(settings.repetitions):
        population = populations.get(r)
        generation = 0 if population is None else population.generation + 1
        if generation <= settings.generations:
            rng = generation_rng(seed, r, generation)
            if population is None and r in initial:
                children = initial_children(initial[r], settings, rng)
            else:
                children = algorithm.ask(population, rng)
            batch.append((r, generation, rng, children, algorithm.to_rescore(population)))
    return sorted(batch, key=lambda entry: (entry[1], entry[0]))


def _show(
    bar: tqdm, batch: Batch, populations: Populations, settings: EvolutionSettings, reused: int, rescored: int
) -> None:
    """Generation, best and mean fitness of the current populations, the evaluations the phenotype
    cache gave without simulating and the survivors scored again (this session), on the progress bar."""
    fitness = np.array([m.fitness for p in populations.values() for m in p.members])
    generation = min(entry[1] for entry in batch)
    again = f" rescored {rescored}" if settings.fitness_evaluations > 1 else ""
    bar.set_postfix_str(
        f"generation {generation}/{settings.generations} best {fitness.max():.3f} mean {fitness.mean():.3f}"
        f" reused {reused}{again}"
    )
