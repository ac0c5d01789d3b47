"""Bodies as module trees (``morphevo.genome.tree``, docs/evolution.md "Bodies as trees"): every mutation
leaves a valid body one step away, tree genomes round-trip through genome files (version 3), and an
evolution with ``initial_bodies`` starts from those bodies and evolves them, on a real SQLite store."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.body import MAX_MODULES
from morphevo.body.io import body_to_dict, save_body, standard_body, standard_body_names
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import load_settings, preset
from morphevo.genome.genome import crossover, develop, mutate, random_genome, tree_genome
from morphevo.genome.serialize import TREE_VERSION, genome_from_dict, genome_to_dict, load_genome
from morphevo.genome.tree import TreeGenotype, mutate_tree
from morphevo.store.db import open_store
from morphevo.store.schema import Individual
from tests.conftest import result_rows

TINY = preset("tiny")


def rotations(body) -> list[int]:
    return sorted(hinge.module.rotation for hinge in body.hinges)


@settings(deadline=None, max_examples=40)
@given(st.sampled_from(standard_body_names()), st.integers(0, 2**32 - 1), st.integers(1, 60))
def test_every_mutation_leaves_a_valid_body_one_step_away(name, seed, steps):
    rng = np.random.default_rng(seed)
    genotype = TreeGenotype.of(standard_body(name))
    for _ in range(steps):
        before = genotype.develop()
        genotype = mutate_tree(genotype, rng)
        after = genotype.develop()  # validated: no overlap, within the module limit
        assert after.hinges and after.num_modules <= MAX_MODULES
        grown = after.num_modules - before.num_modules
        turned = grown == 0 and after != before
        assert grown in (-1, 0, 1) and (not turned or len(after.hinges) == len(before.hinges))
    again = TreeGenotype.of(standard_body(name))
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        again = mutate_tree(again, rng)
    assert again == genotype  # the seed decides


def test_the_three_operators_all_act():
    rng = np.random.default_rng(3)
    genotype = TreeGenotype.of(standard_body("spider"))
    sizes, turns = set(), 0
    for _ in range(60):
        before = genotype.develop()
        genotype = mutate_tree(genotype, rng)
        after = genotype.develop()
        sizes.add(after.num_modules - before.num_modules)
        turns += after.num_modules == before.num_modules and rotations(after) != rotations(before)
    assert {-1, 1} <= sizes and turns > 0


@settings(deadline=None, max_examples=30)
@given(st.sampled_from(standard_body_names()), st.integers(0, 2**32 - 1), st.booleans())
def test_a_tree_genome_round_trips_through_its_file_form(name, seed, with_channel):
    rng = np.random.default_rng(seed)
    genome = tree_genome(standard_body(name), rng, with_channel=with_channel)
    for _ in range(5):
        genome = mutate(genome, rng, probability=1.0)
    data = genome_to_dict(genome)
    assert data["version"] == TREE_VERSION and set(data["body"]) == {"tree"}
    assert ("channel" in data["brain"]) is with_channel
    assert genome_from_dict(json.loads(json.dumps(data))) == genome
    body, brain = develop(genome)
    assert body == genome.body.develop() and brain.weights.shape == (len(body.hinges),) * 2


def test_a_tree_child_has_parent_ones_body_and_a_grn_genome_is_unchanged():
    rng = np.random.default_rng(5)
    first = tree_genome(standard_body("gecko"), rng)
    second = tree_genome(standard_body("spider"), rng)
    assert crossover(first, second, rng).body == first.body
    grn = random_genome(np.random.default_rng(1))
    assert genome_to_dict(grn)["version"] == 1 and set(genome_to_dict(grn)["body"]) == {"genes"}


@pytest.mark.parametrize(
    ("tree", "message"),
    [
        ({"type": "hinge"}, "body tree: core: the root module must be a core"),
        ({"type": "core", "children": {"up": {"type": "brick"}}}, "body tree: core: a core has no face 'up'"),
    ],
)
def test_a_bad_tree_in_a_genome_file_is_refused(tmp_path, capsys, tree, message):
    data = genome_to_dict(tree_genome(standard_body("gecko"), np.random.default_rng(1)))
    data["body"]["tree"] = tree
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    with pytest.raises(MorphevoError, match=message):
        load_genome(path)
    assert main(["develop", str(path), "--out-body", str(tmp_path / "b.json")]) == 2
    assert message in capsys.readouterr().err and not (tmp_path / "b.json").exists()


def test_an_evolution_from_initial_bodies_starts_from_them_and_evolves_them(tmp_path):
    starts = (body_to_dict(standard_body("gecko")), body_to_dict(standard_body("spider")))
    trees = TINY.replace(initial_bodies=("gecko", "spider"), generations=4)
    url = f"sqlite:///{tmp_path / 't.sqlite'}"
    run_experiment(trees, url, seed=2, workers=2, progress=False)
    store = open_store(url, create=False)
    with store.session() as session:
        individuals = session.query(Individual).order_by(Individual.id).all()
        bodies = [(i.generation.index, i.genome["body"]["tree"]) for i in individuals]
    store.close()
    first = [tree for generation, tree in bodies if generation == 0]
    assert len(first) == 2 * TINY.population_size and all(tree in starts for tree in first)
    assert any(tree not in starts for generation, tree in bodies if generation > 0)
    again = f"sqlite:///{tmp_path / 'again.sqlite'}"
    run_experiment(trees, again, seed=2, workers=1, progress=False)
    assert result_rows(url) == result_rows(again)


def test_initial_bodies_from_a_settings_file_and_the_command_line(tmp_path, capsys):
    save_body(standard_body("gecko"), tmp_path / "mine.json")
    (tmp_path / "trees.toml").write_text(
        'name = "trees"\npopulation_size = 3\noffspring_size = 2\ngenerations = 1\nrepetitions = 1\n'
        'duration = 0.6\ninitial_bodies = ["spider", "mine.json"]\n'
    )
    loaded = load_settings(tmp_path / "trees.toml")
    assert loaded.initial_bodies == ("spider", body_to_dict(standard_body("gecko")))
    db = tmp_path / "t.sqlite"
    argv = ["evolve", "--config", str(tmp_path / "trees.toml"), "--db", str(db), "--quiet", "--seed", "1"]
    assert main(argv) == 0
    assert main([*argv, "--resume", "--initial-body", "snake"]) == 2
    err = capsys.readouterr().err
    assert "initial_bodies ['spider', a body of 11 modules, 5 hinges] -> ['snake']" in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--initial-body", "gecko", "--body", "spider"], "initial_bodies and body exclude each other"),
        (["--initial-body", "horse"], "--initial-body: horse: cannot read body"),
        (
            ["--initial-body", "gecko", "--initial-population", "tiny"],
            "initial_bodies and initial_population",
        ),
    ],
)
def test_bad_initial_bodies_exit_2_and_store_nothing(tmp_path, capsys, extra, message):
    db = tmp_path / "b.sqlite"
    assert main(["evolve", "--preset", "tiny", "--db", str(db), "--name", "x", *extra]) == 2
    assert message in capsys.readouterr().err and not db.exists()


def test_settings_refuse_initial_bodies_that_are_not_a_list_of_bodies():
    for bad, message in (
        ((), "non-empty list"),
        ("gecko", "non-empty list"),
        (("gecko", 3), "initial_bodies: body must"),
    ):
        with pytest.raises(MorphevoError, match=message):
            TINY.replace(initial_bodies=bad)
    with pytest.raises(MorphevoError, match="initial_bodies: body: it has no active hinge"):
        TINY.replace(initial_bodies=({"type": "core"},))


@settings(deadline=None, max_examples=20)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.25, 1.0]))
def test_a_mutated_child_changes_its_body_only_as_often_as_body_mutation_probability(seed, p):
    rng = np.random.default_rng(seed)
    parent = tree_genome(standard_body("spider"), rng, with_channel=True)
    children = [mutate(parent, rng, probability=1.0, body_probability=p) for _ in range(200)]
    assert all(child.brain != parent.brain for child in children)
    changed = sum(child.body != parent.body for child in children)
    if p == 0.0:
        assert changed == 0
    else:  # a turn of a hinge may give the same body back, rarely; binomial sd of 200 draws <= 7.1
        assert abs(changed - 200 * p) <= 5 * 7.1 + 0.05 * 200 * p
    again = np.random.default_rng(seed)
    tree_genome(standard_body("spider"), again, with_channel=True)
    assert [mutate(parent, again, probability=1.0, body_probability=p) for _ in range(200)] == children


def test_an_evolution_whose_bodies_never_mutate_keeps_its_start_bodies_and_evolves_brains(tmp_path):
    starts = (body_to_dict(standard_body("gecko")), body_to_dict(standard_body("spider")))
    still = TINY.replace(initial_bodies=("gecko", "spider"), generations=4, body_mutation_probability=0.0)
    url = f"sqlite:///{tmp_path / 's.sqlite'}"
    run_experiment(still, url, seed=2, workers=1, progress=False)
    store = open_store(url, create=False)
    with store.session() as session:
        genomes = [i.genome for i in session.query(Individual)]
    store.close()
    assert len(genomes) == 2 * (TINY.population_size + 4 * TINY.offspring_size)
    assert all(genome["body"]["tree"] in starts for genome in genomes)
    assert len({json.dumps(genome["brain"], sort_keys=True) for genome in genomes}) > 2 * TINY.population_size


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("body_mutation_probability = 1.5", "body_mutation_probability must be in [0, 1], not 1.5"),
        ("body_mutation_probability = -0.1", "body_mutation_probability must be in [0, 1], not -0.1"),
        ('body_mutation_probability = "half"', "body_mutation_probability"),
        ('body_mutation_probability = 0.5\nbody = "gecko"', "the body is fixed"),
    ],
)
def test_a_bad_body_mutation_probability_exits_2_and_stores_nothing(tmp_path, capsys, line, message):
    (tmp_path / "bad.toml").write_text(
        'name = "bad"\npopulation_size = 3\noffspring_size = 2\ngenerations = 1\nrepetitions = 1\n'
        f"duration = 0.6\n{line}\n"
    )
    db = tmp_path / "b.sqlite"
    assert main(["evolve", "--config", str(tmp_path / "bad.toml"), "--db", str(db), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err and not db.exists()
