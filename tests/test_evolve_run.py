"""Whole runs of the ``tiny`` preset: what is stored, and that workers, Dask, PostgreSQL, interruptions
and dying workers leave the results exactly as one plain run (every row of every result table, ids too)."""

import hashlib
import json
import os
import uuid
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import func, select

from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import EvaluationResult, evaluate_genome
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.store.db import open_store
from morphevo.store.schema import (
    Experiment,
    Generation,
    Individual,
    PopulationMember,
    Repetition,
    RunLog,
)
from tests.conftest import result_rows

TINY = preset("tiny")
SEED = 5


def digest(genome) -> int:
    """A number fixed by the genome, the same in every process."""
    return int(hashlib.sha256(json.dumps(genome, sort_keys=True).encode()).hexdigest(), 16)


def die_once(markers, genome, physics, duration, dynamics="continuous"):
    """The real evaluation, but one genome in six kills its worker the first time."""
    marker = Path(markers) / f"{digest(genome):x}"
    if digest(genome) % 6 == 0 and not marker.exists():
        marker.touch()
        os._exit(3)
    return evaluate_genome(genome, physics, duration, dynamics)


def interrupt_after(markers, calls, genome, physics, duration, dynamics="continuous"):
    """The real evaluation, until the ``calls``-th one, which interrupts the run (Ctrl-C)."""
    (Path(markers) / uuid.uuid4().hex).touch()
    if len(os.listdir(markers)) > calls:
        raise KeyboardInterrupt
    return evaluate_genome(genome, physics, duration, dynamics)


def crash_some(genome, physics, duration, dynamics="continuous"):
    """A cheap evaluation that fails for a third of the genomes."""
    if digest(genome) % 3 == 0:
        raise RuntimeError("simulator crashed")
    return EvaluationResult(fitness=float(np.mean(genome["body"]["genes"])))


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """The reference: ``tiny`` with seed 5 on 2 local workers, in SQLite."""
    path = tmp_path_factory.mktemp("baseline") / "runs.sqlite"
    experiment_id = run_experiment(TINY, str(path), seed=SEED, workers=2, progress=False)
    return path, experiment_id, result_rows(path)


def test_a_run_stores_every_generation_its_populations_and_their_lineage(baseline):
    path, experiment_id, _ = baseline
    store = open_store(path, create=False)
    with store.session() as session:
        experiment = session.get(Experiment, experiment_id)
        assert experiment.settings == TINY.to_dict() and experiment.seed == SEED
        assert experiment.code_version.startswith("0.")
        assert [r.index for r in experiment.repetitions] == [0, 1]
        generations = TINY.generations + 1
        assert session.scalar(select(func.count()).select_from(Generation)) == 2 * generations
        assert session.scalar(select(func.count()).select_from(RunLog)) == 2 * generations
        assert session.scalar(select(func.count()).select_from(Individual)) == 2 * TINY.evaluations_until(2)
        for repetition in experiment.repetitions:
            previous: set[int] = set()
            for generation in repetition.generations:
                members = {m.individual_id for m in generation.members}
                born = set(
                    session.scalars(select(Individual.id).where(Individual.generation_id == generation.id))
                )
                assert len(members) == len(generation.members) == TINY.population_size
                assert members <= previous | born
                for child in session.scalars(select(Individual).where(Individual.id.in_(born))):
                    parents = {child.parent1_id, child.parent2_id} - {None}
                    assert len(parents) == (2 if generation.index else 0) and parents <= previous
                previous = members
        first = session.scalar(select(Individual).order_by(Individual.id.desc()))
        again = evaluate_genome(first.genome, TINY.physics, TINY.duration)
        assert (first.fitness, first.final_x, first.measures) == (
            again.fitness,
            again.final_x,
            again.measures,
        )
        best = session.scalar(
            select(func.max(Individual.fitness))
            .join(PopulationMember, PopulationMember.individual_id == Individual.id)
            .join(Generation, Generation.id == PopulationMember.generation_id)
            .join(Repetition)
            .where(Generation.index == TINY.generations)
        )
        assert best == session.scalar(select(func.max(Individual.fitness)))
    store.close()


def test_the_number_of_workers_does_not_change_the_results(baseline, tmp_path):
    path = tmp_path / "one.sqlite"
    run_experiment(TINY, str(path), seed=SEED, workers=1, progress=False)
    assert result_rows(path) == baseline[2]


def test_a_postgresql_run_interrupted_and_resumed_equals_the_plain_sqlite_run(
    baseline,
    postgres_url,
    tmp_path,
):
    with pytest.raises(KeyboardInterrupt):
        run_experiment(
            TINY,
            postgres_url,
            seed=SEED,
            workers=2,
            progress=False,
            evaluate=partial(interrupt_after, str(tmp_path), 8),
        )
    store = open_store(postgres_url, create=False)
    with store.session() as session:
        committed = session.scalar(select(func.count()).select_from(Generation))
    store.close()
    assert 0 < committed < 2 * (TINY.generations + 1)
    run_experiment(TINY, postgres_url, seed=None, workers=2, resume=True, progress=False)
    assert result_rows(postgres_url) == baseline[2]


def test_dying_workers_do_not_change_the_results(baseline, tmp_path):
    path = tmp_path / "dying.sqlite"
    markers = tmp_path / "markers"
    markers.mkdir()
    run_experiment(
        TINY, str(path), seed=SEED, workers=2, progress=False, evaluate=partial(die_once, str(markers))
    )
    assert any(markers.iterdir())
    assert result_rows(path) == baseline[2]


def test_crashing_evaluations_get_fitness_zero_with_the_reason_and_the_run_goes_on(tmp_path):
    path = tmp_path / "crash.sqlite"
    with ThreadPoolExecutor(2) as threads:
        run_experiment(TINY.replace(generations=4), str(path), seed=1, executor=threads, evaluate=crash_some)
    store = open_store(path, create=False)
    with store.session() as session:
        failed = list(session.scalars(select(Individual).where(Individual.failure.is_not(None))))
        assert failed and all(
            i.failure == "RuntimeError: simulator crashed" and i.fitness == 0 for i in failed
        )
        assert all(digest(i.genome) % 3 == 0 for i in failed)
        assert session.scalar(select(func.max(Generation.index))) == 4
    store.close()


def test_an_existing_experiment_is_never_overwritten_and_resumes_only_as_it_was(baseline):
    path, experiment_id, rows = baseline
    before = path.read_bytes()
    with pytest.raises(MorphevoError, match=r"experiment 'tiny' \(id 1\) already exists in /.*--resume"):
        run_experiment(TINY, str(path), seed=SEED, progress=False)
    with pytest.raises(
        MorphevoError, match=r"cannot resume 'tiny' with other settings \(population_size 3 -> 4\)"
    ):
        run_experiment(TINY.replace(population_size=4), str(path), seed=SEED, resume=True, progress=False)
    with pytest.raises(MorphevoError, match=r"cannot resume 'tiny' with fewer generations \(2 -> 1\)"):
        run_experiment(TINY.replace(generations=1), str(path), seed=SEED, resume=True, progress=False)
    with pytest.raises(MorphevoError, match="cannot resume 'tiny' with seed 6: it has 5"):
        run_experiment(TINY, str(path), seed=6, resume=True, progress=False)
    assert path.read_bytes() == before
    assert run_experiment(TINY, str(path), seed=None, workers=1, resume=True, progress=False) == experiment_id
    assert result_rows(path) == rows


def test_a_run_extended_by_more_generations_ends_as_the_longer_run(baseline, tmp_path):
    """Generation g's draws do not depend on how many follow it: one generation, then --resume with two,
    gives every row of the two-generation run, the stored settings too."""
    path = tmp_path / "extended.sqlite"
    run_experiment(TINY.replace(generations=1), str(path), seed=SEED, workers=2, progress=False)
    assert main(["evolve", "--preset", "tiny", "--db", str(path), "--resume", "--quiet"]) == 0
    assert result_rows(path) == baseline[2]


def test_a_run_is_not_extended_under_what_is_built_on_its_final_generation(baseline, tmp_path, capsys):
    path = tmp_path / "built-on.sqlite"
    path.write_bytes(baseline[0].read_bytes())
    longer = ["evolve", "--preset", "tiny", "--generations", "3", "--db", str(path), "--resume", "--quiet"]
    start = ["--initial-population", "tiny", "--name", "next", "--generations", "1"]
    assert main(["evolve", "--preset", "tiny", *start, "--db", str(path), "--seed", "1", "--quiet"]) == 0
    rows = result_rows(path)
    assert main(longer) == 2
    assert "experiment 'next' starts from its final generation (2)" in capsys.readouterr().err
    assert result_rows(path) == rows
    path.write_bytes(baseline[0].read_bytes())
    assert main(["select", "--db", str(path), "--experiment", "tiny", "--n", "2", "--min-distance", "0"]) == 0
    rows = result_rows(path)
    assert main(longer) == 2
    assert "agents are chosen from its final generation (2)" in capsys.readouterr().err
    assert result_rows(path) == rows


def test_experiments_coexist_in_one_database(baseline, tmp_path):
    path = tmp_path / "two.sqlite"
    other = TINY.replace(name="other", population_size=4, generations=1)
    with ThreadPoolExecutor(2) as threads:
        run_experiment(TINY.replace(generations=1), str(path), seed=1, executor=threads, evaluate=crash_some)
        second = run_experiment(other, str(path), seed=None, executor=threads, evaluate=crash_some)
    store = open_store(path, create=False)
    with store.session() as session:
        assert session.scalars(select(Experiment.name).order_by(Experiment.id)).all() == ["tiny", "other"]
        assert 0 <= session.get(Experiment, second).seed < 2**63
    store.close()
