"""Is a faster physics faithful to the paper's (RK4 at 1 ms)? Two population-level tests of each candidate.

1. Perturbation ensembles. Bodies with brains: ``--random`` random genomes (``random_genome`` of
   generators seeded (``--seed``, i)) and ``--evolved`` distinct individuals of the paper-physics
   evolution below (round robin over its repetitions' final populations, fittest first). Replicate r of
   a body runs its CPG (continuous dynamics) from a perturbed start, the team's replicate noise model
   ``morphevo.brain.perturb.replicate_brain``: r = 0 unperturbed, r >= 1 adds N(0, (1e-3 A)^2) to every
   oscillator's x and y, drawn from ``SeedSequence(seed, spawn_key=(key, r))`` (key: the body's index
   for random genomes, the individual's id for evolved ones; seed: ``--seed`` or the experiment's).
   Paper physics at r = 2..K+1 gives a body's fitness distribution (30-s runs, s = 0, fitness = paper
   Eq. 4, a failed run counts 0 as in evolution). Its 5th-95th percentile band, widened by the band's
   own sampling error, is the two-sided normal tolerance interval with 90 % content at 95 % confidence
   (mean +- k sd, Howe's k; k = 3.13 for K = 8): order-statistic intervals cannot bound a 5th
   percentile from below with K < 45 samples (P(min <= q05) = 1 - 0.95^K). A candidate is consistent
   for a body when its run at r = 1 lies inside. The reference (what a perfect candidate scores) is
   paper physics itself: each of the K + 1 paper replicates r = 1..K+1 left out in turn against the
   band of the other K. A candidate passes when its share of consistent moving bodies (ensemble
   median >= ``MOVING`` m; the walking ones, >= ``WALKING`` m, and the bias on the creeping ones in
   between are printed beside) is at most ``MAX_DEFICIT`` below the reference share and its count of
   consistent bodies is not significantly low (one-sided exact permutation test at ``ALPHA``: were the
   candidate paper physics, its run would be exchangeable with a body's K + 1 paper runs, which gives
   each body's probability of consistency, and the count is Poisson-binomial). Also Spearman's rho of
   the r = 1 fitness against the ensemble medians over all bodies (reference: paper at r = 1).
2. Evolution outcomes. ``morphevo evolve`` of a pop-10 experiment (10 + 5, 30 generations, the paper's
   operators, no elitism, 6 repetitions, seed ``EVOLUTION_SEED``) into
   DATA/evolution.sqlite, in paper physics and in each ``--evolve`` candidate. The best individual of
   every repetition's final population is re-evaluated in paper physics and in its own physics, the mean
   over replicates r = 1..``--reevaluations`` each. Its share = paper mean / own mean (the physics'
   transfer; the share of the one recorded run, which the winner's curse lowers even in paper physics,
   is printed beside). A candidate passes when the median share is >= ``MIN_SHARE`` and the paper-
   physics means of its bests do not differ from those of the paper evolution's (two-sided
   Mann-Whitney U, p >= ``ALPHA``).

Every finished run is cached in DATA/runs.sqlite, keyed by its full identity (genome, physics spec,
duration, perturbation, MuJoCo version), so an interrupted validation resumes where it stopped and a
rerun prints the tables without simulating (but for the speed-ups: paper physics and every candidate
timed in one pass here over replicate 1 of ``--timing`` bodies, since cached runs carry the CPU times of
whenever they ran on a shared host; ``--timing 0`` takes those). Runs go to one pool of ``--workers``
(at most 2) processes;
the evolutions run one at a time, resumed when interrupted. By default 24 random and 16 evolved
bodies, K = 8; ``--screen``: the cheap first pass (16 random and 8 evolved bodies, no candidate
evolutions).

Run: ``nice -n 15 python benchmarks/validate_physics.py --data DIR [--screen] [--candidates SPEC ...]
[--evolve SPEC ...] [--workers 2] [--timing 8]`` (SPEC: ``morphevo.physics`` spec, e.g. ``implicitfast@2ms``).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import multiprocessing
import sqlite3
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from scipy.stats import binomtest, chi2, mannwhitneyu, norm, spearmanr

from morphevo.body.io import body_to_json
from morphevo.brain.perturb import PERTURBATION, replicate_brain
from morphevo.errors import EvaluationError
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.genome import develop, random_genome
from morphevo.genome.serialize import genome_from_dict, genome_to_dict
from morphevo.physics import PHYSICS_PRESETS, physics_settings
from morphevo.sim.simulate import Simulator
from morphevo.store.db import final_individuals, open_store
from morphevo.store.schema import Experiment

#: The CPG dynamics of every run and evolution (the team's default).
DYNAMICS = "continuous"
#: A body moves, or walks, when the median of its paper ensemble is at least this, m in the run. The
#: test counts the moving bodies; the walking ones are shown beside (the bodies that creep 1-8 cm are
#: where Euler and implicit(fast) differ from paper physics, RK4 at a longer step does not:
#: docs/physics.md).
MOVING, WALKING = 0.01, 0.1
#: The band: content and confidence of the normal tolerance interval.
CONTENT, CONFIDENCE = 0.90, 0.95
#: Pass thresholds: the largest deficit of consistent share against the reference (the minimum effect
#: size), the significance level of both tests, the smallest median share of fitness kept.
MAX_DEFICIT, ALPHA, MIN_SHARE = 0.10, 0.05, 0.90
#: The evolutions: pop-10 settings with the physics left out, their seed.
EVOLUTION = {
    "population_size": 10,
    "offspring_size": 5,
    "generations": 30,
    "repetitions": 6,
    "tournament_size": 4,
    "crossover_probability": 1.0,
    "mutation_probability": 0.9,
    "elitism": False,
    "dynamics": DYNAMICS,
    "duration": 30.0,
}
EVOLUTION_SEED = 13
#: The candidates: integrator and timestep (up to 10 ms: MuJoCo keeps the model's contact time constant
#: of 0.02 s up to there, where it is 2 timesteps), and solver caps on the fastest family.
CANDIDATES = [
    *(f"{integrator}@{ms}ms" for integrator in ("Euler", "implicitfast", "implicit") for ms in ("2", "2.5")),
    "implicitfast@5ms",
    "implicit@5ms",
    "implicitfast@2ms,iterations=2",
    "implicitfast@2.5ms,iterations=2",
    *(f"RK4@{ms}ms" for ms in ("2", "2.5", "3.125", "5", "6.25", "8.33333333", "10")),
]
#: The candidates evolved by default: the fastest of the screening pass and of the RK4 steps
#: (docs/physics.md), and the two longest RK4 steps passing the ensemble test.
EVOLVED = ["implicitfast@5ms", "RK4@10ms", "RK4@6.25ms", "RK4@5ms"]
PAPER = PHYSICS_PRESETS["paper"].spec


def say(line: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {line}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------- runs
@dataclass(frozen=True)
class Run:
    """One run of ``duration`` s: a genome (canonical JSON), a physics spec, a replicate of the
    perturbation seeded by (seed, key)."""

    genome: str
    physics: str
    replicate: int
    seed: int
    key: int
    duration: float

    @property
    def identity(self) -> str:
        """Everything that decides the run's result, as canonical JSON."""
        fields = dataclasses.asdict(self) | {
            "perturbation": PERTURBATION,
            "dynamics": DYNAMICS,
            "mujoco": mujoco.__version__,
        }
        return json.dumps(fields, sort_keys=True)

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.identity.encode()).hexdigest()


@dataclass(frozen=True)
class Result:
    """A run's fitness (0 when it failed, ``failure`` says why) and the CPU seconds of its closed loop."""

    fitness: float
    failure: str | None
    cpu: float


def simulate(run: Run) -> Result:
    """Run it (in a worker)."""
    body, brain = develop(genome_from_dict(json.loads(run.genome)), dynamics=DYNAMICS)
    simulator = Simulator(body, physics_settings(run.physics))
    brain = replicate_brain(brain, run.seed, run.key, run.replicate)
    start = time.process_time()
    try:
        fitness, failure = simulator.run(brain, run.duration).fitness, None
    except EvaluationError as exc:
        fitness, failure = 0.0, str(exc)
    return Result(fitness, failure, time.process_time() - start)


class Cache:
    """Finished runs in an SQLite file, keyed by the digest of their identity."""

    def __init__(self, path: Path) -> None:
        self.connection = sqlite3.connect(path)
        self.connection.execute(
            "CREATE TABLE IF NOT EXISTS run (digest TEXT PRIMARY KEY, identity TEXT NOT NULL, "
            "fitness REAL NOT NULL, failure TEXT, cpu REAL NOT NULL)"
        )

    def get(self, run: Run) -> Result | None:
        row = self.connection.execute(
            "SELECT fitness, failure, cpu FROM run WHERE digest = ?", (run.digest,)
        ).fetchone()
        return None if row is None else Result(*row)

    def put(self, run: Run, result: Result) -> None:
        with self.connection:
            self.connection.execute(
                "INSERT OR REPLACE INTO run VALUES (?, ?, ?, ?, ?)",
                (run.digest, run.identity, result.fitness, result.failure, result.cpu),
            )


def run_all(runs: list[Run], cache: Cache, workers: int, stage: str) -> dict[Run, Result]:
    """Every run's result: from the cache, or simulated on ``workers`` processes and cached as it ends."""
    results = {run: cache.get(run) for run in dict.fromkeys(runs)}
    todo = [run for run, result in results.items() if result is None]
    if todo:
        say(f"{stage}: {len(todo)} of {len(results)} runs to simulate on {workers} processes")
        started = time.perf_counter()
        context = multiprocessing.get_context("forkserver")
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = {pool.submit(simulate, run): run for run in todo}
            for done, future in enumerate(as_completed(futures), 1):
                results[futures[future]] = result = future.result()
                cache.put(futures[future], result)
                if done % 20 == 0 or done == len(todo):
                    rate = (time.perf_counter() - started) / done
                    left = rate * (len(todo) - done) / 60
                    say(f"{stage}: {done}/{len(todo)} ({rate:.1f} s per run, {left:.0f} min left)")
    return results  # type: ignore[return-value]


# ------------------------------------------------------------------------------------------ evolution
def slug(spec: str) -> str:
    """A spec as a name: ``implicitfast@2ms,iterations=2`` -> ``implicitfast-2ms-iterations2``."""
    return spec.replace("@", "-").replace(",", "-").replace("=", "")


def label(spec: str) -> str:
    return f"paper ({spec})" if spec == PAPER else spec


def experiment_name(spec: str) -> str:
    return "pop10-paper" if spec == PAPER else f"pop10-{slug(spec)}"


def evolve(data: Path, spec: str, workers: int) -> None:
    """``morphevo evolve`` of the pop-10 experiment in ``spec`` into DATA/evolution.sqlite (resumed)."""
    name, physics = experiment_name(spec), "paper" if spec == PAPER else spec
    settings = EvolutionSettings.from_dict(EVOLUTION | {"name": name, "physics": physics})
    config = data / f"{name}.toml"
    lines = [f"# Written by benchmarks/validate_physics.py: a pop-10 evolution in physics {physics!r}."]
    # TOML has no null: a setting that is None is left out, which is its default.
    lines += [f"{k} = {json.dumps(v)}" for k, v in settings.to_dict().items() if v is not None]
    config.write_text("\n".join(lines) + "\n")
    db = data / "evolution.sqlite"
    exists = False
    if db.exists():
        store = open_store(db, create=False)
        try:
            with store.session() as session:
                exists = session.query(Experiment).filter_by(name=name).first() is not None
        finally:
            store.close()
    command = [
        str(Path(sys.executable).parent / "morphevo"),
        "evolve",
        "--config",
        str(config),
        "--db",
        str(db),
    ]
    command += ["--workers", str(workers), "--seed", str(EVOLUTION_SEED), "--quiet"]
    say(f"evolution {name}: {'resuming' if exists else 'starting'} ({' '.join(command[1:])})")
    with open(data / f"{name}.log", "a") as log:
        subprocess.run(command + (["--resume"] if exists else []), check=True, stdout=log, stderr=log)


def finals(data: Path, spec: str) -> tuple[int, list[list[tuple[int, float, dict[str, Any]]]]]:
    """(the experiment's seed, per repetition its final population as (id, fitness, genome), fittest
    first)."""
    store = open_store(data / "evolution.sqlite", create=False)
    try:
        with store.session() as session:
            experiment = session.query(Experiment).filter_by(name=experiment_name(spec)).one()
            populations: dict[int, list[tuple[int, float, dict[str, Any]]]] = {}
            for individual in final_individuals(session, experiment.id):
                populations.setdefault(individual.repetition_id, []).append(
                    (individual.id, individual.fitness, individual.genome)
                )
            seed = experiment.seed
    finally:
        store.close()
    return seed, [sorted(p, key=lambda m: (-m[1], m[0])) for _, p in sorted(populations.items())]


# --------------------------------------------------------------------------------------------- bodies
@dataclass(frozen=True)
class BodySource:
    """A body with brain of the ensembles: its genome, and the (seed, key) of its perturbations."""

    genome: str
    seed: int
    key: int
    evolved: bool

    def run(self, physics: str, replicate: int) -> Run:
        return Run(self.genome, physics, replicate, self.seed, self.key, EVOLUTION["duration"])


def canonical(genome: dict[str, Any]) -> str:
    return json.dumps(genome, sort_keys=True)


def bodies(data: Path, count_random: int, count_evolved: int, seed: int) -> list[BodySource]:
    """Random genomes, then distinct evolved phenotypes round robin over the paper evolution's repetitions."""
    sources = [
        BodySource(canonical(genome_to_dict(random_genome(np.random.default_rng((seed, i))))), seed, i, False)
        for i in range(count_random)
    ]
    evolution_seed, populations = finals(data, PAPER)
    seen: set[str] = set()
    queues = [list(p) for p in populations]
    while count_evolved > 0 and any(queues):
        for queue in queues:
            while queue and count_evolved > 0:
                individual_id, _, genome = queue.pop(0)
                body, brain = develop(genome_from_dict(genome))
                phenotype = body_to_json(body) + repr(brain.weights.tolist())
                if phenotype not in seen:
                    seen.add(phenotype)
                    sources.append(BodySource(canonical(genome), evolution_seed, individual_id, True))
                    count_evolved -= 1
                    break
    return sources


# ------------------------------------------------------------------------------------------ ensembles
def tolerance_factor(n: int, content: float = CONTENT, confidence: float = CONFIDENCE) -> float:
    """Howe's k of the two-sided normal tolerance interval: mean +- k sd holds ``content`` of the
    distribution with ``confidence``, from n samples."""
    z = norm.ppf((1 + content) / 2)
    return math.sqrt((n - 1) * (1 + 1 / n) * z**2 / chi2.ppf(1 - confidence, n - 1))


def band(values: np.ndarray) -> tuple[float, float]:
    """The widened 5th-95th percentile band of a body's ensemble."""
    half = tolerance_factor(len(values)) * values.std(ddof=1)
    return values.mean() - half, values.mean() + half


def inside(value: float, values: np.ndarray) -> bool:
    low, high = band(values)
    return low <= value <= high


def null_probability(candidate: float, paper: np.ndarray) -> float:
    """P(consistent) of a body if the candidate's run were one more paper replicate: each of the K + 2
    values in turn as the candidate's, the band of K of the other K + 1 (every choice), equally likely."""
    values = np.append(paper, candidate)
    hits = [
        inside(values[i], np.delete(rest, j))
        for i in range(len(values))
        for rest in [np.delete(values, i)]
        for j in range(len(rest))
    ]
    return float(np.mean(hits))


def poisson_binomial_cdf(count: int, probabilities: np.ndarray) -> float:
    """P(at most ``count`` successes) of independent trials with these success probabilities."""
    distribution = np.array([1.0])
    for q in probabilities:
        distribution = np.append(distribution * (1 - q), 0.0) + np.append(0.0, distribution * q)
    return float(distribution[: count + 1].sum())


def reference_share(paper: np.ndarray) -> float:
    """A perfect candidate's share of consistent bodies: each paper replicate of a body (rows) left out
    in turn against the band of the others."""
    k = paper.shape[1] - 1
    return float(np.mean([[inside(row[j], np.delete(row, j)) for j in range(k + 1)] for row in paper]))


@dataclass(frozen=True)
class Consistency:
    """A candidate on a set of bodies: its share of consistent ones, the reference's, and the p of the
    permutation test of its count."""

    share: float
    reference: float
    p: float

    @classmethod
    def of(cls, fitness: np.ndarray, paper: np.ndarray) -> Consistency:
        """``fitness`` (bodies,) of the candidate at r = 1; ``paper`` (bodies, K + 1) at r = 1..K+1."""
        consistent = np.array([inside(f, row[1:]) for f, row in zip(fitness, paper, strict=True)])
        null = np.array([null_probability(f, row) for f, row in zip(fitness, paper, strict=True)])
        p = poisson_binomial_cdf(int(consistent.sum()), null)
        return cls(float(consistent.mean()), reference_share(paper), p)

    @property
    def deficit(self) -> float:
        return self.reference - self.share


@dataclass(frozen=True)
class EnsembleRow:
    """A candidate on the ensembles: consistency over the moving bodies (the test) and over the walking
    ones; over the walking bodies the median of (f - ensemble median) / ensemble median and the
    two-sided sign test of f above the ensemble median (a perfect candidate is above and below alike),
    and that median over the creeping ones (moving, not walking); Spearman over all bodies."""

    name: str
    speedup: float
    moving: Consistency
    walking: Consistency
    bias: float
    bias_p: float
    creeping_bias: float
    spearman: float
    failed: int

    @property
    def passes(self) -> bool:
        return self.moving.deficit <= MAX_DEFICIT and self.moving.p >= ALPHA


def timed_cpu(sources: list[BodySource], candidates: list[str], bodies: int) -> dict[str, float]:
    """CPU seconds of paper physics and of each candidate over the same closed loops, timed in one pass
    here (cached runs carry the times of whenever they ran, on a shared host): replicate 1 of up to
    ``bodies`` bodies, half random and half evolved, every physics in turn on one body before the next."""
    random = [s for s in sources if not s.evolved][: bodies - bodies // 2]
    evolved = [s for s in sources if s.evolved][: bodies // 2]
    say(f"timing: {len(random) + len(evolved)} bodies x {len(candidates) + 1} physics in this process")
    cpu = dict.fromkeys([PAPER, *candidates], 0.0)
    for source in random + evolved:
        for spec in cpu:
            cpu[spec] += simulate(source.run(spec, 1)).cpu
    return cpu


def ensembles(
    sources: list[BodySource], candidates: list[str], k: int, cache: Cache, workers: int, timing: int
) -> tuple[dict[str, float], list[EnsembleRow]]:
    """The reference's facts and one row per candidate (the paper ensembles: replicates 1..K+1); the
    speed-ups from ``timed_cpu`` over ``timing`` bodies (0: from the cached runs' CPU times)."""
    paper_runs = [s.run(PAPER, r) for s in sources for r in range(1, k + 2)]
    candidate_runs = [s.run(c, 1) for c in candidates for s in sources]
    results = run_all(paper_runs + candidate_runs, cache, workers, "ensembles")
    paper = np.array([[results[s.run(PAPER, r)].fitness for r in range(1, k + 2)] for s in sources])
    medians = np.median(paper[:, 1:], axis=1)
    moving, walking = medians >= MOVING, medians >= WALKING
    creeping = moving & ~walking
    cpu = (
        timed_cpu(sources, candidates, timing)
        if timing
        else {c: sum(results[s.run(c, 1)].cpu for s in sources) for c in [PAPER, *candidates]}
    )
    reference_deviation = (paper[walking, 0] - medians[walking]) / medians[walking]
    facts = {
        "bodies": len(sources),
        "evolved": sum(s.evolved for s in sources),
        "moving": int(moving.sum()),
        "walking": int(walking.sum()),
        "creeping_bias": float(np.median((paper[creeping, 0] - medians[creeping]) / medians[creeping])),
        "k": k,
        "reference_moving": reference_share(paper[moving]),
        "reference_walking": reference_share(paper[walking]),
        "spearman": float(spearmanr(paper[:, 0], medians).statistic),
        "bias": float(np.median(reference_deviation)),
        "bias_p": float(binomtest(int((reference_deviation > 0).sum()), len(reference_deviation)).pvalue),
        "k_factor": tolerance_factor(k),
        "paper_failed": int(sum(results[r].failure is not None for r in paper_runs)),
        "cpu_random": float(np.mean([results[s.run(PAPER, 1)].cpu for s in sources if not s.evolved])),
        "cpu_evolved": float(
            np.mean([results[s.run(PAPER, 1)].cpu for s in sources if s.evolved] or [math.nan])
        ),
    }
    rows = []
    for c in candidates:
        fitness = np.array([results[s.run(c, 1)].fitness for s in sources])
        deviation = (fitness[walking] - medians[walking]) / medians[walking]
        above = int((deviation > 0).sum())
        rows.append(
            EnsembleRow(
                c,
                speedup=cpu[PAPER] / cpu[c],
                moving=Consistency.of(fitness[moving], paper[moving]),
                walking=Consistency.of(fitness[walking], paper[walking]),
                bias=float(np.median(deviation)),
                bias_p=float(binomtest(above, int((deviation != 0).sum())).pvalue),
                creeping_bias=float(np.median((fitness[creeping] - medians[creeping]) / medians[creeping])),
                spearman=float(spearmanr(fitness, medians).statistic),
                failed=sum(results[s.run(c, 1)].failure is not None for s in sources),
            )
        )
    return facts, rows


# ----------------------------------------------------------------------------------- evolution outcomes
def u_counts(m: int, n: int) -> np.ndarray:
    """How many of the C(m + n, m) orderings of two samples without ties give each Mann-Whitney U
    (0..mn): c(m, n) = c(m - 1, n) shifted by n + c(m, n - 1)."""
    table = [np.ones(1)] * (n + 1)  # table[j]: counts of (i, j) for the row i being built
    for i in range(1, m + 1):
        row = [np.ones(1)]
        for j in range(1, n + 1):
            counts = np.zeros(i * j + 1)
            counts[j:] += table[j]
            counts[: len(row[j - 1])] += row[j - 1]
            row.append(counts)
        table = row
    return table[n]


def shift(a: np.ndarray, b: np.ndarray, confidence: float = 1 - ALPHA) -> tuple[float, float, float]:
    """The Hodges-Lehmann shift of ``a`` against ``b`` (median of all differences a_i - b_j) and its
    exact distribution-free interval (the k-th smallest and largest differences, k - 1 the largest U
    with P(U <= k - 1) <= (1 - confidence) / 2 under the null)."""
    differences = np.sort(np.subtract.outer(a, b).ravel())
    cdf = np.cumsum(u_counts(len(a), len(b))) / math.comb(len(a) + len(b), len(a))
    k = int(np.searchsorted(cdf, (1 - confidence) / 2, side="right"))
    low, high = (differences[k - 1], differences[-k]) if k >= 1 else (-math.inf, math.inf)
    return float(np.median(differences)), float(low), float(high)


@dataclass(frozen=True)
class EvolutionRow:
    """One physics' evolution: per repetition its best individual's recorded fitness and replicate means;
    against the paper evolution's bests in paper physics, the Mann-Whitney p and the shift (m, interval)."""

    name: str
    recorded: np.ndarray
    paper_mean: np.ndarray
    own_mean: np.ndarray
    p: float
    shift: tuple[float, float, float]

    @property
    def share(self) -> float:
        return float(np.median(self.shares))

    @property
    def recorded_share(self) -> float:
        return float(np.median(self.paper_mean / self.recorded))

    @property
    def shares(self) -> np.ndarray:
        return self.paper_mean / self.own_mean

    @property
    def passes(self) -> bool:
        return self.share >= MIN_SHARE and self.p >= ALPHA


def outcomes(data: Path, specs: list[str], replicates: int, cache: Cache, workers: int) -> list[EvolutionRow]:
    """The paper evolution's row, then one per candidate evolution."""
    bests = {}
    for spec in [PAPER, *specs]:
        seed, populations = finals(data, spec)
        bests[spec] = [(seed, *population[0]) for population in populations]

    def runs(spec: str, physics: str) -> list[list[Run]]:
        return [
            [
                Run(canonical(genome), physics, r, seed, individual, EVOLUTION["duration"])
                for r in range(1, replicates + 1)
            ]
            for seed, individual, _, genome in bests[spec]
        ]

    wanted = [run for spec in bests for physics in {PAPER, spec} for rs in runs(spec, physics) for run in rs]
    results = run_all(wanted, cache, workers, "re-evaluations")

    def means(spec: str, physics: str) -> np.ndarray:
        return np.array([np.mean([results[run].fitness for run in rs]) for rs in runs(spec, physics)])

    reference = means(PAPER, PAPER)
    rows = []
    for spec in bests:
        paper_mean = means(spec, PAPER)
        p = (
            1.0
            if spec == PAPER
            else float(mannwhitneyu(paper_mean, reference, alternative="two-sided").pvalue)
        )
        recorded = np.array([fitness for _, _, fitness, _ in bests[spec]])
        rows.append(
            EvolutionRow(spec, recorded, paper_mean, means(spec, spec), p, shift(paper_mean, reference))
        )
    return rows


# -------------------------------------------------------------------------------------------- report
def print_ensembles(facts: dict[str, float], rows: list[EnsembleRow]) -> None:
    print(
        f"{facts['bodies']} bodies ({facts['bodies'] - facts['evolved']} random, "
        f"{facts['evolved']} evolved), K = {facts['k']} paper replicates per band (+1 for the reference), "
        f"{EVOLUTION['duration']:g}-s runs; ensemble median >= {MOVING:g} m (moving): {facts['moving']}, "
        f">= {WALKING:g} m (walking): {facts['walking']}; failed paper runs: {facts['paper_failed']}; "
        f"band = mean +- {facts['k_factor']:.2f} sd; CPU s per paper run: random {facts['cpu_random']:.2f}, "
        f"evolved {facts['cpu_evolved']:.2f}"
    )
    print(
        "| physics | speed-up (CPU) | consistent, moving | deficit, moving | p, moving (one-sided) "
        "| consistent, walking (p) | bias, walking (sign test p) | bias, creeping | Spearman vs medians "
        "| failed | passes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print(
        f"| {label(PAPER)}, a fresh perturbation (reference) | 1.00 | {facts['reference_moving']:.1%} | - "
        f"| - | {facts['reference_walking']:.1%} | {facts['bias']:+.1%} ({facts['bias_p']:.2f}) "
        f"| {facts['creeping_bias']:+.1%} | {facts['spearman']:.3f} | 0 | - |"
    )
    for row in sorted(rows, key=lambda row: -row.speedup):
        print(
            f"| {row.name} | {row.speedup:.2f} | {row.moving.share:.1%} | {row.moving.deficit:+.1%} "
            f"| {row.moving.p:.3f} | {row.walking.share:.1%} ({row.walking.p:.3f}) "
            f"| {row.bias:+.1%} ({row.bias_p:.2f}) | {row.creeping_bias:+.1%} | {row.spearman:.3f} "
            f"| {row.failed} | {'yes' if row.passes else 'no'} |"
        )


def print_outcomes(rows: list[EvolutionRow], replicates: int) -> None:
    n = len(rows[0].recorded)
    print(
        f"pop-10 evolutions, {EVOLUTION['generations']} generations, {n} repetitions "
        f"(seed {EVOLUTION_SEED}); the best of each final population re-evaluated, mean of {replicates} "
        "perturbed replicates"
    )
    print(
        "| evolved in | best, recorded (median) | best in paper physics (median, range) "
        "| share paper / own (median, range) | share paper / recorded | shift vs paper evolution "
        f"(Hodges-Lehmann, {1 - ALPHA:.0%} interval) | Mann-Whitney p vs paper | passes |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        verdict, p, moved = (
            ("-", "-", "-")
            if row.name == PAPER
            else (
                "yes" if row.passes else "no",
                f"{row.p:.3f}",
                "{:+.2f} m ({:+.2f} to {:+.2f})".format(*row.shift),
            )
        )
        print(
            f"| {label(row.name)} | {np.median(row.recorded):.2f} m | {np.median(row.paper_mean):.2f} m "
            f"({row.paper_mean.min():.2f}-{row.paper_mean.max():.2f}) | {row.share:.1%} "
            f"({row.shares.min():.0%}-{row.shares.max():.0%}) | {row.recorded_share:.1%} | {moved} | {p} "
            f"| {verdict} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", required=True, type=Path, help="folder of the run cache and evolution store"
    )
    parser.add_argument("--screen", action="store_true", help="the cheap first pass: fewer bodies, K = 8")
    parser.add_argument("--random", type=int, help="random genomes (default 24; screen 16)")
    parser.add_argument("--evolved", type=int, help="evolved individuals (default 16; screen 8)")
    parser.add_argument("--k", type=int, help="paper replicates per band (default 8)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the random genomes and their replicates")
    parser.add_argument(
        "--candidates", nargs="+", default=CANDIDATES, type=lambda s: physics_settings(s).spec
    )
    parser.add_argument("--evolve", nargs="*", default=EVOLVED, type=lambda s: physics_settings(s).spec)
    parser.add_argument(
        "--reevaluations", type=int, default=8, help="replicates per re-evaluation (default 8)"
    )
    parser.add_argument("--workers", type=int, default=2, choices=(1, 2))
    parser.add_argument(
        "--timing", type=int, default=8, help="bodies timed in one pass for the speed-ups (0: cached times)"
    )
    args = parser.parse_args()
    screen = {"random": 16, "evolved": 8, "k": 8} if args.screen else {"random": 24, "evolved": 16, "k": 8}
    for key, value in screen.items():
        if getattr(args, key) is None:
            setattr(args, key, value)

    args.data.mkdir(parents=True, exist_ok=True)
    cache = Cache(args.data / "runs.sqlite")
    evolve(args.data, PAPER, args.workers)
    if not args.screen:
        for spec in args.evolve:
            evolve(args.data, spec, args.workers)
    sources = bodies(args.data, args.random, args.evolved, args.seed)
    facts, rows = ensembles(sources, args.candidates, args.k, cache, args.workers, args.timing)
    evolution = (
        [] if args.screen else outcomes(args.data, args.evolve, args.reevaluations, cache, args.workers)
    )
    print_ensembles(facts, rows)
    if args.screen:
        best = max((row for row in rows if row.passes), key=lambda row: row.speedup, default=None)
        print(f"fastest candidate passing the ensemble test: {best.name if best else 'none'}")
    else:
        print()
        print_outcomes(evolution, args.reevaluations)
        passing = {row.name for row in rows if row.passes} & {row.name for row in evolution if row.passes}
        best = max((row for row in rows if row.name in passing), key=lambda row: row.speedup, default=None)
        print(f"fastest candidate passing both tests: {best.name if best else 'none'}")


if __name__ == "__main__":
    main()
