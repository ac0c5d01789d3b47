"""Paper-scale speed: the projected wall time of ``morphevo paper --preset paper`` on this machine's 2 cores,
in ``default`` and in ``paper`` physics, from evaluations/s of the real evaluation path measured against
raw MuJoCo in the same run; and a Dask cluster of 2 local workers against the process pool.

The evaluation path is ``morphevo.evolve.evaluation``: ``evaluate_genome`` (develop, measures, model
build, closed loop at 20 Hz) on a ``ProcessEvaluator`` of 2 persistent worker processes, or through an
``ExecutorEvaluator`` on a Dask ``LocalCluster`` of 2 single-threaded worker processes on 127.0.0.1.
The raw limit is bare ``mj_step(model, data, nstep)`` over the same models, steps and controls (each
evaluation's recorded and replayed, checked bit for bit), one process on one core, in each physics; a
2-worker ratio is evaluations/s / (2 x the raw limit's). Genomes: ``--genomes`` random ones and, with
``--db``, ``--evolved`` ones of distinct phenotypes of those stores' final populations (evolved bodies
cost more per step than random ones, and they are what an evolution evaluates after its first
generation). The host
is shared, so every genome's raw replays are followed by its evaluations in every configuration (2
copies each, side by side), ``--repeat`` passes, medians of the per-pass rates.

The projection: the job's evaluations (paper-pop10 and paper-pop50, 10 repetitions each: 45,600 of 30
s), each evolution less the share the phenotype cache gives without simulating
(``evolve.evaluation.PhenotypeCache``) in the evolutions of the ``--reuse`` stores of its shape (population,
offspring, generations, dynamics; the physics and repetitions may differ): the individuals whose
phenotype came earlier in their experiment (0 without one), plus the steering study with its replicates
(2 x ``selection.n`` = 20 agents x 12 replicates x
3 gains x 30 s) and the calibration of each agent (``job.estimate.calibration_runs`` of 30 s for a body
of the evolved genomes' median number of hinges), all at the measured 2-worker rate of the evolved
genomes (the random ones without ``--db``) in the job's CPG dynamics; selection, statistics and the
report take seconds and are left out. ``paper`` keeps paper physics for everything, ``--physics
default`` moves everything to ``default``. The floor beside it: the same simulated seconds with both
cores at the raw limit of one (bare ``mj_step``, nothing else): no evaluation path can beat it.

Run: ``python benchmarks/bench_paper.py [--genomes 4] [--db STORE ... --evolved 4] [--reuse STORE ...]
[--repeat 3]``; ends with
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
from morphevo.job.estimate import calibration_runs
from morphevo.job.settings import job_preset
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.simulate import Simulator
from morphevo.store.db import experiments, final_individuals, open_store
from morphevo.store.schema import Individual, Repetition

#: Workers of every configuration measured (the machine's 2 cores).
WORKERS = 2


@dataclasses.dataclass
class Replay:
    """One genome's model in one physics and the controls its evaluation applied, tick by tick."""

    simulator: Simulator
    controls: np.ndarray
    final_qpos: np.ndarray

    @classmethod
    def record(cls, genome: GenomeData, physics: str, duration: float, dynamics: str) -> Replay:
        body, brain = develop(genome_from_dict(genome), dynamics)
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


#: What makes two evolutions alike for the phenotype cache's share: its population, offspring and
#: generations (convergence) and the CPG dynamics; the physics and the repetitions may differ.
Shape = tuple[int, int, int, str]


def shape(settings: EvolutionSettings) -> Shape:
    return settings.population_size, settings.offspring_size, settings.generations, settings.dynamics


def reused_shares(db: str) -> dict[Shape, tuple[int, int]]:
    """Per shape of evolution in ``db``: how many individuals ``PhenotypeCache`` gives from an earlier
    individual of their experiment (the same ``phenotype_key`` under the experiment's settings), of how
    many."""
    counts: dict[Shape, tuple[int, int]] = {}
    with stored(db) as session:
        for experiment in experiments(session):
            settings = EvolutionSettings.from_dict(experiment.settings)
            fitness = settings.fitness_function(experiment.seed)
            seen: set[str | None] = set()
            reused = total = 0
            genomes = session.scalars(
                select(Individual.genome)
                .join(Repetition)
                .where(Repetition.experiment_id == experiment.id)
                .order_by(Individual.id)
            )
            for genome in genomes:
                key = phenotype_key(genome, settings.physics, settings.duration, settings.dynamics, fitness)
                reused += key is not None and key in seen
                seen.add(key)
                total += 1
            before = counts.get(shape(settings), (0, 0))
            counts[shape(settings)] = (before[0] + reused, before[1] + total)
    return counts


@contextlib.contextmanager
def stored(db: str) -> Iterator[object]:
    """A session of the store at ``db`` (which must exist), closed after."""
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            yield session
    finally:
        store.close()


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


def paper_job_seconds(shares: dict[Shape, tuple[int, int]], hinges: int) -> tuple[float, float, list[str]]:
    """Simulated seconds of ``morphevo paper --preset paper``: its evolutions, each less the share the
    phenotype cache reused in ``shares``' evolutions of its shape (none without one), and the steering
    study and calibration of agents of ``hinges`` hinges; and a line per evolution saying its share."""
    job = job_preset("paper")
    evolution, said = 0.0, []
    for e in job.experiments:
        reused, total = shares.get(shape(e.settings), (0, 0))
        share = reused / total if total else 0.0
        evaluations = e.settings.repetitions * e.settings.evaluations_until(e.settings.generations)
        evolution += evaluations * e.settings.duration * (1 - share)
        source = f"{reused} of {total} individuals of --reuse" if total else "no evolution of its shape given"
        said.append(f"{e.settings.name}: {evaluations} evaluations, {share:.1%} reused ({source})")
    agents = len(job.experiments) * job.selection.n
    steering = job.steering
    runs = steering.replicates * len(steering.gains) * steering.duration
    calibration = calibration_runs(job, hinges) * (job.calibration.duration if job.calibration else 0.0)
    return evolution, agents * (runs + calibration), said


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genomes", type=int, default=4, help="random genomes (default 4)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--db", nargs="+", help="stores whose final populations give the evolved genomes")
    parser.add_argument("--evolved", type=int, default=4, help="evolved genomes from --db (default 4)")
    parser.add_argument(
        "--reuse", nargs="+", default=[], help="stores of evolutions shaped as the job's (the cache's share)"
    )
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
    dynamics = {e.settings.dynamics for e in job_preset("paper").experiments}.pop()
    replays = {p: [Replay.record(g, p, args.duration, dynamics) for g in genomes] for p in physics}
    for replay in (r for rs in replays.values() for r in rs):
        replay.check()
    configurations = {
        (p, "processes"): Evaluation(evaluate_genome, p, args.duration, dynamics) for p in physics
    }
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
            Evaluation(evaluate_genome, "default", args.duration, dynamics), executor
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
        f"{kinds.count('evolved')} evolved), {args.duration:g} s evaluations, {dynamics} dynamics, "
        f"{args.repeat} passes; "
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
    bodies = [r.simulator.body for r, kind in zip(replays["paper"], kinds, strict=True) if kind == basis]
    hinges = int(np.median([len(body.hinges) for body in bodies]))
    shares: dict[Shape, tuple[int, int]] = {}
    for store in args.reuse:
        for key, (reused, total) in reused_shares(store).items():
            before = shares.get(key, (0, 0))
            shares[key] = (before[0] + reused, before[1] + total)
    evolution, study, said = paper_job_seconds(shares, hinges)
    hours = {
        p: (evolution + study) / (rates[p, "processes", basis] * args.duration) / 3600
        for p in ("default", "paper")
    }
    job = job_preset("paper")
    print("phenotype cache: " + "; ".join(said))
    print(
        f"paper job: {evolution:.0f} simulated s of evolution to simulate, {study:.0f} of steering "
        f"({job.steering.replicates} replicates) and calibration ({calibration_runs(job, hinges)} runs per "
        f"agent of {hinges} hinges), at the {basis} genomes' rates"
    )
    floor = {p: (evolution + study) / (WORKERS * limits[p, basis] * args.duration) / 3600 for p in hours}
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
