"""Open a store (an SQLite file by path, or any SQLAlchemy URL, e.g. PostgreSQL); the queries the rest needs.

``open_store`` checks everything before it writes: a path that is a folder or a file that is not an
SQLite database, an unknown driver, an unreachable server, or a database that already holds other
tables is a ``MorphevoError`` and the data are left as they were.

Once open, a failure of the database itself (read-only, damaged, disk full, locked, a lost server, a
row another process wrote at the same moment) is a ``StoreError`` naming the store and what to do,
raised by the engine's ``handle_error`` event wherever the statement ran; the transaction it broke is
rolled back, so what was committed before stays whole.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import (
    URL,
    Engine,
    ExceptionContext,
    Table,
    create_engine,
    event,
    false,
    func,
    inspect,
    make_url,
    select,
    update,
)
from sqlalchemy.exc import (
    ArgumentError,
    IntegrityError,
    NoSuchModuleError,
    OperationalError,
    ProgrammingError,
    SQLAlchemyError,
)
from sqlalchemy.orm import Session, joinedload, sessionmaker

from morphevo.errors import MorphevoError
from morphevo.files import check_output, read_head
from morphevo.store.migrate import exclusive, migrate
from morphevo.store.schema import (
    Base,
    Experiment,
    Generation,
    Individual,
    PopulationMember,
    Repetition,
    SchemaVersion,
)

_SQLITE_HEADER = b"SQLite format 3\x00"
#: Seconds SQLite waits for another process's write before ``database is locked``.
SQLITE_TIMEOUT = 60.0
#: Execution option: a unique-key conflict is expected (``store.lock``), not a store error.
CONFLICT_EXPECTED = "morphevo_conflict_expected"


class StoreError(MorphevoError):
    """The database failed (read-only, damaged, full, locked, unreachable); the message says what to do.

    ``resumable``: the committed work is whole and the same command continues it once the cause is gone.
    """

    def __init__(self, message: str, resumable: bool = False) -> None:
        super().__init__(message)
        self.resumable = resumable


def _problem(exc: BaseException, backend: str) -> str | None:
    """What went wrong with the database, by SQLite's error name or PostgreSQL's SQLSTATE."""
    name = getattr(exc, "sqlite_errorname", "") or ""
    state = getattr(exc, "sqlstate", None) or ""
    checks = (
        ("read-only", name.startswith("SQLITE_READONLY") or state in ("25006", "42501")),
        ("damaged", name.startswith(("SQLITE_CORRUPT", "SQLITE_NOTADB")) or state in ("XX001", "XX002")),
        ("full", name == "SQLITE_FULL" or state.startswith("53")),
        ("io", name.startswith("SQLITE_IOERR")),
        ("locked", name.startswith("SQLITE_BUSY") or state in ("55P03", "40P01")),
        ("cannot open", name.startswith("SQLITE_CANTOPEN")),
        ("conflict", name.startswith("SQLITE_CONSTRAINT") or state == "23505"),
        ("connection", backend == "postgresql" and (state.startswith(("08", "57P")) or not state)),
    )
    return next((problem for problem, applies in checks if applies), None)


def _advice(problem: str, shown: str, file: str | None) -> tuple[str, bool]:
    """The sentence for a problem with the store ``shown`` (an SQLite ``file`` or None), and whether the
    same command continues once its cause is gone."""
    copy = f"cp {file} copy.sqlite" if file else "a copy"
    advice = {
        "read-only": (
            f"{shown} is read-only: make it writable, or work on a writable copy ({copy}); commands that "
            "only read a store (report, plot, verdicts) work on a read-only one",
            False,
        ),
        "damaged": (
            f"{shown} is damaged: nothing more was written to it; restore it from a backup"
            + (
                f", or save what is intact with `sqlite3 {file} .recover | sqlite3 recovered.sqlite`"
                if file
                else ""
            ),
            False,
        ),
        "full": (
            f"the disk holding {shown} is full: what was committed before is kept; free some space",
            True,
        ),
        "io": (
            f"could not write {shown} (the disk may be full, failing, or past a file-size limit): what was "
            "committed before is kept",
            True,
        ),
        "locked": (
            f"{shown} stayed locked by another process for {SQLITE_TIMEOUT:g} s: wait for it to finish",
            True,
        ),
        "cannot open": (
            f"cannot open {shown}: its folder must exist and be writable (SQLite writes a journal beside it)",
            False,
        ),
        "conflict": (
            f"another process wrote the same rows to {shown} at the same moment: run one writer per "
            "experiment; this command's last step was not kept",
            False,
        ),
        "connection": (f"lost the database server of {shown}: what was committed before is kept", True),
    }
    return advice[problem]


def _translate_errors(backend: str, shown: str, file: str | None) -> Callable[[ExceptionContext], None]:
    """A ``handle_error`` listener raising a ``StoreError`` in place of the database failures it knows."""

    def translate(context: ExceptionContext) -> None:
        original = context.original_exception
        problem = _problem(original, backend)
        if problem is None or not isinstance(context.sqlalchemy_exception, SQLAlchemyError):
            return
        if problem == "connection" and not isinstance(context.sqlalchemy_exception, OperationalError):
            return
        expected = context.connection is not None and context.connection.get_execution_options().get(
            CONFLICT_EXPECTED
        )
        ddl = context.execution_context is not None and context.execution_context.isddl
        if problem == "conflict" and (
            expected or ddl or not isinstance(context.sqlalchemy_exception, IntegrityError)
        ):
            return
        if problem == "connection" and context.connection is None:  # connecting, not connected
            message, resumable = f"cannot open database {shown}: its server cannot be reached", True
        else:
            message, resumable = _advice(problem, shown, file)
        reason = str(original).strip().splitlines()[0] if str(original).strip() else type(original).__name__
        raise StoreError(f"{message} ({reason})", resumable) from None

    return translate


@dataclass(frozen=True)
class Store:
    """An open database: ``engine`` and ``session`` (a ``sessionmaker``); ``url`` is printable."""

    engine: Engine
    session: sessionmaker[Session]
    url: str

    def close(self) -> None:
        """Release the engine's connections."""
        self.engine.dispose()

    @contextlib.contextmanager
    def transaction(self) -> Iterator[Session]:
        """A session whose block is one transaction, committed at its end (rolled back on an error),
        with Ctrl-C held until the commit is through (``held_interrupts``)."""
        with held_interrupts(), self.session() as session, session.begin():
            yield session


@contextlib.contextmanager
def held_interrupts() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) while the block runs and raise it (``KeyboardInterrupt``) once it is done.

    An interrupt inside SQLAlchemy's flush or commit leaves the transaction half closed: its rollback
    raises "This transaction is closed" instead of the interrupt, and SQLite's write lock stays with
    the lost connection, so releasing the writer's lock then waits out the busy timeout. Only the main
    thread receives signals; elsewhere, and where SIGINT is ignored, the block runs as it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received and callable(previous):
            previous(signal.SIGINT, None)  # Python's own handler raises KeyboardInterrupt
        elif received and previous == signal.SIG_DFL:
            signal.raise_signal(signal.SIGINT)


def database_url(url_or_path: str | Path) -> URL:
    """The SQLAlchemy URL of a URL string, or of an SQLite file given by path."""
    text = str(url_or_path)
    if "://" not in text:
        return URL.create("sqlite", database=str(Path(text).expanduser().absolute()))
    try:
        return make_url(text)
    except (ArgumentError, ValueError):
        example = "postgresql+psycopg://user@host/db"
        raise MorphevoError(f"{text!r} is not a database URL (e.g. {example})") from None


def sqlite_file(url: URL) -> str | None:
    """The file of an SQLite URL (``sqlite:///path``, or ``sqlite:///file:path?mode=ro&uri=true``); None
    for another database or an in-memory one."""
    database = url.database or ""
    if url.get_backend_name() != "sqlite" or database in ("", ":memory:"):
        return None
    if url.query.get("uri") == "true" and database.startswith("file:"):
        path = database.removeprefix("file:").split("?")[0]
        return None if path in ("", ":memory:") or url.query.get("mode") == "memory" else path
    return database


def _check_sqlite_file(path: Path, create: bool) -> None:
    try:
        if path.is_dir():
            raise MorphevoError(f"{path} is a folder, not a database file")
        if not path.exists():
            if not create:
                raise MorphevoError(f"no database at {path}")
            check_output(path, "database file", make_folders=True)  # its name too, before any work
            path.parent.mkdir(parents=True, exist_ok=True)
            return
    except OSError as exc:  # a name too long, a folder that cannot be made
        raise MorphevoError(f"cannot use {path} as a database file ({exc.strerror or exc})") from None
    header = read_head(path, "database", len(_SQLITE_HEADER))
    if header and header != _SQLITE_HEADER:
        raise MorphevoError(f"{path} is not an SQLite database")


def _enable_sqlite_foreign_keys(dbapi_connection: Any, _record: Any) -> None:
    dbapi_connection.execute("PRAGMA foreign_keys = ON")


def _engine(url: URL, shown: str, file: str | None) -> Engine:
    backend = url.get_backend_name()
    connect_args: dict[str, Any] = {}
    if backend == "sqlite":
        connect_args["timeout"] = SQLITE_TIMEOUT
    elif backend == "postgresql" and "connect_timeout" not in url.query:
        connect_args["connect_timeout"] = 10
    try:
        engine = create_engine(url, connect_args=connect_args)
    except (NoSuchModuleError, ImportError, ArgumentError) as exc:
        raise MorphevoError(f"cannot use database {shown}: {exc} (is its driver installed?)") from None
    if backend == "sqlite":
        event.listen(engine, "connect", _enable_sqlite_foreign_keys)
    event.listen(engine, "handle_error", _translate_errors(backend, shown, file))
    return engine


def create_tables(engine: Engine, tables: Sequence[Table] | None = None, tries: int = 3) -> None:
    """Make the missing ``tables`` (default: all) in one transaction that holds the write lock
    (``migrate.exclusive``), so that another process sees none or all of them, never a half-made store;
    a failure while another process holds that lock (a lock wait that timed out) is tried again."""
    for attempt in range(tries):
        try:
            with exclusive(engine) as connection:
                marked = connection.execution_options(**{CONFLICT_EXPECTED: True})
                Base.metadata.create_all(marked, tables=tables)
            return
        except (OperationalError, IntegrityError, ProgrammingError):
            if attempt == tries - 1:
                raise
            time.sleep(0.1)


def open_store(url_or_path: str | Path, create: bool = True) -> Store:
    """Open (and with ``create`` make the tables of) the store at an SQLite path or a database URL.

    Raises ``MorphevoError`` before writing anything when the target cannot be a morphevo store.
    """
    url = database_url(url_or_path)
    shown = url.render_as_string(hide_password=True)
    file = sqlite_file(url)
    if file is not None:
        _check_sqlite_file(Path(file), create)
        shown = file
    engine = _engine(url, shown, file)
    try:
        tables = set(inspect(engine).get_table_names())
        if tables and Experiment.__tablename__ not in tables:
            names = ", ".join(sorted(tables))
            raise MorphevoError(f"{shown} holds other tables, it is not a morphevo store: {names}")
        if not tables and not create:
            raise MorphevoError(f"{shown} is not a morphevo store (it has no tables)")
        migrate(engine)
        if create:
            create_tables(engine)
    except SQLAlchemyError as exc:
        engine.dispose()
        reason = str(getattr(exc, "orig", None) or exc).strip().splitlines()[0]
        raise MorphevoError(f"cannot open database {shown}: {reason}") from None
    except MorphevoError:
        engine.dispose()
        raise
    return Store(engine, sessionmaker(engine, expire_on_commit=False), shown)


def check_writable(store: Store) -> None:
    """Refuse a store this process cannot write (a read-only file, URI, mount or database role) before
    any work: one update that changes no row, rolled back, raises the ``StoreError`` a real write would."""
    with store.engine.connect() as connection, connection.begin() as transaction:
        connection.execute(update(SchemaVersion).where(false()).values(version=SchemaVersion.version))
        transaction.rollback()


def experiments(session: Session) -> list[Experiment]:
    """Every experiment, by id."""
    return list(session.scalars(select(Experiment).order_by(Experiment.id)))


def find_experiment(session: Session, id_or_name: int | str) -> Experiment:
    """The experiment with this id (a number) or name; ``MorphevoError`` listing the known ones if none."""
    text = str(id_or_name)
    is_id = text.isdigit() and len(text) <= 18  # an id the database can hold; anything else is a name
    where = Experiment.id == int(text) if is_id else Experiment.name == text
    experiment = session.scalar(select(Experiment).where(where))
    if experiment is None:
        known = ", ".join(f"{e.id} ({e.name})" for e in experiments(session)) or "none"
        raise MorphevoError(f"no experiment {text!r} in the store (experiments: {known})")
    return experiment


def last_generation(session: Session, repetition_id: int) -> Generation | None:
    """The last committed generation of a repetition, None when it has none."""
    return session.scalar(
        select(Generation).where(Generation.repetition_id == repetition_id).order_by(Generation.index.desc())
    )


def final_individuals(session: Session, experiment_id: int) -> list[Individual]:
    """The last generation's population of every repetition of an experiment, by repetition and slot."""
    return [member.individual for member in final_members(session, experiment_id)]


def final_members(session: Session, experiment_id: int) -> list[PopulationMember]:
    """The members of the last generation's population of every repetition of an experiment (each
    with the fitness selection gave it, and its individual), by repetition and slot."""
    last = (
        select(Generation.repetition_id, func.max(Generation.index).label("index"))
        .join(Repetition)
        .where(Repetition.experiment_id == experiment_id)
        .group_by(Generation.repetition_id)
        .subquery()
    )
    query = (
        select(PopulationMember)
        .join(Generation, Generation.id == PopulationMember.generation_id)
        .join(last, (last.c.repetition_id == Generation.repetition_id) & (last.c.index == Generation.index))
        .join(Repetition, Repetition.id == Generation.repetition_id)
        .order_by(Repetition.index, PopulationMember.slot)
        .options(joinedload(PopulationMember.individual))
    )
    return list(session.scalars(query))


def repetition_bests(session: Session, experiment_id: int) -> list[PopulationMember]:
    """The best final member of each repetition of an experiment (by the fitness selection gave it; the
    first slot of a tie), by repetition."""
    best: dict[int, PopulationMember] = {}
    for member in final_members(session, experiment_id):
        r = member.individual.repetition.index
        if r not in best or member.fitness > best[r].fitness:
            best[r] = member
    return [best[r] for r in sorted(best)]


def individual_genome(session: Session, individual_id: int) -> dict[str, Any]:
    """The genome (``morphevo.genome.serialize`` form) of an individual."""
    genome = session.scalar(select(Individual.genome).where(Individual.id == individual_id))
    if genome is None:
        raise MorphevoError(f"no individual {individual_id} in the store")
    return genome


def population_fitness(session: Session, experiment_id: int) -> Sequence[tuple[int, int, float, float]]:
    """(repetition index, generation index, max fitness, mean fitness) of every population, in order:
    the fitness its members were selected by (the mean of their scores)."""
    query = (
        select(
            Repetition.index,
            Generation.index,
            func.max(PopulationMember.fitness),
            func.avg(PopulationMember.fitness),
        )
        .join(Generation, Generation.repetition_id == Repetition.id)
        .join(PopulationMember, PopulationMember.generation_id == Generation.id)
        .where(Repetition.experiment_id == experiment_id)
        .group_by(Repetition.index, Generation.index)
        .order_by(Repetition.index, Generation.index)
    )
    return [(int(r), int(g), float(hi), float(mean)) for r, g, hi, mean in session.execute(query)]
