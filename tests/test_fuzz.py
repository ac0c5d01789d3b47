"""Fuzzing: mutated body files, genome and phenotype files, and command lines never end in a traceback.

Every case runs ``morphevo.cli.main`` in this process (a few run as real processes): it must exit 0,
or 2 with stderr starting ``error:`` (1 only for a simulation that failed, which says so), and a case
that exits 2 writes nothing. The cases come from one seeded ``numpy.random.Generator``, so a failure
names a case that can be replayed: ``_body_cases(seed)[k]`` and so on, with ``seed`` the ``SEED`` it
ran with.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os
import shutil
import subprocess
import sys
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from morphevo.body.io import body_to_json, standard_body, standard_body_names
from morphevo.cli import main
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.phenotype import phenotype_to_dict
from morphevo.genome.serialize import genome_to_json
from tests.conftest import PAPER_DATA, copy_store, tiny_store

#: The seed of every case; set ``MORPHEVO_FUZZ_SEED`` to explore others (a failure names its seed).
SEED = int(os.environ.get("MORPHEVO_FUZZ_SEED", "20240514"))
BODY_CASES = 2000
GENOME_CASES = 600
ARGV_CASES = 800

#: Snippets spliced into a file's text: JSON syntax, odd numbers and strings, bytes that are not UTF-8.
_SNIPPETS = [
    "[",
    "]",
    "{",
    "}",
    '"',
    ",",
    ":",
    "null",
    "true",
    "-",
    "1e999",
    "NaN",
    "-Infinity",
    "0.5",
    "-0",
    "9" * 5000,
    "1" * 25,
    "\\ud800",
    "\\u0000",
    "\x00",
    '"type"',
    '"children"',
    '"hinge"',
    '"brick"',
    '"core"',
    '"front"',
    '"rotation": 90',
    '"genes"',
    '"weights"',
    "[" * 1000 + "]" * 1000,
]
#: JSON values a mutation puts in place of another.
_VALUES: list[object] = [
    None,
    True,
    False,
    0,
    -1,
    1,
    90,
    45,
    2**70,
    1.5,
    -0.0,
    1e308,
    "",
    "core",
    "hinge",
    "brick",
    "front",
    "x" * 300,
    [],
    {},
    [1, 2],
    [[0.1]],
    {"type": "hinge"},
    {"type": []},
    [[]],
    ["a"],
    float("nan"),
]


def _mutate_text(text: str, rng: np.random.Generator) -> bytes:
    """One to three edits of the text: flip a byte, cut, splice in a snippet, duplicate a span, truncate."""
    data = bytearray(text.encode())
    for _ in range(int(rng.integers(1, 4))):
        where = int(rng.integers(len(data) + 1))
        kind = int(rng.integers(5))
        if kind == 0 and data:
            data[min(where, len(data) - 1)] = int(rng.integers(256))
        elif kind == 1:
            del data[where : where + int(rng.integers(1, 40))]
        elif kind == 2:
            data[where:where] = _SNIPPETS[int(rng.integers(len(_SNIPPETS)))].encode()
        elif kind == 3:
            span = data[where : where + int(rng.integers(1, 200))]
            data[where:where] = span
        else:
            del data[where:]
    return bytes(data)


def _paths(value, prefix=()):
    """Every path (a tuple of keys and indices) inside nested dicts and lists."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, child in items:
        yield (*prefix, key)
        yield from _paths(child, (*prefix, key))


def _mutate_json(data, rng: np.random.Generator) -> bytes:
    """One to three structural edits: a value replaced, a key dropped or added, an entry deep-copied."""
    data = json.loads(json.dumps(data))
    for _ in range(int(rng.integers(1, 4))):
        depths: dict[int, list[tuple]] = {}
        for path in _paths(data):  # a depth first, then a path of it: top-level keys are hit as often
            depths.setdefault(len(path), []).append(path)
        if not depths:
            break
        paths = depths[sorted(depths)[int(rng.integers(len(depths)))]]
        path = paths[int(rng.integers(len(paths)))]
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        kind = int(rng.integers(4))
        if kind == 0:
            parent[path[-1]] = copy.deepcopy(_VALUES[int(rng.integers(len(_VALUES)))])
        elif kind == 1:
            del parent[path[-1]]
        elif kind == 2 and isinstance(parent, dict):
            parent[["colour", "type", "format", "version", "x"][int(rng.integers(5))]] = 1
        else:
            parent[path[-1]] = copy.deepcopy(data)  # the whole file inside itself
    return json.dumps(data).encode()


def _mutated(sources: list[str], count: int, rng: np.random.Generator) -> list[bytes]:
    """``count`` mutations of the JSON texts ``sources``, half on the text, half on the structure."""
    cases = []
    for k in range(count):
        text = sources[int(rng.integers(len(sources)))]
        cases.append(_mutate_text(text, rng) if k % 2 else _mutate_json(json.loads(text), rng))
    return cases


def _body_cases(seed: int = SEED) -> list[bytes]:
    rng = np.random.default_rng(seed)
    bodies = [body_to_json(standard_body(name)) for name in standard_body_names()]
    bodies += [body_to_json(develop(random_genome(np.random.default_rng(s)))[0]) for s in range(4)]
    hinges = 496  # a chain of 496 hinges (json.dumps cannot even write it)
    chain = '{"type": "hinge", "children": {"front": ' * hinges + "{}" + "}}" * hinges
    extremes = [f'{{"type": "core", "children": {{"front": {chain}}}}}'.encode(), b"\xff", b""]
    return extremes + _mutated(bodies, BODY_CASES, rng)


def _genome_cases(seed: int = SEED) -> list[bytes]:
    rng = np.random.default_rng(seed + 1)
    genomes = [random_genome(np.random.default_rng(s)) for s in range(6)]
    texts = [genome_to_json(g) for g in genomes]
    texts += [json.dumps(phenotype_to_dict(*develop(g))) for g in genomes[:2]]
    return _mutated(texts, GENOME_CASES, rng)


class _Case:
    """One command line run in this process: exit code, stderr, and the traceback if one escaped."""

    def __init__(self, argv: list[str]) -> None:
        self.argv = argv
        out, err = io.StringIO(), io.StringIO()
        self.trace = ""
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                self.code = main(argv)
        except SystemExit as exc:  # --help and --version
            self.code = exc.code
        except BaseException:  # what the fuzzing looks for
            self.code, self.trace = None, traceback.format_exc()
        self.err = err.getvalue()

    def problem(self) -> str | None:
        """Why this case breaks the rule, or None."""
        if self.trace:
            return f"traceback:\n{self.trace}"
        if self.code == 2 and not self.err.startswith("error: "):
            return f"exit 2 without an error line: {self.err[:300]!r}"
        if self.code == 1 and not self.err.startswith("error: the simulation failed"):
            return f"exit 1: {self.err[:300]!r}"
        if self.code not in (0, 1, 2):
            return f"exit {self.code!r}: {self.err[:300]!r}"
        return None


def _check(cases: list[bytes], folder: Path, argv: Callable[[Path, Path], list[str]]) -> None:
    """Write each case to a file, run ``argv(file, out folder)``; every problem is reported at the end."""
    problems = []
    for k, content in enumerate(cases):
        path, out = folder / f"case{k}.json", folder / f"out{k}"
        path.write_bytes(content)
        out.mkdir()
        case = _Case(argv(path, out))
        problem = case.problem()
        if problem is None and case.code == 2 and any(out.iterdir()):
            problem = f"exit 2 but wrote {sorted(p.name for p in out.iterdir())}"
        if problem:
            problems.append(f"case {k} {case.argv} on {content[:200]!r}: {problem}")
        shutil.rmtree(out)
        path.unlink()
    assert not problems, f"{len(problems)} of {len(cases)} cases (seed {SEED}):\n" + "\n".join(problems[:5])


def test_mutated_body_files_are_measured_or_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _check(_body_cases(), tmp_path, lambda path, out: ["measures", str(path)])


def test_mutated_genome_and_phenotype_files_are_read_or_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    def argv(path: Path, out: Path) -> list[str]:
        k = int(path.stem.removeprefix("case"))
        if k % 3 == 0:
            return ["develop", str(path), "--out", str(out / "p.json"), "--out-body", str(out / "b.json")]
        return ["measures", str(path)]

    _check(_genome_cases(), tmp_path, argv)


@pytest.fixture
def inputs(tmp_path, tmp_path_factory) -> dict[str, tuple[list[str], list[str]]]:
    """Values of each kind a command line may take: (good ones, bad ones); outputs go below ``out/``."""
    genome = random_genome(np.random.default_rng(3))
    files = {"body.json": body_to_json(standard_body("spider")), "g.json": genome_to_json(genome)}
    files["p.json"] = json.dumps(phenotype_to_dict(*develop(genome)))
    files["bad.json"] = '{"type": []}'
    files["job.toml"] = 'name = "x"\nseed = -1\n[[experiments]]\n'
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "folder").mkdir()
    out = tmp_path / "out"
    out.mkdir()
    damaged = copy_store(tiny_store(tmp_path_factory), tmp_path, "damaged.db")
    with damaged.open("r+b") as f:
        f.seek(4096)
        f.write(bytes(range(256)) * 64)
    good_db = str(copy_store(tiny_store(tmp_path_factory), tmp_path, "good.db"))
    paths = [
        str(tmp_path / "folder"),
        str(tmp_path / "missing" / "x"),
        "a" * 300,
        "",
        str(tmp_path / "bad.json"),
    ]
    dbs = [str(damaged), str(tmp_path / "bad.json"), str(tmp_path / "folder")]
    dbs += [
        "postgresql+psycopg://u@127.0.0.1:1/x",
        "mysql://x/y",
        f"sqlite:///file:{damaged}?mode=ro&uri=true",
    ]
    numbers = ["0", "-1", "1e9", "nan", "inf", "abc", "", "9" * 5000, "99999999999999999999", "-0.5"]
    inputs = [str(tmp_path / name) for name in ("body.json", "g.json", "p.json")]
    return {
        "body": (["spider", "gecko", *inputs], ["octopus", *paths]),
        "out": (
            [str(out / f"o{suffix}") for suffix in (".json", ".csv", ".png", ".xml")],
            [str(out / "o"), *paths],
        ),
        "dir": ([str(out / "d")], [str(tmp_path / "body.json"), "/proc/x", *paths]),
        "bad_dir": ([], [str(tmp_path / "body.json"), "/proc/x", "a" * 300, "", str(tmp_path / "g.json/x")]),
        "traj": (
            [str(PAPER_DATA)],
            [str(tmp_path / "folder"), str(tmp_path / "missing"), str(tmp_path / "g.json")],
        ),
        "db": ([good_db], [str(tmp_path / "none.db"), *dbs]),
        "bad_db": ([], dbs),
        "number": (["1", "2", "0.3"], numbers),
        "gain": (["0", "0.05", "-0.05"], numbers),
        "duration": (["0.2", "0.4"], ["1e9", "3600.2", "0.3", *numbers]),
        "name": (["tiny", "study"], ["nope", "a b", "x" * 200, *numbers]),
        "choice": (
            ["paper", "default", "continuous", "paper-code", "sine", "cpg", "raw", "numeric"],
            ["fast", ""],
        ),
        "config": (
            [],
            [str(tmp_path / "job.toml"), str(tmp_path / "bad.json"), str(tmp_path / "missing.toml")],
        ),
    }


#: Command -> (positional kinds, {option: value kind}): None for a flag, "!" marks a required one (a
#: word alone, e.g. ``plot fitness``). Heavy commands only get stores (``bad_db``) and folders
#: (``bad_dir``) that are refused, so
#: that every case stays fast.
_GRAMMAR: dict[str, tuple[list[str], dict[str, str | None]]] = {
    "measures": (["body"], {"--paper": None}),
    "develop": (["body"], {"--out": "out!", "--out-body": "out"}),
    "random-genome": ([], {"--seed": "number!", "--out": "out!"}),
    "export-mjcf": (["body"], {"--out": "out!", "--physics": "choice"}),
    "draw": (["body"], {"--out": "out!", "--title": "name"}),
    "simulate": (
        ["body"],
        {
            "--out": "out!",
            "--duration": "duration!",
            "--controller": "choice",
            "--gain": "gain",
            "--input-joint": "number",
            "--physics": "choice",
            "--dynamics": "choice",
            "--seed": "number",
        },
    ),
    "cpg-demo": (
        [],
        {
            "--out-csv": "out!",
            "--duration": "number",
            "--dt": "number",
            "--omega": "number",
            "--dynamics": "choice",
            "--t-on": "number",
        },
    ),
    "cpg-sweep": ([], {"--out-png": "out!", "--points": "number", "--s-max": "number"}),
    "cascade": (["traj"], {"--bootstrap": "number!", "--encoding": "choice", "--seed": "number"}),
    "select": (
        [],
        {
            "--db": "db!",
            "--experiment": "name!",
            "--n": "number",
            "--top": "number",
            "--min-distance": "number",
            "--scaling": "choice",
            "--measures": "name",
        },
    ),
    "plot": ([], {"fitness": "!", "--db": "db!", "--out": "out!", "--experiment": "name"}),
    "unlock": ([], {"--db": "db!", "--experiment": "name!"}),
    "evolve": (
        [],
        {
            "--preset": "name!",
            "--db": "bad_db!",
            "--seed": "number",
            "--generations": "number",
            "--resume": None,
            "--workers": "number",
        },
    ),
    "paper": (
        [],
        {
            "--preset": "name",
            "--config": "config",
            "--out": "bad_dir!",
            "--seed": "number",
            "--physics": "choice",
        },
    ),
    "steer": ([], {"--db": "bad_db!", "--experiment": "name!", "--gains": "gain", "--duration": "duration"}),
    "report": ([], {"--db": "bad_db!", "--out": "dir!"}),
    "presets": ([], {}),
    "bodies": ([], {}),
}


def _argv_cases(values: dict[str, tuple[list[str], list[str]]], rng: np.random.Generator) -> list[list[str]]:
    """Command lines: a command, its positionals and a random subset of its options, every value good
    but one or two (some none); now and then an unknown option or a missing value; a few oddities."""

    def pick(kind: str, bad: bool) -> str:
        good, wrong = values[kind]
        pool = wrong if bad or not good else good
        return pool[int(rng.integers(len(pool)))]

    cases: list[list[str]] = [[], ["--version"], ["nosuch"], ["simulate", "--help"], ["-x"]]
    commands = sorted(_GRAMMAR)
    while len(cases) < ARGV_CASES:
        command = commands[int(rng.integers(len(commands)))]
        positionals, options = _GRAMMAR[command]
        chosen = [o for o, kind in options.items() if rng.random() < (0.95 if kind and "!" in kind else 0.5)]
        slots = len(positionals) + len(chosen)
        bad = (
            set(rng.choice(slots, size=min(slots, int(rng.integers(3))), replace=False).tolist())
            if slots
            else set()
        )
        argv = [command]
        for k, kind in enumerate(positionals):
            argv.append(pick(kind, k in bad))
        for k, option in enumerate(chosen, start=len(positionals)):
            kind = (options[option] or "").rstrip("!")
            argv += [option] if not kind else [option, pick(kind, k in bad)]
        if command in ("simulate", "cpg-demo") and "--duration" not in argv:
            argv += ["--duration", "0.2"]  # a valid run of the default 30 s would be slow
        if command == "cascade" and "--bootstrap" not in argv:
            argv += ["--bootstrap", "5"]
        if rng.random() < 0.1:
            argv.insert(
                int(rng.integers(1, len(argv) + 1)), ["--nope", "--out", "-", "--db"][int(rng.integers(4))]
            )
        cases.append(argv)
    return cases


def test_command_lines_with_good_and_bad_values_never_end_in_a_traceback(inputs, monkeypatch):
    out = Path(inputs["out"][0][0]).parent
    monkeypatch.chdir(out)  # a relative output lands where the check sees it
    problems = []
    for argv in _argv_cases(inputs, np.random.default_rng(SEED + 2)):
        before = sorted(out.rglob("*"))
        case = _Case(argv)
        problem = case.problem()
        if problem is None and case.code == 2 and sorted(out.rglob("*")) != before:
            problem = "exit 2 but wrote into out/"
        if problem:
            problems.append(f"{argv}: {problem}")
    assert not problems, f"{len(problems)} of {ARGV_CASES} lines (seed {SEED}):\n" + "\n".join(problems[:5])


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "spider", "--duration", "1e9", "--out", "o.csv"],
        ["video", "spider", "--duration", "1e9", "--out", "o.mp4"],
        ["cpg-demo", "--duration", "1e9", "--dt", "1e-6", "--out-csv", "c.csv"],
        ["evolve", "--preset", "tiny", "--db", "e.sqlite", "--seed", "99999999999999999999"],
        ["draw", "spider", "--out", "."],
        ["measures", "bad.json"],
    ],
)
def test_real_processes_exit_2_with_one_error_line_and_write_nothing(tmp_path, argv):
    (tmp_path / "bad.json").write_bytes(b"\xff")
    program = "import sys; from morphevo.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-c", program, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]
