"""Is a faster physics preset faithful to the paper's (RK4 at 1 ms)? Fitness (paper Eq. 4) of the same
bodies and brains under each candidate against the paper preset, over full-length runs.

Bodies: ``--bodies`` random genomes (``random_genome`` of generators seeded (seed, i)) and the
``--evolved`` best distinct individuals of an evolution: those of every experiment in ``--db``, or of a
short run of the ``quick`` preset into a temporary SQLite file. Each body runs its own CPG brain, s = 0.

Per candidate, over the bodies whose paper run succeeded (a failed candidate run counts as fitness 0,
as in evolution): the median and 90th percentile of |f - f_paper| / f_paper over the bodies that move
(f_paper >= ``MOVING`` m; the relative error of a body that stands still is noise over nothing),
Spearman's rank correlation of f over all bodies, and the speed-up: CPU seconds of the paper runs over
the candidate's. Pass: median <= 2 % and Spearman >= 0.95. The noise floor rows compare the paper
preset with itself from a disturbed initial state: the core 1e-9 m higher, or the first hinge turned by
1e-9 rad. A moving body is *regular* when the two disturbances move its fitness by less than 0.1 %
(else *chaotic*); the medians over each kind are printed beside.

Run: ``python benchmarks/validate_physics.py [--bodies 30] [--seed 1] [--evolved 12] [--db run.sqlite]
[--candidates Euler@1 RK4@2 ...] [--duration 30] [--workers 2] [--csv per-body.csv]``.
"""

from __future__ import annotations

import argparse
import csv
import math
import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import spearmanr
from sqlalchemy import select

from morphevo.body.io import body_to_json
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.physics import PHYSICS_PRESETS, PhysicsSettings
from morphevo.sim.simulate import Simulator
from morphevo.store.db import experiments, open_store
from morphevo.store.schema import Individual, Repetition

#: A body moves when its paper fitness is at least this, m in the run.
MOVING = 0.01
#: Pass thresholds: median relative error of fitness, Spearman's rho.
MAX_MEDIAN_ERROR = 0.02
MIN_SPEARMAN = 0.95
#: The candidates of the issue, integrator@timestep in ms.
CANDIDATES = [
    f"{integrator}@{ms}"
    for integrator in ("Euler", "implicitfast", "implicit")
    for ms in ("1", "2", "2.5", "5")
] + ["RK4@2", "RK4@2.5"]
#: The initial state's disturbance of the noise floor: m (the core's height) or rad (the first hinge).
DISTURBANCE = 1e-9
#: A moving body is regular when the disturbances change its fitness by less than this fraction.
REGULAR = 1e-3


@dataclass(frozen=True)
class Config:
    """One physics to run every body in: a preset's settings, from the initial state or one with
    ``qpos[disturbed]`` moved by ``DISTURBANCE`` (the noise floor)."""

    name: str
    physics: PhysicsSettings
    disturbed: str | None = None


def candidate(text: str) -> Config:
    """``INTEGRATOR@MS``, e.g. ``implicitfast@2.5`` (argparse type)."""
    integrator, _, ms = text.partition("@")
    try:
        return Config(text, PhysicsSettings(integrator, float(ms) / 1000))
    except (ValueError, MorphevoError) as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: not INTEGRATOR@MS ({exc})") from None


def run(genome: dict[str, Any], config: Config, duration: float) -> tuple[float | None, float]:
    """(fitness or None when the run failed, CPU seconds of the closed loop) of a genome in one physics."""
    body, brain = develop(genome_from_dict(genome))
    simulator = Simulator(body, config.physics)
    if config.disturbed == "core":
        simulator.model.qpos0[2] += DISTURBANCE
    elif config.disturbed == "hinge":
        simulator.model.qpos0[simulator.model.joint(body.hinges[0].path).qposadr[0]] += DISTURBANCE
    start = time.process_time()
    try:
        fitness = simulator.run(brain, duration).fitness
    except EvaluationError:
        fitness = None
    return fitness, time.process_time() - start


def evolved_genomes(db: str | None, count: int, seed: int, workers: int) -> list[dict[str, Any]]:
    """The ``count`` fittest genomes of distinct phenotypes of every experiment in ``db`` (or of a short
    evolution)."""
    if count == 0:
        return []
    with tempfile.TemporaryDirectory() as folder:
        if db is None:
            db = str(Path(folder) / "evolved.sqlite")
            settings = preset("quick").replace(name="validate-physics")
            run_experiment(settings, db, seed=seed, workers=workers, progress=False)
        store = open_store(db, create=False)
        try:
            with store.session() as session:
                ids = [e.id for e in experiments(session)]
                query = (
                    select(Individual.genome)
                    .join(Repetition)
                    .where(Repetition.experiment_id.in_(ids), Individual.failure.is_(None))
                    .order_by(Individual.fitness.desc(), Individual.id)
                )
                genomes: dict[str, dict[str, Any]] = {}
                for genome in session.scalars(query):
                    body, brain = develop(genome_from_dict(genome))
                    genomes.setdefault(body_to_json(body) + repr(brain.weights.tolist()), genome)
                    if len(genomes) == count:
                        break
        finally:
            store.close()
    return list(genomes.values())


def measure(
    genomes: list[dict[str, Any]], configs: list[Config], duration: float, workers: int
) -> dict[str, list[tuple[float | None, float]]]:
    """Every genome in every configuration, on ``workers`` processes: {config: [(fitness, cpu s)]}."""
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        futures = {c.name: [pool.submit(run, g, c, duration) for g in genomes] for c in configs}
        return {name: [f.result() for f in fs] for name, fs in futures.items()}


@dataclass(frozen=True)
class Row:
    """One configuration against the paper preset: relative errors of fitness over the moving bodies
    (``median``, ``p90``; ``regular``, ``chaotic``: medians over those kinds), Spearman's rho over all."""

    name: str
    median: float
    p90: float
    spearman: float
    speedup: float
    regular: float
    chaotic: float
    failed: int

    @property
    def passes(self) -> bool:
        return self.median <= MAX_MEDIAN_ERROR and self.spearman >= MIN_SPEARMAN


def compare(
    name: str, fitness: dict[str, np.ndarray], seconds: dict[str, np.ndarray], regular: np.ndarray
) -> Row:
    """The metrics of configuration ``name`` against ``paper`` (arrays over the bodies whose paper run
    succeeded; NaN fitness: a failed run, counted as 0)."""
    f_paper, f_other = fitness["paper"], np.nan_to_num(fitness[name])
    moving = f_paper >= MOVING
    error = np.abs(f_other - f_paper) / np.where(moving, f_paper, 1.0)
    return Row(
        name,
        median=float(np.median(error[moving])),
        p90=float(np.quantile(error[moving], 0.9)),
        spearman=float(spearmanr(f_paper, f_other).statistic),
        speedup=float(seconds["paper"].sum() / seconds[name].sum()),
        regular=float(np.median(error[regular])) if regular.any() else math.nan,
        chaotic=float(np.median(error[moving & ~regular])) if (moving & ~regular).any() else math.nan,
        failed=int(np.isnan(fitness[name]).sum()),
    )


def write_csv(path: str, genomes: list[dict[str, Any]], results: dict[str, list]) -> None:
    """One row per body: its kind, modules, hinges and fitness in every configuration."""
    names = list(results)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["body", "modules", "hinges", *names])
        for i, genome in enumerate(genomes):
            body, _ = develop(genome_from_dict(genome))
            fitness = ["" if results[n][i][0] is None else repr(results[n][i][0]) for n in names]
            writer.writerow([i, len(body.placements), len(body.hinges), *fitness])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bodies", type=int, default=30, help="random genomes (default 30)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--evolved", type=int, default=12, help="evolved individuals (default 12)")
    parser.add_argument("--db", help="take the evolved individuals from this store instead of evolving")
    parser.add_argument("--candidates", nargs="+", type=candidate, default=[candidate(c) for c in CANDIDATES])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--csv", help="write every body's fitness in every configuration here")
    args = parser.parse_args()

    started = time.perf_counter()
    rngs = [np.random.default_rng((args.seed, i)) for i in range(args.bodies)]
    genomes = [genome_to_dict(random_genome(rng)) for rng in rngs]
    genomes += evolved_genomes(args.db, args.evolved, args.seed, args.workers)
    paper = PHYSICS_PRESETS["paper"]
    noise = [
        Config("paper, core 1e-9 m higher", paper, disturbed="core"),
        Config("paper, first hinge 1e-9 rad", paper, disturbed="hinge"),
    ]
    configs = [Config("paper", paper), *noise, *args.candidates]
    results = measure(genomes, configs, args.duration, args.workers)
    if args.csv:
        write_csv(args.csv, genomes, results)

    ran = np.array([f is not None for f, _ in results["paper"]])
    fitness = {n: np.array([math.nan if f is None else f for f, _ in r])[ran] for n, r in results.items()}
    seconds = {n: np.array([t for _, t in r])[ran] for n, r in results.items()}
    f_paper = fitness["paper"]
    moving = f_paper >= MOVING
    spread = [
        np.abs(np.nan_to_num(fitness[c.name]) - f_paper) / np.where(moving, f_paper, 1.0) for c in noise
    ]
    regular = moving & (np.max(spread, axis=0) < REGULAR)
    minutes = (time.perf_counter() - started) / 60
    chaotic = moving & ~regular
    print(
        f"{len(genomes)} bodies ({args.bodies} random from seed {args.seed}, {len(genomes) - args.bodies} "
        f"evolved), {args.duration:g} s runs, {minutes:.0f} min on {args.workers} processes; paper runs "
        f"failed: {int((~ran).sum())}; moving (fitness >= {MOVING:g} m): {int(moving.sum())}, of which "
        f"regular: {int(regular.sum())}, chaotic: {int(chaotic.sum())}"
    )
    cpu = np.array([t for _, t in results["paper"]])
    print(
        f"CPU seconds of a paper run: random bodies {cpu[: args.bodies].mean():.2f} on average, evolved "
        f"{cpu[args.bodies :].mean() if len(cpu) > args.bodies else math.nan:.2f}"
    )
    print(
        "| physics | median rel. error | 90th percentile | Spearman | speed-up vs paper "
        "| median, regular | median, chaotic | failed | passes |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    rows = [compare(c.name, fitness, seconds, regular) for c in configs[1:]]
    for row in rows:
        verdict = "noise floor" if row.name in {c.name for c in noise} else ("yes" if row.passes else "no")
        print(
            f"| {row.name} | {row.median:.1%} | {row.p90:.0%} | {row.spearman:.3f} | {row.speedup:.2f} "
            f"| {row.regular:.1%} | {row.chaotic:.1%} | {row.failed} | {verdict} |"
        )
    passing = [row for row in rows[len(noise) :] if row.passes]
    best = max(passing, key=lambda row: row.speedup, default=None)
    print(f"fastest passing candidate: {best.name if best else 'none'}")


if __name__ == "__main__":
    main()
