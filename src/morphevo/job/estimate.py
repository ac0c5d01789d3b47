"""A job's time: its remaining work projected at costs timed on this machine, printed before the work starts.

The work (``job_work``), per experiment: the evaluations left, of which the phenotype cache gives a
share without simulating (``cache_share``: the share per generation measured in evolutions of the paper
job's shapes, ``REUSE``), the first generation's apart (random genomes, nothing to reuse); its agents'
steering runs and calibration runs (``calibration_runs``); and the bodies' sizes (``Sizes``: they grow
from the random genomes' to the evolved ones' over ``MATURITY`` generations).

The costs (``Costs``), wall seconds per simulated second: of an evaluation per worker, linear in the
body's hinges between a first generation's (random genomes) and an evolved body's, and of a steering run
(closed loop) in the stage's threads, timed on the evolved-like genomes shipped with morphevo
(``evolved_sample``); the parent's seconds per individual (its phenotype key, in series with the
workers) and an experiment's own (its pool's start, its report). ``time_costs`` times them as the job
runs its work: a batch on the job's workers, a batch of runs in threads; ``benchmarks/bench_paper.py``
measures them on the evaluation path, 2 workers, in CPU seconds (an idle machine's wall).

The projection (``project``): each batch of evaluations (a generation of every repetition) spread over
the workers, ending with its last evaluation (on average half an evaluation per worker but one idle),
after the parent's keys; the steering and calibration runs at the threads' cost for the agents' bodies.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from morphevo.brain.perturb import replicate_brain
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import GenomeData, default_workers, evaluate_genome, phenotype_key
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.job.settings import JobSettings
from morphevo.steering.calibrate import PAPER_GAIN, PAPER_HINGE, Design, both_signs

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


#: Generations over which an evolution's bodies grow from the random genomes' size to the evolved ones'
#: (measured: the chosen agents have 12 hinges on average after 5 generations, the quick job; 28 after
#: 30, the 30-generation pop-10 job; random genomes 8.4, the 150-generation evolutions' agents 27-29).
MATURITY = 25
#: Random genomes developed for a first generation's mean body size.
SIZE_SAMPLE = 50


@dataclass(frozen=True)
class Sizes:
    """Hinges of a first generation's bodies (``random``: those of random genomes, one each) and of
    evolved ones (``evolved``, their mean)."""

    random: tuple[int, ...]
    evolved: float

    @staticmethod
    def grown(generation: float) -> float:
        """The share of evolved bodies in ``generation``: from 0 to 1 over ``MATURITY`` generations."""
        return min(1.0, max(0.0, generation / MATURITY))

    def at(self, generation: float) -> float:
        """Mean hinges of the bodies of ``generation``."""
        grown = self.grown(generation)
        return (1 - grown) * float(np.mean(self.random)) + grown * self.evolved

    def mixture(self, generation: float) -> tuple[tuple[float, int], ...]:
        """The bodies of ``generation`` as (probability, hinges): each random genome's, and the evolved
        ones' (rounded)."""
        grown = self.grown(generation)
        random = [((1 - grown) / len(self.random), h) for h in self.random] if grown < 1 else []
        return (*random, (grown, max(1, round(self.evolved))))


@dataclass(frozen=True)
class Costs:
    """Wall seconds per simulated second of an evaluation per worker (a batch's wall x workers /
    evaluations): ``random`` of bodies of ``random_hinges`` hinges (on average) and ``evolved`` of bodies
    of ``evolved_hinges``, linear in the hinges between and beyond (at least a tenth of the cheaper);
    ``steering`` of an evolved body's steering or calibration run as the stage runs them (a batch of one
    body's runs in threads, one per core: its wall / runs), in the same proportion for other bodies.
    ``parent``: seconds per individual in the parent (its phenotype key); ``experiment``: seconds per
    experiment besides its runs (its worker pool's start, its report)."""

    random: float
    evolved: float
    steering: float
    random_hinges: float
    evolved_hinges: float
    parent: float = 0.0
    experiment: float = 0.0

    def evaluation(self, hinges: float) -> float:
        """An evaluation's wall seconds per simulated second per worker, bodies of ``hinges`` hinges."""
        span = self.evolved_hinges - self.random_hinges
        slope = (self.evolved - self.random) / span if span else 0.0
        cost = self.evolved + slope * (hinges - self.evolved_hinges)
        return max(cost, 0.1 * min(self.random, self.evolved))

    def steered(self, hinges: float) -> float:
        """A steering run's wall seconds per simulated second, bodies of ``hinges`` hinges."""
        return self.steering * self.evaluation(hinges) / self.evaluation(self.evolved_hinges)


@dataclass(frozen=True)
class ExperimentWork:
    """An experiment's work left: evaluations ``first`` of a first generation (bodies of ``first_hinges``
    hinges on average) and ``offspring`` after it (of ``hinges``), of which ``reused`` (expected) the
    cache gives without simulating, in ``batches`` of ``batch_size`` simulated on average,
    ``seconds`` simulated each; its ``agents``, their bodies (``agent_sizes``: (probability, hinges)),
    each one's ``steering_runs`` of ``steering_duration`` seconds and ``calibration_runs`` (per size) of
    ``calibration_duration``."""

    name: str
    first: int
    offspring: int
    reused: float
    batches: int
    batch_size: float
    seconds: float
    first_hinges: float
    hinges: float
    agents: int
    agent_sizes: tuple[tuple[float, int], ...]
    steering_runs: int
    calibration_runs: tuple[int, ...]
    steering_duration: float
    calibration_duration: float

    @property
    def agent_hinges(self) -> float:
        """The agents' mean hinges."""
        return sum(w * h for w, h in self.agent_sizes)

    @property
    def steering_seconds(self) -> float:
        return self.agents * self.steering_runs * self.steering_duration

    @property
    def agent_calibration_runs(self) -> float:
        """The agents' calibration runs, expected over their sizes."""
        mean = sum(w * runs for (w, _), runs in zip(self.agent_sizes, self.calibration_runs, strict=True))
        return self.agents * mean

    @property
    def calibration_seconds(self) -> float:
        return self.agent_calibration_runs * self.calibration_duration

    @property
    def evaluations(self) -> int:
        return self.first + self.offspring

    @property
    def share(self) -> float:
        return self.reused / self.evaluations if self.evaluations else 0.0


@dataclass(frozen=True)
class Work:
    """A job's work left, by experiment."""

    experiments: tuple[ExperimentWork, ...]

    @property
    def evolution_seconds(self) -> float:
        """Simulated seconds of the evolutions, less what the cache gives."""
        return sum((e.evaluations - e.reused) * e.seconds for e in self.experiments)

    @property
    def steering_runs(self) -> int:
        return sum(e.agents * e.steering_runs for e in self.experiments)

    @property
    def steering_seconds(self) -> float:
        return sum(e.steering_seconds for e in self.experiments)

    @property
    def calibration_runs(self) -> int:
        """The expected calibration runs."""
        return round(sum(e.agent_calibration_runs for e in self.experiments))

    @property
    def calibration_seconds(self) -> float:
        return sum(e.calibration_seconds for e in self.experiments)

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
    job: JobSettings, settings: EvolutionSettings, remaining: int, sizes: Sizes, reuse: Reuse = REUSE
) -> ExperimentWork:
    """The work left of one of ``job``'s experiments with ``remaining`` evaluations: the offspring of its
    last generations (those of all its repetitions, taken as equally far) with the most re-scores of
    their survivors (``fitness_evaluations``), and what is left of its first generation, the cache's
    share of the offspring by ``reuse``, bodies of ``sizes``; its agents' steering and calibration
    (``selection.n`` agents, every run)."""
    per_generation = settings.offspring_size * settings.repetitions
    offspring = min(remaining, settings.generations * per_generation)
    first = remaining - offspring
    left = math.ceil(offspring / per_generation) if per_generation else 0
    generations = range(settings.generations - left + 1, settings.generations + 1)
    reused = cache_share(settings, generations, reuse) * offspring
    rescores = settings.rescores_at_most(settings.generations) - settings.rescores_at_most(
        settings.generations - left
    )
    offspring += settings.repetitions * rescores
    batches = left + (1 if first else 0)
    bodies = sizes.mixture(settings.generations)
    return ExperimentWork(
        settings.name,
        first,
        offspring,
        reused,
        batches,
        (remaining - reused) / batches if batches else 0.0,
        settings.simulated_seconds_per_evaluation,
        sizes.at(0),
        float(np.mean([sizes.at(g) for g in generations])) if generations else sizes.at(settings.generations),
        job.selection.n,
        bodies,
        len(job.steering.gains) * job.steering.replicates,
        tuple(calibration_runs(job, h) for _, h in bodies),
        job.steering.duration,
        job.calibration.duration if job.calibration else 0.0,
    )


def calibration_runs(job: JobSettings, hinges: int) -> int:
    """The most runs the calibration of one agent of ``hinges`` hinges adds to the job's steering runs
    (0 without a calibration): its runs (``steering.calibrate``: the zero-gain replicates under hinge 0,
    every hinge with both signs of every magnitude on the calibration replicates, or the screen's and
    its kept candidates' when the design screens, the paper's protocol on the held-out ones) less those
    the steering stage stores with the same key (same duration), plus the choice's 2 Kh held-out runs
    (none when the choice is the paper's protocol)."""
    c = job.calibration
    if c is None:
        return 0
    design = c.design
    replicates = [*design.calibration_replicates, *design.held_out_replicates]
    runs = {(PAPER_HINGE, 0.0, r) for r in replicates}
    inputs = [(h, m) for h in range(hinges) for m in design.magnitudes]
    runs |= set(both_signs(inputs, design.screen_replicates))
    if design.screen:  # the kept candidates on the rest, taken as the last ones (none shared)
        rest = range(design.screen, design.calibration)
        kept = inputs[len(inputs) - min(design.keep, len(inputs)) :]
        runs |= set(both_signs(kept, rest))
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
        screen_replicates=design.screen,
        kept_candidates=design.keep,
    )
    steering = dataclasses.replace(job.steering, replicates=design.calibration + design.held_out)
    return dataclasses.replace(job, steering=steering, calibration=calibration)


def agent_runs(job: JobSettings, hinges: int) -> int:
    """Runs per agent of ``hinges`` hinges of the steering stage and the calibration together."""
    return len(job.steering.gains) * job.steering.replicates + calibration_runs(job, hinges)


def job_work(job: JobSettings, remaining: dict[str, int], sizes: Sizes, reuse: Reuse = REUSE) -> Work:
    """The work left of ``job`` with ``remaining`` evaluations per experiment (by name), bodies of
    ``sizes``, the cache's share by ``reuse``: ``experiment_work`` of each experiment."""
    return Work(
        tuple(
            experiment_work(job, e.settings, remaining[e.settings.name], sizes, reuse)
            for e in job.experiments
        )
    )


def project(work: Work, costs: Costs, workers: int) -> Projection:
    """Wall seconds of ``work`` at ``costs`` on ``workers`` workers (see the module's docstring)."""
    evolution = steering = calibration = 0.0
    for e in work.experiments:
        evolution += costs.experiment + e.evaluations * costs.parent
        for (weight, hinges), runs in zip(e.agent_sizes, e.calibration_runs, strict=True):
            study = weight * e.agents * costs.steered(hinges)
            steering += e.steering_runs * e.steering_duration * study
            calibration += runs * e.calibration_duration * study
        evaluations = e.evaluations - e.reused
        if not evaluations:
            continue
        simulated = e.first * costs.evaluation(e.first_hinges) + (e.offspring - e.reused) * costs.evaluation(
            e.hinges
        )
        task = simulated / evaluations * e.seconds
        if e.batch_size <= workers:  # a batch takes its longest evaluation
            evolution += e.batches * task
        else:
            evolution += (evaluations + e.batches * (workers - 1) / 2) * task / workers
    return Projection(workers, evolution, steering, calibration)


@cache
def evolved_sample() -> tuple[dict, ...]:
    """The evolved-like genomes shipped with morphevo (``evolved.json``: where they come from, and each
    genome's experiment, individual, fitness and hinges)."""
    text = resources.files("morphevo.job").joinpath("evolved.json").read_text(encoding="utf-8")
    return tuple(json.loads(text)["genomes"])


def mean_hinges(genomes: list[GenomeData]) -> float:
    """The mean number of hinges of the bodies of ``genomes``."""
    return float(np.mean([len(develop(genome_from_dict(g))[0].hinges) for g in genomes]))


#: Seconds per experiment of a job besides its runs: its worker pool's start is timed, its report (the
#: page and its figures, about 2.5 s per experiment on the quick job and the 30-generation pop-10 job,
#: docs/paper-job.md) is this.
REPORT_SECONDS = 2.5


def time_costs(job: JobSettings, sample: int, rng: np.random.Generator, workers: int | None) -> Costs:
    """``Costs`` timed here as the job runs its work: ``sample`` random genomes (``random_genome``: a
    first generation) and ``sample`` evolved-like ones (``evolved_sample``, the first) evaluated in one
    batch each on ``workers`` worker processes (``ProcessEvaluator``, started and warmed for it, which
    times an experiment's start; None: a cluster's, timed here in this process); each evolved body
    steered (gain +0.05 at hinge 0, closed loop) in a batch of one run per core (``run_batch``); the
    phenotype key of all. Everything in the job's physics, the first experiment's duration and
    dynamics."""
    from morphevo.evolve.evaluation import Evaluation, ProcessEvaluator
    from morphevo.sim.batch import run_batch
    from morphevo.sim.simulate import Simulator

    settings = job.experiments[0].settings
    physics, duration, dynamics = job.physics, settings.duration, settings.dynamics
    setting = (physics, duration, dynamics)
    randoms = [genome_to_dict(random_genome(rng)) for _ in range(sample)]
    evolved = [entry["genome"] for entry in evolved_sample()[:sample]]
    started = time.perf_counter()
    for genome in randoms + evolved:
        phenotype_key(genome, physics, duration, dynamics)
    parent = (time.perf_counter() - started) / (2 * sample)
    started = time.perf_counter()
    pool = None if workers is None else ProcessEvaluator(Evaluation(evaluate_genome, *setting), workers)
    if pool is not None:
        pool(evolved[:1] * workers)  # every worker started and warm: an evaluation more than the start
    start = time.perf_counter() - started
    try:
        per_worker = []
        for genomes in (randoms, evolved):
            started = time.perf_counter()
            if pool is None:
                for genome in genomes:
                    evaluate_genome(genome, *setting)
            else:
                pool(genomes)
            width = 1 if workers is None else min(workers, len(genomes))
            per_worker.append((time.perf_counter() - started) * width / (len(genomes) * duration))
    finally:
        if pool is not None:
            pool.close()
    cores = default_workers()
    steered = 0.0
    for genome in evolved:
        body, brain = develop(genome_from_dict(genome), dynamics)
        simulator = Simulator(body, physics)
        brain = dataclasses.replace(brain, sensory_gain=PAPER_GAIN, input_hinge=PAPER_HINGE)
        brains = [replicate_brain(brain, job.seed, 0, r) for r in range(1, cores + 1)]
        started = time.perf_counter()
        run_batch(simulator, brains, job.steering.duration)
        steered += (time.perf_counter() - started) / (len(brains) * job.steering.duration)
    hinges = mean_hinges(randoms), mean_hinges(evolved)
    start = max(0.0, start - (per_worker[1] * duration if pool is not None else 0.0))
    return Costs(per_worker[0], per_worker[1], steered / sample, *hinges, parent, start + REPORT_SECONDS)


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
        agents = ", ".join(f"{e.agent_hinges:.0f}" for e in w.experiments)
        where = "1 core (a cluster divides it by its cores)" if workers is None else f"{workers} workers"
        return (
            f"estimate: {_duration(p.total)} on {where} (evolution {_duration(p.evolution)}: "
            f"{evaluations:,} evaluations, about {reused / max(evaluations, 1):.0%} given by the phenotype "
            f"cache; steering {_duration(p.steering)}: {w.steering_runs} runs; calibration "
            f"{_duration(p.calibration)}: {w.calibration_runs} runs for agents of about {agents} hinges), "
            f"from timing {self.sample} random and {self.sample} evolved-like genome(s) here: "
            f"{c.random:.3f} and {c.evolved:.3f} s per simulated s per worker ({c.random_hinges:.0f} and "
            f"{c.evolved_hinges:.0f} hinges), steered {c.steering:.3f}"
        )


def _duration(seconds: float) -> str:
    """Seconds, minutes or hours, whichever reads best."""
    if seconds < 600:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def estimate_job(
    job: JobSettings, remaining: dict[str, int], rng: np.random.Generator, workers: int | None
) -> Estimate:
    """Time ``job.timing_sample`` genomes of each kind (``time_costs``) and project the work left
    (``remaining`` evaluations by experiment name) on ``workers`` (None: 1, a cluster's share), for
    bodies from those of ``SIZE_SAMPLE`` random genomes to the timed evolved ones'."""
    costs = time_costs(job, job.timing_sample, rng, workers)
    first = tuple(len(develop(random_genome(rng))[0].hinges) for _ in range(SIZE_SAMPLE))
    work = job_work(job, remaining, Sizes(first, costs.evolved_hinges))
    return Estimate(job.timing_sample, work, costs, project(work, costs, workers or 1))
