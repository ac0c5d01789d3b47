"""Tuning the feedback law's timing constants on a synthetic robot (docs/goto.md, "The tuned constants").

The robot walks at 0.05 m/s (D = 1.5 m in 30 s) with a 1-Hz, 1-cm sideways gait wobble; its course
turns at drift + authority x u deg/s plus white noise (20 deg/s per tick: a heading random walk of
about 14 deg over 10 s), u being the command the real ``FeedbackController`` (over a real CPG) chooses.
Each constant is varied alone around ``DEFAULT_LAW``; the score is the number of the 8 targets at D
reached (within 0.25 D in 60 s), summed over the scenarios (drift, authority) and noise seeds.

Run: ``python benchmarks/goto_tune_synthetic.py [--seeds 3]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.goto.control import DEFAULT_LAW, FeedbackBrain, FeedbackLaw
from morphevo.goto.path import targets_around
from morphevo.physics import CONTROL_RATE
from morphevo.sim.controller import Sensors

DT = 1.0 / CONTROL_RATE
SCENARIOS = ((0.0, 10.0), (5.0, 10.0), (10.0, 10.0), (0.0, 5.0), (-8.0, 12.0))
VARIANTS = {
    "window": (0.5, 1.0, 2.0),
    "dwell": (0.5, 1.5, 3.0),
    "tau": (1.0, 3.0, 10.0),
    "aligned": (15.0, 30.0, 60.0),
    "prior": (2.0, 5.0, 10.0),
}
CPG = random_cpg_brain(standard_body("spider"), np.random.default_rng(3))
READING = np.array([2.0, 1.0, 9.81])


def reaches(law: FeedbackLaw, target, drift: float, authority: float, rng: np.random.Generator) -> bool:
    """One synthetic 60-s run toward ``target``: does the core come within 0.25 D?"""
    controller = FeedbackBrain(CPG, target, 0.05, law).controller()
    x = y = heading = 0.0
    for tick in range(round(60.0 * CONTROL_RATE)):
        t = tick * DT
        wobble = 0.01 * math.sin(2 * math.pi * t)
        position = np.array([x - wobble * math.sin(heading), y + wobble * math.cos(heading), 0.1])
        controller.control(
            Sensors(t, READING, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(8), position), DT
        )
        rate = drift + authority * controller.gain / (0.05 * law.magnitude) + 20.0 * rng.standard_normal()
        heading += math.radians(rate) * DT
        x, y = x + 0.05 * math.cos(heading) * DT, y + 0.05 * math.sin(heading) * DT
        if math.hypot(target[0] - x, target[1] - y) <= 0.25 * 1.5:
            return True
    return False


def score(law: FeedbackLaw, seeds: int) -> list[int]:
    """Targets reached per scenario, summed over the noise seeds."""
    out = []
    for drift, authority in SCENARIOS:
        rng = np.random.default_rng(1)
        out.append(
            sum(reaches(law, t, drift, authority, rng) for _ in range(seeds) for t in targets_around(1.5))
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    total = 8 * args.seeds
    print(f"scenarios (drift, authority) deg/s: {SCENARIOS}; each out of {total}")
    for name, values in VARIANTS.items():
        for value in values:
            law = dataclasses.replace(DEFAULT_LAW, **{name: value})
            counts = score(law, args.seeds)
            print(f"{name} = {value:g}: {counts} sum {sum(counts)} of {total * len(SCENARIOS)}", flush=True)


if __name__ == "__main__":
    main()
