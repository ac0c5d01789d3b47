"""Batched steering: one body's runs (gains x replicates) in ``run_batch`` with 2 threads against the same
runs one by one, beside raw MuJoCo stepping of the same runs one by one and two at once.

The steering study's path (``steering.steer``): per body, the brains of ``run_brain`` for the paper's gains
-0.05, 0, 0.05 and replicates 0..K-1 (the stated noise model), one ``Simulator``. The raw reference is
bare ``mj_step(model, data, nstep)`` at the same physics over the same model and steps, with the controls
each run applied (recorded, replayed: the same final state, checked bit for bit): one by one in this
thread, and split over two threads with their own ``MjData`` (what two cores give raw MuJoCo here, the
ceiling of any batching). The batch's outcomes are checked equal to the runs one by one. The machine is
shared, so each pass measures all four side by side and the medians of ``--repeat`` passes are shown.

Run: ``python benchmarks/bench_steering.py [--replicates 4] [--duration 10] [--repeat 3] [--genomes 2]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np

from morphevo.body.io import standard_body
from morphevo.brain.cpg import CpgBrain, random_cpg_brain
from morphevo.genome.genome import develop, random_genome
from morphevo.sim.batch import run_batch
from morphevo.sim.simulate import Simulator
from morphevo.steering.steer import DEFAULT_GAINS, run_brain


def wall(function, *args) -> float:
    """Wall seconds of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def record(simulator: Simulator, brain: CpgBrain, duration: float) -> np.ndarray:
    """The controls a run applied, tick by tick (the observer sees the previous tick's targets)."""
    seen: list[np.ndarray] = []
    simulator.run(brain, duration, observe=lambda data: seen.append(data.ctrl.copy()))
    return np.array(seen[1:])


def replay(model: mujoco.MjModel, data: mujoco.MjData, controls: np.ndarray, nstep: int) -> np.ndarray:
    """Bare physics of one run: reset, then per tick set ctrl and ``mj_step`` with nstep; the final qpos."""
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    for control in controls:
        data.ctrl[:] = control
        mujoco.mj_step(model, data, nstep)
    return data.qpos.copy()


def bodies(genomes: int) -> list[tuple[str, object, CpgBrain]]:
    """The standard bodies with random CPG brains, and random genomes' phenotypes with >= 2 hinges."""
    found = [(name, standard_body(name)) for name in ("spider", "gecko", "snake")]
    chosen = [(name, body, random_cpg_brain(body, np.random.default_rng(1))) for name, body in found]
    rng = np.random.default_rng(7)
    while len(chosen) < 3 + genomes:
        body, brain = develop(random_genome(rng))
        if len(body.hinges) >= 2:
            chosen.append((f"genome {len(chosen) - 2}", body, brain))
    return chosen


def bench(body, brain: CpgBrain, replicates: int, duration: float, repeat: int) -> dict[str, float]:
    """Median wall seconds of the four ways (one by one, batch, raw one by one, raw two at once)."""
    simulator = Simulator(body, "paper")
    brains = [run_brain(brain, 0, 1, g, r, 0) for r in range(replicates) for g in DEFAULT_GAINS]
    controls = [record(simulator, b, duration) for b in brains]
    finals = [simulator.run(b, duration) for b in brains]
    nstep = simulator.physics.steps_per_tick
    models = [simulator.model, simulator.model]
    datas = [mujoco.MjData(simulator.model) for _ in range(2)]
    for c, final in zip(controls, finals, strict=True):  # the replay is the runs' own physics
        assert np.array_equal(replay(models[0], datas[0], c, nstep)[:2], [final.x[-1], final.y[-1]])

    def alone() -> None:
        assert [simulator.run(b, duration) for b in brains] == finals

    def batch() -> None:
        assert run_batch(simulator, brains, duration, threads=2) == finals

    def raw() -> None:
        for c in controls:
            replay(models[0], datas[0], c, nstep)

    def raw_two() -> None:
        halves = [controls[0::2], controls[1::2]]
        with ThreadPoolExecutor(2) as pool:
            list(pool.map(lambda k: [replay(models[k], datas[k], c, nstep) for c in halves[k]], (0, 1)))

    times: dict[str, list[float]] = {"alone": [], "batch": [], "raw": [], "raw_two": []}
    for _ in range(repeat):
        for name, function in (("alone", alone), ("batch", batch), ("raw", raw), ("raw_two", raw_two)):
            times[name].append(wall(function))
    return {name: statistics.median(values) for name, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=4)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--genomes", type=int, default=2)
    args = parser.parse_args()
    runs = args.replicates * len(DEFAULT_GAINS)
    print(
        f"{runs} runs per body ({len(DEFAULT_GAINS)} gains x {args.replicates} replicates), "
        f"{args.duration:g} s each, paper physics; medians of {args.repeat} passes"
    )
    print(f"{'body':>10} {'hinges':>6} {'alone/raw':>9} {'batch/raw':>9} {'speed-up':>8} {'raw 2x':>7}")
    speedups, ceilings = [], []
    for name, body, brain in bodies(args.genomes):
        t = bench(body, brain, args.replicates, args.duration, args.repeat)
        speedups.append(t["alone"] / t["batch"])
        ceilings.append(t["raw"] / t["raw_two"])
        print(
            f"{name:>10} {len(body.hinges):>6} {t['alone'] / t['raw']:>9.2f} {t['batch'] / t['raw']:>9.2f} "
            f"{speedups[-1]:>7.2f}x {ceilings[-1]:>6.2f}x"
        )
    print(
        f"batched steering, 2 threads: {statistics.median(speedups):.2f}x the runs one by one "
        f"(median over bodies; raw MuJoCo two at once: {statistics.median(ceilings):.2f}x)"
    )


if __name__ == "__main__":
    main()
