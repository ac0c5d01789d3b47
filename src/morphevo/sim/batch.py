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
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco

from morphevo.errors import EvaluationError, MorphevoError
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


def run_batch(
    simulator: Simulator, brains: Sequence[Brain], duration: float = 30.0, threads: int | None = None
) -> list[Outcome]:
    """Run every brain for ``duration`` seconds on ``simulator``'s body, ``threads`` at a time.

    Returns, in the brains' order, each run's ``Trajectory`` or its ``EvaluationError``. ``threads``
    defaults to one per core (at most one per brain). A brain for another number of hinges, a bad
    duration or ``threads`` < 1 raise ``MorphevoError``.
    """
    hinges = len(simulator.body.hinges)
    for i, brain in enumerate(brains):
        if brain.num_hinges != hinges:
            raise MorphevoError(f"brain {i} drives {brain.num_hinges} hinges, the body has {hinges}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise MorphevoError(f"threads must be a whole number >= 1, not {threads!r}")
    if not brains:
        return []
    threads = min(threads or _cores(), len(brains))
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
        return [run(brain) for brain in brains]
    with ThreadPoolExecutor(threads, thread_name_prefix="morphevo-run") as pool:
        return list(pool.map(run, brains))
