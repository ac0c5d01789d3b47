"""Evaluating genomes: one evaluation (develop, measure, simulate), and evaluators that run many.

An evaluation never ends a run: ``EvaluationError`` or any other exception gives fitness 0 and the
reason. ``ProcessEvaluator`` keeps a pool of worker processes across generations; a worker that dies
(``BrokenProcessPool``) is replaced and the evaluations it may have held are run again, one at a time, so
that the one that killed it is known: if it dies again its fitness is 0. ``ExecutorEvaluator`` uses any
``concurrent.futures.Executor`` (e.g. Dask's). Results come back in task order, whatever the number of
workers or the order they finish in. ``PhenotypeCache`` in front of either simulates each phenotype
once: genomes that develop into the same body and brains (a neutral mutation, a clone) get the result
of the first, which a simulation would give again bit for bit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.evolve.fitness import DISPLACEMENT, Fitness

#: A genome in its ``morphevo.genome.serialize`` form (plain JSON data): what travels and is stored.
GenomeData = dict[str, Any]
#: Longest failure reason kept.
MAX_REASON = 1000
#: Modules the process server imports once, so that each new worker starts with them.
_PRELOAD = [
    "morphevo.evolve.evaluation",
    "morphevo.genome.serialize",
    "morphevo.sim.batch",
    "morphevo.sim.simulate",
]


@dataclass(frozen=True)
class EvaluationResult:
    """What one evaluation gives: ``fitness`` (paper Eq. 4; 0 when it failed, ``failure`` says why), the
    behaviour summary (final core x, y in m, final heading in rad, xy displacement in m; None when it
    failed) and the body's morphological measures (None when the body could not be developed)."""

    fitness: float
    failure: str | None = None
    final_x: float | None = None
    final_y: float | None = None
    heading: float | None = None
    displacement: float | None = None
    measures: dict[str, float] | None = None

    def __post_init__(self) -> None:
        if not math.isfinite(self.fitness):
            raise ValueError(f"fitness must be finite, not {self.fitness}")

    @classmethod
    def failed(cls, exc: BaseException | str, measures: dict[str, float] | None = None) -> EvaluationResult:
        """Fitness 0 with the reason: an exception (its type and message) or a text."""
        reason = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
        return cls(0.0, failure=reason[:MAX_REASON], measures=measures)


#: ``evaluate(genome, physics, duration, dynamics)``: what workers run for each individual; a re-score
#: (``Fitness.rescore`` n >= 1) adds the keyword ``rescore=n``.
EvaluateFunction = Callable[..., EvaluationResult]


#: A fixed body: a standard body's name or a body's JSON form (``EvolutionSettings.body``).
FixedBody = str | dict[str, Any] | None


def develop_genome(genome: GenomeData, dynamics: str, body: FixedBody = None) -> tuple[Any, Any]:
    """The body and CPG of ``genome`` (``morphevo.genome.serialize`` form) in ``dynamics``; on the fixed
    ``body`` (a standard body's name or a body's JSON form) when one is given."""
    from morphevo.body.io import body_of
    from morphevo.genome.genome import develop
    from morphevo.genome.serialize import genome_from_dict

    return develop(genome_from_dict(genome), dynamics, None if body is None else body_of(body))


def evaluate_genome(
    genome: GenomeData,
    physics: str,
    duration: float,
    dynamics: str = "continuous",
    fitness: Fitness = DISPLACEMENT,
    body: FixedBody = None,
    rescore: int = 0,
) -> EvaluationResult:
    """Develop a genome (``morphevo.genome.serialize`` form) with a CPG of ``dynamics`` (on the fixed
    body ``body`` when given), measure its body and score it by ``fitness``
    (``morphevo.evolve.fitness``; by default one run with s = 0, Eq. 4), its ``rescore``-th re-score
    when that is >= 1 (``Fitness.rescore``).

    The runs of one body go through ``sim.batch.run_batch`` (threads over one model); under ``arrival``
    the zero-gain runs that measure the agent's own distance (and with an ordering scale the runs at -g
    and +g beside them) first, then the feedback runs toward targets at it. The behaviour summary is
    that of the fitness's ``summary_run`` (replicate 0: unperturbed). A failing run gives fitness 0 with
    the reason (the measures are kept).
    """
    from morphevo.body.measures import compute_measures
    from morphevo.evolve.targeted import own_distance
    from morphevo.sim.batch import run_batch
    from morphevo.sim.simulate import Simulator

    if rescore:
        fitness = dataclasses.replace(fitness, rescore=rescore)
    body_, brain = develop_genome(genome, dynamics, body)
    measures = compute_measures(body_)
    try:
        simulator = Simulator(body_, physics=physics)
        distances, summary_runs, orders = None, None, None
        if fitness.kind == "arrival":
            zero_gain = fitness.distance_brains(brain, genome)
            short = zero_gain + fitness.ordering_brains(zero_gain)
            short_runs = run_batch(simulator, short, fitness.distance_duration(duration))
            for i, run in enumerate(short_runs):
                if isinstance(run, Exception):
                    return EvaluationResult.failed(
                        f"{fitness.describe_short_run(i)}: {type(run).__name__}: {run}", measures
                    )
            summary_runs = short_runs[: fitness.replicates]
            distances = [own_distance(run) for run in summary_runs]
            if fitness.ordering:
                orders = fitness.ordering_scores(summary_runs, short_runs[fitness.replicates :])
        runs = run_batch(simulator, fitness.brains(brain, genome, distances), duration)
        for i, run in enumerate(runs):
            if isinstance(run, Exception):
                where = "" if len(runs) == 1 else f"{fitness.describe_run(i, distances)}: "
                return EvaluationResult.failed(f"{where}{type(run).__name__}: {run}", measures)
        summary = (summary_runs or runs)[fitness.summary_run].summary()
        return EvaluationResult(
            fitness=fitness.score(runs, genome, distances, orders),
            final_x=summary["final_x"],
            final_y=summary["final_y"],
            heading=summary["final_heading"],
            displacement=summary["fitness"],
            measures=measures,
        )
    except Exception as exc:
        return EvaluationResult.failed(exc, measures)


def phenotype_key(
    genome: GenomeData,
    physics: str,
    duration: float,
    dynamics: str,
    fitness: Fitness = DISPLACEMENT,
    body: FixedBody = None,
    rescore: int = 0,
) -> str | None:
    """A digest of all that ``evaluate_genome`` gives for ``genome`` (and ``rescore``) depends on: its
    developed body, the brain of every run ``fitness`` makes, the physics, the duration and the fitness
    (under ``arrival``: the zero-gain brains and the targets' bearings, which fix the feedback runs);
    None when the genome does not develop (its evaluation reports why)."""
    from morphevo.body.io import body_to_json
    from morphevo.physics import recorded_physics

    if rescore:
        fitness = dataclasses.replace(fitness, rescore=rescore)
    try:
        body_, brain = develop_genome(genome, dynamics, body)
        arrival = fitness.kind == "arrival"
        brains = fitness.distance_brains(brain, genome) if arrival else fitness.brains(brain, genome)
        digest = hashlib.sha256(body_to_json(body_).encode())
        digest.update(repr((recorded_physics(physics), float(duration), fitness)).encode())
        for r in fitness.replicate_indices if arrival else ():
            digest.update(fitness.bearings(genome, r).tobytes())
    except Exception:  # a genome that does not develop is evaluated, and fails there
        return None
    for run in brains:
        _digest_brain(digest, run)
    return digest.hexdigest()


def _digest_brain(digest: Any, brain: Any) -> None:
    """Feed every field of a brain into ``digest``: arrays by their bits, a brain inside it (the CPG of a
    feedback brain) field by field, a CPG's start state too."""
    for field in dataclasses.fields(brain):
        value = getattr(brain, field.name)
        if isinstance(value, np.ndarray):
            digest.update(f"{field.name}{value.shape}".encode() + value.tobytes())
        elif dataclasses.is_dataclass(value):
            digest.update(f"{field.name}:".encode())
            _digest_brain(digest, value)
        else:
            digest.update(f"{field.name}={value!r};".encode())
    if hasattr(brain, "start_state"):
        digest.update(np.concatenate(brain.start_state()).tobytes())


@dataclass(frozen=True)
class Evaluation:
    """One task for a worker: ``evaluate(genome, physics, duration, dynamics)`` (with ``rescore=n`` for
    a re-score), any exception turned into a failure."""

    evaluate: EvaluateFunction
    physics: str
    duration: float
    dynamics: str = "continuous"

    def __call__(self, genome: GenomeData, rescore: int = 0) -> EvaluationResult:
        extra = {"rescore": rescore} if rescore else {}
        try:
            result = self.evaluate(genome, self.physics, self.duration, self.dynamics, **extra)
        except Exception as exc:
            return EvaluationResult.failed(exc)
        if not isinstance(result, EvaluationResult):
            return EvaluationResult.failed(f"the evaluation returned {type(result).__name__}, not a result")
        return result


def _init_worker() -> None:
    """Worker initializer: leave Ctrl-C to the parent (which stops the pool), and end this worker as soon
    as the process that started it dies (even by SIGKILL)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_when_ready, args=(parent.sentinel,), daemon=True).start()


def _exit_when_ready(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


def default_workers() -> int:
    """One worker per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class ProcessEvaluator:
    """Evaluations in a pool of ``workers`` processes, kept across calls and replaced when one dies.

    At most ``workers`` evaluations are submitted at a time, so those a dying worker may have held are
    the few in flight; each is run again alone, and an evaluation that kills its worker alone gets 0.
    """

    def __init__(self, evaluation: Evaluation, workers: int | None = None) -> None:
        self.evaluation = evaluation
        self.workers = default_workers() if workers is None else workers
        if self.workers < 1:
            raise MorphevoError(f"workers must be >= 1, not {self.workers}")
        self._context = multiprocessing.get_context("forkserver")
        self._context.set_forkserver_preload(_PRELOAD)
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        """A fresh pool whose workers are known to start (else ``RuntimeError``: nothing could run)."""
        pool = ProcessPoolExecutor(self.workers, mp_context=self._context, initializer=_init_worker)
        try:
            pool.submit(os.getpid).result()
        except BrokenProcessPool as exc:
            pool.shutdown(wait=True)
            raise RuntimeError(f"worker processes die as they start: {exc}") from exc
        return pool

    def _replace_pool(self, broken: ProcessPoolExecutor) -> None:
        if self._pool is broken:
            broken.shutdown(wait=True, cancel_futures=True)
            self._pool = self._new_pool()

    def _submit(self, task: Task) -> tuple[Future[EvaluationResult], ProcessPoolExecutor]:
        """Submit to the pool, replacing it first when it is already known to be broken."""
        try:
            return self._pool.submit(self.evaluation, *task), self._pool
        except BrokenProcessPool:
            self._replace_pool(self._pool)
            return self._pool.submit(self.evaluation, *task), self._pool

    def __call__(
        self, genomes: Sequence[GenomeData], rescores: Sequence[int] | None = None
    ) -> list[EvaluationResult]:
        """The results of ``genomes`` (each its re-score of ``rescores``; default 0, at birth), in order."""
        tasks = _tasks(genomes, rescores)
        results: dict[int, EvaluationResult] = {}
        todo = deque(range(len(genomes)))
        in_flight: dict[Future[EvaluationResult], tuple[int, ProcessPoolExecutor]] = {}
        suspects: list[int] = []
        while todo or in_flight:
            while todo and len(in_flight) < self.workers:
                i = todo.popleft()
                future, pool = self._submit(tasks[i])
                in_flight[future] = (i, pool)
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in done:
                i, pool = in_flight.pop(future)
                try:
                    results[i] = future.result()
                except BrokenProcessPool:
                    suspects.append(i)
                    self._replace_pool(pool)
                except Exception as exc:
                    results[i] = _lost(exc)
        for i in sorted(suspects):
            results[i] = self._alone(tasks[i])
        return [results[i] for i in range(len(genomes))]

    def _alone(self, task: Task) -> EvaluationResult:
        """Run one evaluation with nothing else in flight (a retry after a worker died)."""
        future, pool = self._submit(task)
        try:
            return future.result()
        except BrokenProcessPool:
            self._replace_pool(pool)
            return EvaluationResult.failed("the worker process died evaluating it, twice")
        except Exception as exc:
            return _lost(exc)

    def describe(self) -> str:
        """How evaluations run, for the run log."""
        return f"{self.workers} local processes"

    def close(self) -> None:
        """Stop the worker processes."""
        self._pool.shutdown(wait=True, cancel_futures=True)


class ExecutorEvaluator:
    """Evaluations on any ``concurrent.futures.Executor`` the caller owns (it is not shut down here).

    All genomes are submitted at once. A task the executor loses (or whose result it cannot return)
    gets fitness 0 with the reason; Dask retries lost tasks itself first. A broken executor
    (``BrokenExecutor``) stops the run: the committed generations are kept for ``--resume``.
    """

    def __init__(self, evaluation: Evaluation, executor: Executor) -> None:
        self.evaluation = evaluation
        self.executor = executor

    def __call__(
        self, genomes: Sequence[GenomeData], rescores: Sequence[int] | None = None
    ) -> list[EvaluationResult]:
        """The results of ``genomes`` (each its re-score of ``rescores``; default 0, at birth), in order."""
        futures = [self.executor.submit(self.evaluation, *task) for task in _tasks(genomes, rescores)]
        return [self._result(future) for future in futures]

    @staticmethod
    def _result(future: Future[EvaluationResult]) -> EvaluationResult:
        try:
            return future.result()
        except BrokenExecutor:
            raise
        except Exception as exc:
            return _lost(exc)

    def describe(self) -> str:
        """How evaluations run, for the run log."""
        return type(self.executor).__name__

    def close(self) -> None:
        """Nothing to do: the caller owns the executor."""


class PhenotypeCache:
    """An evaluator that runs each phenotype once: a genome whose ``key`` (``phenotype_key``) was
    evaluated before without failing, or appears earlier in the same call, gets that result; the rest
    go to ``evaluator``. A failure is not kept (a lost task or a dead worker need not repeat): a genome
    whose twin failed in the same call is evaluated itself. ``reused`` counts the results given from
    the cache. Results are what the evaluations would give (they are deterministic), so a run with the
    cache stores what one without it stores."""

    def __init__(
        self, evaluator: ProcessEvaluator | ExecutorEvaluator, key: Callable[..., str | None]
    ) -> None:
        self.evaluator = evaluator
        self._key = key
        self._known: dict[str, EvaluationResult] = {}
        self.reused = 0

    def __call__(
        self, genomes: Sequence[GenomeData], rescores: Sequence[int] | None = None
    ) -> list[EvaluationResult]:
        """The results of ``genomes`` (each its re-score of ``rescores``; default 0, at birth), in order."""
        tasks = _tasks(genomes, rescores)
        keys = [self._key(genome, rescore=n) if n else self._key(genome) for genome, n in tasks]
        results: dict[int, EvaluationResult] = {}
        first: set[str] = set()
        todo: list[int] = []
        twins: list[int] = []
        for i, key in enumerate(keys):
            if key is not None and key in self._known:
                results[i] = self._known[key]
            elif key is not None and key in first:
                twins.append(i)
            else:
                if key is not None:
                    first.add(key)
                todo.append(i)
        self._run(tasks, keys, todo, results)
        served = {i: self._known[key] for i in twins if (key := keys[i]) is not None and key in self._known}
        results.update(served)
        self._run(tasks, keys, [i for i in twins if i not in served], results)
        self.reused += len(genomes) - len(todo) - len(twins) + len(served)
        return [results[i] for i in range(len(genomes))]

    def _run(
        self,
        tasks: Sequence[Task],
        keys: list[str | None],
        todo: list[int],
        results: dict[int, EvaluationResult],
    ) -> None:
        """Evaluate the tasks at ``todo`` into ``results`` and keep those that did not fail."""
        if not todo:
            return
        genomes = [tasks[i][0] for i in todo]
        rescores = [tasks[i][1] for i in todo]
        for i, result in zip(todo, self.evaluator(genomes, rescores), strict=True):
            results[i] = result
            key = keys[i]
            if key is not None and result.failure is None:
                self._known[key] = result

    def describe(self) -> str:
        """How evaluations run, for the run log (the cache leaves no trace there: a resumed run, whose
        cache starts empty, writes what an uninterrupted one writes)."""
        return self.evaluator.describe()

    def close(self) -> None:
        """Close the evaluator."""
        self.evaluator.close()


#: One evaluation to run: a genome and which of its scores (``Fitness.rescore``; 0 at birth).
Task = tuple[GenomeData, int]


def _tasks(genomes: Sequence[GenomeData], rescores: Sequence[int] | None) -> list[Task]:
    """The genomes paired with their re-score indices (0 for all when ``rescores`` is None)."""
    if rescores is None:
        return [(genome, 0) for genome in genomes]
    if len(rescores) != len(genomes):
        raise ValueError(f"{len(rescores)} re-score indices for {len(genomes)} genomes")
    return list(zip(genomes, rescores, strict=True))


def _lost(exc: Exception) -> EvaluationResult:
    """The failure of a task the executor could not run or whose result it could not return."""
    return EvaluationResult.failed(f"the executor lost it: {type(exc).__name__}: {exc}")


@contextmanager
def dask_executor(address: str, timeout: float = 10.0) -> Iterator[Executor]:
    """An executor on the Dask distributed cluster whose scheduler is at ``address``.

    Dask is an optional extra (``pip install 'morphevo[dask]'``); a missing Dask or an unreachable
    scheduler is a ``MorphevoError``. The client is closed on exit.
    """
    try:
        from distributed import Client
    except ImportError:
        raise MorphevoError("--dask-scheduler needs Dask distributed: pip install 'morphevo[dask]'") from None
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise MorphevoError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
    try:
        yield client.get_executor()
    finally:
        client.close()
