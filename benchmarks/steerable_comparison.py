"""Evolving for steerability against evolving for displacement, judged on fresh replicates (issue 12).

Four arms, one experiment each, with the same sizes, seed (so the same initial populations), physics,
dynamics and duration; they differ in the fitness only (docs/evolution.md, "Fitness"):

- ``displacement``: the paper's Eq. 4, one run;
- ``steerable``: runs at gains -g, 0, +g (g = 0.05, s into hinge 0), one replicate;
- ``displacement-robust``, ``steerable-robust``: the same over K = 3 replicates (mean).

The same budget is the same number of individuals evaluated (repetitions x (mu + generations x
lambda)); the simulated seconds differ (1, 3, 3 and 9 runs per individual) and are reported.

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
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy import stats
from sqlalchemy import func, select

from morphevo.evolve.evaluation import default_workers
from morphevo.evolve.fitness import Fitness
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.store.db import final_individuals, find_experiment, open_store
from morphevo.store.schema import Generation, Repetition, RunLog
from morphevo.study.choose import choose_agents, chosen_agents
from morphevo.study.significance import SteeringVerdict, judge
from morphevo.study.steer import SteeringSetup, run_steering, stored_replicates, trajectory

#: The fitness settings of each arm, over the common settings.
ARMS = {
    "displacement": {"fitness": "displacement"},
    "steerable": {"fitness": "steerable"},
    "displacement-robust": {"fitness": "displacement", "fitness_replicates": 3},
    "steerable-robust": {"fitness": "steerable", "fitness_replicates": 3},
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


def analyse_arm(db: str, arm: str) -> dict | None:
    s = settings(arm)
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            try:
                experiment = find_experiment(session, s.name)
            except Exception:
                return None
            chosen = chosen_agents(session, experiment.id)
            if not chosen:
                return None
            setup = SteeringSetup(0, s.physics, s.duration, s.dynamics)
            runs = stored_replicates(session, [c.individual_id for c in chosen], setup)
            gains = (-s.fitness_gain, 0.0, s.fitness_gain)
            robots, stored, repetition, fresh_fitness, fresh_d0, stored_d0, genomes = (
                {},
                {},
                {},
                {},
                {},
                {},
                {},
            )
            lost = []
            for agent in chosen:
                ind = agent.individual
                keys = [(ind.id, g, r) for r in range(1, FRESH + 1) for g in gains]
                found = [runs.get(key) for key in keys]
                if any(run is None or run.failure for run in found):
                    lost.append(ind.id)
                    continue
                tracks = [trajectory(run) for run in found]
                by_gain = {g: [t for t, key in zip(tracks, keys, strict=True) if key[1] == g] for g in gains}
                robots[str(ind.id)] = by_gain
                own = s.fitness_function(experiment.seed)
                fresh = Fitness(own.kind, own.gain, own.input_hinge, FRESH, own.statistic)
                ordered = tracks if own.kind == "steerable" else by_gain[0.0]
                fresh_fitness[str(ind.id)] = fresh.score(ordered)
                fresh_d0[str(ind.id)] = float(np.mean([t.fitness for t in by_gain[0.0]]))
                stored[str(ind.id)] = ind.fitness
                stored_d0[str(ind.id)] = ind.displacement or 0.0
                repetition[str(ind.id)] = ind.repetition.index
                genomes[str(ind.id)] = json.dumps(ind.genome, sort_keys=True)
            evaluations = session.scalar(
                select(func.sum(RunLog.evaluations))
                .join(Generation)
                .join(Repetition)
                .where(Repetition.experiment_id == experiment.id)
            )
            seconds = session.scalar(
                select(func.sum(RunLog.seconds))
                .join(Generation)
                .join(Repetition)
                .where(Repetition.experiment_id == experiment.id)
            )
    finally:
        store.close()
    verdicts = {r.robot_id: r.verdict for r in judge(robots)} if robots else {}
    per_rep = {}
    for rep in sorted(set(repetition.values())):
        ids = [i for i in robots if repetition[i] == rep]
        own = judge({i: robots[i] for i in ids})
        per_rep[rep] = sum(r.verdict == SteeringVerdict.AS_INTENDED for r in own), len(ids)
    counts = Counter(str(v) for v in verdicts.values())
    ids = list(robots)
    ratio = [fresh_fitness[i] / stored[i] for i in ids if stored[i] > 0]
    return {
        "arm": arm,
        "settings": {k: v for k, v in s.to_dict().items() if k.startswith("fitness") or k in COMMON},
        "individuals_evaluated": evaluations,
        "simulated_seconds": evaluations * s.simulated_seconds_per_evaluation,
        "evaluation_wall_seconds": seconds,
        "agents": len(chosen),
        "judged": len(ids),
        "lost": lost,
        "distinct_genomes": len(set(genomes.values())),
        "verdicts": dict(counts),
        "as_intended": counts.get("as intended", 0),
        "as_intended_per_repetition": per_rep,
        "fresh_zero_gain_displacement_mean": float(np.mean([fresh_d0[i] for i in ids])) if ids else math.nan,
        "stored_zero_gain_displacement_mean": float(np.mean([stored_d0[i] for i in ids]))
        if ids
        else math.nan,
        "stored_fitness_mean": float(np.mean([stored[i] for i in ids])) if ids else math.nan,
        "fresh_fitness_mean": float(np.mean([fresh_fitness[i] for i in ids])) if ids else math.nan,
        "fitness_survival_median": float(np.median(ratio)) if ratio else math.nan,
        "fitness_survival_of_means": (
            float(np.mean([fresh_fitness[i] for i in ids]) / np.mean([stored[i] for i in ids]))
            if ids
            else math.nan
        ),
    }


def analyse(db: str, as_json: bool) -> None:
    results = [r for arm in ARMS if (r := analyse_arm(db, arm)) is not None]
    if as_json:
        print(json.dumps(results, indent=2, default=str))
        return
    physics = preset("steerable-quick").physics
    say(f"common: {COMMON}, seed {SEED}, fresh replicates 1..{FRESH}, {physics!r} physics")
    for r in results:
        say(f"\n{r['arm']}: {r['individuals_evaluated']} individuals, {r['simulated_seconds']:,.0f} sim. s")
        say(f"  {r['evaluation_wall_seconds']:,.0f} s evaluating (wall, from the run log)")
        say(f"  agents {r['agents']} (judged {r['judged']}, distinct genomes {r['distinct_genomes']})")
        say(f"  verdicts {r['verdicts']}; as intended {proportion(r['as_intended'], r['judged'])}")
        say(f"  as intended per repetition (Holm within it): {r['as_intended_per_repetition']}")
        fresh, own = r["fresh_zero_gain_displacement_mean"], r["stored_zero_gain_displacement_mean"]
        say(f"  zero-gain displacement: fresh {fresh:.3f} m, the evolution's run {own:.3f} m")
        say(f"  fitness: stored {r['stored_fitness_mean']:.3f}, fresh {r['fresh_fitness_mean']:.3f}")
        of_means, median = r["fitness_survival_of_means"], r["fitness_survival_median"]
        say(f"  fitness kept on fresh replicates: ratio of means {of_means:.0%}, median ratio {median:.0%}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=("evolve", "study", "all", "analyse"))
    parser.add_argument("arm", nargs="?", choices=tuple(ARMS))
    parser.add_argument("--db", default="/work/team/data/steerable/comparison.sqlite")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    Path(args.db).parent.mkdir(parents=True, exist_ok=True)
    if args.step == "analyse":
        analyse(args.db, args.json)
    elif args.step == "all":
        for arm in ("displacement", "steerable"):
            evolve(args.db, arm, args.workers)
        for arm in ("steerable", "displacement"):
            study(args.db, arm)
        for arm in ("displacement-robust", "steerable-robust"):
            evolve(args.db, arm, args.workers)
            study(args.db, arm)
    elif args.step == "evolve":
        evolve(args.db, args.arm, args.workers)
    else:
        study(args.db, args.arm)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
