"""An estimate of a job's time from a short timing on this machine, printed before the work starts.

A few random genomes (as evolution's initial populations draw them) are developed and simulated here,
one after another, in each physics preset the job uses; their mean wall time per simulated second
scales to the job's remaining evaluations (spread over the workers), its steering runs and its
calibration runs (in core seconds: they run in threads, one per core, ``sim.batch``). Calibration
tries every hinge of a body, so its runs are counted for bodies with the timed genomes' mean number of
hinges. Evolved bodies cost more than random ones (``EVOLVED_COST``), so the estimate is a range: from
the random genomes' cost up to that ratio times it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from morphevo.evolve.evaluation import evaluate_genome
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.job.settings import JobSettings

#: Cost of an evolved body's simulated second over a random one's, measured here (docs/paper-job.md):
#: the ``quick`` job's evolution and steering took 0.19 core-s per simulated s, random genomes 0.10.
EVOLVED_COST = 1.8


@dataclass(frozen=True)
class Timing:
    """Mean wall seconds per simulated second of the timed genomes, and their mean number of hinges."""

    per_simulated_second: float
    hinges: float


@dataclass(frozen=True)
class Estimate:
    """Seconds per simulated second by physics preset, and the job's remaining work in core seconds:
    evolution, steering and calibration (runs at most; ``hinges`` the bodies assumed for the latter)."""

    sample: int
    per_simulated_second: dict[str, float]
    evolution_core_seconds: float
    evaluations: int
    steering_seconds: float
    steering_runs: int
    calibration_seconds: float = 0.0
    calibration_runs: int = 0
    hinges: float = 0.0

    def describe(self, workers: int | None) -> str:
        """One paragraph for the user; ``workers`` None: evaluations run on a cluster of unknown size."""
        speeds = ", ".join(
            f"{s:.3f} s per simulated s in {p!r}" for p, s in self.per_simulated_second.items()
        )
        if workers is None:
            evolution = f"{_range(self.evolution_core_seconds)} of one core, divided by the cluster's cores"
        else:
            evolution = f"{_range(self.evolution_core_seconds / workers)} on {workers} workers"
        calibration = (
            f"; calibration up to {self.calibration_runs} runs (bodies of {self.hinges:.0f} hinges, the "
            f"timed genomes' mean), {_range(self.calibration_seconds)} of one core"
            if self.calibration_runs
            else ""
        )
        return (
            f"estimate from timing {self.sample} random genome(s) here ({speeds}; evolved bodies cost up to "
            f"{EVOLVED_COST:g}x as much): evolution {self.evaluations:,} evaluations, {evolution}; steering "
            f"up to {self.steering_runs} runs, {_range(self.steering_seconds)} of one core{calibration} "
            "(steering and calibration in threads, one per core)"
        )


def _range(seconds: float) -> str:
    """From ``seconds`` (random bodies) to ``EVOLVED_COST`` times it, in the larger one's unit."""
    high = seconds * EVOLVED_COST
    unit, scale = ("s", 1) if high < 120 else ("min", 60) if high < 7200 else ("h", 3600)
    digits = 1 if unit == "h" else 0
    return f"{seconds / scale:.{digits}f}-{high / scale:.{digits}f} {unit}"


def time_evaluations(sample: int, physics: str, duration: float, rng: np.random.Generator) -> Timing:
    """Mean wall seconds per simulated second of ``sample`` random genomes, evaluated here, and their mean
    number of hinges."""
    genomes = [random_genome(rng) for _ in range(sample)]
    hinges = float(np.mean([len(develop(genome)[0].hinges) for genome in genomes]))
    started = time.perf_counter()
    for genome in genomes:
        evaluate_genome(genome_to_dict(genome), physics, duration)
    return Timing((time.perf_counter() - started) / (sample * duration), hinges)


def estimate_job(job: JobSettings, remaining: dict[str, int], rng: np.random.Generator) -> Estimate:
    """Time ``job.timing_sample`` genomes per physics preset used; scale to ``remaining`` evaluations
    (by experiment name), to every steering run and to every calibration run (``selection.n`` agents per
    experiment)."""
    durations: dict[str, float] = {}
    for e in job.experiments:
        durations.setdefault(e.settings.physics, e.settings.duration)
    durations.setdefault(job.physics, job.steering.duration)
    timings = {p: time_evaluations(job.timing_sample, p, d, rng) for p, d in durations.items()}
    speed = {p: t.per_simulated_second for p, t in timings.items()}
    evolution = sum(
        remaining[e.settings.name] * e.settings.simulated_seconds_per_evaluation * speed[e.settings.physics]
        for e in job.experiments
    )
    agents = job.selection.n * len(job.experiments)
    steering = agents * len(job.steering.gains) * job.steering.replicates
    hinges = timings[job.physics].hinges
    calibration = 0
    if job.calibration is not None:
        calibration = agents * job.calibration.design.runs_per_agent(max(1, math.ceil(hinges)))
    seconds = speed[job.physics]
    return Estimate(
        job.timing_sample,
        speed,
        evolution,
        sum(remaining.values()),
        steering * job.steering.duration * seconds,
        steering,
        calibration * job.calibration.duration * seconds if job.calibration else 0.0,
        calibration,
        hinges,
    )
