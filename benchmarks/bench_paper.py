"""Paper-scale speed: the projected wall time of ``morphevo paper --preset paper`` on this machine's 2 cores,
in ``default`` and in ``paper`` physics, from the real evaluation path measured against raw MuJoCo on the
same 2 cores in the same run.

The evaluation path is ``morphevo.evolve.evaluation``: ``evaluate_genome`` (develop, measures, model
build, the plan and MuJoCo's rollout) on a ``ProcessEvaluator`` of 2 persistent worker processes, each
genome evaluated twice side by side; with ``--dask``, also through an ``ExecutorEvaluator`` on a Dask
``LocalCluster`` of 2 single-threaded workers. The raw limit is bare ``mj_step(model, data, nstep)``
over the same models, steps and controls (each evaluation's recorded and replayed, checked bit for bit),
on 2 processes side by side as well, so both cores are busy in both and the load of other work on a
shared host falls on both alike. Every genome's raw pair is followed by its evaluation pairs,
``--repeat`` passes, medians of the per-pass values. Each pair is timed in wall seconds and in the CPU
seconds of every process involved (``cpu_seconds``: Linux schedstat of this process and every child
multiprocessing started, every thread), which other work on the host changes much less: ``per worker /
raw limit`` is a replay's CPU seconds over an evaluation's (and, beside it, the same of wall rates), and
the projection takes the CPU seconds as an idle machine's wall.

Genomes: ``--genomes`` random ones (seed ``--seed``: the first generation's cost) and the evolved-like
genomes shipped with morphevo (``morphevo.job.estimate.evolved_sample``, ``src/morphevo/job/evolved.json``:
distinct phenotypes of the final populations of 150-generation evolutions of both paper shapes; its
``source`` says how they were made), or with ``--db`` those of the final populations in those stores.

The projection is ``morphevo.job.estimate.project`` (what ``morphevo paper`` prints as its estimate)
of the paper job's work (``job_work``: 45,600 evaluations of 30 s less the phenotype cache's share
``REUSE``, the steering runs with their replicates and the calibration of the agents, for bodies from
the random genomes' sizes to the evolved ones') at the costs measured here: per worker an evaluation's
CPU seconds, linear in the hinges between the random genomes' and the evolved ones', the steering and
calibration runs at the evolved evaluations' cost per core (in threads, one per core), and the parent's
phenotype key per individual (timed here). The floor beside it: the same simulated seconds with both
cores at the raw limit (bare ``mj_step``, nothing else): no evaluation path can beat it.

The cache's shares, ``REUSE``, were measured once, in ``default`` physics under MuJoCo 4.2.0, from one
repetition of the ``paper-pop50`` shape (seed 21) and two of ``paper-pop10`` (seed 22), 150 generations
each: ``morphevo evolve --config C --db S --repetitions R --seed N --workers 2`` with C the presets
``paper-pop50``/``paper-pop10`` with ``physics = "default"``, then ``python benchmarks/bench_paper.py
--reuse S ...``, which prints them per block of generations in ``REUSE``'s form and projects with them.

Run: ``python benchmarks/bench_paper.py [--genomes 4] [--evolved 6] [--db STORE ...] [--reuse STORE ...]
[--repeat 3] [--dask]``; ends with ``floor: ...`` and
``projection: paper job X.X h default physics, Y.Y h paper physics (2 workers)``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import multiprocessing
import os
import time
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np
from sqlalchemy import select

from morphevo.evolve.evaluation import (
    Evaluation,
    ExecutorEvaluator,
    GenomeData,
    ProcessEvaluator,
    evaluate_genome,
    phenotype_key,
)
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.job.estimate import (
    REUSE,
    REUSE_BLOCK,
    Costs,
    Sizes,
    evolved_sample,
    job_work,
    mean_hinges,
    project,
)
from morphevo.job.settings import job_preset
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.simulate import Simulator
from morphevo.store.db import experiments, final_individuals, open_store
from morphevo.store.schema import Generation, Individual, Repetition

#: Workers of every configuration measured (the machine's 2 cores).
WORKERS = 2
PHYSICS = ("default", "paper")


class Replay:
    """One genome's model in one physics and the controls its evaluation applied, tick by tick."""

    def __init__(self, genome: GenomeData, physics: str, duration: float, dynamics: str) -> None:
        body, brain = develop(genome_from_dict(genome), dynamics)
        self.simulator = Simulator(body, physics)
        seen: list[np.ndarray] = []
        self.simulator.run(brain, duration, observe=lambda data: seen.append(data.ctrl.copy()))
        # The observer sees data.ctrl before each tick's controller: the previous tick's targets.
        self.controls, final = np.array(seen[1:]), self.simulator.data.qpos.copy()
        self.step()
        if not np.array_equal(self.simulator.data.qpos, final):
            raise SystemExit("the raw replay does not reproduce the evaluation's physics")

    def step(self) -> None:
        """The bare physics of the evaluation: reset, then per tick set ctrl and ``mj_step`` with nstep."""
        model, data = self.simulator.model, self.simulator.data
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        nstep = self.simulator.physics.steps_per_tick
        for control in self.controls:
            data.ctrl[:] = control
            mujoco.mj_step(model, data, nstep)


#: A raw worker's replays: (genome index, physics) -> Replay, made as it starts.
_replays: dict[tuple[int, str], Replay] = {}


def _record(genomes: list[GenomeData], duration: float, dynamics: str) -> None:
    """A raw worker's initializer: record (and check) the replay of every genome in every physics."""
    for i, genome in enumerate(genomes):
        for physics in PHYSICS:
            _replays[i, physics] = Replay(genome, physics, duration, dynamics)


def raw_replay(index: int, physics: str) -> None:
    """In a raw worker: replay genome ``index``'s evaluation in ``physics``."""
    _replays[index, physics].step()


def started(seconds: float) -> int:
    """In a worker, once its initializer is done: wait ``seconds``, then say which process it is."""
    time.sleep(seconds)
    return os.getpid()


def cpu_seconds() -> float:
    """CPU seconds so far of this process and every child process multiprocessing started (the worker
    pools, idle or not), every thread, from Linux's /proc/PID/task/TID/schedstat (nanoseconds)."""
    total = 0
    for pid in [os.getpid(), *(child.pid for child in multiprocessing.active_children())]:
        for task in Path(f"/proc/{pid}/task").glob("*/schedstat"):
            with contextlib.suppress(OSError):
                total += int(task.read_text().split()[0])
    return total / 1e9


def measured(function, *args) -> tuple[float, float]:
    """Wall seconds and CPU seconds (``cpu_seconds``) of one call."""
    cpu, start = cpu_seconds(), time.perf_counter()
    function(*args)
    return time.perf_counter() - start, cpu_seconds() - cpu


@contextlib.contextmanager
def stored(db: str) -> Iterator[object]:
    """A session of the store at ``db`` (which must exist), closed after."""
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            yield session
    finally:
        store.close()


def evolved_genomes(dbs: list[str], count: int) -> list[GenomeData]:
    """Up to ``count`` genomes of distinct phenotypes (``phenotype_key``) of the final populations of every
    experiment in the stores ``dbs``, taken slot by slot across the repetitions and stores."""
    members = []
    for db in dbs:
        with stored(db) as session:
            members += [
                (EvolutionSettings.from_dict(e.settings).dynamics, i.genome)
                for e in experiments(session)
                for i in final_individuals(session, e.id)
            ]
    by_slot = sorted(enumerate(members), key=lambda pair: (pair[0] % 10, pair[0]))
    distinct: dict[str | None, GenomeData] = {}
    for _, (dynamics, genome) in by_slot:
        distinct.setdefault(phenotype_key(genome, "paper", 30.0, dynamics), genome)
    return [genome for key, genome in distinct.items() if key is not None][:count]


def reuse_blocks(dbs: list[str]) -> dict[tuple[int, int, str], tuple[float, ...]]:
    """Per shape (population, offspring, dynamics) of the evolutions in ``dbs``: the share of each block
    of ``REUSE_BLOCK`` generations' offspring whose phenotype (``phenotype_key`` under the experiment's
    settings) came earlier in its experiment, which ``PhenotypeCache`` gives without simulating."""
    counts: dict[tuple[int, int, str], dict[int, list[int]]] = {}
    for db in dbs:
        with stored(db) as session:
            for experiment in experiments(session):
                s = EvolutionSettings.from_dict(experiment.settings)
                fitness = s.fitness_function(experiment.seed)
                blocks = counts.setdefault((s.population_size, s.offspring_size, s.dynamics), {})
                seen: set[str | None] = set()
                rows = session.execute(
                    select(Individual.genome, Generation.index)
                    .join(Repetition, Individual.repetition_id == Repetition.id)
                    .join(Generation, Individual.generation_id == Generation.id)
                    .where(Repetition.experiment_id == experiment.id)
                    .order_by(Individual.id)
                )
                for genome, generation in rows:
                    key = phenotype_key(genome, s.physics, s.duration, s.dynamics, fitness)
                    if generation > 0:
                        block = blocks.setdefault((generation - 1) // REUSE_BLOCK, [0, 0])
                        block[0] += key is not None and key in seen
                        block[1] += 1
                    seen.add(key)
    return {
        shape: tuple(round(blocks[b][0] / blocks[b][1], 3) for b in sorted(blocks))
        for shape, blocks in counts.items()
    }


@contextlib.contextmanager
def dask_cluster(workers: int) -> Iterator[Executor]:
    """A Dask LocalCluster of ``workers`` single-threaded processes on 127.0.0.1 and its executor, with
    ``pure=False``: every submission runs, as in the process pool (Dask's default, ``pure=True``, runs
    the equal copies of one evaluation the comparison submits once)."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client.get_executor(pure=False)


def parent_seconds(genomes: list[GenomeData], dynamics: str) -> float:
    """CPU seconds of one phenotype key (what the parent computes per individual), mean over ``genomes``."""
    started = time.process_time()
    for genome in genomes:
        phenotype_key(genome, "default", 30.0, dynamics)
    return (time.process_time() - started) / len(genomes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genomes", type=int, default=4, help="random genomes (default 4)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--evolved", type=int, default=6, help="evolved genomes (default 6)")
    parser.add_argument("--db", nargs="+", help="stores whose final populations give the evolved genomes")
    parser.add_argument("--reuse", nargs="+", default=[], help="stores to measure the cache's shares from")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--dask", action="store_true", help="also a Dask LocalCluster of 2 workers")
    args = parser.parse_args()

    job = job_preset("paper")
    dynamics = {e.settings.dynamics for e in job.experiments}.pop()
    randoms = [
        genome_to_dict(random_genome(np.random.default_rng((args.seed, i)))) for i in range(args.genomes)
    ]
    if args.db:
        evolved = evolved_genomes(args.db, args.evolved)
    else:
        evolved = [entry["genome"] for entry in evolved_sample()[: args.evolved]]
    genomes, kinds = randoms + evolved, ["random"] * len(randoms) + ["evolved"] * len(evolved)
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    shape = (2, args.repeat, len(genomes))  # wall, CPU seconds of each pair
    raw = {p: np.zeros(shape) for p in PHYSICS}
    configurations = {
        (p, "processes"): Evaluation(evaluate_genome, p, args.duration, dynamics) for p in PHYSICS
    }
    seconds = {key: np.zeros(shape) for key in configurations}
    context = multiprocessing.get_context("forkserver")
    with contextlib.ExitStack() as stack:
        recording = (genomes, args.duration, dynamics)
        raws = stack.enter_context(ProcessPoolExecutor(WORKERS, context, _record, recording))
        evaluators = {key: ProcessEvaluator(e, WORKERS) for key, e in configurations.items()}
        for evaluator in evaluators.values():
            stack.callback(evaluator.close)
        if args.dask:
            executor = stack.enter_context(dask_cluster(WORKERS))
            evaluation = Evaluation(evaluate_genome, "default", args.duration, dynamics)
            evaluators["default", "dask"] = ExecutorEvaluator(evaluation, executor)
            seconds["default", "dask"] = np.zeros(shape)

        def raw_pair(index: int, physics: str) -> None:
            for future in [raws.submit(raw_replay, index, physics) for _ in range(WORKERS)]:
                future.result()

        # Both raw workers started, with every replay recorded, before any timing (a task runs after its
        # worker's initializer; one that waits is not taken by the same worker twice).
        while len({f.result() for f in [raws.submit(started, 0.5) for _ in range(WORKERS)]}) < WORKERS:
            pass
        for evaluator in evaluators.values():
            for _ in range(2):
                evaluator([genomes[0]] * WORKERS)  # every worker started and warm
        for repeat in range(args.repeat):
            for i, genome in enumerate(genomes):
                for p in PHYSICS:
                    raw[p][:, repeat, i] = measured(raw_pair, i, p)
                for key, evaluator in evaluators.items():
                    seconds[key][:, repeat, i] = measured(evaluator, [genome] * WORKERS)
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")

    kind_of = np.array(kinds)
    basis = "evolved" if evolved else "random"
    hinges = {
        kind: mean_hinges([g for g, k in zip(genomes, kinds, strict=True) if k == kind])
        for kind in set(kinds)
    }
    print(
        f"{len(genomes)} genomes ({len(randoms)} random from seed {args.seed}, {len(evolved)} evolved"
        f"{' from --db' if args.db else ', shipped'}: {hinges[basis]:.1f} hinges on average), "
        f"{args.duration:g} s evaluations, {dynamics} dynamics, {args.repeat} passes, "
        f"MuJoCo {mujoco.__version__}; "
        f"default = {PHYSICS_PRESETS['default'].spec}, paper = {PHYSICS_PRESETS['paper'].spec}"
    )
    print(
        "Pairs of runs side by side on 2 workers; CPU: seconds of every process involved (workers, parent), "
        "which the load of other work barely changes; wall: as it ran here, under that load"
    )
    print(
        "| physics | evaluator | genomes | CPU s per evaluation | raw CPU s per replay | per worker / raw "
        "limit (CPU) | evaluations/s (wall) | per worker / raw limit (wall) | vs paper physics (CPU) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    per_evaluation, per_replay, rates, limits = {}, {}, {}, {}
    for key, table in seconds.items():
        for kind in sorted(set(kinds)):
            mask, p = kind_of == kind, key[0]
            per_evaluation[(*key, kind)] = float(
                np.median(table[1][:, mask].sum(axis=1) / (WORKERS * mask.sum()))
            )
            per_replay[p, kind] = float(np.median(raw[p][1][:, mask].sum(axis=1) / (WORKERS * mask.sum())))
            rates[(*key, kind)] = float(np.median(WORKERS * mask.sum() / table[0][:, mask].sum(axis=1)))
            limits[p, kind] = float(np.median(WORKERS * mask.sum() / raw[p][0][:, mask].sum(axis=1)))
    for (p, evaluator, kind), cpu in per_evaluation.items():
        rate, limit = rates[p, evaluator, kind], limits[p, kind]
        versus = per_evaluation["paper", "processes", kind] / cpu
        print(
            f"| {p} | {evaluator} | {kind} | {cpu:.3f} | {per_replay[p, kind]:.3f} | "
            f"{per_replay[p, kind] / cpu:.3f} | {rate:.3f} | {rate / limit:.3f} | {versus:.2f}x |"
        )
    hinge_counts = [len(develop(genome_from_dict(g))[0].hinges) for g in genomes]
    for p in PHYSICS:
        ratio = np.median(seconds[p, "processes"][1], axis=0) / np.median(raw[p][1], axis=0)
        cells = ", ".join(f"{k} {h}: {r:.3f}" for k, h, r in zip(kinds, hinge_counts, ratio, strict=True))
        print(f"evaluation / raw per genome ({p}, CPU; kind, hinges: ratio): {cells}")
    if args.dask:
        dask = rates["default", "dask", basis] / rates["default", "processes", basis]
        print(
            f"Dask LocalCluster (2 workers) / process pool (2 workers), default physics, {basis}, wall: "
            f"{dask:.3f}"
        )

    reuse = REUSE
    if args.reuse:
        reuse = reuse_blocks(args.reuse)
        print(f"REUSE measured from --reuse (per block of {REUSE_BLOCK} generations): {reuse}")
    remaining = {
        e.settings.name: e.settings.repetitions * e.settings.evaluations_until(e.settings.generations)
        for e in job.experiments
    }
    counts = [len(develop(genome_from_dict(g))[0].hinges) for g in randoms] or [round(hinges[basis])]
    work = job_work(job, remaining, Sizes(tuple(counts), hinges[basis]), reuse)
    parent = parent_seconds(genomes, dynamics)
    hours, floor = {}, {}
    for p in PHYSICS:
        # Per worker on 2 idle cores: an evaluation's CPU seconds (its share of the pair's) per simulated s.
        cost = {kind: per_evaluation[p, "processes", kind] / args.duration for kind in set(kinds)}
        # Steering and calibration runs in threads, one per core: at the evaluations' cost per core.
        random = cost.get("random", cost[basis]), hinges.get("random", hinges[basis])
        costs = Costs(random[0], cost[basis], cost[basis] / WORKERS, random[1], hinges[basis], parent)
        hours[p] = project(work, costs, WORKERS).total / 3600
        limit = per_replay[p, basis] / args.duration
        floor[p] = (work.evolution_seconds + work.study_seconds) * limit / WORKERS / 3600
    shares = "; ".join(
        f"{e.name}: {e.evaluations:,} evaluations, {e.share:.1%} given by the cache" for e in work.experiments
    )
    print(f"phenotype cache ({'--reuse' if args.reuse else 'REUSE, recorded'}): {shares}")
    print(
        f"paper job: {work.evolution_seconds:.0f} simulated s of evolution to simulate, "
        f"{work.steering_seconds:.0f} of steering ({work.steering_runs} runs, {job.steering.replicates} "
        f"replicates) and {work.calibration_seconds:.0f} of calibration ({work.calibration_runs} runs, "
        f"agents of {work.experiments[0].agent_hinges:.0f} hinges); the parent's phenotype key "
        f"{parent * 1000:.1f} ms per individual"
    )
    print(
        f"floor: {floor['default']:.1f} h default physics, {floor['paper']:.1f} h paper physics "
        f"(both cores at the raw limit of bare mj_step, nothing else)"
    )
    print(
        f"projection: paper job {hours['default']:.1f} h default physics, "
        f"{hours['paper']:.1f} h paper physics ({WORKERS} workers)"
    )


if __name__ == "__main__":
    main()
