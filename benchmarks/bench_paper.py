"""Paper-scale speed: evaluations/s of the real evaluation path against the raw MuJoCo limit, worker memory,
and the projected wall time of the paper's experiments on this machine.

The evaluation path is ``morphevo.evolve.evaluation``: a ``ProcessEvaluator`` (persistent worker
processes) running ``evaluate_genome`` (develop, measures, model build, closed loop at 20 Hz), at the
``default`` and the ``paper`` preset with 1 and 2 workers. The raw limit is bare
``mj_step(model, data, nstep)`` at paper physics (RK4, 1 ms) over the same models, the same number of
steps and the controls each evaluation applied (recorded and replayed: the same physics, checked bit for
bit), in this process on one core. Each ratio is evaluations/s / (workers x the raw limit's), and
beside it the CPU seconds of the raw stepping over the workers' (less sensitive to other load). The
machine is shared, so wall clocks scatter and neighbouring runs are compared: each genome's raw replay
is followed by its evaluation in every configuration (as many copies as workers, evaluated side by
side), and by two copies of the replay stepped at once in two processes (what two cores give raw
MuJoCo here); ``--repeat`` such passes over the genomes, medians of the per-pass ratios. Also: peak RSS per
worker (VmHWM), run_batch with 2 threads against the same runs one by one, and the projected wall time of
the paper scale (2 experiments x 10 repetitions x (mu + 150 lambda) evaluations) with 2 workers.

Run: ``python benchmarks/bench_paper.py [--genomes 8] [--seed 1] [--repeat 3] [--duration 30]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import time
from pathlib import Path

import mujoco
import numpy as np

from morphevo.evolve.evaluation import Evaluation, ProcessEvaluator, evaluate_genome
from morphevo.evolve.settings import preset
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.physics import PHYSICS_PRESETS
from morphevo.sim.batch import run_batch
from morphevo.sim.simulate import Simulator

#: The paper's experiments, whose evaluations the projection counts.
PAPER_PRESETS = ("paper-pop10", "paper-pop50")
#: (physics preset, workers) of the evaluators measured.
CONFIGURATIONS = (("default", 1), ("default", 2), ("paper", 1), ("paper", 2))
#: Sensory gains of the run_batch check (a steering study's, and one more).
GAINS = (-0.05, 0.0, 0.05, 0.1)


@dataclasses.dataclass
class Replay:
    """One genome's paper-physics model and the controls its evaluation applied, tick by tick."""

    simulator: Simulator
    controls: np.ndarray
    final_qpos: np.ndarray

    @classmethod
    def record(cls, genome: dict, duration: float) -> Replay:
        body, brain = develop(genome_from_dict(genome))
        simulator = Simulator(body, "paper")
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


#: The replays, for the forked helpers that step two at once.
_REPLAYS: list[Replay] = []


def _step_replay(i: int) -> tuple[float, float]:
    """Wall and CPU seconds of stepping replay ``i`` (in a forked helper process)."""
    cpu = time.process_time()
    return wall(_REPLAYS[i].step), time.process_time() - cpu


def wall(function, *args) -> float:
    """Wall seconds of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def _processes() -> dict[int, int]:
    """{pid: parent pid} of every process (Linux /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rpartition(")")[2].split()[1])
    return parents


def _workers() -> set[int]:
    """This process's grandchildren: the pool workers the forkserver started."""
    parents = _processes()
    children = {pid for pid, parent in parents.items() if parent == os.getpid()}
    return {pid for pid, parent in parents.items() if parent in children}


def cpu_seconds(pids: set[int]) -> float:
    """User + system CPU seconds the processes have used (Linux /proc)."""
    ticks = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        ticks += int(fields[11]) + int(fields[12])
    return ticks / os.sysconf("SC_CLK_TCK")


def peak_rss_mib(pid: int) -> float:
    """VmHWM (peak resident set) of a process, MiB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def batch_speedup(genome: dict, duration: float) -> float:
    """Wall time of one body's runs at ``GAINS`` one by one over that of ``run_batch`` with 2 threads."""
    body, brain = develop(genome_from_dict(genome))
    simulator = Simulator(body, "paper")
    brains = [dataclasses.replace(brain, sensory_gain=gain) for gain in GAINS]
    alone = wall(lambda: [simulator.run(b, duration) for b in brains])
    return alone / wall(run_batch, simulator, brains, duration, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--genomes", type=int, default=8, help="random genomes (default 8)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()

    genomes = [
        genome_to_dict(random_genome(np.random.default_rng((args.seed, i)))) for i in range(args.genomes)
    ]
    replays = [Replay.record(g, args.duration) for g in genomes]
    for replay in replays:
        replay.step()
        if not np.array_equal(replay.simulator.data.qpos, replay.final_qpos):
            raise SystemExit("the raw replay does not reproduce the evaluation's physics")
    order = np.argsort([-wall(r.step) for r in replays])
    _REPLAYS[:] = replays
    pair = multiprocessing.get_context("fork").Pool(2)  # before any thread starts here
    evaluators, workers = {}, {}
    for physics, count in CONFIGURATIONS:
        before = _workers()
        evaluator = ProcessEvaluator(Evaluation(evaluate_genome, physics, args.duration), count)
        evaluator([genomes[order[-1]]] * count)  # starts every worker (the pool starts them on demand)
        evaluators[physics, count], workers[physics, count] = evaluator, _workers() - before
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    # Per pass: seconds of raw stepping (wall, CPU) and of each configuration's evaluations (wall, CPU).
    # The same for raw stepping in two processes at once (per process).
    raw_s, seconds = np.zeros((args.repeat, 2)), np.zeros((len(CONFIGURATIONS), args.repeat, 2))
    pair_s = np.zeros((args.repeat, 2))
    try:
        for repeat in range(args.repeat):
            for i, (genome, replay) in enumerate(zip(genomes, replays, strict=True)):
                cpu = time.process_time()
                raw_s[repeat] += wall(replay.step), time.process_time() - cpu
                pair_s[repeat] += np.mean(pair.map(_step_replay, [i, i], chunksize=1), axis=0)
                for k, (key, evaluator) in enumerate(evaluators.items()):
                    cpu = cpu_seconds(workers[key])
                    seconds[k, repeat, 0] += wall(evaluator, [genome] * key[1])
                    seconds[k, repeat, 1] += cpu_seconds(workers[key]) - cpu
        peaks = {key: max(peak_rss_mib(pid) for pid in pids) for key, pids in workers.items()}
    finally:
        pair.terminate()
        for evaluator in evaluators.values():
            evaluator.close()
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")

    steps = sum(len(r.controls) for r in replays) * PHYSICS_PRESETS["paper"].steps_per_tick
    modules = [len(r.simulator.body.placements) for r in replays]
    raw = float(np.median(raw_s[:, 0]))
    print(
        f"{len(genomes)} random genomes (seed {args.seed}; {min(modules)}-{max(modules)} modules), "
        f"{args.duration:g} s evaluations, median of {args.repeat} repeats"
    )
    print(
        f"raw limit at paper physics: {len(replays) / raw:.3f} evaluations/s on one core "
        f"({raw / steps * 1e6:.1f} us per RK4 step); default preset = {PHYSICS_PRESETS['default']}"
    )
    print("| preset | workers | evaluations/s | per worker / raw limit | raw CPU / worker CPU | peak RSS |")
    print("|---|---|---|---|---|---|")
    pair_ratio = float(np.median(raw_s[:, 0] / pair_s[:, 0]))
    pair_cpu = float(np.median(raw_s[:, 1] / pair_s[:, 1]))
    print(
        f"| raw mj_step | 2 processes | {2 * len(genomes) / np.median(pair_s[:, 0]):.3f} | {pair_ratio:.3f} "
        f"| {pair_cpu:.3f} | |"
    )
    rates = {}
    for k, key in enumerate(CONFIGURATIONS):
        rates[key] = float(np.median(key[1] * len(genomes) / seconds[k, :, 0]))
        ratio = float(np.median(raw_s[:, 0] / seconds[k, :, 0]))
        cpu = float(np.median(key[1] * raw_s[:, 1] / seconds[k, :, 1]))
        print(f"| {key[0]} | {key[1]} | {rates[key]:.3f} | {ratio:.3f} | {cpu:.3f} | {peaks[key]:.0f} MiB |")
    total = sum(s.repetitions * s.evaluations_until(s.generations) for s in map(preset, PAPER_PRESETS))
    for physics in ("paper", "default"):
        hours = total / rates[physics, 2] / 3600
        print(f"paper scale ({total} evaluations), 2 workers, {physics} physics: {hours:.1f} h")
    speedup = batch_speedup(genomes[int(order[0])], args.duration)
    print(f"run_batch, 2 threads, {len(GAINS)} gains of the costliest body: {speedup:.2f}x one by one")


if __name__ == "__main__":
    main()
