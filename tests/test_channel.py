"""The evolved sensory channel (docs/cpg.md, "Sensory channel"): the CPPN's channel output, genome files
of version 2, development into the CPG's weights v_i, and what develop and draw show of it."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.genome.cppn import (
    CHANNEL,
    OUTPUT,
    Cppn,
    Link,
    mutate_brain,
    query_channel,
    random_brain_genotype,
)
from morphevo.genome.genome import develop, mutate, random_genome, sensory_channel
from morphevo.genome.serialize import genome_from_dict, genome_from_json, genome_to_dict, genome_to_json

seeds = st.integers(0, 2**32 - 1)


def test_without_the_channel_a_seed_draws_the_genome_it_always_drew():
    plain = random_brain_genotype(np.random.default_rng(3))
    assert not plain.with_channel and all(link.target == OUTPUT for link in plain.links[:5])
    assert random_brain_genotype(np.random.default_rng(3), with_channel=False) == plain
    data = genome_to_dict(random_genome(np.random.default_rng(3)))
    assert data["version"] == 1 and "channel" not in data["brain"]


def test_a_cppn_with_the_channel_starts_with_every_input_linked_to_both_outputs():
    cppn = Cppn((), (), 6, with_channel=True)
    assert cppn.outputs == (OUTPUT, CHANNEL)
    start = random_brain_genotype(np.random.default_rng(0), mutations=0, with_channel=True)
    assert sorted((k.source, k.target) for k in start.links) == sorted(
        (i, o) for i in range(5) for o in (OUTPUT, CHANNEL)
    )


def test_the_channel_output_is_the_sine_of_its_weighted_inputs_at_one_cell_given_twice():
    links = (Link(6, 0, CHANNEL, 0.5), Link(7, 2, CHANNEL, 0.25), Link(8, 4, CHANNEL, -1.0))
    cppn = Cppn((), links, 9, with_channel=True)
    cells = np.array([[1.0, 2.0], [-3.0, 0.0]])
    np.testing.assert_allclose(query_channel(cppn, cells), np.sin(0.75 * cells[:, 0] - 1.0))
    with pytest.raises(MorphevoError, match="no sensory channel output"):
        query_channel(Cppn((), (), 6), cells)


def test_links_into_the_channel_need_a_cppn_with_the_channel():
    with pytest.raises(MorphevoError, match="joins 0 -> -1"):
        Cppn((), (Link(6, 0, CHANNEL, 1.0),), 7)


@settings(max_examples=25, deadline=None)
@given(seeds, st.integers(0, 40))
def test_mutation_keeps_the_channel_and_genomes_round_trip_through_version_2(seed, steps):
    rng = np.random.default_rng(seed)
    genome = random_genome(rng, with_channel=True)
    for _ in range(steps):
        genome = mutate(genome, rng, probability=1.0)
    assert genome.brain.with_channel
    data = genome_to_dict(genome)
    assert data["version"] == 2 and data["brain"]["channel"] is True
    assert genome_from_dict(data) == genome
    assert genome_from_json(genome_to_json(genome)) == genome
    body, brain = develop(genome)
    np.testing.assert_array_equal(brain.input_weights, sensory_channel(genome.brain, body))
    assert brain.input_weights.shape == (len(body.hinges),) and (np.abs(brain.input_weights) <= 1).all()


@settings(max_examples=25, deadline=None)
@given(seeds)
def test_channel_mutations_only_ever_target_an_existing_output(seed):
    rng = np.random.default_rng(seed)
    cppn = random_brain_genotype(rng, with_channel=True)
    for _ in range(30):
        cppn = mutate_brain(cppn, rng)
        assert {k.target for k in cppn.links} <= {n.id for n in cppn.hidden} | {OUTPUT, CHANNEL}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["brain"].pop("channel"), r"missing key\(s\) \['channel'\]"),
        (lambda d: d["brain"].update(channel=False), "channel must be true in a version-2 genome"),
        (lambda d: d.update(version=1), r"unknown key\(s\) \['channel'\]"),
    ],
)
def test_malformed_version_2_genomes_are_refused(edit, message):
    data = genome_to_dict(random_genome(np.random.default_rng(1), with_channel=True))
    edit(data)
    with pytest.raises(MorphevoError, match=message):
        genome_from_dict(data)


def test_a_genome_develops_on_a_fixed_body_with_the_channel_at_that_bodys_hinges():
    genome = random_genome(np.random.default_rng(5), with_channel=True)
    spider = standard_body("spider")
    body, brain = develop(genome, body=spider)
    assert body is spider and brain.num_hinges == len(spider.hinges) == len(brain.input_weights)
    cells = np.array([h.cell for h in spider.hinges], dtype=float)
    np.testing.assert_array_equal(brain.input_weights, query_channel(genome.brain, cells))


def test_develop_and_draw_show_which_oscillators_listen(tmp_path, capsys):
    genome = random_genome(np.random.default_rng(9), with_channel=True)
    path = tmp_path / "g.json"
    path.write_text(genome_to_json(genome))
    assert main(["develop", str(path), "--out", str(tmp_path / "p.json")]) == 0
    _, brain = develop(genome)
    shown = f"hinge 0 {brain.input_weights[0]:+.2f}"
    out = capsys.readouterr().out
    assert "sensory channel (v_i):" in out and shown in out
    phenotype = json.loads((tmp_path / "p.json").read_text())
    assert phenotype["brain"]["input_weights"] == brain.input_weights.tolist()
    assert main(["draw", str(tmp_path / "p.json"), "--out", str(tmp_path / "d.png")]) == 0
    assert shown in capsys.readouterr().out and (tmp_path / "d.png").stat().st_size > 10_000
    plain = tmp_path / "plain.json"
    plain.write_text(genome_to_json(random_genome(np.random.default_rng(9))))
    assert main(["develop", str(plain), "--out", str(tmp_path / "q.json")]) == 0
    assert "sensory channel" not in capsys.readouterr().out
