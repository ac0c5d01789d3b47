"""Store: round trips on SQLite and PostgreSQL, its queries, and refusals that leave data as it was."""

import itertools
import sqlite3

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sqlalchemy import select

from morphevo.errors import MorphevoError
from morphevo.store.db import (
    experiments,
    final_individuals,
    final_members,
    find_experiment,
    individual_genome,
    open_store,
    population_fitness,
)
from morphevo.store.schema import (
    RESULT_TABLES,
    Base,
    ChosenAgent,
    Experiment,
    Generation,
    Individual,
    PopulationMember,
    Repetition,
    SteeringRun,
)


def fill(store) -> dict[str, int]:
    """One experiment with two repetitions of two generations each, a chosen agent and a steering run."""
    with store.session() as session, session.begin():
        experiment = Experiment(name="e", settings={"population_size": 2}, seed=2**62, code_version="t")
        session.add(experiment)
        for r in range(2):
            repetition = Repetition(experiment=experiment, index=r)
            g0, g1 = Generation(repetition=repetition, index=0), Generation(repetition=repetition, index=1)
            session.add_all([g0, g1])
            session.flush()
            born = [
                Individual(
                    repetition_id=repetition.id,
                    serial=s,
                    generation_id=(g0 if s < 2 else g1).id,
                    genome={"genes": [0.1 * s, 1 / 3], "r": r},
                    fitness=float(s + r) / 7,
                    failure=None if s != 1 else "EvaluationError: diverged",
                    measures={"coverage": 0.25 * s},
                )
                for s in range(3)
            ]
            session.add_all(born)
            session.flush()
            born[2].parent1_id, born[2].parent2_id = born[0].id, born[1].id
            session.add_all(
                PopulationMember(
                    generation_id=g0.id, slot=i, individual_id=born[i].id, fitness=born[i].fitness, scores=1
                )
                for i in (0, 1)
            )
            session.add_all(
                PopulationMember(generation_id=g1.id, slot=i, individual_id=born[j].id, fitness=0.5, scores=2)
                for i, j in enumerate((2, 0))
            )
        session.flush()
        agent = ChosenAgent(
            experiment=experiment, individual_id=born[2].id, rank=0, measures={"coverage": 0.5}
        )
        session.add(agent)
        session.flush()
        t = np.linspace(0, 30, 151)
        session.add(
            SteeringRun(
                chosen_agent_id=agent.id,
                individual_id=born[2].id,
                gain=-0.05,
                input_hinge=0,
                dynamics="continuous",
                physics="paper",
                duration=30.0,
                replicate=0,
                t=t,
                x=np.sin(t),
                y=np.cos(t) / 3,
                z=np.full(151, 0.07),
                heading=t / 100,
                tick_t=np.arange(600) / 20,
                s=np.tanh(np.arange(600) / 7.0),
                fitness=1.25,
            )
        )
        return {"experiment": experiment.id, "last": born[2].id}


def check_contents(store, ids) -> None:
    with store.session() as session:
        assert [e.name for e in experiments(session)] == ["e"]
        experiment = find_experiment(session, "e")
        assert experiment.seed == 2**62 and experiment.settings == {"population_size": 2}
        assert find_experiment(session, ids["experiment"]).id == experiment.id
        final = final_individuals(session, experiment.id)
        assert [(i.repetition.index, i.serial) for i in final] == [(0, 2), (0, 0), (1, 2), (1, 0)]
        assert individual_genome(session, ids["last"]) == {"genes": [0.2, 1 / 3], "r": 1}
        rows = population_fitness(session, experiment.id)  # the members' fitness, not their birth scores
        assert rows == [(0, 0, 1 / 7, 0.5 / 7), (0, 1, 0.5, 0.5), (1, 0, 2 / 7, 1.5 / 7), (1, 1, 0.5, 0.5)]
        members = final_members(session, experiment.id)
        assert [(m.individual.serial, m.fitness, m.scores) for m in members] == [(2, 0.5, 2), (0, 0.5, 2)] * 2
        run = session.scalar(select(SteeringRun))
        t = np.linspace(0, 30, 151)
        np.testing.assert_array_equal(run.t, t)
        np.testing.assert_array_equal(run.x, np.sin(t))
        np.testing.assert_array_equal(run.s, np.tanh(np.arange(600) / 7.0))
        assert run.chosen_agent.individual.serial == 2 and run.chosen_agent.measures == {"coverage": 0.5}
        failed = session.scalar(select(Individual).where(Individual.failure.is_not(None)))
        assert failed.failure.startswith("EvaluationError") and failed.final_x is None


def test_an_sqlite_store_keeps_everything_and_reopens(tmp_path):
    path = tmp_path / "sub" / "runs.sqlite"
    store = open_store(path)
    ids = fill(store)
    store.close()
    check_contents(open_store(path, create=False), ids)
    check_contents(open_store(f"sqlite:///{path}"), ids)
    assert set(RESULT_TABLES) | {"run_log", "writer_lock"} == set(Base.metadata.tables)


def test_a_postgresql_store_keeps_everything(postgres_url):
    store = open_store(postgres_url)
    ids = fill(store)
    store.close()
    check_contents(open_store(postgres_url, create=False), ids)


@pytest.fixture(scope="module")
def filled(tmp_path_factory):
    store = open_store(tmp_path_factory.mktemp("filled") / "f.sqlite")
    yield store, fill(store)
    store.close()


_REPLICATES = itertools.count()


@settings(max_examples=25, deadline=None)
@given(
    values=hnp.arrays(np.float64, st.integers(0, 40), elements=st.floats(allow_nan=True, allow_infinity=True))
)
def test_trajectory_arrays_round_trip_bit_for_bit(filled, values):
    store, ids = filled
    run = SteeringRun(
        individual_id=ids["last"],
        gain=0.0,
        input_hinge=0,
        dynamics="continuous",
        physics="paper",
        duration=1.0,
        replicate=next(_REPLICATES),  # a new key for every example
        fitness=0,
    )
    run.x = values
    with store.session() as session, session.begin():
        session.add(run)
    with store.session() as session:
        stored = session.scalar(select(SteeringRun.x).where(SteeringRun.id == run.id))
    assert stored.dtype == np.float64 and stored.tobytes() == values.tobytes()


def unchanged(path, act) -> str:
    """Run ``act``, which must raise ``MorphevoError``, and check the file's bytes did not change."""
    before = path.read_bytes()
    with pytest.raises(MorphevoError) as info:
        act()
    assert path.read_bytes() == before
    return str(info.value)


def test_a_file_that_is_not_a_database_is_refused_untouched(tmp_path):
    text = tmp_path / "notes.sqlite"
    text.write_text("these are my notes\n")
    assert "is not an SQLite database" in unchanged(text, lambda: open_store(text))


def test_a_foreign_sqlite_database_is_refused_untouched(tmp_path):
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as connection:
        connection.execute("create table mine (a integer)")
        connection.execute("insert into mine values (1)")
    connection.close()
    assert "not a morphevo store: mine" in unchanged(other, lambda: open_store(other))


def test_folders_missing_files_and_bad_urls_are_refused(tmp_path):
    with pytest.raises(MorphevoError, match="is a folder"):
        open_store(tmp_path)
    with pytest.raises(MorphevoError, match="no database at"):
        open_store(tmp_path / "missing.sqlite", create=False)
    assert not (tmp_path / "missing.sqlite").exists()
    with pytest.raises(MorphevoError, match="cannot use database nosuch://x"):
        open_store("nosuch://x")
    with pytest.raises(MorphevoError, match="is not a database URL"):
        open_store("postgresql://host:notaport/db")
    with pytest.raises(
        MorphevoError, match=r"cannot open database postgresql\+psycopg://u:\*\*\*@127.0.0.1:1/x"
    ):
        open_store("postgresql+psycopg://u:secret@127.0.0.1:1/x")
