"""What the feedback costs: wall time of a goto run (``FeedbackBrain``) and of the same CPG at a fixed
gain, each divided by bare ``mj_step(model, data, nstep)`` calls over the same model and number of
steps, measured in the same run.

Run: ``python benchmarks/bench_goto.py [--body spider] [--duration 30] [--repeat 5]``. The kinds
alternate, ``--repeat`` times each; the ratios are of the fastest run of each kind (the least
disturbed by other jobs).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.goto.control import FeedbackBrain
from morphevo.physics import CONTROL_RATE
from morphevo.sim.simulate import Simulator


def raw(simulator: Simulator, duration: float) -> None:
    """The bare physics: reset, then per tick ``mj_step`` with ``nstep``."""
    model, data, nstep = simulator.model, simulator.data, simulator.physics.steps_per_tick
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    for _ in range(round(duration * CONTROL_RATE)):
        mujoco.mj_step(model, data, nstep)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--body", default="spider")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    body = standard_body(args.body)
    simulator = Simulator(body, "paper")
    cpg = random_cpg_brain(body, np.random.default_rng(3), sensory_gain=0.05)
    kinds = {
        "raw mj_step": lambda: raw(simulator, args.duration),
        "CPG, fixed gain": lambda: simulator.run(cpg, args.duration),
        "CPG under feedback": lambda: simulator.run(
            FeedbackBrain(dataclasses.replace(cpg, sensory_gain=0.0), (1.0, 1.0), 0.05), args.duration
        ),
    }
    best = dict.fromkeys(kinds, float("inf"))
    for _ in range(args.repeat):
        for name, run in kinds.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    base = best["raw mj_step"]
    print(f"{args.body}, {args.duration:g} s simulated, fastest of {args.repeat}:")
    for name, seconds in best.items():
        print(f"  {name:20s} {seconds:7.3f} s  {seconds / base:5.2f} x raw")
    overhead = best["CPG under feedback"] / best["CPG, fixed gain"]
    print(f"  the feedback's own cost: {overhead:.3f} x the fixed-gain run")


if __name__ == "__main__":
    main()
