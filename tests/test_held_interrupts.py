"""Ctrl-C never cuts a commit in half (``store.db.held_interrupts``, ``Store.transaction``): the signal
is held until the block is through, then raised, and the store is left committed and unlocked. Real
signals to this process, a real SQLite file."""

import os
import signal
import threading

import pytest

from morphevo.store.db import held_interrupts, open_store
from morphevo.store.lock import writing
from morphevo.store.schema import Experiment, WriterLock


@pytest.fixture(autouse=True)
def python_handles_sigint():
    """Python's own Ctrl-C handler for each test, whatever this process inherited (a shell's background
    job starts with SIGINT ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _interrupt_me() -> None:
    os.kill(os.getpid(), signal.SIGINT)  # delivered to the main thread before the next bytecode


def test_an_interrupt_is_held_until_the_block_ends_then_raised():
    done = []
    with pytest.raises(KeyboardInterrupt), held_interrupts():
        _interrupt_me()
        done.append("after the signal")
    assert done == ["after the signal"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_an_interrupt_nothing_is_raised_and_an_error_passes_through():
    with held_interrupts():
        pass
    with pytest.raises(ValueError), held_interrupts():
        raise ValueError("the block's own error")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_interrupt_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with held_interrupts():
            _interrupt_me()
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_off_the_main_thread_the_block_runs_as_it_is():
    seen = []

    def body():
        with held_interrupts():
            seen.append(signal.getsignal(signal.SIGINT))

    thread = threading.Thread(target=body)
    thread.start()
    thread.join()
    assert seen == [signal.default_int_handler]


def test_an_interrupt_mid_transaction_commits_and_leaves_the_store_unlocked(tmp_path):
    store = open_store(tmp_path / "s.sqlite")
    try:
        with pytest.raises(KeyboardInterrupt), writing(store, "e"), store.transaction() as session:
            session.add(Experiment(name="e", settings={}, seed=1, code_version="t"))
            session.flush()  # SQLite's write lock is taken here
            _interrupt_me()
        with store.session() as session:
            assert [e.name for e in session.query(Experiment)] == ["e"]
            assert session.query(WriterLock).count() == 0
        with writing(store, "e"), store.transaction() as session:  # another writer, at once
            session.add(Experiment(name="f", settings={}, seed=2, code_version="t"))
    finally:
        store.close()
