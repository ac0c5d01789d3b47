"""Choosing agents from a stored experiment (docs/paper-notes.md section 8): recorded, deterministic,
refusals.

The stores are real SQLite files holding a real ``tiny`` run, evolved once per session (``tiny_store``)
and copied for every test that writes.
"""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import func, select

from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.steering.select import scale
from morphevo.store.db import final_individuals, open_store
from morphevo.store.schema import ChosenAgent, Experiment
from tests.conftest import EXPERIMENT, copy_store, digest, tiny_store


@pytest.fixture(scope="module")
def evolved(tmp_path_factory):
    return tiny_store(tmp_path_factory)


@pytest.fixture
def db(evolved, tmp_path):
    return copy_store(evolved, tmp_path)


def _final_vectors(path: Path, names=PAPER_MEASURES) -> dict[int, np.ndarray]:
    store = open_store(path, create=False)
    try:
        with store.session() as session:
            final = final_individuals(session, 1)
            return {i.id: np.array([i.measures[n] for n in names]) for i in final}
    finally:
        store.close()


def test_choice_is_recorded_deterministic_and_spread(evolved, db, tmp_path):
    store = open_store(db, create=False)
    selection = choose_agents(store, EXPERIMENT)
    with store.session() as session:
        rows = chosen_agents(session, selection.experiment_id)
    store.close()
    ids = [c.individual_id for c in selection.chosen]
    assert [r.individual_id for r in rows] == ids and [r.rank for r in rows] == list(range(len(ids)))
    assert all(
        r.measures == c.measures and r.diversity == c.diversity
        for r, c in zip(rows, selection.chosen, strict=True)
    )
    assert all(list(c.measures) == list(PAPER_MEASURES) for c in selection.chosen)
    vectors = _final_vectors(db)
    assert selection.candidates == len(vectors) and set(ids) <= set(vectors)
    assert 2 <= len(ids) <= 10
    assert all(np.linalg.norm(vectors[a] - vectors[b]) >= 0.5 for a, b in combinations(ids, 2))
    # Diversity as recorded: the mean distance to every other final individual.
    every = np.array(list(vectors.values()))
    for choice in selection.chosen:
        distances = np.linalg.norm(every - vectors[choice.individual_id], axis=1)
        assert choice.diversity == pytest.approx(distances.sum() / (len(every) - 1))
    assert [c.diversity for c in selection.chosen] == sorted(
        (c.diversity for c in selection.chosen), reverse=True
    )
    # Another copy of the same store chooses the same agents.
    other = open_store(copy_store(evolved, tmp_path / "again"), create=False)
    try:
        again = choose_agents(other, "1")
    finally:
        other.close()
    assert again.chosen == selection.chosen


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(1, 8),
    min_distance=st.floats(0.0, 3.0),
    scaling=st.sampled_from(["raw", "standardised"]),
    names=st.lists(
        st.sampled_from((*PAPER_MEASURES, "num_hinges", "surface_exposed")),
        min_size=1,
        max_size=4,
        unique=True,
    ),
)
def test_no_two_chosen_are_closer_than_the_threshold(
    evolved, tmp_path_factory, n, min_distance, scaling, names
):
    path = copy_store(evolved, tmp_path_factory.mktemp("property"))
    store = open_store(path, create=False)
    try:
        selection = choose_agents(
            store, EXPERIMENT, n=n, min_distance=min_distance, scaling=scaling, measures=names
        )
    finally:
        store.close()
    vectors = _final_vectors(path, names)
    scaled = dict(zip(vectors, scale(np.array(list(vectors.values())), scaling), strict=True))
    ids = [c.individual_id for c in selection.chosen]
    assert 1 <= len(ids) <= n and len(set(ids)) == len(ids)
    assert all(np.linalg.norm(scaled[a] - scaled[b]) >= min_distance for a, b in combinations(ids, 2))
    assert all(list(c.measures) == names for c in selection.chosen)
    # The most diverse candidate always comes first.
    spread = {i: np.linalg.norm(np.array(list(scaled.values())) - v, axis=1).sum() for i, v in scaled.items()}
    assert spread[ids[0]] == pytest.approx(max(spread.values()))


def test_cli_prints_the_choice_and_refuses_a_second_without_replace(db, capsys):
    assert main(["select", "--db", str(db), "--experiment", EXPERIMENT, "--n", "3"]) == 0
    out = capsys.readouterr().out
    store = open_store(db, create=False)
    with store.session() as session:
        first = [a.individual_id for a in chosen_agents(session, 1)]
    assert len(first) <= 3 and all(f"\t{i}\t" in out for i in first)
    before = digest(db)
    assert main(["select", "--db", str(db), "--experiment", EXPERIMENT]) == 2
    err = capsys.readouterr().err
    assert "already has" in err and "--replace" in err and "Traceback" not in err
    assert digest(db) == before
    assert main(["select", "--db", str(db), "--experiment", EXPERIMENT, "--n", "1", "--replace"]) == 0
    with store.session() as session:
        assert [a.individual_id for a in chosen_agents(session, 1)] == first[:1]
        assert session.scalar(select(func.count()).select_from(ChosenAgent)) == 1
    store.close()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--experiment", "nope"], "no experiment 'nope' in the store (experiments: 1 (study))"),
        (["--experiment", "7"], "no experiment '7'"),
        (["--experiment", EXPERIMENT, "--measures", "coverage,wingspan"], "unknown measure(s) ['wingspan']"),
        (["--experiment", EXPERIMENT, "--measures", "coverage,coverage"], "given more than once"),
        (
            ["--experiment", EXPERIMENT, "--min-distance", "nan"],
            "argument --min-distance: 'nan' is not finite",
        ),
        (["--experiment", EXPERIMENT, "--min-distance", "-1"], "min_distance must be a finite number"),
    ],
)
def test_bad_input_is_refused_and_the_store_untouched(db, capsys, args, message):
    before = digest(db)
    assert main(["select", "--db", str(db), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert digest(db) == before


def test_no_store_and_empty_experiment(tmp_path, capsys):
    assert main(["select", "--db", str(tmp_path / "none.db"), "--experiment", "1"]) == 2
    assert "no database at" in capsys.readouterr().err
    store = open_store(tmp_path / "empty.db")
    try:
        with store.session() as session, session.begin():
            session.add(Experiment(name="unrun", settings={}, seed=0, code_version="test"))
        with pytest.raises(MorphevoError, match="has no committed generation: run `morphevo evolve` first"):
            choose_agents(store, "unrun")
    finally:
        store.close()
