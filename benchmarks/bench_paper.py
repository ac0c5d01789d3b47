"""Paper-scale speed: the projected wall time of ``morphevo paper --preset paper`` on this machine's 2 cores,
in ``default`` and in ``paper`` physics, from evaluations/s of the real evaluation path measured against
raw MuJoCo in the same run; and a Dask cluster of 2 local workers against the process pool.

The evaluation path is ``morphevo.evolve.evaluation``: ``evaluate_genome`` (develop, measures, model
build, closed loop at 20 Hz) on a ``ProcessEvaluator`` of 2 persistent worker processes, or through an
``ExecutorEvaluator`` on a Dask ``LocalCluster`` of 2 single-threaded worker processes on 127.0.0.1.
The raw limit is bare ``mj_step(model, data, nstep)`` over the same models, steps and controls (each
evaluation's recorded and replayed, checked bit for bit), one process on one core, in each physics; a
2-worker ratio is evaluations/s / (2 x the raw limit's). Genomes: ``--genomes`` random ones and, with
``--db``, ``--evolved`` distinct ones of that store's final populations (evolved bodies cost more per
step than random ones, and they are what an evolution evaluates after its first generation). The host
is shared, so every genome's raw replays are followed by its evaluations in every configuration (2
copies each, side by side), ``--repeat`` passes, medians of the per-pass rates.

The projection: the job's evaluations (paper-pop10 and paper-pop50, 10 repetitions each: 45,600 of 30
s) plus the steering study with replicates (2 x ``selection.n`` = 20 agents x K = 8 replicates x 3 gains
x 30 s) and a calibration of ``CALIBRATION_RUNS`` runs of ``CALIBRATION_SECONDS`` s per agent, all at
the measured 2-worker rate per simulated second of the evolved genomes (the random ones without
``--db``); selection, statistics and the report take seconds and are left out. ``paper`` keeps paper
physics for everything, ``--physics default`` moves everything to ``default``.

Run: ``python benchmarks/bench_paper.py [--genomes 4] [--db STORE --evolved 4] [--repeat 3]``; ends with
``projection: paper job X.X h default physics, Y.Y h paper physics (2 workers)``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import logging
import os
import time
from collections.abc import Iterator

import mujoco
import numpy as np

from morphevo.evolve.evaluation import (
    Evaluation,
    ExecutorEvaluator,
    GenomeData,
    ProcessEvaluator,
    evaluate_genome,
)
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.job.settings import job_preset
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.simulate import Simulator
from morphevo.store.db import experiments, final_individuals, open_store

#: The steering study with replicates the projection assumes: K replicates per agent and gain.
REPLICATES = 8
#: The calibration per agent the projection assumes: runs, simulated seconds each.
CALIBRATION_RUNS, CALIBRATION_SECONDS = 100, 10.0
#: Workers of every configuration measured (the machine's 2 cores).
WORKERS = 2


@dataclasses.dataclass
class Replay:
    """One genome's model in one physics and the controls its evaluation applied, tick by tick."""

    simulator: Simulator
    controls: np.ndarray
    final_qpos: np.ndarray

    @classmethod
    def record(cls, genome: GenomeData, physics: str, duration: float) -> Replay:
        body, brain = develop(genome_from_dict(genome))
        simulator = Simulator(body, physics)
        seen: list[np.ndarray] = []
        simulator.run(brain, duration, observe=lambda data: seen.append(data.ctrl.copy()))
        # The observer sees data.ctrl before each tick's controller: the previous tick's targets.
        return cls(simulator, np.array(seen[1:]), simulator.data.qpos.copy())

    def step(self) -> None:
        """The bare physics of the evaluation: reset, then per tick set ctrl and ``mj_step`` with nstep."""
        model, data = self.simulator.model, self.simulator.data
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        for control in self.controls:
            data.ctrl[:] = control
            mujoco.mj_step(model, data, self.simulator.physics.steps_per_tick)

    def check(self) -> None:
        self.step()
        if not np.array_equal(self.simulator.data.qpos, self.final_qpos):
            raise SystemExit("the raw replay does not reproduce the evaluation's physics")


def wall(function, *args) -> float:
    """Wall seconds of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def evolved_genomes(db: str, count: int) -> list[GenomeData]:
    """Up to ``count`` distinct genomes of the final populations of every experiment in ``db``, taken
    slot by slot across the repetitions."""
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            members = [i for e in experiments(session) for i in final_individuals(session, e.id)]
    finally:
        store.close()
    by_slot = sorted(enumerate(members), key=lambda pair: (pair[0] % 10, pair[0]))
    distinct: dict[str, GenomeData] = {}
    for _, individual in by_slot:
        distinct.setdefault(repr(individual.genome), individual.genome)
    return list(distinct.values())[:count]


@contextlib.contextmanager
def dask_cluster(workers: int) -> Iterator[object]:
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


def paper_job_seconds() -> tuple[float, float]:
    """Simulated seconds of ``morphevo paper --preset paper``: (evolution, steering and calibration)."""
    job = job_preset("paper")
    evolution = sum(
        e.settings.repetitions * e.settings.evaluations_until(e.settings.generations) * e.settings.duration
        for e in job.experiments
    )
    agents = len(job.experiments) * job.selection.n
    steering = agents * REPLICATES * len(job.steering.gains) * job.steering.duration
    return evolution, steering + agents * CALIBRATION_RUNS * CALIBRATION_SECONDS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genomes", type=int, default=4, help="random genomes (default 4)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--db", help="a store whose final populations give the evolved genomes")
    parser.add_argument("--evolved", type=int, default=4, help="evolved genomes from --db (default 4)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()

    genomes = [
        genome_to_dict(random_genome(np.random.default_rng((args.seed, i)))) for i in range(args.genomes)
    ]
    kinds = ["random"] * len(genomes)
    if args.db:
        evolved = evolved_genomes(args.db, args.evolved)
        genomes += evolved
        kinds += ["evolved"] * len(evolved)
    physics = ["default", "paper"]
    replays = {p: [Replay.record(g, p, args.duration) for g in genomes] for p in physics}
    for replay in (r for rs in replays.values() for r in rs):
        replay.check()
    configurations = {(p, "processes"): Evaluation(evaluate_genome, p, args.duration) for p in physics}
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    # Seconds per pass and genome: raw stepping by physics, evaluations by configuration (2 copies).
    raw = {p: np.zeros((args.repeat, len(genomes))) for p in physics}
    seconds = {key: np.zeros((args.repeat, len(genomes))) for key in [*configurations, ("default", "dask")]}
    with contextlib.ExitStack() as stack:
        evaluators = {key: ProcessEvaluator(e, WORKERS) for key, e in configurations.items()}
        for evaluator in evaluators.values():
            stack.callback(evaluator.close)
        executor = stack.enter_context(dask_cluster(WORKERS))
        evaluators["default", "dask"] = ExecutorEvaluator(
            Evaluation(evaluate_genome, "default", args.duration), executor
        )
        for evaluator in evaluators.values():
            evaluator([genomes[0]] * WORKERS)  # every worker started and warm
        for repeat in range(args.repeat):
            for i, genome in enumerate(genomes):
                for p in physics:
                    raw[p][repeat, i] = wall(replays[p][i].step)
                for key, evaluator in evaluators.items():
                    seconds[key][repeat, i] = wall(evaluator, [genome] * WORKERS)
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")

    kind_of = np.array(kinds)
    basis = "evolved" if "evolved" in kinds else "random"
    print(
        f"{len(genomes)} genomes ({kinds.count('random')} random from seed {args.seed}, "
        f"{kinds.count('evolved')} evolved), {args.duration:g} s evaluations, {args.repeat} passes; "
        f"default = {PHYSICS_PRESETS['default'].spec}, paper = {PHYSICS_PRESETS['paper'].spec}"
    )
    print(
        "| physics | evaluator | genomes | evaluations/s | per worker / raw limit | raw limit, evaluations/s "
        "(1 core) | vs paper physics |"
    )
    print("|---|---|---|---|---|---|---|")
    rates, limits = {}, {}
    for key, table in seconds.items():
        for kind in sorted(set(kinds)):
            mask = kind_of == kind
            rates[(*key, kind)] = float(np.median(WORKERS * mask.sum() / table[:, mask].sum(axis=1)))
            limits[key[0], kind] = float(np.median(mask.sum() / raw[key[0]][:, mask].sum(axis=1)))
    for (p, evaluator, kind), rate in rates.items():
        limit, versus = limits[p, kind], rate / rates["paper", "processes", kind]
        print(
            f"| {p} | {evaluator} | {kind} | {rate:.3f} | {rate / (WORKERS * limit):.3f} | {limit:.3f} "
            f"| {versus:.2f}x |"
        )
    dask = rates["default", "dask", basis] / rates["default", "processes", basis]
    print(f"Dask LocalCluster (2 workers) / process pool (2 workers), default physics, {basis}: {dask:.3f}")
    evolution, study = paper_job_seconds()
    hours = {
        p: (evolution + study) / (rates[p, "processes", basis] * args.duration) / 3600
        for p in ("default", "paper")
    }
    print(
        f"paper job: {evolution:.0f} simulated s of evolution, {study:.0f} of steering "
        f"({REPLICATES} replicates) and calibration ({CALIBRATION_RUNS} runs of {CALIBRATION_SECONDS:g} s "
        f"per agent), at the {basis} genomes' rates"
    )
    print(
        f"projection: paper job {hours['default']:.1f} h default physics, "
        f"{hours['paper']:.1f} h paper physics ({WORKERS} workers)"
    )


if __name__ == "__main__":
    main()
