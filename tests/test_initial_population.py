"""An experiment started from another's final populations (docs/evolution.md, "Starting from another
experiment"): what its first generation holds, that a seed gives it again, the sensory channel added as
a random genome's, and every refusal before anything is stored."""

import json
import shutil
import sqlite3

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.genome.cppn import CHANNEL, OUTPUT, add_channel, mutate_brain, query_channel, query_weights
from morphevo.genome.genome import Genome, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict

SOURCE = EvolutionSettings(
    name="first",
    population_size=4,
    offspring_size=2,
    generations=1,
    repetitions=2,
    physics="RK4@5ms",
    duration=4.0,
)
#: The second stage: the targeted fitness with the evolved channel, from the first's populations.
STAGED = preset("targeted-quick").replace(
    name="second",
    population_size=3,
    offspring_size=2,
    generations=1,
    repetitions=2,
    duration=6.0,
    initial_population="first",
)


@pytest.fixture(scope="module")
def source_store(tmp_path_factory):
    """A store holding the finished first stage."""
    path = tmp_path_factory.mktemp("initial") / "source.sqlite"
    run_experiment(SOURCE, f"sqlite:///{path}", seed=3, workers=1, progress=False)
    return path


def _rows(path, query, *args):
    with sqlite3.connect(path) as connection:
        return connection.execute(query, args).fetchall()


def _individuals(path, experiment):
    """(repetition, serial, generation, fitness, genome, parent1) of an experiment's individuals."""
    rows = _rows(
        path,
        "SELECT r.'index', i.serial, g.'index', i.fitness, i.genome, i.parent1_id FROM individual i "
        "JOIN repetition r ON r.id = i.repetition_id JOIN experiment e ON e.id = r.experiment_id "
        "JOIN generation g ON g.id = i.generation_id WHERE e.name = ? ORDER BY i.id",
        experiment,
    )
    return [(r, s, g, f, json.loads(genome), p) for r, s, g, f, genome, p in rows]


def _final_fittest(path, experiment, repetition, count):
    """The genomes of the ``count`` fittest members of the repetition's last population, ties by slot."""
    rows = _rows(
        path,
        "SELECT i.fitness, m.slot, i.genome FROM population_member m JOIN individual i ON i.id = "
        "m.individual_id JOIN generation g ON g.id = m.generation_id JOIN repetition r ON r.id = "
        "g.repetition_id JOIN experiment e ON e.id = r.experiment_id WHERE e.name = ? AND r.'index' = ? "
        "AND g.'index' = (SELECT max(g2.'index') FROM generation g2 WHERE g2.repetition_id = r.id)",
        experiment,
        repetition,
    )
    return [json.loads(genome) for *_, genome in sorted(rows, key=lambda row: (-row[0], row[1]))[:count]]


def test_the_first_generation_is_the_sources_fittest_with_the_channel_added(source_store, tmp_path):
    path = tmp_path / "staged.sqlite"
    shutil.copy(source_store, path)
    run_experiment(STAGED, f"sqlite:///{path}", seed=4, workers=1, progress=False)
    staged = _individuals(path, "second")
    assert len(staged) == 2 * (3 + 2)
    for r in range(2):
        first = [row for row in staged if row[0] == r and row[2] == 0]
        fittest = _final_fittest(path, "first", r, 3)
        assert [row[1] for row in first] == [0, 1, 2] and all(row[5] is None for row in first)
        for (*_, genome, _), source in zip(first, fittest, strict=True):
            before, after = genome_from_dict(source), genome_from_dict(genome)
            assert after.body == before.body and genome["version"] == 2 and after.brain.with_channel
            # The coupling output is the source genome's; the channel is new.
            assert after.brain.links[: len(before.brain.links)] == before.brain.links
            assert {link.target for link in after.brain.links[len(before.brain.links) :]} == {CHANNEL}
        # Later children descend from the first generation, as in any experiment.
        later = [row for row in staged if row[0] == r and row[2] == 1]
        assert len(later) == 2 and all(row[5] is not None for row in later)
    # The same seed gives the same rows in another store.
    again = tmp_path / "again.sqlite"
    shutil.copy(source_store, again)
    run_experiment(STAGED, f"sqlite:///{again}", seed=4, workers=1, progress=False)
    assert _individuals(again, "second") == staged


def test_a_source_with_the_channel_keeps_it_and_the_paper_channel_adds_none(source_store, tmp_path):
    path = tmp_path / "paper.sqlite"
    shutil.copy(source_store, path)
    paper = SOURCE.replace(name="again", population_size=4, initial_population="first")
    run_experiment(paper, f"sqlite:///{path}", seed=5, workers=1, progress=False)
    for r in range(2):
        first = [row[4] for row in _individuals(path, "again") if row[0] == r and row[2] == 0]
        assert first == _final_fittest(path, "first", r, 4)


def _refused(path, capsys, *flags):
    before = _rows(path, "SELECT count(*) FROM individual")
    code = main(["evolve", "--preset", "targeted-quick", "--db", str(path), "--quiet", *flags])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and "Traceback" not in err
    assert _rows(path, "SELECT count(*) FROM individual") == before
    assert _rows(path, "SELECT count(*) FROM experiment WHERE name != 'first'") == [(0,)]
    return err


def test_every_bad_source_is_refused_before_anything_is_stored(source_store, tmp_path, capsys):
    path = tmp_path / "refused.sqlite"
    shutil.copy(source_store, path)
    err = _refused(path, capsys, "--initial-population", "missing")
    assert "no experiment 'missing' in the store" in err
    err = _refused(path, capsys, "--initial-population", "first", "--repetitions", "3")
    assert "'first' has 2 repetition(s), 3 are needed" in err
    # targeted-quick keeps 10 in a population; the first stage's have 4.
    err = _refused(path, capsys, "--initial-population", "first", "--repetitions", "2")
    assert "repetition 0 of 'first' has 4 member(s), population_size is 10" in err
    err = _refused(path, capsys, "--initial-population", "targeted-quick")
    assert "cannot start from itself" in err
    err = _refused(path, capsys, "--initial-population", "no spaces")
    assert "is not an experiment name" in err
    with sqlite3.connect(path) as connection:  # the first stage as if it had been interrupted
        connection.execute(
            "UPDATE experiment SET settings = json_set(settings, '$.generations', 2) WHERE name = 'first'"
        )
    err = _refused(path, capsys, "--initial-population", "first", "--repetitions", "2")
    assert "'first' is not finished (repetition 0 at generation 1 of 2); resume it first" in err


def test_an_id_is_not_taken_for_a_name(source_store, tmp_path):
    path = tmp_path / "id.sqlite"
    shutil.copy(source_store, path)
    (source_id,) = _rows(path, "SELECT id FROM experiment WHERE name = 'first'")[0]
    with pytest.raises(MorphevoError, match="by its name"):
        run_experiment(
            SOURCE.replace(name="byid", initial_population=str(source_id)),
            f"sqlite:///{path}",
            seed=1,
            workers=1,
            progress=False,
        )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), mutations=st.integers(0, 30))
def test_adding_the_channel_keeps_the_couplings_and_gives_a_channel(seed, mutations):
    rng = np.random.default_rng(seed)
    brain = random_genome(rng).brain
    for _ in range(mutations):
        brain = mutate_brain(brain, rng)
    added = add_channel(brain, np.random.default_rng(seed + 1))
    cells = rng.uniform(-5, 5, (7, 2))
    others = rng.uniform(-5, 5, (7, 2))
    assert added.with_channel and not brain.with_channel
    np.testing.assert_array_equal(query_weights(added, cells, others), query_weights(brain, cells, others))
    channel = query_channel(added, cells)
    assert channel.shape == (7,) and np.all(np.abs(channel) <= 1)
    new = added.links[len(brain.links) :]
    assert len(new) == 5 and all(link.target == CHANNEL and -1 <= link.weight <= 1 for link in new)
    assert all(link.target != CHANNEL for link in brain.links) and OUTPUT not in {link.target for link in new}
    assert add_channel(added, np.random.default_rng(0)) is added
    # It survives the genome file's round trip.
    data = genome_to_dict(Genome(random_genome(np.random.default_rng(seed)).body, added))
    assert genome_from_dict(data).brain == added
