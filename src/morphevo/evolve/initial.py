"""The first generation from another experiment (docs/evolution.md, "Starting from another experiment").

An experiment with ``initial_population = "NAME"`` starts repetition r from the final population of
repetition r of experiment NAME in the same store instead of from random genomes: its
``population_size`` fittest members (ties in the population's order), evaluated anew under this
experiment's fitness. Evolution in stages, e.g. bodies and gaits first selected for displacement, then
for going where they are sent. When this experiment evolves the sensory channel and a genome has none,
the channel is added as a random genome's is (``morphevo.genome.cppn.add_channel``), drawn from the
generation's own generator, so a seed gives the same first generation on every run.
"""

from __future__ import annotations

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from morphevo.errors import MorphevoError
from morphevo.evolve.algorithm import Child
from morphevo.evolve.evaluation import GenomeData
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.cppn import INPUTS, add_channel
from morphevo.genome.genome import Genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.limits import MAX_BRAIN_LINKS
from morphevo.store.db import final_members, find_experiment, last_generation
from morphevo.store.schema import Repetition


def initial_genomes(session: Session, settings: EvolutionSettings) -> dict[int, list[GenomeData]]:
    """The genomes that start each repetition of ``settings`` (by index), fittest first; empty when
    its ``initial_population`` is None. ``MorphevoError`` when the named experiment is missing, not
    finished, or has fewer repetitions or members than ``settings`` needs; reads only."""
    name = settings.initial_population
    if name is None:
        return {}
    try:
        source = find_experiment(session, name)
    except MorphevoError as exc:
        raise MorphevoError(f"initial_population: {exc}") from None
    if source.name != name:  # a number names an experiment by id; the settings keep the name
        raise MorphevoError(
            f"initial_population names an experiment by its name ({source.name!r}), not id {name}"
        )
    generations = int(source.settings["generations"])
    repetitions = session.scalars(
        select(Repetition).where(Repetition.experiment_id == source.id).order_by(Repetition.index)
    ).all()
    if len(repetitions) < settings.repetitions:
        raise MorphevoError(
            f"initial_population: experiment {name!r} has {len(repetitions)} repetition(s), "
            f"{settings.repetitions} are needed"
        )
    for repetition in repetitions[: settings.repetitions]:
        last = last_generation(session, repetition.id)
        at = -1 if last is None else last.index
        if at < generations:
            raise MorphevoError(
                f"initial_population: experiment {name!r} is not finished (repetition {repetition.index} "
                f"at generation {at} of {generations}); resume it first"
            )
    members: dict[int, list[tuple[float, int, GenomeData]]] = {}
    for slot, member in enumerate(final_members(session, source.id)):
        individual = member.individual
        members.setdefault(individual.repetition.index, []).append((member.fitness, slot, individual.genome))
    genomes = {}
    for r in range(settings.repetitions):
        found = sorted(members.get(r, []), key=lambda m: (-m[0], m[1]))
        if len(found) < settings.population_size:
            raise MorphevoError(
                f"initial_population: repetition {r} of {name!r} has {len(found)} member(s), "
                f"population_size is {settings.population_size}"
            )
        genomes[r] = [genome for *_, genome in found[: settings.population_size]]
        if settings.channel == "evolved" and any(
            _links_after_channel(g) > MAX_BRAIN_LINKS for g in genomes[r]
        ):
            raise MorphevoError(
                f"initial_population: a genome of repetition {r} of {name!r} has too many brain links to "
                f"add the sensory channel's {len(INPUTS)} (at most {MAX_BRAIN_LINKS})"
            )
    return genomes


def initial_children(
    genomes: list[GenomeData], settings: EvolutionSettings, rng: np.random.Generator
) -> list[Child[GenomeData]]:
    """Generation 0 of a repetition from ``genomes`` (serials 0..mu-1, no parents in this experiment),
    with the sensory channel added where ``settings`` evolves it."""
    if settings.channel == "evolved":
        genomes = [_with_channel(genome, rng) for genome in genomes]
    return [Child(serial, genome, ()) for serial, genome in enumerate(genomes)]


def _links_after_channel(data: GenomeData) -> int:
    brain = genome_from_dict(data).brain
    return len(brain.links) + (0 if brain.with_channel else len(INPUTS))


def _with_channel(data: GenomeData, rng: np.random.Generator) -> GenomeData:
    genome = genome_from_dict(data)
    if genome.brain.with_channel:
        return data
    return genome_to_dict(Genome(genome.body, add_channel(genome.brain, rng)))
