"""``morphevo goto``: a real short MuJoCo run of a genome file and of a stored agent, and its bad inputs."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from morphevo.body.io import save_body, standard_body
from morphevo.cli import main
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import save_genome
from morphevo.goto.agent import split_agent_spec
from tests.conftest import EXPERIMENT, chosen_store, copy_store, digest


@pytest.fixture(scope="module")
def chosen(tmp_path_factory):
    return chosen_store(tmp_path_factory)


@pytest.fixture(scope="module")
def genome_file(tmp_path_factory):
    """A random genome whose body has hinges."""
    path = tmp_path_factory.mktemp("genome") / "walker.json"
    for seed in range(100):
        genome = random_genome(np.random.default_rng(seed))
        if len(develop(genome)[0].hinges) >= 2:
            save_genome(genome, path)
            return path
    raise AssertionError("no random genome with two hinges in 100 seeds")


def _exit_code(args) -> int:
    """The exit code of ``morphevo ARGS``, whether the CLI returns it or argparse exits with it."""
    try:
        return main(args)
    except SystemExit as stop:
        return stop.code


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_goto_a_genome_file_writes_every_replicates_path_and_a_picture(genome_file, tmp_path, capsys):
    out = tmp_path / "to-target.csv"
    code = main(
        [
            "goto",
            str(genome_file),
            "--target",
            "0.3",
            "-0.2",
            "--duration",
            "2",
            "--replicates",
            "2",
            "--left-gain",
            "0.2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    assert "replicate 0:" in printed and "replicate 1:" in printed
    rows = _rows(out)
    assert list(rows[0]) == ["replicate", "t", "x", "y", "z", "heading", "s", "distance"]
    assert [sum(r["replicate"] == str(k) for r in rows) for k in (0, 1)] == [11, 11]  # 2 s at 5 Hz
    first = rows[0]
    assert float(first["distance"]) == pytest.approx(
        math.hypot(0.3 - float(first["x"]), -0.2 - float(first["y"]))
    )
    # Replicate 1 starts from a perturbed CPG: another path.
    paths = {k: [float(r["x"]) for r in rows if r["replicate"] == str(k)] for k in (0, 1)}
    assert paths[0] != paths[1]
    assert out.with_suffix(".png").stat().st_size > 1000


def test_goto_a_stored_agent_named_by_an_url_with_colons(chosen, tmp_path):
    db = copy_store(chosen, tmp_path)
    before = digest(db)
    out = tmp_path / "stored.csv"
    agent = f"sqlite:///{db}:{EXPERIMENT}:5"
    assert split_agent_spec(agent) == (f"sqlite:///{db}", EXPERIMENT, "5")
    args = [
        "goto",
        agent,
        "--target",
        "1",
        "1",
        "--duration",
        "1",
        "--input-joint",
        "0",
        "--left-gain",
        "-0.05",
    ]
    assert main([*args, "--out", str(out)]) == 0
    assert len(_rows(out)) == 6
    assert digest(db) == before  # goto reads the store, never writes it


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--target", "nan", "1"], "not finite"),
        (["--target", "1", "inf"], "not finite"),
        (["--target", "1", "x"], "not a number"),
        (["--target", "0", "0"], "radius"),
        (["--target", "1", "1", "--duration", "0"], "--duration: '0' must be > 0"),
        (["--target", "1", "1", "--duration", "-3"], "--duration: '-3' must be > 0"),
        (["--target", "1", "1", "--duration", "3600.2"], "above the limit"),
        (["--target", "1", "1", "--duration", "0.3"], "multiple"),
        (["--target", "1", "1", "--replicates", "1001"], "above the limit"),
        (["--target", "1", "1", "--aligned", "0"], "aligned must be in"),
    ],
)
def test_bad_numbers_are_refused_and_nothing_is_written(genome_file, tmp_path, capsys, options, message):
    out = tmp_path / "p.csv"
    code = _exit_code(["goto", str(genome_file), *options, "--left-gain", "0.1", "--out", str(out)])
    assert code == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_target_needs_two_numbers(genome_file, tmp_path, capsys):
    out = tmp_path / "p.csv"
    assert (
        _exit_code(["goto", str(genome_file), "--target", "1", "--left-gain", "0.1", "--out", str(out)]) == 2
    )
    assert "--target" in capsys.readouterr().err


def test_agents_without_a_choice_or_a_brain_are_refused(chosen, genome_file, tmp_path, capsys):
    db = copy_store(chosen, tmp_path / "db")
    before = digest(db)
    out = tmp_path / "p.csv"
    body = tmp_path / "spider.json"
    save_body(standard_body("spider"), body)
    cases = [
        ([f"{db}:{EXPERIMENT}:5"], "no qualified calibration"),
        ([f"{db}:{EXPERIMENT}:5", "--left-gain", "0.1"], "needs --input-joint"),
        ([f"{db}:{EXPERIMENT}:5", "--input-joint", "0"], "needs --left-gain"),
        ([f"{db}:{EXPERIMENT}:5", "--input-joint", "99", "--left-gain", "0.1"], "does not exist"),
        ([f"{db}:{EXPERIMENT}:5", "--input-joint", "0", "--left-gain", "0"], "other than 0"),
        ([f"{db}:{EXPERIMENT}:99999", "--input-joint", "0", "--left-gain", "0.1"], "has no individual"),
        ([f"{db}:nope:5", "--input-joint", "0", "--left-gain", "0.1"], "no experiment"),
        ([str(genome_file)], "carries no calibration"),
        ([str(body), "--left-gain", "0.1"], "needs a CPG brain"),
    ]
    for args, message in cases:
        assert main(["goto", *args, "--target", "1", "1", "--out", str(out)]) == 2, args
        assert message in capsys.readouterr().err, args
    assert not out.exists() and not out.with_suffix(".png").exists()
    assert digest(db) == before


def test_bad_outputs_are_refused_before_any_run(genome_file, tmp_path, capsys):
    for out, message in [
        (tmp_path / "p.txt", "must end in .csv"),
        (tmp_path / "no" / "p.csv", "does not exist"),
    ]:
        code = main(["goto", str(genome_file), "--target", "1", "1", "--left-gain", "0.1", "--out", str(out)])
        assert code == 2 and message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_goto_renders_a_video(genome_file, tmp_path, offscreen_gl):
    out = tmp_path / "v.csv"
    args = [
        "goto",
        str(genome_file),
        "--target",
        "1",
        "0",
        "--duration",
        "1",
        "--left-gain",
        "0.1",
        "--video",
    ]
    assert main([*args, "--out", str(out)]) == 0
    assert out.with_suffix(".mp4").stat().st_size > 1000
