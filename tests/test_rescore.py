"""Re-scored survivors (``fitness_evaluations``): each score a fresh draw, fitness their running mean,
stored with the population, and the same rows whatever the workers or an interruption."""

import dataclasses
import os
import re
import subprocess
import sys
import uuid
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import func, select

from morphevo.evolve.algorithm import Member, Population, SteadyState
from morphevo.evolve.evaluation import evaluate_genome, phenotype_key
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.run import GENOME_OPERATORS, run_experiment
from morphevo.evolve.settings import preset
from morphevo.genome.genome import random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.report.html import number
from morphevo.report.page import write_report
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.store.db import final_members, open_store, population_fitness
from morphevo.store.schema import Generation, Individual, PopulationMember, Rescore, RunLog
from tests.conftest import result_rows

RESCORED = preset("tiny").replace(name="rescored", generations=4, fitness_evaluations=3)
SEED = 11


def interrupt_after(markers, calls, genome, physics, duration, dynamics, rescore=0):
    """The run's own evaluation (re-scores too), until the ``calls``-th one, which interrupts the run."""
    (Path(markers) / uuid.uuid4().hex).touch()
    if len(os.listdir(markers)) > calls:
        raise KeyboardInterrupt
    fitness = RESCORED.fitness_function(SEED)
    return evaluate_genome(genome, physics, duration, dynamics, fitness, rescore=rescore)


@pytest.fixture(scope="module")
def rescored(tmp_path_factory):
    """``tiny`` over 4 generations with 3 scores per survivor, on 2 local workers."""
    path = tmp_path_factory.mktemp("rescored") / "runs.sqlite"
    run_experiment(RESCORED, str(path), seed=SEED, workers=2, progress=False)
    return path, result_rows(path)


@given(k=st.integers(1, 6), n=st.integers(0, 20))
def test_the_re_scores_of_a_genome_run_disjoint_perturbed_replicates(k, n):
    fitness = Fitness(replicates=k, rescore=n)
    assert fitness.replicate_indices == range(n * k, (n + 1) * k)
    if n:
        assert 0 not in fitness.replicate_indices  # only the birth score runs the unperturbed replicate 0


def test_a_re_score_is_the_genome_on_its_next_replicates_and_targets():
    genome = genome_to_dict(random_genome(np.random.default_rng(3)))
    targeted = preset("targeted-quick").replace(body="spider", duration=5.0).fitness_function(SEED)
    again = dataclasses.replace(targeted, rescore=1)
    assert list(again.bearings(genome, 2)) == list(targeted.bearings(genome, 2))  # one stream of replicates
    spider = evaluate_genome(genome, "default", 5.0, fitness=targeted, body="spider", rescore=1)
    direct = evaluate_genome(genome, "default", 5.0, fitness=again, body="spider")
    birth = evaluate_genome(genome, "default", 5.0, fitness=targeted, body="spider")
    assert spider == direct and spider.fitness != birth.fitness
    keys = {
        phenotype_key(genome, "default", 5.0, "continuous", targeted, "spider", rescore=n) for n in range(3)
    }
    assert len(keys) == 3


@settings(max_examples=50, deadline=None)
@given(scores=st.lists(st.floats(-10, 10, allow_nan=False), min_size=1, max_size=8), most=st.integers(1, 9))
def test_a_members_fitness_is_the_running_mean_of_its_scores_until_it_has_enough(scores, most):
    algorithm = SteadyState(RESCORED.replace(fitness_evaluations=most), GENOME_OPERATORS)
    population = Population(1, (Member(0, {}, scores[0]), Member(1, {}, 5.0, most)), 2)
    given_scores = [scores[0]]
    for score in scores[1:]:
        again = algorithm.to_rescore(population)
        assert 1 not in again  # a member with its M scores is not scored again
        if not again:
            break
        population = algorithm.rescored(population, again, [score])
        given_scores.append(score)
    member = population.members[0]
    assert member.scores == len(given_scores) <= most
    assert member.fitness == pytest.approx(np.mean(given_scores), abs=1e-9)
    assert population.members[1] == Member(1, {}, 5.0, most)


def test_survivors_are_scored_again_and_selected_by_the_mean_of_their_scores(rescored):
    path, _ = rescored
    store = open_store(path, create=False)
    with store.session() as session:
        again = session.scalars(select(Rescore).order_by(Rescore.id)).all()
        assert again, "no survivor was scored again"
        births = {i.id: i.fitness for i in session.scalars(select(Individual))}
        by_individual: dict[int, list[Rescore]] = {}
        for row in again:
            by_individual.setdefault(row.individual_id, []).append(row)
        for individual, rows in by_individual.items():
            assert [r.number for r in rows] == list(range(1, len(rows) + 1)) and len(rows) <= 2
            assert any(r.fitness != births[individual] for r in rows) or births[individual] == 0
        for member in session.scalars(select(PopulationMember)):
            generation = session.get(Generation, member.generation_id).index
            scores = [births[member.individual_id]] + [
                r.fitness
                for r in by_individual.get(member.individual_id, [])
                if session.get(Generation, r.generation_id).index <= generation
            ]
            assert member.scores == len(scores) <= 3
            assert member.fitness == pytest.approx(np.mean(scores), rel=1e-12, abs=1e-15)
        logged = session.scalar(select(func.sum(RunLog.evaluations)))
        individuals = session.scalar(select(func.count()).select_from(Individual))
        assert logged == individuals + len(again)
        assert len(again) <= 2 * RESCORED.rescores_at_most(RESCORED.generations)
        final = final_members(session, 1)
        assert max(m.fitness for m in final) == max(
            hi for r, g, hi, _ in population_fitness(session, 1) if g == 4
        )
    store.close()


def test_re_scored_runs_are_the_same_on_threads_and_after_an_interruption(rescored, tmp_path):
    _, rows = rescored
    threads = tmp_path / "threads.sqlite"
    with ThreadPoolExecutor(2) as executor:
        run_experiment(RESCORED, str(threads), seed=SEED, executor=executor, progress=False)
    assert result_rows(threads) == rows
    resumed = tmp_path / "resumed.sqlite"
    markers = tmp_path / "markers"
    markers.mkdir()
    with pytest.raises(KeyboardInterrupt):
        run_experiment(
            RESCORED,
            str(resumed),
            seed=SEED,
            workers=1,
            progress=False,
            evaluate=partial(interrupt_after, str(markers), 20),  # in generation 2
        )
    store = open_store(resumed, create=False)
    with store.session() as session:
        committed = session.scalar(select(func.count()).select_from(Generation))
        assert session.scalar(select(func.count()).select_from(Rescore)) > 0  # cut after a re-score
    store.close()
    assert 0 < committed < 2 * (RESCORED.generations + 1)
    run_experiment(RESCORED, str(resumed), seed=None, workers=2, resume=True, progress=False)
    assert result_rows(resumed) == rows


def test_one_score_per_individual_stores_no_re_scores_and_the_birth_fitness(tmp_path):
    path = tmp_path / "once.sqlite"
    run_experiment(RESCORED.replace(fitness_evaluations=1), str(path), seed=SEED, workers=1, progress=False)
    store = open_store(path, create=False)
    with store.session() as session:
        assert session.scalar(select(func.count()).select_from(Rescore)) == 0
        for member in session.scalars(select(PopulationMember)):
            assert (member.fitness, member.scores) == (member.individual.fitness, 1)
    store.close()


@pytest.mark.parametrize("value", ["0", "101", "2.5", "x"])
def test_a_bad_number_of_scores_is_refused_and_nothing_is_stored(value, tmp_path):
    db = tmp_path / "runs.sqlite"
    main = "import sys; from morphevo.cli import main; sys.exit(main(sys.argv[1:]))"
    command = [sys.executable, "-c", main, "evolve", "--preset", "tiny", "--db", str(db)]
    done = subprocess.run([*command, "--fitness-evaluations", value], capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "fitness" in done.stderr and "evaluations" in done.stderr, done.stderr
    assert not db.exists()


def test_the_report_shows_a_chosen_agents_fitness_as_selection_used_it(rescored, tmp_path):
    path, _ = rescored
    db = tmp_path / "copy.sqlite"
    db.write_bytes(path.read_bytes())
    store = open_store(db, create=False)
    try:
        choose_agents(store, RESCORED.name, n=6, top=6, min_distance=0.0)  # all six
        with store.session() as session:
            members = {m.individual_id: m for m in final_members(session, 1)}
            chosen = [(c.rank, c.individual_id) for c in chosen_agents(session, 1)]
        moved = [i for _, i in chosen if number(members[i].fitness) != number(members[i].individual.fitness)]
        assert moved, "no chosen agent's mean differs from its birth fitness as the report rounds it"
        page = write_report(store, tmp_path / "report").read_text(encoding="utf-8")
    finally:
        store.close()
    table = page.split("<caption>The chosen agents of rescored")[1].split("</table>")[0]
    rows = [re.findall(r"<td[^>]*>(.*?)</td>", row) for row in table.split("<tr>")[2:]]
    assert [(int(cells[0]), int(cells[1])) for cells in rows] == chosen
    assert [cells[3] for cells in rows] == [number(members[i].fitness) for _, i in chosen]
