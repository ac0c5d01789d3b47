"""Several closed-loop runs of one body at once, e.g. one agent's steering runs at several gains.

Each thread steps its own ``MjData`` over the simulator's model (built once, shared read-only): MuJoCo's
Python binding releases the GIL inside ``mj_step``, so the 50 physics steps of a tick run in parallel
and only the per-tick Python (sensors, controller) takes turns. A run is ``Simulator.run`` itself on
a copy of the simulator that owns its data, so every trajectory is bit for bit the one a run alone
gives. A run that fails (``EvaluationError``: diverging physics, a failing controller) is reported in
its place and the others go on.
"""

from __future__ import annotations

import copy
import os
import queue
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco

from morphevo.errors import EvaluationError, MorphevoError
from morphevo.limits import MAX_WORKERS, check_at_most
from morphevo.sim.controller import Brain
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory

#: What a run of a batch gives: its trajectory, or the error that ended it.
Outcome = Trajectory | EvaluationError


def _cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _own_data(simulator: Simulator) -> Simulator:
    """A copy of ``simulator`` that shares its model and has its own ``MjData``."""
    twin = copy.copy(simulator)
    twin.data = mujoco.MjData(simulator.model)
    return twin


def check_threads(threads: int | None) -> None:
    """``MorphevoError`` unless ``threads`` is None (one per core) or a whole number in 1..``MAX_WORKERS``."""
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise MorphevoError(f"threads must be a whole number >= 1, not {threads!r}")
    if threads is not None:
        check_at_most("threads", threads, MAX_WORKERS)


def iter_batch(
    simulator: Simulator, brains: Sequence[Brain], duration: float = 30.0, threads: int | None = None
) -> Iterator[Outcome]:
    """Run every brain for ``duration`` seconds on ``simulator``'s body, ``threads`` at a time, and yield
    each run's ``Trajectory`` or ``EvaluationError`` in the brains' order as soon as it and those before
    it are done (a caller can store each at once).

    ``threads`` defaults to one per core (at most one per brain). A brain for another number of hinges
    or ``threads`` < 1 raise ``MorphevoError`` at the call, a bad duration at the first outcome. Closing
    the iterator early cancels the runs not started and waits for those running.
    """
    hinges = len(simulator.body.hinges)
    for i, brain in enumerate(brains):
        if brain.num_hinges != hinges:
            raise MorphevoError(f"brain {i} drives {brain.num_hinges} hinges, the body has {hinges}")
    check_threads(threads)
    threads = min(threads or _cores(), max(len(brains), 1))
    idle: queue.SimpleQueue[Simulator] = queue.SimpleQueue()
    idle.put(simulator)
    for _ in range(threads - 1):
        idle.put(_own_data(simulator))

    def run(brain: Brain) -> Outcome:
        own = idle.get()
        try:
            return own.run(brain, duration)
        except EvaluationError as exc:
            return exc
        finally:
            idle.put(own)

    if threads == 1:
        return map(run, brains)
    return _in_order(run, brains, threads)


def _in_order(run: Callable[[Brain], Outcome], brains: Sequence[Brain], threads: int) -> Iterator[Outcome]:
    pool = ThreadPoolExecutor(threads, thread_name_prefix="morphevo-run")
    try:
        for future in [pool.submit(run, brain) for brain in brains]:
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def run_batch(
    simulator: Simulator, brains: Sequence[Brain], duration: float = 30.0, threads: int | None = None
) -> list[Outcome]:
    """Every outcome of ``iter_batch`` (same arguments), in the brains' order."""
    return list(iter_batch(simulator, brains, duration, threads))
