"""A fixed body given whole (docs/evolution.md, "Runs of the evolution"): any body, not only a standard one,
as the body every individual has; kept with the settings, read from a body, genome or phenotype file
(``evolve --body FILE``, a settings file's ``body``), and a stored individual's written by ``develop``."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import body_from_dict, body_to_dict, save_body, standard_body
from morphevo.cli import main
from morphevo.errors import MorphevoError
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import EvolutionSettings, load_settings, preset, read_body
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.phenotype import phenotype_to_dict
from morphevo.genome.serialize import genome_from_dict, genome_to_dict, load_genome, save_genome
from morphevo.store.db import open_store
from morphevo.store.schema import Experiment, Individual
from tests.conftest import result_rows

TINY = preset("tiny").replace(repetitions=1)


def grown_body(seed: int):
    """The body a random genome's GRN grows."""
    return develop(random_genome(np.random.default_rng(seed)))[0]


@settings(deadline=None, max_examples=25)
@given(st.integers(0, 2**32 - 1), st.integers(0, 2**32 - 1))
def test_any_grown_body_with_a_hinge_is_a_fixed_body_kept_whole(body_seed, genome_seed):
    body = grown_body(body_seed)
    if not body.hinges:
        with pytest.raises(MorphevoError, match="no active hinge"):
            TINY.replace(body=body_to_dict(body))
        return
    fixed = TINY.replace(body=body_to_dict(body))
    assert fixed.body == body_to_dict(body)
    assert EvolutionSettings.from_dict(json.loads(json.dumps(fixed.to_dict()))) == fixed  # as stored
    other = genome_to_dict(random_genome(np.random.default_rng(genome_seed)))
    developed, brain = fixed.develop(other)
    assert developed == body and brain.weights.shape == (len(body.hinges), len(body.hinges))


@settings(deadline=None, max_examples=20)
@given(st.integers(0, 2**32 - 1))
def test_a_body_genome_or_phenotype_file_fixes_the_same_body(tmp_path_factory, seed):
    folder = tmp_path_factory.mktemp("files")
    genome = random_genome(np.random.default_rng(seed))
    body, brain = develop(genome)
    save_genome(genome, folder / "g.json")
    save_body(body, folder / "b.json")
    (folder / "p.json").write_text(json.dumps(phenotype_to_dict(body, brain)))
    read = [read_body(name, folder) for name in ("g.json", "b.json", "p.json")]
    assert read == [body_to_dict(body)] * 3
    assert read_body("gecko", folder) == "gecko"


def test_a_standard_body_given_whole_evolves_exactly_as_by_name(tmp_path):
    """The body travels to the workers as data: the spider's JSON form gives every row the name gives."""
    by_name = f"sqlite:///{tmp_path / 'name.sqlite'}"
    whole = f"sqlite:///{tmp_path / 'whole.sqlite'}"
    run_experiment(TINY.replace(body="spider"), by_name, seed=4, workers=2, progress=False)
    run_experiment(
        TINY.replace(body=body_to_dict(standard_body("spider"))), whole, seed=4, workers=2, progress=False
    )
    rows, again = result_rows(by_name), result_rows(whole)
    assert rows.pop(Experiment.__tablename__) != again.pop(Experiment.__tablename__)  # the settings differ
    assert rows == again and len(rows[Individual.__tablename__]) == 7


def test_a_settings_file_names_a_body_file_beside_it(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    folder.mkdir()
    body = grown_body(7)
    save_body(body, folder / "agent.json")
    (folder / "fixed.toml").write_text(
        'name = "fixed"\npopulation_size = 3\noffspring_size = 2\ngenerations = 1\nrepetitions = 1\n'
        'body = "agent.json"\n'
    )
    monkeypatch.chdir(tmp_path)  # relative to the settings file, not to the working folder
    assert load_settings(folder / "fixed.toml").body == body_to_dict(body)
    (folder / "fixed.toml").write_text((folder / "fixed.toml").read_text().replace("agent", "gone"))
    with pytest.raises(MorphevoError, match=r"fixed.toml: body: .*gone.json: cannot read"):
        load_settings(folder / "fixed.toml")


@pytest.fixture(scope="module")
def stored_tiny(tmp_path_factory):
    """A store holding one ``tiny`` run of one repetition (seed 2), to copy."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.sqlite"
    run_experiment(TINY, f"sqlite:///{path}", seed=2, workers=1, progress=False)
    return path


@pytest.fixture
def evolved_on_a_grown_body(tmp_path):
    """A tiny run (seed 3) on the body of a random genome, through ``develop`` and ``evolve --body FILE``."""
    genome = tmp_path / "genome.json"
    save_genome(random_genome(np.random.default_rng(7)), genome)
    body = tmp_path / "body.json"
    assert main(["develop", str(genome), "--out-body", str(body)]) == 0
    db = tmp_path / "runs.sqlite"
    argv = [
        "evolve",
        "--preset",
        "tiny",
        "--repetitions",
        "1",
        "--body",
        str(body),
        "--db",
        str(db),
        "--quiet",
    ]
    assert main([*argv, "--seed", "3"]) == 0
    return body, db, argv


def test_evolve_on_a_body_file_stores_the_body_and_develop_gives_it_back(evolved_on_a_grown_body, capsys):
    body, db, _ = evolved_on_a_grown_body
    store = open_store(str(db), create=False)
    with store.session() as session:
        stored = session.query(Individual).order_by(Individual.id.desc()).first()
        robot, genome = stored.id, stored.genome
    store.close()
    out = db.parent / "robot.json"
    grown = db.parent / "robot-genome.json"
    source = ["--db", str(db), "--experiment", "tiny", "--robot", str(robot)]
    assert main(["develop", *source, "--out-body", str(out), "--out-genome", str(grown)]) == 0
    assert out.read_text() == body.read_text()  # the fixed body, not the one its genome grows
    assert load_genome(grown) == genome_from_dict(genome)
    assert "its experiment's fixed body is not in it" in capsys.readouterr().out
    assert develop(load_genome(grown))[0] != body_from_dict(json.loads(body.read_text()))


def test_resume_takes_the_same_body_and_refuses_another(evolved_on_a_grown_body, capsys):
    body, db, argv = evolved_on_a_grown_body
    before = result_rows(f"sqlite:///{db}")
    assert main([*argv, "--resume"]) == 0
    capsys.readouterr()
    swapped = [*argv[:-4], "spider", *argv[-3:], "--resume"]
    assert main(swapped) == 2
    fixed = body_from_dict(json.loads(body.read_text()))
    shown = f"(body a body of {fixed.num_modules} modules, {len(fixed.hinges)} hinges -> 'spider')"
    assert shown in capsys.readouterr().err
    assert result_rows(f"sqlite:///{db}") == before


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({"type": "core", "children": {"front": {"type": "brick"}}}, "body: it has no active hinge"),
        ({"type": "hinge"}, "core: the root module must be a core, not a hinge"),
        (None, "nothing.json: cannot read body, genome or phenotype file"),
        ("horse", "horse: cannot read body, genome or phenotype file"),
    ],
)
def test_evolve_refuses_a_body_it_cannot_fix_and_stores_nothing(stored_tiny, tmp_path, capsys, body, message):
    db = tmp_path / "b.sqlite"
    db.write_bytes(stored_tiny.read_bytes())
    before = result_rows(f"sqlite:///{db}")
    spec = tmp_path / "nothing.json" if body is None else "horse" if body == "horse" else tmp_path / "b.json"
    if isinstance(body, dict):
        spec.write_text(json.dumps(body))
    argv = ["evolve", "--preset", "tiny", "--name", "other", "--body", str(spec), "--db", str(db)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert result_rows(f"sqlite:///{db}") == before


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "name one genome: a genome file, or a stored one with --db, --experiment, --robot"),
        (["--db", "x.sqlite", "--robot", "1", "--out-body", "b.json"], "name one genome"),
        (["GENOME", "--db", "x.sqlite", "--experiment", "e", "--robot", "1"], "name one genome"),
        (["GENOME", "--out-genome", "g.json"], "--out-genome writes a stored genome"),
        (["--db", "DB", "--experiment", "tiny", "--robot", "1"], "name what to write"),
        (
            ["--db", "DB", "--experiment", "tiny", "--robot", "999", "--out-body", "b.json"],
            "no individual 999",
        ),
    ],
)
def test_develop_refuses_what_it_cannot_do_and_writes_nothing(
    stored_tiny, tmp_path, monkeypatch, capsys, argv, message
):
    monkeypatch.chdir(tmp_path)
    save_genome(random_genome(np.random.default_rng(1)), "g0.json")
    (tmp_path / "db.sqlite").write_bytes(stored_tiny.read_bytes())
    argv = [{"GENOME": "g0.json", "DB": "db.sqlite"}.get(a, a) for a in argv]
    assert main(["develop", *argv]) == 2
    assert message in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["db.sqlite", "g0.json"]
