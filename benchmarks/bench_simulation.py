"""How close one evaluation comes to raw MuJoCo: wall time of a 30-s closed-loop evaluation divided by the
wall time of bare ``mj_step(model, data, nstep)`` calls over the same model, the same number of steps and
the same controls (so the same physics, checked bit for bit). Target: <= 1.05.

Run: ``python benchmarks/bench_simulation.py [--repeat 7] [--duration 30] [--controller sine cpg]``.
Evaluation and raw runs alternate, ``--repeat`` times each. The ratio is of the fastest runs of each
kind (the least disturbed by other jobs, as ``timeit`` advises); the median ratio of each evaluation to
the raw run after it is printed beside it.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from morphevo.body.io import standard_body, standard_body_names
from morphevo.physics import CONTROL_RATE
from morphevo.sim.simulate import Simulator
from morphevo.sim.sine import random_sine_brain


def make_brain(kind: str, body, seed: int):
    rng = np.random.default_rng(seed)
    if kind == "cpg":
        from morphevo.brain.cpg import random_cpg_brain

        return random_cpg_brain(body, rng, sensory_gain=0.05, input_hinge=0)
    return random_sine_brain(body, rng)


class Recorder:
    """Wraps a brain and keeps the targets its controller returned (for the raw replay)."""

    def __init__(self, brain) -> None:
        self.brain = brain
        self.targets: list[np.ndarray] = []

    @property
    def num_hinges(self) -> int:
        return self.brain.num_hinges

    def controller(self):
        inner, targets = self.brain.controller(), self.targets

        class Recording:
            def control(self, sensors, dt):
                out = np.array(inner.control(sensors, dt), dtype=float)
                targets.append(out)
                return out

            @property
            def sensory_value(self):
                return inner.sensory_value

        return Recording()


def timed(function, *args) -> float:
    """Wall seconds of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def raw_replay(simulator: Simulator, controls: np.ndarray, data: mujoco.MjData) -> None:
    """The bare physics: reset, then per tick set ctrl and ``mj_step`` with ``nstep``."""
    model, nstep = simulator.model, simulator.physics.steps_per_tick
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    for ctrl in controls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep)


def bench(name: str, kind: str, duration: float, repeat: int) -> dict[str, float]:
    body = standard_body(name)
    simulator = Simulator(body, "paper")
    brain = make_brain(kind, body, seed=0)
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
    return {
        "evaluation_s": float(evaluation.min()),
        "raw_s": float(raw.min()),
        "us_per_step": float(raw.min()) / steps * 1e6,
        "ratio": float(evaluation.min() / raw.min()),
        "pair_ratio": float(np.median(evaluation / raw)),
        "us_per_tick": float(evaluation.min() - raw.min()) / ticks * 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--controller", nargs="+", default=["sine", "cpg"], choices=["sine", "cpg"])
    args = parser.parse_args()
    ticks = round(args.duration * CONTROL_RATE)
    print(f"{args.duration:g} s evaluations ({ticks} ticks), paper physics, {args.repeat} runs of each")
    print("ratio: fastest evaluation / fastest raw run (the runs least disturbed by other jobs);")
    print("pair ratio: median of evaluation / the raw run after it; us/tick: the difference per control tick")
    header = [("evaluation s", 12), ("raw s", 8), ("us/step", 8), ("ratio", 6), ("pair ratio", 10)]
    header.append(("us/tick", 8))
    print(f"{'body':8s} {'brain':5s} " + " ".join(f"{h:>{w}s}" for h, w in header))
    for name in standard_body_names():
        for kind in args.controller:
            r = bench(name, kind, args.duration, args.repeat)
            print(
                f"{name:8s} {kind:5s} {r['evaluation_s']:12.3f} {r['raw_s']:8.3f} "
                f"{r['us_per_step']:8.1f} {r['ratio']:6.3f} {r['pair_ratio']:10.3f} {r['us_per_tick']:8.1f}"
            )


if __name__ == "__main__":
    main()
