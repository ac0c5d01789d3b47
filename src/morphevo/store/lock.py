"""One writer per experiment: a lock row in the store that a second writer finds, and is refused by.

A command that writes an experiment's rows (``evolve``, ``select``, ``paper``) holds the row
``writer_lock(experiment = its name)`` while it works, inserted in a transaction of its own: a second
process inserting the same name waits for the first commit and gets a unique-key conflict, on SQLite
and PostgreSQL alike, so two processes can never write one experiment at once, not even while creating
it. The row says who holds it (host, process id, command, since when). A lock whose process is gone
from this host (killed, crashed) is stale and taken over; one held from another host can only be
cleared by a person, with ``morphevo unlock`` (``clear_lock``). The table
(``schema.WriterLock``) is not a result: it is left out of ``schema.RESULT_TABLES``.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import shlex
import socket
import sys
import uuid
from collections.abc import Iterator
from dataclasses import dataclass

from sqlalchemy import delete, insert, inspect, select
from sqlalchemy.exc import IntegrityError, SQLAlchemyError

from morphevo.errors import MorphevoError
from morphevo.store.db import CONFLICT_EXPECTED, Store, create_tables, held_interrupts
from morphevo.store.schema import WriterLock

#: Locks held by this process: (store, experiment) -> how many nested holders.
_HELD: dict[tuple[str, str], int] = {}


@dataclass(frozen=True)
class Holder:
    """Who holds a lock, as its row says."""

    experiment: str
    host: str
    pid: int
    command: str
    since: datetime.datetime

    def describe(self) -> str:
        since = self.since.strftime("%Y-%m-%d %H:%M:%S")  # UTC
        return f"`{self.command}` (process {self.pid} on {self.host}, since {since} UTC)"

    @property
    def is_gone(self) -> bool:
        """True when the holder ran on this host and its process no longer exists."""
        if self.host != socket.gethostname():
            return False
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:  # a process of another user has that id: it exists
            return False
        return False


def _holder(connection, experiment: str) -> tuple[Holder, str] | None:
    table = WriterLock.__table__
    row = connection.execute(select(table).where(table.c.experiment == experiment)).first()
    if row is None:
        return None
    since = row.since.astimezone(datetime.UTC) if row.since.tzinfo else row.since  # SQLite: naive UTC
    return Holder(row.experiment, row.host, row.pid, row.command, since), row.token


def _unlock_command(store_url: str, experiment: str) -> str:
    return shlex.join(["morphevo", "unlock", "--db", store_url, "--experiment", experiment])


def _being_written(store: Store, holder: Holder) -> MorphevoError:
    unlock = _unlock_command(store.url, holder.experiment)
    return MorphevoError(
        f"experiment {holder.experiment!r} in {store.url} is being written by {holder.describe()}: one "
        "process at a time writes an experiment; wait for that one to finish. If it is gone (its machine "
        f"went down), clear its lock with: {unlock}"
    )


def check_unlocked(store: Store, experiment: str) -> None:
    """Refuse (reading only) an experiment another live process is writing."""
    if not inspect(store.engine).has_table(WriterLock.__tablename__):
        return
    with store.engine.connect() as connection:
        held = _holder(connection, experiment)
    if held is not None and not held[0].is_gone and (store.url, experiment) not in _HELD:
        raise _being_written(store, held[0])


def _acquire(store: Store, experiment: str, token: str) -> None:
    """Insert the lock row, taking over a stale one; ``MorphevoError`` when another process holds it."""
    create_tables(store.engine, [WriterLock.__table__])  # a store made before locks existed
    row = {
        "experiment": experiment,
        "token": token,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "command": shlex.join(["morphevo", *sys.argv[1:]])[:500],
        "since": datetime.datetime.now(datetime.UTC),
    }
    with store.engine.connect().execution_options(**{CONFLICT_EXPECTED: True}) as connection:
        for _ in range(3):  # the holder may release, or a stale holder be cleared, between two tries
            try:
                with connection.begin():
                    connection.execute(insert(WriterLock).values(row))
                return
            except IntegrityError:
                pass
            with connection.begin():
                held = _holder(connection, experiment)
                if held is not None and held[0].is_gone:
                    connection.execute(delete(WriterLock).where(WriterLock.token == held[1]))
                    continue
            if held is not None:
                raise _being_written(store, held[0])
    raise MorphevoError(
        f"could not lock experiment {experiment!r} in {store.url}: other processes keep taking it"
    )


def _release(store: Store, token: str) -> None:
    """Delete our lock row; a failure leaves a stale lock, which the next writer on this host clears."""
    with contextlib.suppress(MorphevoError, SQLAlchemyError), store.engine.begin() as connection:
        connection.execute(delete(WriterLock).where(WriterLock.token == token))


@contextlib.contextmanager
def writing(store: Store, experiment: str) -> Iterator[None]:
    """Hold the experiment's lock (by name) while the block writes; nested holds in one process share it."""
    key = (store.url, experiment)
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    token = uuid.uuid4().hex
    acquired = False
    try:
        with held_interrupts():  # a Ctrl-C between taking the lock and holding it would leave it taken
            _acquire(store, experiment, token)
            acquired = True
            _HELD[key] = 1
        yield
    finally:
        if acquired:
            del _HELD[key]
            with held_interrupts():
                _release(store, token)


def clear_lock(store: Store, experiment: str) -> Holder | None:
    """Remove the experiment's lock and return who held it (None: it was not locked).

    Refused while the holder runs on this host: stop that process first.
    """
    create_tables(store.engine, [WriterLock.__table__])
    with store.engine.begin() as connection:
        held = _holder(connection, experiment)
        if held is None:
            return None
        holder, token = held
        if holder.host == socket.gethostname() and not holder.is_gone:
            raise MorphevoError(
                f"experiment {experiment!r} is being written by {holder.describe()}, which is still running "
                "here: stop it (Ctrl-C) instead of clearing its lock"
            )
        connection.execute(delete(WriterLock).where(WriterLock.token == token))
    return holder
