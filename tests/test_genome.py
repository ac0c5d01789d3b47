"""Genomes: develop into (Body, CpgBrain), mutate, cross over, and round-trip through JSON exactly."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.body import Body
from morphevo.brain.cpg import CpgBrain, hinge_neighbourhood
from morphevo.errors import MorphevoError
from morphevo.genome.cppn import query_weights
from morphevo.genome.genome import Genome, crossover, develop, mutate, random_genome
from morphevo.genome.grn import BodyGenotype
from morphevo.genome.serialize import (
    genome_from_dict,
    genome_from_json,
    genome_to_dict,
    genome_to_json,
    load_genome,
    save_genome,
)

seeds = st.integers(0, 2**32 - 1)


def _lineage(seed: int, generations: int) -> tuple[Genome, Genome]:
    """Two genomes after ``generations`` rounds of crossover and mutation from random ones."""
    rng = np.random.default_rng(seed)
    a, b = random_genome(rng), random_genome(rng)
    for _ in range(generations):
        a, b = mutate(crossover(a, b, rng), rng, probability=1.0), mutate(b, rng)
    return a, b


def test_develop_queries_the_cppn_for_every_pair_within_two_hops():
    rng = np.random.default_rng(2)
    genome = next(g for g in (random_genome(rng) for _ in range(50)) if len(develop(g)[0].hinges) >= 3)
    body, brain = develop(genome)
    assert isinstance(body, Body) and isinstance(brain, CpgBrain)
    n = len(body.hinges)
    mask = hinge_neighbourhood(body)
    assert brain.num_hinges == n and brain.weights.shape == (n, n)
    assert np.all(brain.weights[~mask] == 0)
    cells = [h.cell for h in body.hinges]
    for j in range(n):
        for i in range(n):
            if mask[j, i]:
                expected = query_weights(genome.brain, [cells[j]], [cells[i]])[0]
                assert brain.weights[j, i] == expected
    assert brain.input_hinge == 0 and brain.sensory_gain == 0.0


def test_a_lone_core_gets_an_empty_brain():
    genome = random_genome(np.random.default_rng(0))
    body, brain = develop(Genome(BodyGenotype(()), genome.brain))
    assert body.num_modules == 1 and brain.num_hinges == 0


@settings(max_examples=15, deadline=None)
@given(seeds)
def test_random_genomes_are_deterministic_and_can_move(seed):
    genome = random_genome(np.random.default_rng(seed))
    assert genome == random_genome(np.random.default_rng(seed))
    body, brain = develop(genome)
    assert body.hinges and brain.num_hinges == len(body.hinges)
    assert develop(genome) == (body, brain)


@settings(max_examples=15, deadline=None)
@given(seeds, st.integers(1, 15))
def test_mutation_and_crossover_never_crash_and_give_valid_genomes(seed, generations):
    for genome in _lineage(seed, generations):
        Genome(BodyGenotype(genome.body.genes), genome.brain)
        body, brain = develop(genome)
        assert body.num_modules <= 30 and brain.num_hinges == len(body.hinges)
        assert np.all(np.abs(brain.weights) <= 1.0)


def test_mutation_probability_zero_keeps_and_crossover_keeps_parent_one_brain():
    rng = np.random.default_rng(4)
    a, b = random_genome(rng), random_genome(rng)
    assert mutate(a, rng, probability=0.0) is a
    assert crossover(a, b, rng).brain == a.brain
    changed = mutate(a, rng, probability=1.0)
    assert changed.brain != a.brain


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(0, 10))
def test_json_round_trips_exactly(seed, generations):
    genome = _lineage(seed, generations)[0]
    text = genome_to_json(genome)
    again = genome_from_json(text)
    assert again == genome and genome_to_json(again) == text
    data = json.loads(text)
    assert data["format"] == "morphevo-genome" and data["version"] == 1
    assert genome_from_dict(genome_to_dict(genome)) == genome


def test_save_and_load(tmp_path):
    genome = random_genome(np.random.default_rng(9))
    save_genome(genome, tmp_path / "g.json")
    assert load_genome(tmp_path / "g.json") == genome


def _valid() -> dict:
    return genome_to_dict(random_genome(np.random.default_rng(1)))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(version=4), "unknown genome format version 4"),
        (lambda d: d.update(version=3), r"body: missing key\(s\) \['tree'\], unknown key\(s\) \['genes'\]"),
        (lambda d: d.update(version=2), r"missing key\(s\) \['channel'\]"),
        (lambda d: d.update(version="1"), "unknown genome format version"),
        (lambda d: d.update(format="other"), "format is 'other'"),
        (lambda d: d.pop("brain"), "missing key"),
        (lambda d: d.update(extra=1), "unknown key"),
        (lambda d: d["body"]["genes"].__setitem__(3, 1.5), "body gene 3 is 1.5"),
        (lambda d: d["body"]["genes"].__setitem__(0, -0.1), "body gene 0"),
        (lambda d: d["body"]["genes"].__setitem__(2, "0.5"), "body gene 2 must be a finite number"),
        (lambda d: d["body"].update(genes={}), "body genes must be a JSON list"),
        (lambda d: d["brain"]["links"][0].update(weight=True), "weight must be a finite number"),
        (lambda d: d["brain"]["links"][0].update(target=0), "joins"),
        (lambda d: d["brain"].update(next_innovation=1.5), "next_innovation must be a whole number"),
    ],
)
def test_malformed_genome_dicts_are_refused_with_the_field_named(edit, message):
    data = _valid()
    edit(data)
    with pytest.raises(MorphevoError, match=message):
        genome_from_dict(data)


def test_nan_in_a_file_is_refused():
    text = genome_to_json(random_genome(np.random.default_rng(1))).replace('"genes": [', '"genes": [NaN, ', 1)
    with pytest.raises(MorphevoError, match=r"g\.json: body gene 0 must be a finite number, not 'NaN'"):
        genome_from_json(text, source="g.json")
