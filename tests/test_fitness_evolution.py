"""Evolution with ``fitness = "steerable"``: a tiny run end to end, interrupted and resumed as if never
stopped, and bad fitness settings refused on the command line before anything is stored."""

import os
import uuid
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import pytest
from sqlalchemy import select

from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import evaluate_genome
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.store.db import open_store
from morphevo.store.schema import Experiment, Generation, Individual
from tests.conftest import committed_generations, result_rows

#: Seed 1 draws two small bodies (6 and 2 modules) for the first population: cheap 10-s runs.
SEED = 1
TINY_STEERABLE = preset("steerable-quick").replace(
    name="steer-tiny", population_size=2, offspring_size=1, generations=1, repetitions=1
)


def interrupt_after(markers, calls, genome, physics, duration, dynamics, fitness):
    """The real evaluation with ``fitness``, until the ``calls``-th one, which interrupts the run."""
    (Path(markers) / uuid.uuid4().hex).touch()
    if len(os.listdir(markers)) > calls:
        raise KeyboardInterrupt
    return evaluate_genome(genome, physics, duration, dynamics, fitness)


@pytest.fixture(scope="module")
def steered(tmp_path_factory):
    """The tiny steerable evolution, uninterrupted, on two threads."""
    path = tmp_path_factory.mktemp("steerable") / "runs.sqlite"
    with ThreadPoolExecutor(2) as threads:
        run_experiment(TINY_STEERABLE, str(path), seed=SEED, executor=threads, progress=False)
    return path, result_rows(path)


def test_a_steerable_evolution_stores_scores_bounded_by_the_displacement(steered):
    path, _ = steered
    store = open_store(path, create=False)
    with store.session() as session:
        experiment = session.scalar(select(Experiment))
        assert experiment.settings["fitness"] == "steerable" and experiment.settings["fitness_gain"] == 0.05
        individuals = list(session.scalars(select(Individual).order_by(Individual.id)))
        assert len(individuals) == TINY_STEERABLE.evaluations_until(1) == 3
        assert all(i.failure is None and 0 <= i.fitness <= i.displacement for i in individuals)
        assert any(i.fitness > 0 for i in individuals)
        last = individuals[-1]
        again = evaluate_genome(
            last.genome, "default", 10.0, "paper-code", TINY_STEERABLE.fitness_function(experiment.seed)
        )
        assert (again.fitness, again.displacement, again.final_x) == (
            last.fitness,
            last.displacement,
            last.final_x,
        )
    store.close()


def test_an_interrupted_steerable_evolution_resumes_to_the_same_rows(steered, tmp_path):
    path = tmp_path / "resumed.sqlite"
    markers = tmp_path / "markers"
    markers.mkdir()
    fitness = TINY_STEERABLE.fitness_function(SEED)
    with ThreadPoolExecutor(1) as thread, pytest.raises(KeyboardInterrupt):
        run_experiment(
            TINY_STEERABLE,
            str(path),
            seed=SEED,
            executor=thread,
            progress=False,
            evaluate=partial(interrupt_after, str(markers), 2, fitness=fitness),
        )
    store = open_store(path, create=False)
    with store.session() as session:
        assert session.scalars(select(Generation.index)).all() == [0]
    store.close()
    with ThreadPoolExecutor(1) as thread:
        run_experiment(TINY_STEERABLE, str(path), seed=None, executor=thread, resume=True, progress=False)
    assert result_rows(path) == steered[1]


def test_a_robust_evolution_scores_the_quantile_of_its_replicates_and_resumes_to_the_same_rows(tmp_path):
    robust = preset("tiny").replace(name="robust", fitness_replicates=2, fitness_statistic=0.25)
    plain, whole, resumed = (tmp_path / f"{name}.sqlite" for name in ("plain", "whole", "resumed"))
    markers = tmp_path / "markers"
    markers.mkdir()
    with ThreadPoolExecutor(2) as threads:
        run_experiment(robust, str(whole), seed=SEED, executor=threads, progress=False)
        run_experiment(robust.replace(fitness_replicates=1), str(plain), seed=SEED, executor=threads)
        with pytest.raises(KeyboardInterrupt):
            fitness = robust.fitness_function(SEED)
            evaluate = partial(interrupt_after, str(markers), 8, fitness=fitness)  # in generation 1
            run_experiment(
                robust, str(resumed), seed=SEED, executor=threads, progress=False, evaluate=evaluate
            )
        assert committed_generations(resumed) == 2  # generation 0 of both repetitions
        run_experiment(robust, str(resumed), seed=None, executor=threads, resume=True, progress=False)
    assert result_rows(resumed) == result_rows(whole)
    first = {}
    for path in (plain, whole):
        store = open_store(path, create=False)
        with store.session() as session:
            generation_0 = select(Individual).join(Generation).where(Generation.index == 0)
            first[path] = [(i.genome, i.fitness, i.displacement) for i in session.scalars(generation_0)]
        store.close()
    mean = robust.replace(fitness_statistic="mean").fitness_function(SEED)
    for (genome, one, d0), (same, quantile, d0_again) in zip(first[plain], first[whole], strict=True):
        assert genome == same and d0 == d0_again == one  # replicate 0 is the plain, unperturbed run
        other = 2 * evaluate_genome(genome, "paper", 0.6, "continuous", mean).fitness - one  # replicate 1
        assert quantile == pytest.approx(min(one, other) + 0.25 * abs(one - other), abs=1e-12)
    assert any(q != one for (_, one, _), (_, q, _) in zip(first[plain], first[whole], strict=True))


def test_resuming_with_another_fitness_is_refused(steered):
    path, rows = steered
    with pytest.raises(
        MorphevoError, match=r"cannot resume 'steer-tiny' with other settings \(fitness_replicates 1 -> 2"
    ):
        run_experiment(TINY_STEERABLE.replace(fitness_replicates=2), str(path), resume=True, seed=None)
    assert result_rows(path) == rows


def test_presets_list_the_steerable_ones(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "steerable-quick" in out and "steerable-pop10" in out
    assert [line.split()[-1] for line in out.splitlines() if line.startswith("steerable-")] == [
        "steerable"
    ] * 2


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (
            'fitness = "fastest"',
            "unknown fitness 'fastest' (fitness: displacement, steerable, targeted, arrival)",
        ),
        ('fitness = "steerable"\nfitness_gain = 0', "fitness_gain must be a finite number > 0, not 0"),
        (
            'fitness = "steerable"\nfitness_gain = -0.05',
            "fitness_gain must be a finite number > 0, not -0.05",
        ),
        ('fitness = "steerable"\nfitness_gain = nan', "fitness_gain must be a finite number > 0, not nan"),
        (
            'fitness = "steerable"\nfitness_gain = "0.05"',
            "fitness_gain must be a finite number > 0, not '0.05'",
        ),
        ("fitness_gain = 0.1", 'fitness_gain = 0.1: not a setting of fitness "displacement"'),
        ('fitness = "steerable"\nduration = 2.0', 'fitness "steerable" needs a duration of at least 10 s'),
        ("fitness_replicates = 0", "fitness_replicates must be >= 1, not 0"),
        (
            'fitness_statistic = "max"',
            "fitness_statistic must be \"mean\" or a quantile in [0, 1], not 'max'",
        ),
    ],
)
def test_bad_fitness_settings_exit_2_and_store_nothing(tmp_path, capsys, lines, message):
    config = tmp_path / "bad.toml"
    config.write_text(
        f'name = "bad"\npopulation_size = 2\noffspring_size = 1\ngenerations = 1\nrepetitions = 1\n{lines}\n'
    )
    db = tmp_path / "new.sqlite"
    assert main(["evolve", "--config", str(config), "--db", str(db), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not db.exists()
