"""Upgrade a store made by an older morphevo to ``schema.SCHEMA_VERSION``, keeping every row.

A store without a ``schema_version`` table is version 0 (morphevo up to 0.1.0+g0a5890c). Version 1 adds
``steering_run.replicate`` and ``steering_run.dynamics``, the unique key over (individual, gain, input
hinge, dynamics, physics, duration, replicate) and the tables ``calibration`` and ``schema_version``.
The old runs are the unperturbed ones (replicate 0) of the continuous Eq. 2 with lambda = 0.1 per
second, a steering strength 25x weaker than the authors' and than today's default: they are labelled
``LEGACY_DYNAMICS``, a name no new run gets, so they stay stored, listed and exportable but never mix
with new runs (``morphevo steer`` refuses to add runs under that label).

The upgrade is one transaction that holds the database's write lock (SQLite ``BEGIN IMMEDIATE``, a
PostgreSQL advisory lock), so it is all or nothing and two processes opening one old store migrate it
once. A store at the current version is only read.

Version 2 adds ``population_member.fitness`` (filled with the member's ``individual.fitness``) and
``population_member.scores`` (1), and the table ``rescore``: every member of an older store was scored
once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from sqlalchemy import Connection, Engine, inspect, select, text, update
from sqlalchemy.exc import IntegrityError

from morphevo.errors import MorphevoError
from morphevo.store.schema import (
    SCHEMA_VERSION,
    Base,
    Experiment,
    Individual,
    PopulationMember,
    SchemaVersion,
    SteeringRun,
)

#: The dynamics of the steering runs of a version-0 store: Eq. 2 in seconds with lambda = 0.1.
LEGACY_DYNAMICS = "continuous-lambda0.1"
#: Key of the PostgreSQL advisory lock held while migrating ("morphevo" in ASCII, as an int64).
_PG_LOCK = 0x6D6F727068657630


def stored_version(connection: Connection) -> int:
    """The schema version of the store behind ``connection`` (0 when it has no ``schema_version``)."""
    if SchemaVersion.__tablename__ not in inspect(connection).get_table_names():
        return 0
    version = connection.scalar(select(SchemaVersion.version))
    return 0 if version is None else version


def _to_1(connection: Connection) -> None:
    """Add the replicate index and the dynamics to the runs of version 0, then their unique key."""
    table = SteeringRun.__tablename__
    columns = {c["name"] for c in inspect(connection).get_columns(table)}
    if "replicate" not in columns:
        connection.execute(text(f"ALTER TABLE {table} ADD COLUMN replicate INTEGER NOT NULL DEFAULT 0"))
    if "dynamics" not in columns:
        connection.execute(
            text(f"ALTER TABLE {table} ADD COLUMN dynamics VARCHAR(100) NOT NULL DEFAULT '{LEGACY_DYNAMICS}'")
        )
    (key,) = (index for index in SteeringRun.__table__.indexes if index.unique)
    try:
        key.create(connection)
    except IntegrityError as exc:
        reason = str(exc.orig).strip().splitlines()[0]
        raise MorphevoError(
            f"cannot upgrade the store: two steering runs share individual, gain, input hinge, physics and "
            f"duration ({reason}); delete one of them and open it again"
        ) from None


def _to_2(connection: Connection) -> None:
    """Give every population member the fitness of its individual, from one score."""
    table, individuals = PopulationMember.__tablename__, Individual.__tablename__
    columns = {c["name"] for c in inspect(connection).get_columns(table)}
    if "fitness" not in columns:
        connection.execute(text(f"ALTER TABLE {table} ADD COLUMN fitness DOUBLE PRECISION"))
        connection.execute(
            text(
                f"UPDATE {table} SET fitness = (SELECT {individuals}.fitness FROM {individuals} "
                f"WHERE {individuals}.id = {table}.individual_id)"
            )
        )
    if "scores" not in columns:
        connection.execute(text(f"ALTER TABLE {table} ADD COLUMN scores INTEGER NOT NULL DEFAULT 1"))


#: Step k brings version k to k + 1.
_STEPS: tuple[Callable[[Connection], None], ...] = (_to_1, _to_2)
assert len(_STEPS) == SCHEMA_VERSION


@contextmanager
def exclusive(engine: Engine) -> Iterator[Connection]:
    """A connection inside one transaction that holds the database's write lock until it commits."""
    with engine.connect() as connection:
        backend = engine.dialect.name
        if backend == "sqlite":  # the driver's own transaction handling would not lock before the reads
            connection = connection.execution_options(isolation_level="AUTOCOMMIT")
            connection.exec_driver_sql("BEGIN IMMEDIATE")
            try:
                yield connection
            except BaseException:
                connection.exec_driver_sql("ROLLBACK")
                raise
            connection.exec_driver_sql("COMMIT")
            return
        with connection.begin():
            if backend == "postgresql":
                connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": _PG_LOCK})
            yield connection


def migrate(engine: Engine) -> int:
    """Upgrade the morphevo store behind ``engine`` to ``SCHEMA_VERSION`` and return the version it had.

    Does nothing for a database without morphevo's tables (``open_store`` creates them) or one at the
    current version. ``MorphevoError`` for a store made by a newer morphevo.
    """
    with engine.connect() as connection:
        if Experiment.__tablename__ not in inspect(connection).get_table_names():
            return SCHEMA_VERSION
        found = stored_version(connection)
    if found > SCHEMA_VERSION:
        raise MorphevoError(
            f"the store has schema version {found}, made by a newer morphevo (this one reads up to "
            f"{SCHEMA_VERSION}): upgrade morphevo"
        )
    if found == SCHEMA_VERSION:
        return found
    with exclusive(engine) as connection:
        version = stored_version(connection)  # another process may have migrated it meanwhile
        for step in _STEPS[version:]:
            step(connection)
        Base.metadata.create_all(connection)  # the tables added since (schema_version with its row)
        connection.execute(update(SchemaVersion).values(version=SCHEMA_VERSION))
    return found
