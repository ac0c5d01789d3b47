"""A job's time: its remaining work projected at costs timed on this machine, printed before the work starts.

The work (``job_work``), in simulated seconds: per experiment the evaluations left, of which the
phenotype cache gives a share without simulating (``cache_share``: the share per generation measured in
evolutions of the paper job's shapes, ``REUSE``), the first generation's apart (random genomes, nothing
to reuse); the steering runs; the calibration runs of agents of ``hinges`` hinges (``calibration_runs``).

The costs (``Costs``), wall seconds per simulated second: of a first generation's evaluation (random
genomes), of an evolved body's evaluation and of an evolved body's steering run (closed loop), timed on
the evolved-like genomes shipped with morphevo (``evolved_sample``); and the parent's seconds per
individual (its phenotype key, in series with the workers). ``time_costs`` times them here, one process;
``benchmarks/bench_paper.py`` measures them on the real evaluation path, 2 workers.

The projection (``project``): each batch of evaluations (a generation of every repetition) spread over
the workers, ending with its last evaluation (on average half an evaluation per worker but one idle),
after the parent's keys; the steering and calibration runs in threads, one per core.
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
import time
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import GenomeData, evaluate_genome, phenotype_key
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.job.settings import JobSettings
from morphevo.steering.calibrate import PAPER_GAIN, PAPER_HINGE, Design

#: The phenotype cache's share of each generation's offspring, per block of 10 generations (the last
#: block holds on after), by population size, offspring and CPG dynamics: measured in 150-generation
#: evolutions of the paper's shapes in ``default`` physics, MuJoCo 4.2.0 (pop 50: one repetition, seed
#: 21; pop 10: two, seed 22), with ``benchmarks/bench_paper.py --reuse`` (docs/paper-job.md, "Time").
Reuse = Mapping[tuple[int, int, str], tuple[float, ...]]
# fmt: off
REUSE: Reuse = {
    (10, 5, "paper-code"): (0.23, 0.21, 0.28, 0.36, 0.33, 0.31, 0.4, 0.33, 0.46, 0.49, 0.38, 0.38, 0.38,
                            0.46, 0.47),
    (50, 25, "paper-code"): (0.068, 0.22, 0.328, 0.472, 0.44, 0.452, 0.452, 0.468, 0.452, 0.428, 0.448, 0.488,
                             0.46, 0.404, 0.432),
}
# fmt: on
#: A share per block of generations.
REUSE_BLOCK = 10


@dataclass(frozen=True)
class Costs:
    """Wall seconds per simulated second per worker: ``initial`` of a first generation's evaluation,
    ``evolved`` of an evolved body's evaluation, ``steering`` of an evolved body's steering run; and
    ``parent`` seconds per individual in the parent (its phenotype key)."""

    initial: float
    evolved: float
    steering: float
    parent: float = 0.0


@dataclass(frozen=True)
class ExperimentWork:
    """An experiment's evaluations left: ``first`` of a first generation, ``offspring`` after it, of
    which ``reused`` (expected) the cache gives without simulating; ``batches`` left and their mean size,
    and the simulated seconds of one evaluation."""

    name: str
    first: int
    offspring: int
    reused: float
    batches: int
    batch_size: float
    seconds: float

    @property
    def evaluations(self) -> int:
        return self.first + self.offspring

    @property
    def share(self) -> float:
        return self.reused / self.evaluations if self.evaluations else 0.0


@dataclass(frozen=True)
class Work:
    """A job's work left: the evolutions, ``steering_runs`` and ``calibration_runs`` (agents of
    ``hinges`` hinges) and their simulated seconds."""

    experiments: tuple[ExperimentWork, ...]
    steering_runs: int
    steering_seconds: float
    calibration_runs: int
    calibration_seconds: float
    hinges: int

    @property
    def evolution_seconds(self) -> float:
        """Simulated seconds of the evolutions, less what the cache gives."""
        return sum((e.evaluations - e.reused) * e.seconds for e in self.experiments)

    @property
    def study_seconds(self) -> float:
        return self.steering_seconds + self.calibration_seconds


@dataclass(frozen=True)
class Projection:
    """Wall seconds of a job's parts on ``workers`` workers."""

    workers: int
    evolution: float
    steering: float
    calibration: float

    @property
    def total(self) -> float:
        return self.evolution + self.steering + self.calibration


def cache_share(settings: EvolutionSettings, generations: range, reuse: Reuse = REUSE) -> float:
    """The expected share of the offspring of ``generations`` (>= 1) that the phenotype cache gives: the
    ``reuse`` of the shape with the nearest population size (on a log scale) for these dynamics; 0 when
    none is recorded."""
    shapes = [shape for shape in reuse if shape[2] == settings.dynamics]
    if not shapes or not generations:
        return 0.0
    size = settings.population_size
    nearest = min(shapes, key=lambda shape: abs(math.log(shape[0] / size)))
    blocks = reuse[nearest]
    return float(np.mean([blocks[min((g - 1) // REUSE_BLOCK, len(blocks) - 1)] for g in generations]))


def experiment_work(
    settings: EvolutionSettings, name: str, remaining: int, reuse: Reuse = REUSE
) -> ExperimentWork:
    """The ``remaining`` evaluations of an experiment: the offspring of its last generations (those of
    all its repetitions, taken as equally far) and what is left of its first generation; the cache's
    share by ``reuse``."""
    per_generation = settings.offspring_size * settings.repetitions
    offspring = min(remaining, settings.generations * per_generation)
    first = remaining - offspring
    left = math.ceil(offspring / per_generation) if per_generation else 0
    generations = range(settings.generations - left + 1, settings.generations + 1)
    reused = cache_share(settings, generations, reuse) * offspring
    batches = left + (1 if first else 0)
    return ExperimentWork(
        name,
        first,
        offspring,
        reused,
        batches,
        (remaining - reused) / batches if batches else 0.0,
        settings.simulated_seconds_per_evaluation,
    )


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


def sized_study(job: JobSettings, design: Design) -> JobSettings:
    """``job`` with the calibration ``design`` (its magnitudes and replicates) and as many steering
    replicates as the design has in all, so that every zero-gain and paper-protocol run is shared."""
    if job.calibration is None:
        raise MorphevoError(f"the job {job.name!r} has no calibration")
    calibration = dataclasses.replace(
        job.calibration,
        magnitudes=design.magnitudes,
        calibration_replicates=design.calibration,
        held_out_replicates=design.held_out,
    )
    steering = dataclasses.replace(job.steering, replicates=design.calibration + design.held_out)
    return dataclasses.replace(job, steering=steering, calibration=calibration)


def agent_runs(job: JobSettings, hinges: int) -> int:
    """Runs per agent of ``hinges`` hinges of the steering stage and the calibration together."""
    return len(job.steering.gains) * job.steering.replicates + calibration_runs(job, hinges)


def job_work(job: JobSettings, remaining: dict[str, int], hinges: int, reuse: Reuse = REUSE) -> Work:
    """The work left of ``job`` with ``remaining`` evaluations per experiment (by name; the cache's share
    by ``reuse``), every steering run and the calibration of agents of ``hinges`` hinges
    (``selection.n`` agents per experiment)."""
    agents = job.selection.n * len(job.experiments)
    steering = agents * len(job.steering.gains) * job.steering.replicates
    calibration = agents * calibration_runs(job, hinges)
    return Work(
        tuple(
            experiment_work(e.settings, e.settings.name, remaining[e.settings.name], reuse)
            for e in job.experiments
        ),
        steering,
        steering * job.steering.duration,
        calibration,
        calibration * job.calibration.duration if job.calibration else 0.0,
        hinges,
    )


def project(work: Work, costs: Costs, workers: int) -> Projection:
    """Wall seconds of ``work`` at ``costs`` on ``workers`` workers (see the module's docstring)."""
    evolution = 0.0
    for e in work.experiments:
        evaluations = e.evaluations - e.reused
        if not evaluations:
            continue
        task = (e.first * costs.initial + (e.offspring - e.reused) * costs.evolved) / evaluations * e.seconds
        if e.batch_size <= workers:  # a batch takes its longest evaluation
            evolution += e.batches * task
        else:
            evolution += (evaluations + e.batches * (workers - 1) / 2) * task / workers
        evolution += e.evaluations * costs.parent
    return Projection(
        workers,
        evolution,
        work.steering_seconds * costs.steering / workers,
        work.calibration_seconds * costs.steering / workers,
    )


@cache
def evolved_sample() -> tuple[dict, ...]:
    """The evolved-like genomes shipped with morphevo (``evolved.json``: where they come from, and each
    genome's experiment, individual, fitness and hinges)."""
    text = resources.files("morphevo.job").joinpath("evolved.json").read_text(encoding="utf-8")
    return tuple(json.loads(text)["genomes"])


def median_hinges(genomes: list[GenomeData]) -> int:
    """The median number of hinges of the bodies of ``genomes``."""
    return round(statistics.median(len(develop(genome_from_dict(g))[0].hinges) for g in genomes))


def time_costs(job: JobSettings, sample: int, rng: np.random.Generator) -> tuple[Costs, list[GenomeData]]:
    """``Costs`` timed here, one process: ``sample`` random genomes (``random_genome``) evaluated as the
    first generation, ``sample`` evolved-like genomes (``evolved_sample``, first ones) evaluated and
    steered (gain +0.05 at hinge 0, closed loop), each in the job's physics, dynamics and durations, and
    the phenotype key of all; and the evolved genomes timed."""
    from morphevo.sim.batch import run_batch
    from morphevo.sim.simulate import Simulator

    settings = job.experiments[0].settings
    physics, duration, dynamics = job.physics, settings.duration, settings.dynamics
    randoms = [genome_to_dict(random_genome(rng)) for _ in range(sample)]
    evolved = [entry["genome"] for entry in evolved_sample()[:sample]]

    def evaluations(genomes: list[GenomeData]) -> float:
        started = time.perf_counter()
        for genome in genomes:
            evaluate_genome(genome, physics, duration, dynamics)
        return (time.perf_counter() - started) / (len(genomes) * duration)

    started = time.perf_counter()
    for genome in randoms + evolved:
        phenotype_key(genome, physics, duration, dynamics)
    parent = (time.perf_counter() - started) / (2 * sample)
    steered = 0.0
    for genome in evolved:
        body, brain = develop(genome_from_dict(genome), dynamics)
        simulator = Simulator(body, physics)
        brain = dataclasses.replace(brain, sensory_gain=PAPER_GAIN, input_hinge=PAPER_HINGE)
        started = time.perf_counter()
        run_batch(simulator, [brain], job.steering.duration, threads=1)
        steered += time.perf_counter() - started
    costs = Costs(
        evaluations(randoms), evaluations(evolved), steered / (sample * job.steering.duration), parent
    )
    return costs, evolved


@dataclass(frozen=True)
class Estimate:
    """A job's projection: its ``work``, the ``costs`` timed on ``sample`` genomes of each kind, and the
    wall seconds by part on the workers."""

    sample: int
    work: Work
    costs: Costs
    projection: Projection

    def describe(self, workers: int | None) -> str:
        """One paragraph for the user; ``workers`` None: evaluations run on a cluster of unknown size."""
        w, c, p = self.work, self.costs, self.projection
        evaluations = sum(e.evaluations for e in w.experiments)
        reused = sum(e.reused for e in w.experiments)
        where = "1 core (a cluster divides it by its cores)" if workers is None else f"{workers} workers"
        return (
            f"estimate: {_duration(p.total)} on {where} (evolution {_duration(p.evolution)}: "
            f"{evaluations:,} evaluations, about {reused / max(evaluations, 1):.0%} given by the phenotype "
            f"cache; steering {_duration(p.steering)}: {w.steering_runs} runs; calibration "
            f"{_duration(p.calibration)}: {w.calibration_runs} runs for bodies of {w.hinges} hinges), from "
            f"timing {self.sample} random and {self.sample} evolved-like genome(s) here: {c.initial:.3f}, "
            f"{c.evolved:.3f} and {c.steering:.3f} s per simulated s (first generation, evolved, steered)"
        )


def _duration(seconds: float) -> str:
    """Seconds, minutes or hours, whichever reads best."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def estimate_job(
    job: JobSettings, remaining: dict[str, int], rng: np.random.Generator, workers: int | None
) -> Estimate:
    """Time ``job.timing_sample`` genomes of each kind (``time_costs``) and project the work left
    (``remaining`` evaluations by experiment name) on ``workers`` (None: 1, a cluster's share)."""
    costs, evolved = time_costs(job, job.timing_sample, rng)
    work = job_work(job, remaining, median_hinges(evolved))
    return Estimate(job.timing_sample, work, costs, project(work, costs, workers or 1))
