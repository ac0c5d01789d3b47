"""How close one evaluation comes to raw MuJoCo: CPU time of a closed-loop evaluation divided by the CPU
time of bare ``mj_step(model, data, nstep)`` calls over the same model, the same number of steps and the
same controls (so the same physics, checked bit for bit). Target: <= 1.03 with a CPG brain.

Run: ``python benchmarks/bench_simulation.py [--repeat 9] [--duration 30] [--physics paper] [--brain sine
continuous paper-code continuous-open paper-code-open hold] [--bodies snake spider gecko genome:0
genome:1]``.

Bodies: the standard ones, ``genome:K``, the K-th random genome (``random_genome`` from seed 2024,
those with at least 4 hinges) developed, and ``evolved:K``, the K-th evolved-like genome shipped with
morphevo (``morphevo.job.estimate.evolved_sample``). Brains: ``continuous`` and ``paper-code`` CPGs
(docs/cpg.md; random weights uniform in [-1, 1] on a standard body, the genome's own CPPN weights on a
genome), both with sensory gain 0.05 into hinge 0 (so s changes every tick: the closed loop of a
steering run); ``continuous-open`` and ``paper-code-open`` the same at gain 0, as evolution runs them
(the simulator plans the targets and MuJoCo's rollout steps through them, ``sim.simulate``); ``sine``
the open-loop sine; ``hold`` a controller that returns the same array every tick (what the simulator's
own loop costs).
Evaluation and raw runs alternate, ``--repeat`` times each, timed in process CPU seconds (other jobs on
the machine then count less). The ratio is of the fastest runs of each kind (the least disturbed, as
``timeit`` advises); the median ratio of each evaluation to the raw run after it is printed beside it,
and us/tick is the difference of the fastest runs per control tick (controller and loop together, in
place: after a tick's physics steps the caches are cold). ctrl us is the controller alone per tick (its
plan at gain 0), fed the
evaluation's recorded sensors outside the simulator (warm caches; fastest of ``--repeat`` runs).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from morphevo.body.io import standard_body, standard_body_names
from morphevo.brain.cpg import random_cpg_brain
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict
from morphevo.job.estimate import evolved_sample
from morphevo.physics import CONTROL_RATE, physics_settings
from morphevo.sim.simulate import Simulator
from morphevo.sim.sine import random_sine_brain

BRAINS = ("sine", "continuous", "paper-code", "continuous-open", "paper-code-open", "hold")
GENOME_SEED = 2024


def genome_body_and_brain(index: int, dynamics: str):
    """The ``index``-th random genome with at least 4 hinges, developed with ``dynamics``."""
    rng = np.random.default_rng(GENOME_SEED)
    found = -1
    while True:
        genome = random_genome(rng)
        body, brain = develop(genome, dynamics)
        found += len(body.hinges) >= 4
        if found == index:
            return body, brain


def body_and_brain(name: str, kind: str):
    """The body ``name`` and a brain of ``kind`` for it (seeded)."""
    dynamics = "continuous" if kind in ("sine", "hold") else kind.removesuffix("-open")
    if name.startswith("genome:"):
        body, brain = genome_body_and_brain(int(name.removeprefix("genome:")), dynamics)
    elif name.startswith("evolved:"):
        genome = evolved_sample()[int(name.removeprefix("evolved:"))]["genome"]
        body, brain = develop(genome_from_dict(genome), dynamics)
    else:
        body = standard_body(name)
        brain = random_cpg_brain(body, np.random.default_rng(0), dynamics=dynamics)
    if kind == "sine":
        return body, random_sine_brain(body, np.random.default_rng(0))
    brain = dataclasses.replace(brain, sensory_gain=0.0 if kind.endswith("-open") else 0.05, input_hinge=0)
    return body, (Hold(brain) if kind == "hold" else brain)


class Hold:
    """A brain whose controller returns the first targets of ``brain`` at every tick."""

    def __init__(self, brain) -> None:
        self.num_hinges = brain.num_hinges
        self._brain = brain

    def controller(self):
        targets = np.array(np.tanh(self._brain.start_state()[0]), dtype=float)

        class Holding:
            sensory_value = 0.0

            def control(self, sensors, dt):
                return targets

        return Holding()


class Recorder:
    """Wraps a brain and keeps the sensors its controller saw and the targets it returned (for the raw
    replay and the controller alone)."""

    def __init__(self, brain) -> None:
        self.brain = brain
        self.sensors: list = []
        self.targets: list[np.ndarray] = []

    @property
    def num_hinges(self) -> int:
        return self.brain.num_hinges

    def controller(self):
        inner, seen, targets = self.brain.controller(), self.sensors, self.targets

        class Recording:
            def control(self, sensors, dt):
                seen.append(sensors)
                out = np.array(inner.control(sensors, dt), dtype=float)
                targets.append(out)
                return out

            @property
            def sensory_value(self):
                return inner.sensory_value

        return Recording()


def timed(function, *args) -> float:
    """CPU seconds of one call."""
    start = time.process_time()
    function(*args)
    return time.process_time() - start


def controller_alone(brain, sensors: list, dt: float) -> None:
    """A fresh controller of ``brain`` fed the recorded ``sensors``, outside the simulator (warm caches);
    one that plans (gain 0) makes its plan."""
    controller = brain.controller()
    plan = getattr(controller, "plan", None)
    if plan is not None and plan(len(sensors), dt) is not None:
        return
    for reading in sensors:
        controller.control(reading, dt)


def raw_replay(simulator: Simulator, controls: np.ndarray, data: mujoco.MjData) -> None:
    """The bare physics: reset, then per tick set ctrl and ``mj_step`` with ``nstep``."""
    model, nstep = simulator.model, simulator.physics.steps_per_tick
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    for ctrl in controls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep)


def bench(name: str, kind: str, duration: float, repeat: int, physics: str) -> dict[str, float]:
    body, brain = body_and_brain(name, kind)
    simulator = Simulator(body, physics)
    recorder = Recorder(brain)
    reference = simulator.run(recorder, duration)
    controls = np.array(recorder.targets).reshape(-1, len(body.hinges))
    raw_data = mujoco.MjData(simulator.model)
    raw_replay(simulator, controls, raw_data)
    if not np.array_equal(raw_data.qpos[:2], [reference.x[-1], reference.y[-1]]):
        raise SystemExit(f"{name}: the raw replay does not reproduce the evaluation's physics")
    evaluation, raw = [], []
    for _ in range(repeat):
        evaluation.append(timed(simulator.run, brain, duration))
        raw.append(timed(raw_replay, simulator, controls, raw_data))
    evaluation, raw = np.array(evaluation), np.array(raw)
    ticks, steps = len(controls), len(controls) * simulator.physics.steps_per_tick
    alone = min(timed(controller_alone, brain, recorder.sensors, 1.0 / CONTROL_RATE) for _ in range(repeat))
    return {
        "hinges": len(body.hinges),
        "evaluation_s": float(evaluation.min()),
        "raw_s": float(raw.min()),
        "us_per_step": float(raw.min()) / steps * 1e6,
        "ratio": float(evaluation.min() / raw.min()),
        "pair_ratio": float(np.median(evaluation / raw)),
        "us_per_tick": float(evaluation.min() - raw.min()) / ticks * 1e6,
        "controller_us": alone / ticks * 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--physics", default="paper", help="a physics preset or spec (default paper)")
    parser.add_argument("--brain", nargs="+", default=list(BRAINS[1:]), choices=BRAINS)
    parser.add_argument("--bodies", nargs="+", default=[*standard_body_names(), "genome:0", "genome:1"])
    args = parser.parse_args()
    ticks = round(args.duration * CONTROL_RATE)
    physics = physics_settings(args.physics)
    print(
        f"{args.duration:g} s evaluations ({ticks} ticks), physics {physics.spec} "
        f"({physics.steps_per_tick} steps per tick), {args.repeat} runs of each"
    )
    print("ratio: fastest evaluation / fastest raw run (CPU time; the runs least disturbed by other jobs);")
    print("pair ratio: median of evaluation / the raw run after it; us/tick: the difference per control tick")
    header = [("hinges", 6), ("evaluation s", 12), ("raw s", 8), ("us/step", 8), ("ratio", 6)]
    header += [("pair ratio", 10), ("us/tick", 8), ("ctrl us", 7)]
    print(f"{'body':9s} {'brain':15s} " + " ".join(f"{h:>{w}s}" for h, w in header))
    for name in args.bodies:
        for kind in args.brain:
            r = bench(name, kind, args.duration, args.repeat, args.physics)
            print(
                f"{name:9s} {kind:15s} {r['hinges']:6d} {r['evaluation_s']:12.3f} {r['raw_s']:8.3f} "
                f"{r['us_per_step']:8.1f} {r['ratio']:6.3f} {r['pair_ratio']:10.3f} {r['us_per_tick']:8.1f} "
                f"{r['controller_us']:7.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
