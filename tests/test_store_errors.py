"""Database failures: read-only, damaged, full disk, concurrent writers. Each is one clear ``error:`` line
naming the store and what to do, exit 2, and leaves what was committed whole; a second writer of one
experiment is refused (SQLite and PostgreSQL, two real processes), a stale lock is cleared."""

import datetime
import json
import os
import resource
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import sqlalchemy
from sqlalchemy import event

from morphevo.cli import main
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.store.db import open_store
from morphevo.store.schema import WriterLock
from tests.conftest import committed_generations, digest, result_rows

_MAIN = [sys.executable, "-c", "import sys; from morphevo.cli import main; sys.exit(main(sys.argv[1:]))"]
SEED = 4
GENERATIONS = 12


#: The ``tiny`` preset with 0.2-s evaluations (a third of its cost), as a settings file.
FAST = preset("tiny").replace(duration=0.2)
_CONFIG: dict[str, str] = {}


@pytest.fixture(scope="module", autouse=True)
def fast_config(tmp_path_factory):
    """Write ``FAST`` as the settings file every command line here names."""
    path = tmp_path_factory.mktemp("config") / "fast.toml"
    path.write_text("".join(f"{k} = {json.dumps(v)}\n" for k, v in FAST.to_dict().items() if v is not None))
    _CONFIG["path"] = str(path)


def _argv(db, generations: int = GENERATIONS, *extra: str) -> list[str]:
    config = ["--config", _CONFIG["path"], "--quiet", "--db", str(db), "--seed", str(SEED)]
    return ["evolve", *config, "--workers", "1", "--generations", str(generations), *extra]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run every interrupted one must end as (its result rows)."""
    path = tmp_path_factory.mktemp("reference") / "reference.sqlite"
    with ThreadPoolExecutor(2) as threads:
        settings = FAST.replace(generations=GENERATIONS)
        run_experiment(settings, str(path), seed=SEED, executor=threads, progress=False)
    return path


def _lock_rows(path) -> list[tuple]:
    with sqlite3.connect(path) as connection:
        return connection.execute("select experiment, host, pid from writer_lock").fetchall()


def test_a_read_only_store_is_refused_naming_it_and_left_as_it_was(reference, tmp_path, capsys):
    path = shutil.copyfile(reference, tmp_path / "ro.sqlite")
    before = digest(path)
    read_only = f"sqlite:///file:{path}?mode=ro&uri=true"
    commands = [
        [*_argv(read_only), "--name", "other"],
        _argv(read_only, GENERATIONS, "--resume"),
        ["select", "--db", read_only, "--experiment", "tiny", "--n", "2"],
    ]
    for argv in commands:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path} is read-only: make it writable, or work on a writable copy"), (
            err
        )
        assert "attempt to write a readonly database" in err and err.count("\n") == 1
    assert (
        main(["plot", "fitness", "--db", read_only, "--out", str(tmp_path / "f.png")]) == 0
    )  # reading works
    assert digest(path) == before and not (tmp_path / "file:").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes files whatever their mode (CI runs as a user)")
def test_a_read_only_file_is_refused(reference, tmp_path, capsys):
    path = shutil.copyfile(reference, tmp_path / "ro.sqlite")
    path.chmod(0o444)
    assert main(["select", "--db", str(path), "--experiment", "tiny"]) == 2
    assert capsys.readouterr().err.startswith(f"error: {path} is read-only")


def test_a_damaged_store_with_an_intact_header_is_refused_by_every_command(reference, tmp_path, capsys):
    path = shutil.copyfile(reference, tmp_path / "bad.sqlite")
    size = path.stat().st_size
    with path.open("r+b") as f:  # every page but the first (the header and the schema) overwritten
        f.seek(4096)
        f.write((bytes(range(256)) * (size // 256))[: size - 4096])
    before = digest(path)
    for argv in (
        _argv(path, GENERATIONS, "--resume"),
        ["select", "--db", str(path), "--experiment", "tiny"],
        ["plot", "fitness", "--db", str(path), "--out", str(tmp_path / "f.png")],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: {path} is damaged: nothing more was written to it; restore it"), err
        assert f"sqlite3 {path} .recover" in err and "(database disk image is malformed)" in err
    assert digest(path) == before


def test_a_full_database_keeps_whole_generations_and_the_same_command_continues(reference, tmp_path, capsys):
    """SQLite's own "database or disk is full" (SQLITE_FULL), made real by a page limit 8 pages above
    the empty store's (``PRAGMA max_page_count`` on every connection), then lifted."""
    path = tmp_path / "full.sqlite"
    open_store(path).close()
    with sqlite3.connect(path) as connection:
        pages = connection.execute("pragma page_count").fetchone()[0]

    def page_limit(connection, _record):
        connection.execute(f"PRAGMA max_page_count = {pages + 8}")

    event.listen(sqlalchemy.engine.Engine, "connect", page_limit)
    try:
        argv = _argv(path)
        assert main(argv) == 2
    finally:
        event.remove(sqlalchemy.engine.Engine, "connect", page_limit)
    err = capsys.readouterr().err
    assert err.startswith(f"error: the disk holding {path} is full: what was committed before is kept")
    assert err.rstrip().endswith(f"then continue with: morphevo {' '.join(argv)} --resume")
    assert 0 < committed_generations(path) < 2 * (GENERATIONS + 1)
    assert _lock_rows(path) == []
    assert main([*argv, "--resume"]) == 0
    assert result_rows(path) == result_rows(reference)


def test_a_file_size_limit_mid_run_is_a_clear_error_and_resumes(reference, tmp_path):
    """A real write failure (EFBIG: the process may not grow a file 40 kB beyond the empty store,
    ``RLIMIT_FSIZE``, as a small disk would refuse), in a process of its own."""
    path = tmp_path / "small.sqlite"
    open_store(path).close()
    limit = path.stat().st_size + 40_000

    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    argv = _argv(path, 20)
    limited = subprocess.run(
        [*_MAIN, *argv], preexec_fn=small_files, capture_output=True, text=True, timeout=300
    )
    assert limited.returncode == 2, limited.stderr
    assert (
        limited.stderr.startswith(f"error: could not write {path} (the disk may be full")
        and "Traceback" not in limited.stderr
    )
    with sqlite3.connect(path) as connection:
        assert connection.execute("pragma integrity_check").fetchone() == ("ok",)
    assert 0 < committed_generations(path) < 2 * 21
    resumed = subprocess.run([*_MAIN, *argv, "--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert committed_generations(path) == 2 * 21


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen([*_MAIN, *argv], stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for_a_commit(process: subprocess.Popen, path) -> None:
    deadline = time.monotonic() + 120
    while committed_generations(path) == 0 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert process.poll() is None, process.stderr.read()


def _refused_by(refused: subprocess.CompletedProcess | tuple[int, str], writer: int, store: str) -> None:
    """``refused`` (a finished process, or its exit code and stderr) was refused by the ``writer``."""
    code, stderr = (refused.returncode, refused.stderr) if not isinstance(refused, tuple) else refused
    assert code == 2 and "Traceback" not in stderr, stderr
    expected = f"error: experiment 'tiny' in {store} is being written by `morphevo evolve"
    assert stderr.startswith(expected), stderr
    assert f"(process {writer} on " in stderr and "wait for that one to finish" in stderr, stderr


def _interrupt(writer: subprocess.Popen) -> None:
    """Ctrl-C the writer: it stops cleanly and releases its lock."""
    os.killpg(writer.pid, signal.SIGINT)
    _, stderr = writer.communicate(timeout=60)
    assert writer.returncode == 130 and "to continue, run: morphevo evolve" in stderr, stderr


def test_one_writer_per_experiment_on_sqlite_two_processes_creating_it_and_a_third_resuming(tmp_path):
    """Two processes create one experiment at the same moment: one writes, the other is refused; while
    the writer runs, a third ``--resume`` and a ``select`` are refused too; Ctrl-C frees the lock."""
    path = tmp_path / "two.sqlite"
    both = [_start(_argv(path, 200)) for _ in range(2)]
    deadline = time.monotonic() + 120
    while all(p.poll() is None for p in both) and time.monotonic() < deadline:
        time.sleep(0.02)
    loser = next(p for p in both if p.poll() is not None)
    writer = next(p for p in both if p is not loser)
    _refused_by((loser.returncode, loser.stderr.read()), writer.pid, str(path))
    _wait_for_a_commit(writer, path)
    resume = subprocess.run(
        [*_MAIN, *_argv(path, 200, "--resume")], capture_output=True, text=True, timeout=120
    )
    select = [*_MAIN, "select", "--db", str(path), "--experiment", "tiny"]
    chosen = subprocess.run(select, capture_output=True, text=True, timeout=120)
    assert writer.poll() is None, "the writer was still running"
    for refused in (resume, chosen):
        _refused_by(refused, writer.pid, str(path))
    _interrupt(writer)
    assert _lock_rows(path) == [] and committed_generations(path) > 0


def test_a_killed_writer_leaves_a_stale_lock_that_the_next_run_clears(reference, tmp_path):
    path = tmp_path / "killed.sqlite"
    process = _start(_argv(path))
    _wait_for_a_commit(process, path)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert [pid for *_, pid in _lock_rows(path)] == [process.pid]
    assert main(_argv(path, GENERATIONS, "--resume")) == 0
    assert result_rows(path) == result_rows(reference) and _lock_rows(path) == []


def test_a_lock_held_from_another_machine_is_cleared_by_unlock(reference, tmp_path, capsys):
    path = shutil.copyfile(reference, tmp_path / "held.sqlite")
    store = open_store(path, create=False)
    with store.engine.begin() as connection:
        since = datetime.datetime(2025, 1, 2, 3, 4, 5, tzinfo=datetime.UTC)
        row = {
            "experiment": "tiny",
            "token": "x",
            "host": "node-7",
            "pid": 1234,
            "command": "morphevo evolve",
            "since": since,
        }
        connection.execute(sqlalchemy.insert(WriterLock).values(row))
    store.close()
    before = digest(path)
    assert main(["select", "--db", str(path), "--experiment", "tiny"]) == 2
    err = capsys.readouterr().err
    assert "being written by `morphevo evolve` (process 1234 on node-7, since 2025-01-02 03:04:05 UTC)" in err
    assert f"clear its lock with: morphevo unlock --db {path} --experiment tiny" in err
    assert digest(path) == before
    assert main(["unlock", "--db", str(path), "--experiment", "tiny"]) == 0
    assert (
        "cleared the lock of experiment 'tiny' held by `morphevo evolve` (process 1234"
        in capsys.readouterr().out
    )
    assert main(["select", "--db", str(path), "--experiment", "tiny", "--n", "2"]) == 0
    assert main(["unlock", "--db", str(path), "--experiment", "tiny"]) == 0
    assert "was not locked" in capsys.readouterr().out


def _count(engine, table: str) -> int:
    """Rows in ``table`` of a PostgreSQL store another process may still be creating (0 before)."""
    try:
        with engine.connect() as connection:
            return connection.execute(sqlalchemy.text(f"select count(*) from {table}")).scalar()
    except sqlalchemy.exc.ProgrammingError:  # the table does not exist yet
        return 0


def test_a_second_writer_of_one_experiment_is_refused_on_postgresql(postgres_url):
    engine = sqlalchemy.create_engine(postgres_url)
    writer = _start(_argv(postgres_url, 200))
    try:
        deadline = time.monotonic() + 120
        while not _count(engine, "generation") and writer.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        resume = [*_MAIN, *_argv(postgres_url, 200, "--resume")]
        refused = subprocess.run(resume, capture_output=True, text=True, timeout=120)
        assert writer.poll() is None, "the writer was still running"
        shown = sqlalchemy.make_url(postgres_url).render_as_string(hide_password=True)
        _refused_by(refused, writer.pid, shown)
        _interrupt(writer)
        assert _count(engine, "writer_lock") == 0 and _count(engine, "generation") > 0
    finally:
        engine.dispose()
