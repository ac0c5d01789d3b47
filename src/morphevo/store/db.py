"""Open a store (an SQLite file by path, or any SQLAlchemy URL, e.g. PostgreSQL); the queries the rest needs.

``open_store`` checks everything before it writes: a path that is a folder or a file that is not an
SQLite database, an unknown driver, an unreachable server, or a database that already holds other
tables is a ``MorphevoError`` and the data are left as they were.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import URL, Engine, create_engine, event, func, inspect, make_url, select
from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from morphevo.errors import MorphevoError
from morphevo.store.migrate import migrate
from morphevo.store.schema import Base, Experiment, Generation, Individual, PopulationMember, Repetition

_SQLITE_HEADER = b"SQLite format 3\x00"


@dataclass(frozen=True)
class Store:
    """An open database: ``engine`` and ``session`` (a ``sessionmaker``); ``url`` is printable."""

    engine: Engine
    session: sessionmaker[Session]
    url: str

    def close(self) -> None:
        """Release the engine's connections."""
        self.engine.dispose()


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


def _check_sqlite_file(path: Path, create: bool) -> None:
    if path.is_dir():
        raise MorphevoError(f"{path} is a folder, not a database file")
    if not path.exists():
        if not create:
            raise MorphevoError(f"no database at {path}")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise MorphevoError(f"cannot create the folder of {path}: {exc}") from None
        return
    try:
        with path.open("rb") as f:
            header = f.read(len(_SQLITE_HEADER))
    except OSError as exc:
        raise MorphevoError(f"cannot read {path}: {exc}") from None
    if header and header != _SQLITE_HEADER:
        raise MorphevoError(f"{path} is not an SQLite database")


def _enable_sqlite_foreign_keys(dbapi_connection: Any, _record: Any) -> None:
    dbapi_connection.execute("PRAGMA foreign_keys = ON")


def _engine(url: URL, shown: str) -> Engine:
    backend = url.get_backend_name()
    connect_args: dict[str, Any] = {}
    if backend == "sqlite":
        connect_args["timeout"] = 60.0
    elif backend == "postgresql" and "connect_timeout" not in url.query:
        connect_args["connect_timeout"] = 10
    try:
        engine = create_engine(url, connect_args=connect_args)
    except (NoSuchModuleError, ImportError, ArgumentError) as exc:
        raise MorphevoError(f"cannot use database {shown}: {exc} (is its driver installed?)") from None
    if backend == "sqlite":
        event.listen(engine, "connect", _enable_sqlite_foreign_keys)
    return engine


def open_store(url_or_path: str | Path, create: bool = True) -> Store:
    """Open (and with ``create`` make the tables of) the store at an SQLite path or a database URL.

    Raises ``MorphevoError`` before writing anything when the target cannot be a morphevo store.
    """
    url = database_url(url_or_path)
    shown = url.render_as_string(hide_password=True)
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        _check_sqlite_file(Path(url.database), create)
    engine = _engine(url, shown)
    try:
        tables = set(inspect(engine).get_table_names())
        if tables and Experiment.__tablename__ not in tables:
            names = ", ".join(sorted(tables))
            raise MorphevoError(f"{shown} holds other tables, it is not a morphevo store: {names}")
        if not tables and not create:
            raise MorphevoError(f"{shown} is not a morphevo store (it has no tables)")
        migrate(engine)
        if create:
            Base.metadata.create_all(engine)
    except SQLAlchemyError as exc:
        engine.dispose()
        reason = str(getattr(exc, "orig", None) or exc).strip().splitlines()[0]
        raise MorphevoError(f"cannot open database {shown}: {reason}") from None
    except MorphevoError:
        engine.dispose()
        raise
    return Store(engine, sessionmaker(engine, expire_on_commit=False), shown)


def experiments(session: Session) -> list[Experiment]:
    """Every experiment, by id."""
    return list(session.scalars(select(Experiment).order_by(Experiment.id)))


def find_experiment(session: Session, id_or_name: int | str) -> Experiment:
    """The experiment with this id (a number) or name; ``MorphevoError`` listing the known ones if none."""
    text = str(id_or_name)
    where = Experiment.id == int(text) if text.isdigit() else Experiment.name == text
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
    last = (
        select(Generation.repetition_id, func.max(Generation.index).label("index"))
        .join(Repetition)
        .where(Repetition.experiment_id == experiment_id)
        .group_by(Generation.repetition_id)
        .subquery()
    )
    query = (
        select(Individual)
        .join(PopulationMember, PopulationMember.individual_id == Individual.id)
        .join(Generation, Generation.id == PopulationMember.generation_id)
        .join(last, (last.c.repetition_id == Generation.repetition_id) & (last.c.index == Generation.index))
        .join(Repetition, Repetition.id == Generation.repetition_id)
        .order_by(Repetition.index, PopulationMember.slot)
    )
    return list(session.scalars(query))


def individual_genome(session: Session, individual_id: int) -> dict[str, Any]:
    """The genome (``morphevo.genome.serialize`` form) of an individual."""
    genome = session.scalar(select(Individual.genome).where(Individual.id == individual_id))
    if genome is None:
        raise MorphevoError(f"no individual {individual_id} in the store")
    return genome


def population_fitness(session: Session, experiment_id: int) -> Sequence[tuple[int, int, float, float]]:
    """(repetition index, generation index, max fitness, mean fitness) of every population, in order."""
    query = (
        select(
            Repetition.index,
            Generation.index,
            func.max(Individual.fitness),
            func.avg(Individual.fitness),
        )
        .join(Generation, Generation.repetition_id == Repetition.id)
        .join(PopulationMember, PopulationMember.generation_id == Generation.id)
        .join(Individual, Individual.id == PopulationMember.individual_id)
        .where(Repetition.experiment_id == experiment_id)
        .group_by(Repetition.index, Generation.index)
        .order_by(Repetition.index, Generation.index)
    )
    return [(int(r), int(g), float(hi), float(mean)) for r, g, hi, mean in session.execute(query)]
