"""Choosing the agents of the steering tests from a stored experiment (docs/paper-notes.md section 8).

The candidates are the final populations of every repetition of one experiment, each described by its
stored measure vector (the paper's nine measures by default); ``select_diverse`` picks them. The choice
is recorded in ``chosen_agent``, most diverse first (rank 0). An experiment keeps one choice: choosing
again needs ``replace``, which deletes the old choice but keeps its steering runs (unlinked from it, so a
later ``steer`` reuses those of individuals chosen again).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session, selectinload

from morphevo.body.measures import MEASURES, PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.steering.select import SCALINGS, Scaling, diversity, scale, select_diverse
from morphevo.store.db import Store, final_members, find_experiment
from morphevo.store.schema import ChosenAgent, Experiment, PopulationMember, SteeringRun


@dataclass(frozen=True)
class Choice:
    """One chosen agent: its ``rank`` (0 = most diverse), individual, repetition and measure vector."""

    rank: int
    individual_id: int
    repetition: int
    fitness: float
    measures: dict[str, float]
    diversity: float


@dataclass(frozen=True)
class Selection:
    """The recorded choice of one experiment and what it was chosen from."""

    experiment_id: int
    experiment_name: str
    chosen: list[Choice]
    candidates: int
    without_measures: list[int]
    """Final individuals left out because their body could not be developed (no stored measures)."""


def chosen_agents(session: Session, experiment_id: int) -> list[ChosenAgent]:
    """The recorded choice of an experiment, by rank, individuals loaded (empty before ``choose_agents``)."""
    query = (
        select(ChosenAgent)
        .where(ChosenAgent.experiment_id == experiment_id)
        .order_by(ChosenAgent.rank)
        .options(selectinload(ChosenAgent.individual))
    )
    return list(session.scalars(query))


def _check_measures(measures: Sequence[str]) -> tuple[str, ...]:
    names = tuple(measures)
    if not names:
        raise MorphevoError("no measures given: name at least one (default: the paper's nine)")
    unknown = [name for name in names if name not in MEASURES]
    if unknown:
        raise MorphevoError(f"unknown measure(s) {unknown} (known: {', '.join(MEASURES)})")
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise MorphevoError(f"measure(s) {repeated} given more than once")
    return names


def _candidates(
    session: Session, experiment: Experiment, names: tuple[str, ...]
) -> tuple[list[PopulationMember], np.ndarray, list[int]]:
    """The final population's members whose individuals have stored measures, their vectors, and the
    ids of the individuals without."""
    members = final_members(session, experiment.id)
    final = [member.individual for member in members]
    if not final:
        raise MorphevoError(
            f"experiment {experiment.name!r} (id {experiment.id}) has no committed generation: "
            "run `morphevo evolve` first"
        )
    with_measures = [i for i in final if i.measures is not None]
    without = [i.id for i in final if i.measures is None]
    kept = [member for member in members if member.individual.measures is not None]
    if not with_measures:
        raise MorphevoError(f"no final individual of experiment {experiment.name!r} has stored measures")
    lacking = sorted({name for i in with_measures for name in names if name not in i.measures})
    if lacking:
        raise MorphevoError(f"the store lacks measure(s) {lacking} of experiment {experiment.name!r}")
    vectors = np.array([[i.measures[name] for name in names] for i in with_measures], dtype=float)
    return kept, vectors, without


def _record(session: Session, experiment: Experiment, choices: list[Choice], replace: bool) -> None:
    """Write the choice, replacing the old one only with ``replace`` (else refuse, writing nothing)."""
    old = chosen_agents(session, experiment.id)
    if old and not replace:
        ids = ", ".join(str(agent.individual_id) for agent in old)
        raise MorphevoError(
            f"experiment {experiment.name!r} already has {len(old)} chosen agents (individuals {ids}); "
            "add --replace to choose again (their steering runs are kept)"
        )
    if old:
        old_ids = [agent.id for agent in old]
        session.execute(
            update(SteeringRun).where(SteeringRun.chosen_agent_id.in_(old_ids)).values(chosen_agent_id=None)
        )
        session.execute(delete(ChosenAgent).where(ChosenAgent.id.in_(old_ids)))
    session.add_all(
        ChosenAgent(
            experiment_id=experiment.id,
            individual_id=choice.individual_id,
            rank=choice.rank,
            measures=choice.measures,
            diversity=choice.diversity,
        )
        for choice in choices
    )


def choose_agents(
    store: Store,
    experiment: int | str,
    *,
    n: int = 10,
    top: int = 30,
    min_distance: float = 0.5,
    scaling: Scaling = "raw",
    measures: Sequence[str] = PAPER_MEASURES,
    replace: bool = False,
) -> Selection:
    """Choose up to ``n`` diverse agents of ``experiment`` (id or name) and record them (section 8).

    Deterministic: the candidates come in repetition and slot order and ``select_diverse`` breaks ties
    by that order. ``diversity`` is each agent's mean distance to all candidates after ``scaling``. Bad
    input (an unknown experiment or measure, an existing choice without ``replace``, ...) raises
    ``MorphevoError`` and writes nothing.
    """
    names = _check_measures(measures)
    if scaling not in SCALINGS:
        raise MorphevoError(f"scaling {scaling!r} is not one of {list(SCALINGS)}")
    with store.transaction() as session:
        found = find_experiment(session, experiment)
        members, vectors, without = _candidates(session, found, names)
        rows = select_diverse(None, vectors, n=n, top=top, min_distance=min_distance, scaling=scaling)
        spread = diversity(scale(vectors, scaling))
        choices = [
            Choice(
                rank=rank,
                individual_id=members[row].individual.id,
                repetition=members[row].individual.repetition.index,
                fitness=members[row].fitness,
                measures=dict(zip(names, vectors[row].tolist(), strict=True)),
                diversity=float(spread[row]),
            )
            for rank, row in enumerate(rows)
        ]
        _record(session, found, choices, replace)
        return Selection(found.id, found.name, choices, len(members), without)
