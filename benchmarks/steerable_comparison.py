"""Evolving for steerability against evolving for displacement, judged on fresh replicates (issue 12).

Four arms, one experiment each, with the same sizes, seed (so the same initial populations), physics,
dynamics and duration; they differ in the fitness only (docs/evolution.md, "Fitness"):

- ``displacement``: the paper's Eq. 4, one run;
- ``steerable``: runs at gains -g, 0, +g (g = 0.05, s into hinge 0), one replicate, threshold m0 = 0
  (an unsteered body scores d0 / 2);
- ``steerable-threshold``: the same with m0 = 5 deg/s (an unsteered body scores 0.12 d0);
- ``displacement-robust``, ``steerable-robust`` (m0 = 5): over K = 3 replicates (mean).

The same budget is the same number of individuals evaluated (repetitions x (mu + generations x
lambda)); the simulated seconds differ (1, 3, 3, 3 and 9 runs per individual) and are reported.

The study: every final-population individual of every repetition is chosen (``choose_agents`` with
n = top = all, min distance 0) and steered with the paper's protocol (hinge 0, gains -g, 0, +g, the
evolution's duration and physics) in replicates 0..R (``run_steering``, stored, resumable). Replicate 0
is the unperturbed run, i.e. the evolution's own runs for a K = 1 arm, so the verdicts use the fresh
replicates 1..R only: ``significance.judge`` with Holm across the arm's agents. From the same fresh runs:
the zero-gain displacement (the displacement cost) and each arm's own fitness recomputed on fresh
replicates against the stored one (how much of the fitness survives).

Run (resumable at every step; each writes only to the database)::

    nice -n 15 python benchmarks/steerable_comparison.py all --db /work/team/data/steerable/comparison.sqlite
    python benchmarks/steerable_comparison.py analyse --db /work/team/data/steerable/comparison.sqlite

``evolve ARM`` and ``study ARM`` run one step; ``all`` runs them in order (the first two arms first).
``export ARM --out DIR`` writes an arm's fresh replicates as a trajectory folder (renumbered from 0),
for ``morphevo verdicts DIR`` (the same verdicts) and ``morphevo cascade DIR`` (Table I on fresh runs).
``analyse`` also correlates the nine measures with the fresh separation m over the distinct genomes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats
from sqlalchemy import func, select

from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import default_workers
from morphevo.evolve.fitness import Fitness, separation
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.sim.course import course_turning_rate
from morphevo.sim.trajectory import Trajectory
from morphevo.store.db import final_individuals, find_experiment, open_store
from morphevo.store.schema import Generation, Repetition, RunLog
from morphevo.study.choose import choose_agents, chosen_agents
from morphevo.study.significance import SteeringVerdict, judge
from morphevo.study.steer import SteeringSetup, run_steering, stored_replicates, trajectory
from morphevo.study.trajectories import write_run

#: The fitness settings of each arm, over the common settings.
ARMS = {
    "displacement": {"fitness": "displacement"},
    "steerable": {"fitness": "steerable", "fitness_threshold": 0.0},
    "steerable-threshold": {"fitness": "steerable", "fitness_threshold": 5.0},
    "displacement-robust": {"fitness": "displacement", "fitness_replicates": 3},
    "steerable-robust": {"fitness": "steerable", "fitness_threshold": 5.0, "fitness_replicates": 3},
}
#: Common settings: steerable-quick's physics, dynamics, 10 s duration, elitism; the paper's pop10 sizes.
COMMON = {"population_size": 10, "offspring_size": 5, "generations": 12, "repetitions": 3}
SEED = 12
#: Steering replicates 0..FRESH: replicate 0 is the unperturbed run, 1..FRESH the fresh ones.
FRESH = 5


def settings(arm: str) -> EvolutionSettings:
    """The evolution settings of one arm."""
    base = preset("steerable-quick").replace(**COMMON)
    return base.replace(name=f"compare-{arm}", fitness_gain=0.05, fitness_input_hinge=0, **ARMS[arm])


def say(text: str) -> None:
    print(text, flush=True)


def evolve(db: str, arm: str, workers: int) -> None:
    s = settings(arm)
    say(f"evolve {s.name}: {s.repetitions} x ({s.population_size} + {s.generations} x {s.offspring_size})")
    run_experiment(s, db, seed=SEED, workers=workers, resume=True, progress=False)


def study(db: str, arm: str) -> None:
    s = settings(arm)
    store = open_store(db)
    try:
        with store.session() as session:
            experiment = find_experiment(session, s.name)
            chosen = chosen_agents(session, experiment.id)
            final = len(final_individuals(session, experiment.id))
        if not chosen:
            chosen = choose_agents(store, s.name, n=final, top=final, min_distance=0.0).chosen
        say(f"study {s.name}: {len(chosen)} agents, replicates 0..{FRESH}")
        summary = run_steering(
            store, s.name, (-s.fitness_gain, 0.0, s.fitness_gain), replicates=FRESH + 1, duration=s.duration
        )
        say(
            f"  {summary.ran} runs simulated, {summary.already_stored} stored, {len(summary.failures)} failed"
        )
    finally:
        store.close()


def proportion(k: int, n: int) -> str:
    """k / n with its exact (Clopper-Pearson) 95 % interval."""
    if n == 0:
        return "n/a"
    low = stats.beta.ppf(0.025, k, n - k + 1) if k else 0.0
    high = stats.beta.ppf(0.975, k + 1, n - k) if k < n else 1.0
    return f"{k}/{n} = {k / n:.0%} [{low:.0%}, {high:.0%}]"


@dataclass
class Judged:
    """One chosen agent with its fresh runs: ``fresh[gain]`` the trajectories of replicates 1..FRESH."""

    id: int
    repetition: int
    genome: str
    measures: dict[str, float]
    fitness: float
    displacement: float
    fresh: dict[float, list[Trajectory]]


def load_arm(db: str, arm: str) -> tuple[EvolutionSettings, int, list[Judged], dict[int, int], float] | None:
    """The arm's settings, seed, judged agents, the agents with a failed fresh run (id: repetition), the wall
    seconds its evolution spent evaluating; None before its study."""
    s = settings(arm)
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            try:
                experiment = find_experiment(session, s.name)
            except MorphevoError:
                return None
            chosen = chosen_agents(session, experiment.id)
            if not chosen:
                return None
            setup = SteeringSetup(0, s.physics, s.duration, s.dynamics)
            runs = stored_replicates(session, [c.individual_id for c in chosen], setup)
            gains = (-s.fitness_gain, 0.0, s.fitness_gain)
            judged: list[Judged] = []
            lost: dict[int, int] = {}
            for agent in chosen:
                ind = agent.individual
                found = {g: [runs.get((ind.id, g, r)) for r in range(1, FRESH + 1)] for g in gains}
                if any(run is None or run.failure for group in found.values() for run in group):
                    lost[ind.id] = ind.repetition.index
                    continue
                fresh = {g: [trajectory(run) for run in group] for g, group in found.items()}
                genome = json.dumps(ind.genome, sort_keys=True)
                measures = {name: ind.measures[name] for name in PAPER_MEASURES}
                judged.append(
                    Judged(
                        ind.id, ind.repetition.index, genome, measures, ind.fitness, ind.displacement, fresh
                    )
                )
            seconds = session.scalar(
                select(func.sum(RunLog.seconds))
                .join(Generation)
                .join(Repetition)
                .where(Repetition.experiment_id == experiment.id)
            )
            # every batch holds one generation of every repetition, each row its batch's seconds
            return s, experiment.seed, judged, lost, float(seconds) / s.repetitions
    finally:
        store.close()


def fresh_fitness(s: EvolutionSettings, agent: Judged) -> float:
    """The arm's own fitness on the agent's fresh replicates (K = FRESH, the arm's statistic)."""
    own = s.fitness_function(0)
    fitness = Fitness(own.kind, own.gain, own.input_hinge, FRESH, own.statistic)
    ordered = [agent.fresh[g][r] for r in range(FRESH) for g in fitness.gains]
    return fitness.score(ordered)


def separation_of(s: EvolutionSettings, agent: Judged) -> float:
    """min(effect of +g, -effect of -g) on the fresh replicates' mean turning rates, deg/s."""
    g = s.fitness_gain
    rate = {gain: np.mean([course_turning_rate(t) for t in agent.fresh[gain]]) for gain in (-g, 0.0, g)}
    return separation(rate[g], rate[0.0], rate[-g])


def analyse_arm(db: str, arm: str) -> dict | None:
    loaded = load_arm(db, arm)
    if loaded is None:
        return None
    s, _, judged, lost, seconds = loaded
    by_id = {str(a.id): a.fresh for a in judged}
    if not judged:
        return None
    verdicts = {r.robot_id: str(r.verdict) for r in judge(by_id)}
    per_repetition = {}
    for rep in sorted({a.repetition for a in judged} | set(lost.values())):
        mine = {str(a.id): a.fresh for a in judged if a.repetition == rep}
        own = judge(mine) if mine else []
        agents = sum(a.repetition == rep for a in judged) + sum(r == rep for r in lost.values())
        per_repetition[rep] = [sum(r.verdict == SteeringVerdict.AS_INTENDED for r in own), agents]
    fresh = np.array([fresh_fitness(s, a) for a in judged])
    stored = np.array([a.fitness for a in judged])
    fresh_d0 = np.array([np.mean([t.fitness for t in a.fresh[0.0]]) for a in judged])
    individuals = s.repetitions * s.evaluations_until(s.generations)
    counts = Counter(verdicts.values())
    return {
        "arm": arm,
        "fitness": {k: v for k, v in s.to_dict().items() if k.startswith("fitness")},
        "individuals_evaluated": individuals,
        "simulated_seconds": individuals * s.simulated_seconds_per_evaluation,
        "evaluation_wall_seconds": seconds,
        "agents": len(judged) + len(lost),
        "judged": len(judged),
        "lost": lost,
        "distinct_genomes": len({a.genome for a in judged}),
        "verdicts": {str(v): counts.get(str(v), 0) for v in SteeringVerdict},
        "as_intended_per_repetition": per_repetition,
        "fresh_zero_gain_displacement_mean": float(fresh_d0.mean()),
        "stored_zero_gain_displacement_mean": float(np.mean([a.displacement for a in judged])),
        "stored_fitness_mean": float(stored.mean()),
        "fresh_fitness_mean": float(fresh.mean()),
        "fitness_kept_ratio_of_means": float(fresh.mean() / stored.mean()),
        "fitness_kept_median_ratio": float(np.median(fresh[stored > 0] / stored[stored > 0])),
        "separation_median": float(np.median([separation_of(s, a) for a in judged])),
    }


def traits(db: str) -> list[tuple[str, float, float, int]]:
    """Spearman rho (and p) of each of the nine measures with the fresh separation, over the distinct
    genomes of every arm studied: which traits go with a steerable body."""
    rows: dict[str, tuple[dict[str, float], float]] = {}
    for arm in ARMS:
        loaded = load_arm(db, arm)
        if loaded is None:
            continue
        s, _, judged, _, _ = loaded
        for agent in judged:
            rows.setdefault(agent.genome, (agent.measures, separation_of(s, agent)))
    m = np.array([value for _, value in rows.values()])
    out = []
    for name in PAPER_MEASURES:
        x = np.array([measures[name] for measures, _ in rows.values()])
        rho, p = stats.spearmanr(x, m) if np.ptp(x) > 0 else (math.nan, math.nan)
        out.append((name, float(rho), float(p), len(m)))
    return out


def export(db: str, arm: str, folder: Path) -> None:
    """The arm's fresh replicates as a trajectory folder, renumbered 0..FRESH-1 (fresh replicate 1
    becomes the folder's replicate 0): ``morphevo verdicts`` judges exactly the runs judged here and
    ``morphevo cascade`` runs Table I on fresh runs."""
    loaded = load_arm(db, arm)
    if loaded is None:
        raise SystemExit(f"no study of {arm} yet")
    _, _, judged, _, _ = loaded
    for agent in judged:
        for gain, runs in agent.fresh.items():
            for k, run in enumerate(runs):
                write_run(
                    folder,
                    agent.id,
                    gain,
                    replicate=k,
                    t=run.t,
                    x=run.x,
                    y=run.y,
                    heading=run.heading,
                    measures=agent.measures,
                    s=run.sample_s(),
                )
    say(f"{folder}: {len(judged)} robots x 3 gains x {FRESH} replicates")


def analyse(db: str, as_json: bool) -> None:
    results = [r for arm in ARMS if (r := analyse_arm(db, arm)) is not None]
    correlations = traits(db)
    if as_json:
        print(json.dumps({"arms": results, "traits": correlations}, indent=2, default=str))
        return
    physics = preset("steerable-quick").physics
    say(f"common: {COMMON}, seed {SEED}, fresh replicates 1..{FRESH}, {physics!r} physics")
    for r in results:
        say(f"\n{r['arm']}: {r['individuals_evaluated']} individuals, {r['simulated_seconds']:,.0f} sim. s")
        say(f"  {r['evaluation_wall_seconds']:,.0f} s evaluating (wall, from the run log)")
        say(f"  agents {r['agents']} (judged {r['judged']}, distinct genomes {r['distinct_genomes']})")
        intended = r["verdicts"]["as intended"]
        say(f"  verdicts {r['verdicts']}, {len(r['lost'])} with a failed fresh run (counted as not)")
        say(f"  as intended: {proportion(intended, r['agents'])} of the final-population agents")
        say(f"  as intended per repetition (Holm within it): {r['as_intended_per_repetition']}")
        fresh, own = r["fresh_zero_gain_displacement_mean"], r["stored_zero_gain_displacement_mean"]
        say(f"  zero-gain displacement: fresh {fresh:.3f} m, the evolution's run {own:.3f} m")
        say(f"  fitness: stored {r['stored_fitness_mean']:.3f}, fresh {r['fresh_fitness_mean']:.3f}")
        of_means, median = r["fitness_kept_ratio_of_means"], r["fitness_kept_median_ratio"]
        say(f"  fitness kept on fresh replicates: ratio of means {of_means:.0%}, median ratio {median:.0%}")
        say(f"  median fresh separation m: {r['separation_median']:.2f} deg/s")
    say("\nmeasure vs fresh separation (Spearman, distinct genomes of all arms):")
    for name, rho, p, n in correlations:
        say(f"  {name:24s} rho {rho:+.2f}  p {p:.3f}  n {n}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=("evolve", "study", "all", "analyse", "export"))
    parser.add_argument("arm", nargs="?", choices=tuple(ARMS))
    parser.add_argument("--db", default="/work/team/data/steerable/comparison.sqlite")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", type=Path, help="export: the trajectory folder to write")
    args = parser.parse_args(argv)
    Path(args.db).parent.mkdir(parents=True, exist_ok=True)
    if args.step == "analyse":
        analyse(args.db, args.json)
    elif args.step == "all":
        for arm in ARMS:
            evolve(args.db, arm, args.workers)
            study(args.db, arm)
    elif args.step == "export":
        export(args.db, args.arm, args.out)
    elif args.step == "evolve":
        evolve(args.db, args.arm, args.workers)
    else:
        study(args.db, args.arm)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
