"""Phenotype files: develop keeps the brain; simulate reads the file exactly as it reads the genome."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.body import Body
from morphevo.body.io import standard_body
from morphevo.body.modules import Core
from morphevo.brain.cpg import CpgBrain, random_cpg_brain
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.genome.files import load_phenotype
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.phenotype import phenotype_from_dict, phenotype_to_dict
from morphevo.genome.serialize import save_genome


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_developed_genome_round_trips_through_its_phenotype_form(seed):
    body, brain = develop(random_genome(np.random.default_rng(seed)))
    data = json.loads(json.dumps(phenotype_to_dict(body, brain)))
    assert phenotype_from_dict(data) == (body, brain)


def test_every_brain_field_round_trips_and_a_body_without_hinges_has_an_empty_brain():
    spider = standard_body("spider")
    brain = random_cpg_brain(spider, np.random.default_rng(1), sensory_gain=0.05, input_hinge=3)
    state = np.random.default_rng(2).normal(size=(2, brain.num_hinges))
    brain = CpgBrain(
        brain.weights,
        omega=5.0,
        amplitude=0.7,
        input_hinge=3,
        sensory_gain=0.05,
        steering_strength=0.2,
        initial_state=state,
        max_step=0.01,
        dynamics="paper-code",
    )
    assert phenotype_from_dict(json.loads(json.dumps(phenotype_to_dict(spider, brain)))) == (spider, brain)
    lone = Body(Core())
    empty = CpgBrain(np.zeros((0, 0)))
    assert phenotype_from_dict(json.loads(json.dumps(phenotype_to_dict(lone, empty)))) == (lone, empty)


def test_develop_writes_a_phenotype_that_simulates_exactly_as_the_genome(tmp_path, capsys):
    genome = tmp_path / "g.json"
    save_genome(random_genome(np.random.default_rng(7)), genome)
    phenotype, body_file = tmp_path / "p.json", tmp_path / "b.json"
    assert main(["develop", str(genome), "--out", str(phenotype), "--out-body", str(body_file)]) == 0
    out = capsys.readouterr().out
    body, brain = develop(random_genome(np.random.default_rng(7)))
    coupled = int((brain.weights != 0).sum())
    assert f"{coupled} non-zero CPG weights" in out and f"the brain is in {phenotype}" in out
    assert load_phenotype(str(phenotype)) == (body, brain)
    trajectories = []
    for source in (genome, phenotype):
        csv = tmp_path / f"{source.stem}.csv"
        assert main(["simulate", str(source), "--gain", "0.05", "--duration", "2", "--out", str(csv)]) == 0
        trajectories.append(csv.read_text())
    assert trajectories[0] == trajectories[1]


def test_develop_with_only_a_body_file_says_the_brain_is_not_kept(tmp_path, capsys):
    genome = tmp_path / "g.json"
    save_genome(random_genome(np.random.default_rng(7)), genome)
    assert main(["develop", str(genome), "--out-body", str(tmp_path / "b.json")]) == 0
    assert "the brain is not kept: add --out" in capsys.readouterr().out
    assert main(["develop", str(genome)]) == 2
    assert capsys.readouterr().err.startswith("error: name what to write")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(version=2), "unknown phenotype format version 2"),
        (lambda d: d.update(extra=1), r"unknown key\(s\) \['extra'\]"),
        (lambda d: d.update(brain={"weights": [[1.0]]}), "the brain drives 1 hinges, the body has"),
        (lambda d: d["brain"].update(weights="x"), "brain weights must be a list of lists"),
        (lambda d: d["brain"].update(omega=[True]), "brain omega must hold numbers only"),
        (lambda d: d["brain"].update(max_step=[1]), "brain max_step must be a single value"),
        (lambda d: d["brain"].update(max_step="fast"), "max_step must be a number"),
        (lambda d: d["brain"].update(dynamics="fast"), "unknown dynamics .fast."),
        (lambda d: d["brain"].update(input_hinge=99), "input_hinge 99 does not exist"),
        (lambda d: d["brain"].update(sensory_gain="NaN"), "sensory_gain must be finite"),
        (lambda d: d["brain"].pop("weights"), "needs 'weights'"),
        (lambda d: d.update(body={"type": "brick"}), "root module must be a core"),
    ],
)
def test_bad_phenotype_files_are_refused_naming_the_file_and_field(tmp_path, change, message):
    body, brain = develop(random_genome(np.random.default_rng(3)))
    data = json.loads(json.dumps(phenotype_to_dict(body, brain)))
    change(data)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data).replace('"NaN"', "NaN"))
    with pytest.raises(MorphevoError, match=message) as caught:
        load_phenotype(str(path))
    assert str(caught.value).startswith(str(path))
