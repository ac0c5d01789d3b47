"""``morphevo random-genome``, ``develop``, and genome files wherever a body is accepted (``simulate``)."""

import csv
import json
import subprocess
import sys

import pytest

from morphevo.body.io import load_body
from morphevo.brain.cpg import CpgBrain
from morphevo.cli import main
from morphevo.genome.files import load_phenotype
from morphevo.genome.genome import develop
from morphevo.genome.serialize import load_genome


@pytest.fixture
def genome_file(tmp_path):
    path = tmp_path / "g.json"
    assert main(["random-genome", "--seed", "12", "--out", str(path)]) == 0
    return path


def test_random_genome_is_a_seeded_genome_file(genome_file, tmp_path, capsys):
    again = tmp_path / "again.json"
    assert main(["random-genome", "--seed", "12", "--out", str(again)]) == 0
    assert again.read_bytes() == genome_file.read_bytes()
    other = tmp_path / "other.json"
    assert main(["random-genome", "--seed", "13", "--out", str(other)]) == 0
    assert other.read_bytes() != genome_file.read_bytes()
    assert json.loads(genome_file.read_text())["format"] == "morphevo-genome"
    assert "151 body genes" in capsys.readouterr().out


def test_develop_writes_the_genome_body(genome_file, tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["develop", str(genome_file), "--out-body", str(out)]) == 0
    body, _ = develop(load_genome(genome_file))
    assert load_body(out) == body
    assert f"{body.num_modules} modules, {len(body.hinges)} hinges" in capsys.readouterr().out


def test_a_genome_file_is_a_phenotype_with_its_own_brain(genome_file):
    body, brain = load_phenotype(str(genome_file))
    expected_body, expected_brain = develop(load_genome(genome_file))
    assert body == expected_body and isinstance(brain, CpgBrain) and brain == expected_brain
    assert load_phenotype("snake")[1] is None


def test_simulate_accepts_a_genome_file(genome_file, tmp_path):
    out = tmp_path / "t.csv"
    assert main(["simulate", str(genome_file), "--duration", "1", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 6 and float(rows[0]["t"]) == 0.0


def test_simulate_steers_a_genome_brain_with_gain_and_input_joint(genome_file, tmp_path, capsys):
    finals = {}
    for gain in ("-0.05", "0.05"):
        out = tmp_path / f"{gain}.csv"
        assert main(["simulate", str(genome_file), "--gain", gain, "--duration", "2", "--out", str(out)]) == 0
        rows = list(csv.DictReader(out.open()))
        finals[gain] = (rows[-1]["x"], rows[-1]["y"], rows[-1]["s"])
    assert finals["-0.05"] != finals["0.05"]
    hinges = len(load_phenotype(str(genome_file))[0].hinges)
    out = tmp_path / "bad.csv"
    assert main(["simulate", str(genome_file), "--input-joint", str(hinges), "--out", str(out)]) == 2
    assert f"input_hinge {hinges} does not exist" in capsys.readouterr().err and not out.exists()


def _bad_files(tmp_path, genome_file):
    data = json.loads(genome_file.read_text())
    cases = {}
    cases["not-json.json"] = ("{ not json", "not valid JSON")
    out_of_range = json.loads(json.dumps(data))
    out_of_range["body"]["genes"][5] = 1.2
    cases["range.json"] = (json.dumps(out_of_range), "body gene 5 is 1.2, not a number in [0, 1]")
    cases["nan.json"] = (
        genome_file.read_text().replace('"genes": [', '"genes": [NaN, ', 1),
        "body gene 0 must be a finite number, not 'NaN'",
    )
    cases["version.json"] = (json.dumps({**data, "version": 7}), "unknown genome format version 7")
    cases["truncated.json"] = (json.dumps({"format": "morphevo-genome", "version": 1}), "missing key")
    for name, (text, _) in cases.items():
        (tmp_path / name).write_text(text)
    return cases


@pytest.mark.parametrize("command", ["develop", "measures"])
def test_bad_genome_files_exit_2_naming_the_file(genome_file, tmp_path, capsys, command):
    for name, (_, message) in _bad_files(tmp_path, genome_file).items():
        path = tmp_path / name
        argv = [command, str(path)] + (
            ["--out-body", str(tmp_path / "b.json")] if command == "develop" else []
        )
        assert main(argv) == 2, name
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path}: ") and message in err, err


def test_a_missing_genome_file_exits_2_without_a_traceback(tmp_path):
    missing = tmp_path / "absent.json"
    program = "import sys; from morphevo.cli import main; sys.exit(main())"
    result = subprocess.run(
        [sys.executable, "-c", program, "develop", str(missing), "--out-body", str(tmp_path / "b.json")],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: {missing}: cannot read genome file")
    assert "Traceback" not in result.stderr
