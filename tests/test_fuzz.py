"""Fuzzing: mutated body files, genome and phenotype files, and command lines never end in a traceback;
and the limits (docs/limits.md) hold for every sub-command: numbers at the float limits in arguments
and in file fields, special files as inputs, unwritable outputs.

Every case runs ``morphevo.cli.main`` in this process (a few run as real processes) under a deadline of
``HANG_SECONDS``: it must exit 0, or 2 with stderr starting ``error:`` (1 only for a simulation that
failed, which says so), and a case that exits 2 writes nothing and leaves its store as it was. The
mutations come from one seeded ``numpy.random.Generator``, so a failure names a case that can be
replayed: ``_body_cases(seed)[k]`` and so on, with ``seed`` the ``SEED`` it ran with; the limit cases
are fixed lists (every option that takes a number, every input and output of every command), and each
class prints its count of cases (``pytest -s``).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from morphevo.body.io import body_to_json, standard_body, standard_body_names
from morphevo.cli import build_parser, main
from morphevo.evolve.settings import preset
from morphevo.genome.genome import develop, random_genome, tree_genome
from morphevo.genome.phenotype import phenotype_to_dict
from morphevo.genome.serialize import genome_to_json
from tests.conftest import (
    PAPER_DATA,
    chosen_store,
    copy_store,
    digest,
    steered_store,
    tiny_store,
    write_synthetic_folder,
)

#: The seed of every case; set ``MORPHEVO_FUZZ_SEED`` to explore others (a failure names its seed).
SEED = int(os.environ.get("MORPHEVO_FUZZ_SEED", "20240514"))
BODY_CASES = 2000
GENOME_CASES = 600
ARGV_CASES = 800
#: A case still running after this many seconds is a hang (every computation ends in a bounded time).
HANG_SECONDS = 20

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
    trees = [
        tree_genome(standard_body(n), np.random.default_rng(7), with_channel=True) for n in ("gecko", "snake")
    ]
    texts = [genome_to_json(g) for g in (*genomes, *trees)]
    texts += [json.dumps(phenotype_to_dict(*develop(g))) for g in genomes[:2]]
    return _mutated(texts, GENOME_CASES, rng)


class _Hang(BaseException):
    """A case ran past ``HANG_SECONDS``."""


@contextlib.contextmanager
def _deadline(seconds: float) -> Iterator[None]:
    """Raise ``_Hang`` in this (the main) thread after ``seconds`` of wall time; a timer set before
    (pytest-timeout's) is set again afterwards with what is left of it."""

    def expire(signum, frame):
        raise _Hang

    previous = signal.signal(signal.SIGALRM, expire)
    outer, _ = signal.setitimer(signal.ITIMER_REAL, seconds)
    started = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(outer - (time.monotonic() - started), 0.001))


class _Case:
    """One command line run in this process under a deadline of ``HANG_SECONDS``: exit code, stderr,
    and the traceback if one escaped (or the hang)."""

    def __init__(self, argv: list[str]) -> None:
        self.argv = argv
        out, err = io.StringIO(), io.StringIO()
        self.trace, self.hung = "", False
        try:
            with _deadline(HANG_SECONDS), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                self.code = main(argv)
        except SystemExit as exc:  # --help and --version
            self.code = exc.code
        except _Hang:
            self.code, self.hung = None, True
        except BaseException:  # what the fuzzing looks for
            self.code, self.trace = None, traceback.format_exc()
        self.err = err.getvalue()

    def problem(self) -> str | None:
        """Why this case breaks the rule, or None."""
        if self.hung:
            return f"hang: still running after {HANG_SECONDS} s"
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
        ["cpg-sweep", "--out-png", "s.png", "--omega", "1e308"],
        ["measures", "/dev/zero"],
        ["simulate", "slow.json", "--duration", "1", "--out", "t.csv"],
    ],
)
def test_real_processes_exit_2_with_one_error_line_and_write_nothing(tmp_path, argv):
    (tmp_path / "bad.json").write_bytes(b"\xff")
    body, brain = develop(random_genome(np.random.default_rng(3)))
    slow = phenotype_to_dict(body, brain)  # 10^10 RK4 substeps per second were asked for
    (tmp_path / "slow.json").write_text(json.dumps(slow | {"brain": slow["brain"] | {"max_step": 1e-12}}))
    program = "import sys; from morphevo.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-c", program, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "slow.json"]


# --- the limits: numbers at the float limits, special files, unwritable outputs (docs/limits.md) ---------

#: Numbers at the float limits as a person types them: the largest and smallest floats, the smallest
#: normal one, subnormals, whole numbers beyond any float, NaN and the infinities.
LIMIT_NUMBERS = [
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "-5e-324",
    "2.2250738585072014e-308",
    "1e-310",
    "9" * 400,
    "-" + "9" * 400,
    "nan",
    "inf",
    "-inf",
    "1e999",
]
#: The same as a JSON file writes them (whole numbers of the most digits a file may hold).
JSON_NUMBERS = [
    *("1e308", "-1e308", "1.7976931348623157e308", "5e-324", "-5e-324", "2.2250738585072014e-308"),
    *("1e-310", "9" * 30, "-" + "9" * 30, "NaN", "Infinity", "-Infinity", "1e999"),
]
#: And as a TOML file (whole numbers of 64 bits at most).
TOML_NUMBERS = [
    *("1e308", "-1e308", "1.7976931348623157e308", "5e-324", "-5e-324", "2.2250738585072014e-308"),
    *("1e-310", "9223372036854775807", "-9223372036854775808", "nan", "inf", "-inf"),
]
#: What a person may name as an input file that is none: devices (one an endless stream), a FIFO
#: without a writer, a folder, a name longer than a file system takes.
SPECIAL_INPUTS = ["/dev/zero", "/dev/urandom", "/dev/null", "{fifo}", "{folder}", "{folder}/" + "n" * 300]
#: Output files nobody can write, root included: under /proc and /sys, below a file, a regular file of
#: /proc, a device, a FIFO, a folder, a name longer than a file system takes.
UNWRITABLE_FILES = [
    "{folder}/" + "n" * 300 + "{suffix}",
    "/proc/x{suffix}",
    "/proc/self/x{suffix}",
    "/proc/self/status",
    "/sys/x{suffix}",
    "{file}/x{suffix}",
    "/dev/null",
    "{fifo}",
    "{folder}",
]
#: Output folders nobody can write in, or that hold a special file a writer would block on, or whose
#: name is too long.
UNWRITABLE_FOLDERS = ["/proc/x", "/sys/x", "/proc/self/status", "{file}", "{file}/x", "/dev", "{piped}"]
UNWRITABLE_FOLDERS += ["{folder}/" + "n" * 300, "{folder}/new/" + "n" * 300 + "/deeper"]


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> dict[str, str]:
    """Real inputs every limit case may name: files, a FIFO, a folder (one holding a FIFO), a trajectory
    folder, the session's chosen and steered stores, an empty folder ``out`` that every case writes
    into and ``blocked``."""
    root = tmp_path_factory.mktemp("limits")
    genome = random_genome(np.random.default_rng(3))
    (root / "g.json").write_text(genome_to_json(genome))
    (root / "p.json").write_text(json.dumps(phenotype_to_dict(*develop(genome))))
    (root / "file").write_text("x")
    os.mkfifo(root / "fifo")
    (root / "folder").mkdir()
    (root / "piped").mkdir()
    os.mkfifo(root / "piped" / "report.html")
    write_synthetic_folder(root / "traj")
    (root / "out").mkdir()
    (root / "blocked" / "g.png").mkdir(parents=True)
    stores = {
        name: build(tmp_path_factory)
        for name, build in (("chosen", chosen_store), ("steered", steered_store))
    }
    return {
        "root": str(root),
        "out": str(root / "out"),
        "blocked": str(root / "blocked"),
        "g": str(root / "g.json"),
        "p": str(root / "p.json"),
        "file": str(root / "file"),
        "fifo": str(root / "fifo"),
        "folder": str(root / "folder"),
        "piped": str(root / "piped"),
        "traj": str(root / "traj"),
        "chosen": str(stores["chosen"]),
        "steered": str(stores["steered"]),
    }


def _read_only(path: Path) -> str:
    """An SQLite URL opening ``path`` read-only: a store nobody can write, root included."""
    return f"sqlite:///file:{path}?mode=ro&uri=true"


def _stores(argv: list[str], world: dict[str, str], folder: Path) -> tuple[list[str], dict[Path, str]]:
    """``argv`` with ``@chosen``, ``@steered`` as fresh copies of those stores (``@ro-...`` read-only ones),
    and each copy's digest, to see that a refused case left it as it was."""
    out, copies = [], {}
    for arg in argv:
        if arg.startswith("@"):
            source = world[arg.removeprefix("@").removeprefix("ro-")]
            path = copy_store(Path(source), folder, f"store{len(copies)}.db")
            copies[path] = digest(path)
            arg = _read_only(path) if arg.startswith("@ro-") else str(path)
        out.append(arg)
    return out, copies


def _limit_cases(kind: str, cases: list[list[str]], world: dict[str, str], tmp_path: Path) -> None:
    """Run each command line (``{name}`` filled from ``world``, ``@store`` a fresh copy) under the
    deadline: exit 0, 1 (a failed simulation) or 2 with an ``error:`` line, never a traceback or a hang;
    a refused case (2) writes nothing into ``out`` and leaves its stores as they were."""
    out = Path(world["out"])
    problems = []
    for case in cases:
        argv, copies = _stores([arg.format(**world) for arg in case], world, tmp_path)
        run = _Case(argv)
        problem = run.problem()
        if problem is None and run.code == 2:
            written = sorted(p.name for p in out.iterdir())
            changed = [str(path) for path, before in copies.items() if digest(path) != before]
            if written or changed:
                problem = f"exit 2 but wrote {written + changed}: {run.err.strip()}"
        if problem:
            problems.append(f"{argv}: {problem}")
        shutil.rmtree(out)
        out.mkdir()
        for path in copies:
            path.unlink()
    print(f"{kind}: {len(cases)} cases, {len(problems)} problems (tracebacks, hangs over {HANG_SECONDS} s)")
    assert not problems, f"{len(problems)} of {len(cases)} {kind} cases:\n" + "\n".join(problems[:5])


#: A short goto of a genome file, and a goto-eval of the study's experiment (its store to be added).
_GOTO = ["goto", "{g}", "--target", "1", "0", "--duration", "0.2", "--left-gain", "0.05"]
_GOTO_EVAL = [
    "goto-eval",
    "--experiment",
    "study",
    "--duration",
    "0.2",
    "--distance-duration",
    "0.2",
    "--quiet",
]
#: A cheap command line of every sub-command that takes a number; a limit case sets one option of it.
#: Commands that run long on good numbers get a store or output they are refused at, after the numbers
#: are checked (``@ro-...``: read-only; ``/proc/x``: an output folder nobody can write in; ``{blocked}``:
#: a folder where goto's picture g.png is a folder).
_NUMBER_BASES = {
    "simulate": ["simulate", "spider", "--duration", "0.2", "--out", "{out}/t.csv"],
    "video": [
        "video",
        "spider",
        "--duration",
        "0.2",
        "--width",
        "32",
        "--height",
        "24",
        "--out",
        "{out}/v.mp4",
    ],
    "view": ["view", "spider", "--duration", "0.2"],
    "draw": ["draw", "spider", "--render", "--width", "32", "--height", "24", "--out", "{out}/d.png"],
    "cpg-demo": ["cpg-demo", "--duration", "1", "--out-csv", "{out}/c.csv"],
    "cpg-sweep": ["cpg-sweep", "--points", "3", "--out-png", "{out}/s.png"],
    "cascade": ["cascade", "{traj}", "--bootstrap", "5"],
    "verdicts": ["verdicts", "{traj}"],
    "steering-figures": ["steering-figures", "{traj}", "--out", "/proc/x"],
    "select": ["select", "--db", "@chosen", "--experiment", "study", "--replace"],
    "steer": ["steer", "--db", "@chosen", "--experiment", "study", "--duration", "0.2", "--gains", "0"],
    "calibrate": ["calibrate", "--db", "@ro-steered", "--experiment", "study", "--quiet"],
    "goto": [*_GOTO, "--out", "{blocked}/g.csv"],
    "goto-eval": [*_GOTO_EVAL, "--db", "@ro-steered"],
    "evolve": ["evolve", "--preset", "tiny", "--db", "@ro-chosen", "--name", "other", "--quiet"],
    "paper": ["paper", "--preset", "tiny", "--out", "/proc/x", "--quiet"],
    "report": ["report", "--db", "@steered", "--out", "/proc/x", "--quiet"],
    "random-genome": ["random-genome", "--seed", "1", "--out", "{out}/g.json"],
    "develop": [
        "develop",
        "--db",
        "@chosen",
        "--experiment",
        "study",
        "--robot",
        "1",
        "--out-body",
        "{out}/b.json",
    ],
}


def _numeric_options() -> dict[str, list[tuple[str, int]]]:
    """Every sub-command's options that take numbers, with how many values each takes."""
    numeric = (int, float)
    found: dict[str, list[tuple[str, int]]] = {}
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, command in commands.items():
        for action in command._actions:
            kind = getattr(action.type, "__qualname__", "")
            takes_number = action.type in numeric or any(
                word in kind for word in ("float", "whole", "seed", "duration", "number", "int")
            )
            if action.option_strings and action.choices is None and takes_number:
                count = action.nargs if isinstance(action.nargs, int) else 1
                found.setdefault(name, []).append((action.option_strings[0], count))
    return found


def test_numbers_at_the_float_limits_in_arguments_are_refused_or_run(world, tmp_path):
    options = _numeric_options()
    assert set(options) <= set(_NUMBER_BASES), (
        f"add a cheap command line for {set(options) - set(_NUMBER_BASES)}"
    )
    cases = []
    for command, command_options in options.items():
        base = _NUMBER_BASES[command]
        for option, count in command_options:
            rest = list(base)
            if option in rest:  # the base's own value of this option gives way
                at = rest.index(option)
                del rest[at : at + 1 + count]
            for value in LIMIT_NUMBERS:
                cases.append([*rest, option, value, *["0"] * (count - 1)])
    _limit_cases("numbers in arguments", cases, world, tmp_path)


def _phenotype_fields() -> list[tuple[str, Callable[[dict, str], None]]]:
    """Where a number enters a phenotype file's brain: (name, put the number there)."""

    def put(key: str, shape: str) -> Callable[[dict, str], None]:
        def change(data: dict, number: str) -> None:
            brain = data["brain"]
            n = len(brain["weights"])
            marker = f"@{number}@"
            if shape == "scalar":
                brain[key] = marker
            elif shape == "vector":
                brain[key] = [marker] * n
            elif shape == "state":
                brain[key] = [[marker] * n, [0.1] * n]
            else:
                brain[key][0][0] = marker

        return change

    shapes = {"weights": "matrix", "omega": "vector", "amplitude": "vector", "initial_state": "state"}
    scalars = ("input_hinge", "sensory_gain", "steering_strength", "max_step")
    return [(key, put(key, shape)) for key, shape in shapes.items()] + [
        (k, put(k, "scalar")) for k in scalars
    ]


def _json_with(data: dict, number: str) -> str:
    """The JSON text of ``data`` with its marker ``"@number@"`` replaced by the number as written."""
    return json.dumps(data).replace(f'"@{number}@"', number)


def test_numbers_at_the_float_limits_in_file_fields_are_refused_or_run(world, tmp_path):
    root = Path(world["root"])
    phenotype = json.loads(Path(world["p"]).read_text())
    genome = json.loads(Path(world["g"]).read_text())
    cases = []
    for field, change in _phenotype_fields():
        for number in JSON_NUMBERS:
            data = copy.deepcopy(phenotype)
            change(data, number)
            path = root / f"p-{field}-{len(cases)}.json"
            path.write_text(_json_with(data, number))
            cases.append(["simulate", str(path), "--duration", "0.2", "--out", "{out}/t.csv"])
    places = {
        "gene": lambda g, m: g["body"]["genes"].__setitem__(0, m),
        "weight": lambda g, m: g["brain"]["links"][0].update(weight=m),
        "source": lambda g, m: g["brain"]["links"][0].update(source=m),
        "innovation": lambda g, m: g["brain"]["links"][0].update(innovation=m),
        "next_innovation": lambda g, m: g["brain"].update(next_innovation=m),
        "body rotation": lambda g, m: g.update(body=None),
    }
    for field, change in places.items():
        for number in JSON_NUMBERS:
            marker = f"@{number}@"
            if field == "body rotation":
                body = {"type": "core", "children": {"front": {"type": "hinge", "rotation": marker}}}
                text = _json_with(body, number)
            else:
                data = copy.deepcopy(genome)
                change(data, marker)
                text = _json_with(data, number)
            path = root / f"g-{len(cases)}.json"
            path.write_text(text)
            cases.append(["measures", str(path)])
    cases += _settings_cases(root) + _job_cases(root) + _trajectory_cases(root, Path(world["traj"]))
    _limit_cases("numbers in file fields", cases, world, tmp_path)


def _settings_cases(root: Path) -> list[list[str]]:
    """Each number of an evolution settings file at the float limits, and physics specs at them."""
    settings = preset("tiny").to_dict()
    numbers = [
        key
        for key, value in settings.items()
        if isinstance(value, int | float) and not isinstance(value, bool)
    ]
    numbers.append("fitness_statistic")
    tables = []
    for key in numbers:
        for number in TOML_NUMBERS:
            steering = key.startswith("fitness_")
            extra = {"fitness": "steerable", "duration": 10.0} if steering else {}
            tables.append({**settings, **extra, key: f"@{number}@"})
    specs = [f"RK4@{n}ms" for n in TOML_NUMBERS] + [f"RK4@1ms,iterations={n}" for n in TOML_NUMBERS]
    specs += [f"RK4@1ms,tolerance={n}" for n in TOML_NUMBERS]
    tables += [{**settings, "physics": spec} for spec in specs]
    cases = []
    for table in tables:
        lines = []
        for key, value in table.items():
            text = value[1:-1] if isinstance(value, str) and value.startswith("@") else json.dumps(value)
            lines.append(f"{key} = {text}")
        path = root / f"s-{len(cases)}.toml"
        path.write_text("\n".join(lines) + "\n")
        cases.append(["evolve", "--config", str(path), "--db", "@ro-chosen", "--name", "other", "--quiet"])
    return cases


_JOB = """name = "j"
seed = {seed}
timing_sample = {timing_sample}
[[experiments]]
label = "a"
evolution = "tiny"
overrides = {{ generations = {generations}, duration = {duration} }}
[selection]
n = {n}
top = {top}
min_distance = {min_distance}
[steering]
gains = [{gain}, 0.0, 0.05]
input_hinge = {input_hinge}
duration = {steering_duration}
replicates = {replicates}
[calibration]
magnitudes = [{magnitude}]
calibration_replicates = {calibration_replicates}
held_out_replicates = {held_out_replicates}
duration = {calibration_duration}
"""
_JOB_VALUES = {
    "seed": "1",
    "timing_sample": "0",
    "generations": "1",
    "duration": "0.2",
    "n": "2",
    "top": "3",
    "min_distance": "0.5",
    "gain": "-0.05",
    "input_hinge": "0",
    "steering_duration": "0.2",
    "replicates": "1",
    "magnitude": "0.05",
    "calibration_replicates": "2",
    "held_out_replicates": "1",
    "calibration_duration": "10.0",
}


def _job_cases(root: Path) -> list[list[str]]:
    """Each number of a job file at the float limits; the job's folder is refused after its settings."""
    cases = []
    for key in _JOB_VALUES:
        for number in TOML_NUMBERS:
            path = root / f"j-{len(cases)}.toml"
            path.write_text(_JOB.format(**{**_JOB_VALUES, key: number}))
            cases.append(["paper", "--config", str(path), "--out", "/proc/x", "--quiet"])
    return cases


def _trajectory_cases(root: Path, source: Path) -> list[list[str]]:
    """A trajectory folder with one number at the float limits: a cell of each kind of column, or the
    gain in a file's name; read by ``cascade`` and ``verdicts``."""
    cases = []
    first = sorted(source.iterdir())[0]
    header = first.read_text().splitlines()[0].split(",")
    for column in ("t", "x", "y", "theta", header[-1]):
        for number in LIMIT_NUMBERS:
            folder = shutil.copytree(source, root / f"traj-{len(cases)}")
            lines = (folder / first.name).read_text().splitlines()
            cells = lines[2].split(",")
            cells[header.index(column)] = number
            lines[2] = ",".join(cells)
            (folder / first.name).write_text("\n".join(lines) + "\n")
            cases += [["cascade", str(folder), "--bootstrap", "5"], ["verdicts", str(folder)]]
    robot, _, rest = first.name.split("_", 2)
    for number in [n for n in LIMIT_NUMBERS if len(n) < 100] + ["9" * 30]:  # a name has at most 255 bytes
        folder = shutil.copytree(source, root / f"traj-{len(cases)}")
        (folder / first.name).rename(folder / f"{robot}_{number}_{rest}")
        cases += [["cascade", str(folder), "--bootstrap", "5"], ["verdicts", str(folder)]]
    return cases


#: Every place a command reads a file or a store a person names (``{input}`` is the special file).
_INPUT_SLOTS = [
    ["measures", "{input}"],
    ["simulate", "{input}", "--duration", "0.2", "--out", "{out}/t.csv"],
    ["video", "{input}", "--duration", "0.2", "--out", "{out}/v.mp4"],
    ["draw", "{input}", "--out", "{out}/d.png"],
    ["export-mjcf", "{input}", "--out", "{out}/m.xml"],
    ["develop", "{input}", "--out", "{out}/p.json"],
    ["goto", "{input}", "--target", "1", "0", "--left-gain", "0.05", "--out", "{out}/g.csv"],
    ["goto", "{input}:study:1", "--target", "1", "0", "--out", "{out}/g.csv"],
    ["evolve", "--config", "{input}", "--db", "{out}/e.db"],
    ["paper", "--config", "{input}", "--out", "{out}/job"],
    ["cascade", "{input}"],
    ["verdicts", "{input}"],
    ["dose-response", "{input}"],
    ["steering-figures", "{input}", "--out", "{out}/f"],
    ["select", "--db", "{input}", "--experiment", "study"],
    ["steer", "--db", "{input}", "--experiment", "study"],
    ["calibrate", "--db", "{input}", "--experiment", "study"],
    ["goto-eval", "--db", "{input}", "--experiment", "study"],
    ["report", "--db", "{input}", "--out", "{out}/r"],
    ["plot", "fitness", "--db", "{input}", "--out", "{out}/f.png"],
    ["unlock", "--db", "{input}", "--experiment", "study"],
    ["evolve", "--preset", "tiny", "--db", "{input}"],
]


def test_special_files_as_inputs_are_refused_without_waiting(world, tmp_path):
    cases = [
        [arg.replace("{input}", special) for arg in slot]
        for slot in _INPUT_SLOTS
        for special in SPECIAL_INPUTS
    ]
    root = Path(world["root"])
    for k, make in enumerate(
        (os.mkfifo, lambda path: path.symlink_to("/dev/zero"), lambda path: path.mkdir())
    ):  # a trajectory folder with a FIFO, a link to a device or a folder in place of a file
        folder = shutil.copytree(world["traj"], root / f"special-traj-{k}")
        first = sorted(folder.iterdir())[0]
        first.unlink()
        make(first)
        for command in (["cascade"], ["verdicts"], ["dose-response"], ["steering-figures"]):
            extra = ["--out", "{out}/f"] if command == ["steering-figures"] else []
            cases.append([*command, str(folder), *extra])
    for name in ("job.json", "morphevo.sqlite"):  # a job folder whose record or store is a FIFO
        folder = root / f"special-job-{name}"
        folder.mkdir()
        os.mkfifo(folder / name)
        cases.append(["paper", "--preset", "tiny", "--out", str(folder), "--quiet"])
    _limit_cases("special files as inputs", cases, world, tmp_path)


#: Every output file of a command ({path}), with the suffix it needs.
_OUTPUT_FILES = [
    (".csv", ["simulate", "spider", "--duration", "0.2", "--out", "{path}"]),
    (".mp4", ["video", "spider", "--duration", "0.2", "--out", "{path}"]),
    (".png", ["draw", "spider", "--out", "{path}"]),
    (".png", ["draw", "spider", "--render", "--out", "{path}"]),
    (".xml", ["export-mjcf", "spider", "--out", "{path}"]),
    (".csv", ["cpg-demo", "--duration", "1", "--out-csv", "{path}"]),
    (".png", ["cpg-demo", "--duration", "1", "--out-csv", "{out}/c.csv", "--out-png", "{path}"]),
    (".png", ["cpg-sweep", "--points", "3", "--out-png", "{path}"]),
    (".csv", ["cpg-sweep", "--points", "3", "--out-png", "{out}/s.png", "--out-csv", "{path}"]),
    (".json", ["random-genome", "--seed", "1", "--out", "{path}"]),
    (".json", ["develop", "{g}", "--out", "{path}"]),
    (".json", ["develop", "{g}", "--out", "{out}/p.json", "--out-body", "{path}"]),
    (".png", ["plot", "fitness", "--db", "@steered", "--out", "{path}"]),
    (".png", ["dose-response", "{traj}", "--out", "{path}"]),
    (
        ".csv",
        [*_GOTO, "--out", "{path}"],
    ),
    (".mp4", [*_GOTO, "--out", "{out}/g.csv", "--video", "{path}"]),
    (".db", ["evolve", "--preset", "tiny", "--db", "{path}", "--quiet"]),
]
#: Every output folder of a command ({path}).
_OUTPUT_FOLDERS = [
    ["steering-figures", "{traj}", "--out", "{path}"],
    ["report", "--db", "@steered", "--out", "{path}", "--quiet"],
    [
        "steer",
        "--db",
        "@chosen",
        "--experiment",
        "study",
        "--duration",
        "0.2",
        "--gains",
        "0",
        "--export",
        "{path}",
    ],
    ["paper", "--preset", "tiny", "--out", "{path}", "--quiet"],
]
#: Commands that store their work, each on a store nobody can write.
_READ_ONLY_STORES = [
    ["steer", "--db", "@ro-chosen", "--experiment", "study", "--duration", "0.2", "--gains", "0"],
    ["calibrate", "--db", "@ro-steered", "--experiment", "study", "--quiet"],
    [*_GOTO_EVAL, "--db", "@ro-steered", "--input-joint", "0", "--left-gain", "0.05", "--replicates", "1"],
    ["select", "--db", "@ro-chosen", "--experiment", "study", "--replace"],
    ["unlock", "--db", "@ro-chosen", "--experiment", "study"],
    ["evolve", "--preset", "tiny", "--db", "@ro-chosen", "--name", "other", "--quiet"],
    ["evolve", "--preset", "tiny", "--db", "@ro-steered", "--name", "study", "--resume", "--quiet"],
]


def test_unwritable_outputs_are_refused_before_any_work(world, tmp_path):
    unwritable_files, unwritable_folders = list(UNWRITABLE_FILES), list(UNWRITABLE_FOLDERS)
    if os.geteuid() != 0:  # a folder without write permission stops every user but root
        locked = Path(world["root"]) / "locked"
        locked.mkdir(exist_ok=True)
        locked.chmod(0o555)
        unwritable_files.append(f"{locked}/x{{suffix}}")
        unwritable_folders.append(f"{locked}/x")
    cases = []
    for suffix, command in _OUTPUT_FILES:
        for path in unwritable_files:
            target = path.format(
                suffix=suffix, file=world["file"], fifo=world["fifo"], folder=world["folder"]
            )
            cases.append([arg.replace("{path}", target) for arg in command])
    for command in _OUTPUT_FOLDERS:
        for path in unwritable_folders:
            target = path.format(file=world["file"], piped=world["piped"], folder=world["folder"])
            cases.append([arg.replace("{path}", target) for arg in command])
    _limit_cases("unwritable outputs", cases + _READ_ONLY_STORES, world, tmp_path)
