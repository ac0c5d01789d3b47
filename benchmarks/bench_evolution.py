"""Evolution speed: evaluations per second of a preset's whole run with 1 and 2 local workers, and how far
the evaluations are from raw MuJoCo.

``raw`` is bare ``mj_step(model, data, nstep)`` over the same models, the same number of steps and the same
controls (recorded from the evaluation and replayed), one process. Runs are timed by the wall clock, the
in-process evaluation and raw stepping by CPU time (``time.process_time``, so that other load on a shared
host does not skew the ratio; each evaluation is followed by its replay); the load average is printed.
Ratios:
- evaluation / raw: ``evaluate_genome`` (develop, measures, model build, closed loop), one process, over raw;
- run / raw: the whole 1-worker run (process pool, ask / tell, database commits) over raw.
Both runs must store identical results (checked).

Run: ``python benchmarks/bench_evolution.py [--preset quick] [--seed 1]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from sqlalchemy import select

from morphevo.evolve.evaluation import evaluate_genome
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import preset
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.sim.simulate import Simulator
from morphevo.store.db import open_store
from morphevo.store.schema import RESULT_TABLES, Base, Individual


def timed_run(settings, path: Path, workers: int, seed: int) -> float:
    start = time.perf_counter()
    run_experiment(settings, str(path), seed=seed, workers=workers, progress=False)
    return time.perf_counter() - start


def stored(path: Path) -> tuple[list[dict], dict[str, list]]:
    """The genomes of every individual, and every result row (to compare two runs)."""
    store = open_store(path, create=False)
    with store.session() as session:
        genomes = list(session.scalars(select(Individual.genome).order_by(Individual.id)))
    with store.engine.connect() as connection:
        # The experiment row holds the code version, which a commit between the two runs would change.
        compared = [name for name in RESULT_TABLES if name != "experiment"]
        rows = {name: list(connection.execute(select(Base.metadata.tables[name]))) for name in compared}
    store.close()
    return genomes, rows


def paired_seconds(genome: dict, physics: str, duration: float) -> tuple[float, float]:
    """CPU seconds of ``evaluate_genome`` and, right after, of bare ``mj_step`` replaying its controls.

    The replay must end in the state the evaluation ended in (same physics, bit for bit).
    """
    start = time.process_time()
    evaluate_genome(genome, physics, duration)
    evaluation = time.process_time() - start
    body, brain = develop(genome_from_dict(genome))
    simulator = Simulator(body, physics)
    controls: list[np.ndarray] = []
    states: list[np.ndarray] = []

    def record(data: mujoco.MjData) -> None:
        controls.append(data.ctrl.copy())
        states.append(data.qpos.copy())

    simulator.run(brain, duration, observe=record)
    model, data = simulator.model, mujoco.MjData(simulator.model)
    nstep = simulator.physics.steps_per_tick
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    start = time.process_time()
    for control in controls[1:]:
        data.ctrl[:] = control
        mujoco.mj_step(model, data, nstep)
    raw = time.process_time() - start
    assert np.array_equal(data.qpos, states[-1]), "the replay left the evaluation's physics"
    return evaluation, raw


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="quick")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    settings = preset(args.preset)
    total = settings.repetitions * settings.evaluations_until(settings.generations)
    with tempfile.TemporaryDirectory() as folder:
        seconds = {w: timed_run(settings, Path(folder) / f"w{w}.sqlite", w, args.seed) for w in (1, 2)}
        genomes, rows = stored(Path(folder) / "w1.sqlite")
        assert stored(Path(folder) / "w2.sqlite")[1] == rows, "1 and 2 workers stored different results"
    evaluation, raw = np.sum(
        [paired_seconds(g, settings.physics, settings.duration) for g in genomes], axis=0
    )
    print(f"preset {args.preset}: {total} evaluations of {settings.duration:g} s simulated")
    print(f"  load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for workers, wall in seconds.items():
        print(f"  {workers} worker(s): {wall:7.1f} s, {total / wall:6.2f} evaluations/s")
    print(f"  speed-up 2 vs 1 workers: {seconds[1] / seconds[2]:.2f}")
    print(f"  raw mj_step: {raw:7.1f} s CPU, {total / raw:6.2f} evaluations/s (one core)")
    print(f"  evaluate_genome: {evaluation:7.1f} s CPU")
    print(f"  evaluation / raw: {evaluation / raw:.3f}   run (1 worker, wall) / raw: {seconds[1] / raw:.3f}")


if __name__ == "__main__":
    main()
