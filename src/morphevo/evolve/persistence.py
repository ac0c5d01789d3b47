"""An evolutionary run in the store: the experiment row, one atomic commit per generation, and resume.

A generation's commit holds its new individuals (with their evaluation results), the re-scores of the
survivors it scored again (``fitness_evaluations``), its population (each member with the fitness it
was selected by) and a ``run_log`` row; a run killed at any moment keeps whole generations only. Rows
are written in a fixed order (generation, then repetition), so an interrupted and resumed run writes
the same rows, with the same SQLite ids, as one that was never stopped.
"""

from __future__ import annotations

import datetime
import secrets
import subprocess
from collections.abc import Sequence
from pathlib import Path

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from morphevo import __version__
from morphevo.errors import MorphevoError
from morphevo.evolve.algorithm import Child, Member, Population
from morphevo.evolve.evaluation import EvaluationResult, GenomeData
from morphevo.evolve.settings import EvolutionSettings, describe_bodies, describe_body
from morphevo.limits import MAX_SEED
from morphevo.store.db import last_generation
from morphevo.store.schema import (
    ChosenAgent,
    Experiment,
    Generation,
    Individual,
    PopulationMember,
    Repetition,
    Rescore,
    RunLog,
)


def code_version() -> str:
    """The package version, with the git commit when the code runs from a checkout."""
    try:
        commit = subprocess.run(
            ["git", "-C", str(Path(__file__).parent), "rev-parse", "--short=12", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+g{commit}"


def check_seed(seed: int | None) -> None:
    """Refuse a seed the store cannot keep (a signed 64-bit integer)."""
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED
    ):
        raise MorphevoError(f"seed must be a whole number in [0, 2^63 - 1], not {seed}")


def stored_experiment(
    session: Session, settings: EvolutionSettings, seed: int | None, resume: bool, store_url: str
) -> Experiment | None:
    """The stored experiment named ``settings.name`` that a run may continue, None when there is none;
    reads only. Without ``resume`` an existing experiment of that name is refused; with it, its
    settings and seed must be the stored ones (``seed`` None takes the stored seed), except for more
    ``generations`` (``check_extension``)."""
    check_seed(seed)
    experiment = session.scalar(select(Experiment).where(Experiment.name == settings.name))
    if experiment is None:
        return None
    if not resume:
        raise MorphevoError(
            f"experiment {settings.name!r} (id {experiment.id}) already exists in {store_url}; "
            "add --resume to continue it, or choose another name (--name)"
        )
    stored = EvolutionSettings.from_dict(experiment.settings, f"experiment {settings.name!r}")
    if (
        stored.generations != settings.generations
        and stored.replace(generations=settings.generations) == settings
    ):
        check_extension(session, experiment, stored.generations, settings.generations)
    elif stored != settings:
        old, new = stored.to_dict(), settings.to_dict()
        show = {"body": describe_body, "initial_bodies": describe_bodies}
        differences = ", ".join(
            f"{k} {show.get(k, repr)(old[k])} -> {show.get(k, repr)(new[k])}" for k in new if old[k] != new[k]
        )
        raise MorphevoError(f"cannot resume {settings.name!r} with other settings ({differences})")
    if seed is not None and seed != experiment.seed:
        raise MorphevoError(f"cannot resume {settings.name!r} with seed {seed}: it has {experiment.seed}")
    return experiment


def check_extension(session: Session, experiment: Experiment, generations: int, more: int) -> None:
    """Refuse to extend ``experiment`` from ``generations`` to ``more`` when that would change what is
    built on its final generation: fewer generations, agents chosen from it, or another experiment that
    starts from it (``initial_population``). Generation g's draws do not depend on how many follow, so an
    extended run ends as one run with ``more`` from the start (tests/test_evolve_run.py)."""
    name = experiment.name
    if more < generations:
        raise MorphevoError(
            f"cannot resume {name!r} with fewer generations ({generations} -> {more}): an experiment is "
            "extended, never cut"
        )
    if session.scalar(select(func.count()).where(ChosenAgent.experiment_id == experiment.id)):
        raise MorphevoError(
            f"cannot extend {name!r} to {more} generations: agents are chosen from its final generation "
            f"({generations}); evolve the longer run under another name"
        )
    for other in session.scalars(select(Experiment).where(Experiment.id != experiment.id)):
        if other.settings.get("initial_population") == name:
            raise MorphevoError(
                f"cannot extend {name!r} to {more} generations: experiment {other.name!r} starts from its "
                f"final generation ({generations}); evolve the longer run under another name"
            )


def open_experiment(
    session: Session, settings: EvolutionSettings, seed: int | None, resume: bool, store_url: str
) -> Experiment:
    """The experiment named ``settings.name``: with ``resume`` the stored one (``stored_experiment``),
    else created; a new one with ``seed`` None gets a fresh random seed. Nothing is written on refusal.
    """
    experiment = stored_experiment(session, settings, seed, resume, store_url)
    if experiment is not None:
        if experiment.settings["generations"] != settings.generations:  # extended (``check_extension``)
            experiment.settings = {**experiment.settings, "generations": settings.generations}
        return experiment
    seed = secrets.randbelow(MAX_SEED + 1) if seed is None else seed
    experiment = Experiment(
        name=settings.name, settings=settings.to_dict(), seed=seed, code_version=code_version()
    )
    session.add(experiment)
    session.flush()
    return experiment


def load_populations(session: Session, experiment_id: int) -> dict[int, Population[GenomeData]]:
    """The last committed population of each started repetition, by repetition index."""
    populations = {}
    for repetition in session.scalars(select(Repetition).where(Repetition.experiment_id == experiment_id)):
        generation = last_generation(session, repetition.id)
        if generation is None:
            continue
        members = tuple(
            Member(m.individual.serial, m.individual.genome, m.fitness, m.scores) for m in generation.members
        )
        last_serial = select(func.max(Individual.serial)).where(Individual.repetition_id == repetition.id)
        born = session.scalar(last_serial)
        populations[repetition.index] = Population(generation.index, members, born + 1)
    return populations


def save_generation(
    session: Session,
    experiment_id: int,
    repetition_index: int,
    children: Sequence[Child[GenomeData]],
    results: Sequence[EvaluationResult],
    population: Population[GenomeData],
    seconds: float,
    workers: str,
    rescores: Sequence[tuple[Member[GenomeData], EvaluationResult]] = (),
) -> None:
    """Add one generation of one repetition: its individuals, the ``rescores`` of its survivors (each
    member as it was before, and its new score), its population and its run-log row."""
    same = (Repetition.experiment_id == experiment_id) & (Repetition.index == repetition_index)
    repetition = session.scalar(select(Repetition).where(same))
    if repetition is None:
        repetition = Repetition(experiment_id=experiment_id, index=repetition_index)
    generation = Generation(repetition=repetition, index=population.generation)
    session.add(generation)
    session.flush()
    ids = _ids(session, repetition.id, {p for c in children for p in c.parents})
    for child, result in zip(children, results, strict=True):
        parents = [ids[p] for p in child.parents] + [None, None]
        session.add(
            Individual(
                repetition_id=repetition.id,
                serial=child.serial,
                generation_id=generation.id,
                genome=child.genome,
                parent1_id=parents[0],
                parent2_id=parents[1],
                fitness=result.fitness,
                failure=result.failure,
                final_x=result.final_x,
                final_y=result.final_y,
                heading=result.heading,
                displacement=result.displacement,
                measures=result.measures,
            )
        )
    session.flush()
    serials = {m.serial for m in population.members} | {m.serial for m, _ in rescores}
    ids = _ids(session, repetition.id, serials)
    session.add_all(
        Rescore(
            individual_id=ids[member.serial],
            generation_id=generation.id,
            number=member.scores,
            fitness=result.fitness,
            failure=result.failure,
        )
        for member, result in rescores
    )
    session.add_all(
        PopulationMember(
            generation_id=generation.id,
            slot=slot,
            individual_id=ids[member.serial],
            fitness=member.fitness,
            scores=member.scores,
        )
        for slot, member in enumerate(population.members)
    )
    session.add(
        RunLog(
            generation_id=generation.id,
            committed_at=datetime.datetime.now(datetime.UTC),
            seconds=seconds,
            evaluations=len(children) + len(rescores),
            workers=workers,
        )
    )


def _ids(session: Session, repetition_id: int, serials: set[int]) -> dict[int, int]:
    """Individual id by serial, within a repetition."""
    if not serials:
        return {}
    rows = session.execute(
        select(Individual.serial, Individual.id).where(
            Individual.repetition_id == repetition_id, Individual.serial.in_(serials)
        )
    )
    return {serial: id_ for serial, id_ in rows}
