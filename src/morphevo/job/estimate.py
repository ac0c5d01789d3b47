"""An estimate of a job's time from a short timing on this machine, printed before the work starts.

A few random genomes (as evolution's initial populations draw them) are developed and simulated here,
one after another, in each physics preset the job uses; their mean wall time per simulated second
scales to the job's remaining evaluations (spread over the workers), its steering runs and its
calibration runs (in core seconds: they run in threads, one per core, ``sim.batch``). Calibration
tries every hinge of a body, so its runs are counted for bodies with the timed genomes' mean number of
hinges up to the most a body has (``MOST_HINGES``: evolved bodies often reach it), less the runs it
shares with the steering stage (``calibration_runs``). Evolved bodies cost
more than random ones (``EVOLVED_COST``), so the estimate is a range: from the random genomes' cost up
to that ratio times it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from morphevo.body.body import MAX_MODULES
from morphevo.evolve.evaluation import evaluate_genome
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_to_dict
from morphevo.job.settings import JobSettings
from morphevo.steering.calibrate import PAPER_GAIN, PAPER_HINGE

#: Cost of an evolved body's simulated second over a random one's, measured here (docs/paper-job.md):
#: the ``quick`` job's evolution and steering took 0.19 core-s per simulated s, random genomes 0.10.
EVOLVED_COST = 1.8
#: The most hinges a body has (every module but the core): the calibration's count at most.
MOST_HINGES = MAX_MODULES - 1


@dataclass(frozen=True)
class Timing:
    """Mean wall seconds per simulated second of the timed genomes, and their mean number of hinges."""

    per_simulated_second: float
    hinges: float


@dataclass(frozen=True)
class Estimate:
    """Seconds per simulated second by physics preset, and the job's remaining work in core seconds:
    evolution, steering (runs at most) and calibration (runs for bodies of ``hinges`` hinges, the timed
    genomes' mean, and at most: bodies of ``MOST_HINGES``)."""

    sample: int
    per_simulated_second: dict[str, float]
    evolution_core_seconds: float
    evaluations: int
    steering_seconds: float
    steering_runs: int
    calibration_seconds: float = 0.0
    calibration_runs: int = 0
    hinges: float = 0.0
    calibration_seconds_most: float = 0.0
    calibration_runs_most: int = 0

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
            f"; calibration {self.calibration_runs}-{self.calibration_runs_most} runs (bodies of "
            f"{self.hinges:.0f} hinges, the timed genomes' mean, to {MOST_HINGES}, the most), "
            f"{_range(self.calibration_seconds, self.calibration_seconds_most)} of one core"
            if self.calibration_runs_most
            else ""
        )
        return (
            f"estimate from timing {self.sample} random genome(s) here ({speeds}; evolved bodies cost up to "
            f"{EVOLVED_COST:g}x as much): evolution {self.evaluations:,} evaluations, {evolution}; steering "
            f"up to {self.steering_runs} runs, {_range(self.steering_seconds)} of one core{calibration} "
            "(steering and calibration in threads, one per core)"
        )


def _range(seconds: float, most: float | None = None) -> str:
    """From ``seconds`` (random bodies) to ``EVOLVED_COST`` times ``most`` (default ``seconds``), in the
    larger one's unit."""
    high = (seconds if most is None else most) * EVOLVED_COST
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


def calibration_runs(job: JobSettings, hinges: int) -> int:
    """The most runs the calibration of one agent of ``hinges`` hinges adds to the job's steering runs
    (0 without a calibration): its runs (``steering.calibrate``: the zero-gain replicates under hinge 0,
    every hinge with both signs of every magnitude on the calibration replicates, the paper's protocol on
    the held-out ones) less those the steering stage stores with the same key (same duration), plus the
    choice's 2 Kh held-out runs (none when the choice is the paper's protocol)."""
    c = job.calibration
    if c is None:
        return 0
    design = c.design
    replicates = [*design.calibration_replicates, *design.held_out_replicates]
    runs = {(PAPER_HINGE, 0.0, r) for r in replicates}
    runs |= {
        (h, sign * m, r)
        for h in range(hinges)
        for m in design.magnitudes
        for sign in (1, -1)
        for r in design.calibration_replicates
    }
    runs |= {(PAPER_HINGE, sign * PAPER_GAIN, r) for sign in (1, -1) for r in design.held_out_replicates}
    steering = job.steering
    if steering.duration == c.duration:
        hinge = steering.input_hinge
        runs -= {
            (hinge if g else PAPER_HINGE, g, r) for g in steering.gains for r in range(steering.replicates)
        }
    return len(runs) + 2 * design.held_out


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
    calibration = agents * calibration_runs(job, max(1, math.ceil(hinges)))
    most = agents * calibration_runs(job, MOST_HINGES)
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
        most * job.calibration.duration * seconds if job.calibration else 0.0,
        most,
    )
