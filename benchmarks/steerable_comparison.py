"""Evolving for steerability against evolving for displacement, on fresh replicates (docs/evolution.md).

Five arms, one experiment each, with the same sizes, seed (so the same initial populations), physics,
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
evolution's duration and physics) in replicates 0..FRESH (``run_steering``, stored, resumable).
Replicate 0 is the unperturbed run, i.e. the evolution's own runs for a K = 1 arm, so everything is
measured on the fresh replicates 1..FRESH only: the verdicts (``significance.judge``, Holm across the
arm's agents; an agent with a failed fresh run counts as not "as intended"), the effects of -g and +g
and the separation m, the zero-gain displacement (the cost), and each arm's own fitness recomputed
on them (K = FRESH, a failed run needed by it scores 0 as in the evolution) over the stored one: the
share of the fitness that survives, per agent with a stored fitness > 0. ``analyse`` compares each
arm with the displacement arm (``morphevo.analysis.groups``: Fisher's exact test for shares, Mann-Whitney
U for medians, each against its minimum effect in ``QUANTITIES``; and the exact permutation test over
the repetitions).

Run everything and print the analysis (resumable: run the same command again after an interruption)::

    nice -n 15 python benchmarks/steerable_comparison.py all \\
        --arms displacement steerable displacement-robust --db runs/steerable-comparison.sqlite

(``--arms`` defaults to all five.) ``evolve ARM`` and ``study ARM`` run one step, ``analyse`` prints
the analysis of the arms studied so far (``--json``); ``export ARM --out DIR`` writes an arm's fresh
replicates as a trajectory folder (renumbered from 0), for ``morphevo verdicts DIR`` (the same
verdicts) and ``morphevo cascade DIR`` (Table I on fresh runs). ``analyse`` also correlates the nine
measures with the fresh separation m over the distinct genomes (Spearman, Holm across the nine).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from morphevo.analysis.groups import (
    Difference,
    clopper_pearson,
    median_difference,
    median_interval,
    permutation_p,
    share_difference,
)
from morphevo.analysis.significance import MIN_EFFECT, RobotSignificance, SteeringVerdict, holm, judge
from morphevo.analysis.trajectories import write_trajectory
from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import default_workers
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.sim.trajectory import Trajectory
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.steering.steer import SteeringSetup, run_steering, stored_replicates, trajectory
from morphevo.store.db import Store, final_individuals, find_experiment, open_store
from morphevo.store.schema import ChosenAgent, Experiment, Generation, Repetition, RunLog

#: The fitness settings of each arm, over the common settings.
ARMS = {
    "displacement": {"fitness": "displacement"},
    "steerable": {"fitness": "steerable", "fitness_threshold": 0.0},
    "steerable-threshold": {"fitness": "steerable", "fitness_threshold": 5.0},
    "displacement-robust": {"fitness": "displacement", "fitness_replicates": 3},
    "steerable-robust": {"fitness": "steerable", "fitness_threshold": 5.0, "fitness_replicates": 3},
}
#: Common settings: steerable-quick's dynamics, 10 s duration, elitism; the paper's pop10 sizes; RK4@1ms
#: physics, named (not the moving default) so that every arm runs in the physics the first arms ran in.
COMMON = {
    "population_size": 10,
    "offspring_size": 5,
    "generations": 12,
    "repetitions": 3,
    "physics": "RK4@1ms",
}
SEED = 12
#: Steering replicates 0..FRESH: replicate 0 is the unperturbed run, 1..FRESH the fresh ones.
FRESH = 5


def settings(arm: str) -> EvolutionSettings:
    """The evolution settings of one arm."""
    base = preset("steerable-quick").replace(**COMMON)
    return base.replace(name=f"compare-{arm}", fitness_gain=0.05, fitness_input_hinge=0, **ARMS[arm])


def say(text: str) -> None:
    print(text, flush=True)


def run_evolution(db: str, s: EvolutionSettings, seed: int, workers: int) -> None:
    """Run (or continue) the experiment of ``s``."""
    say(f"evolve {s.name}: {s.repetitions} x ({s.population_size} + {s.generations} x {s.offspring_size})")
    run_experiment(s, db, seed=seed, workers=workers, resume=True, progress=False)


def evolve(db: str, arm: str, workers: int) -> None:
    run_evolution(db, settings(arm), SEED, workers)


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
    low, high = clopper_pearson(k, n)
    return f"{k}/{n} = {k / n:.0%} [{low:.0%}, {high:.0%}]"


@dataclass
class Agent:
    """One chosen agent: ``fresh[gain]`` the successful runs of replicates 1..FRESH, ``failures`` the
    reasons of those that failed (``gain: reason``)."""

    id: int
    repetition: int
    genome: str
    measures: dict[str, float]
    fitness: float
    displacement: float
    fresh: dict[float, list[Trajectory]]
    failures: list[str]

    @property
    def complete(self) -> bool:
        """Every fresh run at every gain succeeded: the agent can be judged."""
        return not self.failures

    @property
    def fresh_displacement(self) -> float:
        """The mean displacement (Eq. 4) of its fresh zero-gain runs, m."""
        runs = self.fresh[0.0]
        return float(np.mean([t.fitness for t in runs])) if runs else math.nan


@dataclass
class Arm:
    """An arm after its study: settings, every chosen agent, wall seconds its evolution spent evaluating."""

    name: str
    settings: EvolutionSettings
    agents: list[Agent]
    seconds: float

    @property
    def judged(self) -> list[Agent]:
        return [a for a in self.agents if a.complete]


@contextmanager
def stored_arm(db: str, name: str) -> Iterator[StoredArm | None]:
    """The store at ``db`` opened for reading an arm's experiment ``name``: the store, a session, the
    experiment and its chosen agents; None when the experiment is not there yet."""
    store = open_store(db, create=False)
    try:
        with store.session() as session:
            try:
                experiment = find_experiment(session, name)
            except MorphevoError:
                yield None
                return
            yield StoredArm(store, session, experiment, chosen_agents(session, experiment.id))
    finally:
        store.close()


@dataclass
class StoredArm:
    """An arm's experiment as ``stored_arm`` reads it."""

    store: Store
    session: Session
    experiment: Experiment
    chosen: list[ChosenAgent]


def load_arm(db: str, arm: str) -> Arm | None:
    """The arm with its fresh runs; None before its study has stored every run."""
    s = settings(arm)
    with stored_arm(db, s.name) as found:
        if found is None or not found.chosen:
            return None
        session, experiment, chosen = found.session, found.experiment, found.chosen
        setup = SteeringSetup(0, s.physics, s.duration, s.dynamics)
        runs = stored_replicates(session, [c.individual_id for c in chosen], setup)
        gains = (-s.fitness_gain, 0.0, s.fitness_gain)
        agents: list[Agent] = []
        for agent in chosen:
            ind = agent.individual
            fresh = {g: [runs.get((ind.id, g, r)) for r in range(1, FRESH + 1)] for g in gains}
            if any(run is None for group in fresh.values() for run in group):
                return None
            agents.append(
                Agent(
                    ind.id,
                    ind.repetition.index,
                    json.dumps(ind.genome, sort_keys=True),
                    {name: ind.measures[name] for name in PAPER_MEASURES},
                    ind.fitness,
                    ind.displacement,
                    {g: [trajectory(r) for r in group if r.failure is None] for g, group in fresh.items()},
                    [f"{g:+g}: {r.failure}" for g, group in fresh.items() for r in group if r.failure],
                )
            )
        seconds = session.scalar(
            select(func.sum(RunLog.seconds))
            .join(Generation)
            .join(Repetition)
            .where(Repetition.experiment_id == experiment.id)
        )
        # every batch holds one generation of every repetition, each row its batch's seconds
        return Arm(arm, s, agents, float(seconds) / s.repetitions)


def fresh_fitness(s: EvolutionSettings, agent: Agent) -> float:
    """The arm's own fitness on the agent's fresh replicates (K = FRESH, the arm's statistic); 0 when
    one of the runs it needs failed, as in the evolution (``evolve.evaluation``)."""
    fitness = dataclasses.replace(s.fitness_function(0), replicates=FRESH)
    if any(len(agent.fresh[g]) < FRESH for g in fitness.gains):
        return 0.0
    ordered = [agent.fresh[g][r] for r in range(FRESH) for g in fitness.gains]
    return fitness.score(ordered, json.loads(agent.genome))


@dataclass
class Outcome:
    """What the fresh replicates say of an arm: the verdicts of its judged agents (Holm across them) and
    ``QUANTITIES``, each as (per-agent values, their repetitions)."""

    arm: Arm
    verdicts: list[RobotSignificance]
    values: dict[str, tuple[np.ndarray, np.ndarray]]

    def count(self, name: str) -> int:
        return int(self.values[name][0].sum())


#: The compared quantities: name -> (label, a share or a median, unit, minimum effect).
QUANTITIES = {
    "as_intended": ('"as intended" (verdict, Holm within the arm)', "share", "", 0.30),
    "separation": ("separation m = min(effect +g, -effect -g)", "median", "deg/s", MIN_EFFECT),
    "effect_left": ("effect of +g (left positive)", "median", "deg/s", MIN_EFFECT),
    "effect_right": ("effect of -g", "median", "deg/s", MIN_EFFECT),
    "displacement": ("zero-gain displacement (10 s)", "median", "m", 0.10),
    "blown_up": ("CPG blew up in a fresh steered run", "share", "", 0.30),
    "fitness_kept": ("fitness kept: fresh / stored (the arm's own fitness)", "median", "", 0.10),
}


def outcome(arm: Arm) -> Outcome:
    g = arm.settings.fitness_gain
    verdicts = judge({str(a.id): a.fresh for a in arm.judged})
    effects = [{e.gain: e.effect for e in v.effects} for v in verdicts]
    right, left = np.array([e[-g] for e in effects]), np.array([e[g] for e in effects])
    intended = {v.robot_id for v in verdicts if v.verdict == SteeringVerdict.AS_INTENDED}
    every = np.array([a.repetition for a in arm.agents])
    judged = np.array([a.repetition for a in arm.judged])
    scored = [a for a in arm.agents if a.fitness > 0]  # a ratio needs a stored fitness
    kept = np.array([fresh_fitness(arm.settings, a) / a.fitness for a in scored])
    values = {
        "as_intended": (np.array([str(a.id) in intended for a in arm.agents], dtype=float), every),
        "separation": (np.minimum(left, -right), judged),  # evolve.fitness.separation of the mean rates
        "effect_left": (left, judged),
        "effect_right": (right, judged),
        "displacement": (np.array([a.fresh_displacement for a in arm.agents]), every),
        "blown_up": (np.array([not a.complete for a in arm.agents], dtype=float), every),
        "fitness_kept": (kept, np.array([a.repetition for a in scored])),
    }
    return Outcome(arm, verdicts, values)


def resampler() -> np.random.Generator:
    """A fresh bootstrap generator for every interval: each interval is the same wherever it is shown."""
    return np.random.default_rng(SEED)


def median_text(values: np.ndarray, unit: str) -> str:
    """The median with its bootstrap 95 % interval, its unit and n."""
    m, low, high = median_interval(values, resampler())
    return f"{m:.2f} [{low:.2f}, {high:.2f}]{' ' + unit if unit else ''}, n {len(values)}"


def per_repetition_values(values: np.ndarray, repetitions: np.ndarray, kind: str) -> np.ndarray:
    """The share (mean, ``kind`` "share") or median of the finite ``values`` within each repetition, in
    repetition order (an agent whose run failed has no distance)."""
    summary = np.nanmean if kind == "share" else np.nanmedian
    return np.array([summary(values[repetitions == r]) for r in sorted(set(repetitions))])


def per_repetition(o: Outcome, name: str) -> np.ndarray:
    """The quantity's share (mean) or median within each repetition, in repetition order."""
    values, repetitions = o.values[name]
    return per_repetition_values(values, repetitions, QUANTITIES[name][1])


def describe(o: Outcome) -> dict:
    """One arm's numbers (``analyse --json``)."""
    arm, s = o.arm, o.arm.settings
    individuals = s.repetitions * s.evaluations_until(s.generations)
    fresh = np.array([fresh_fitness(s, a) for a in arm.agents])
    stored = np.array([a.fitness for a in arm.agents])
    failures = Counter(reason.split(" at t = ")[0] for a in arm.agents for reason in a.failures)
    out = {
        "arm": arm.name,
        "fitness": {k: v for k, v in s.to_dict().items() if k.startswith("fitness")},
        "individuals_evaluated": individuals,
        "simulated_seconds": individuals * s.simulated_seconds_per_evaluation,
        "evaluation_wall_seconds": arm.seconds,
        "agents": len(arm.agents),
        "judged": len(arm.judged),
        "distinct_genomes": len({a.genome for a in arm.agents}),
        "verdicts": {str(v): sum(r.verdict == v for r in o.verdicts) for v in SteeringVerdict},
        "failed_fresh_runs": sum(len(a.failures) for a in arm.agents),
        "failures": dict(failures),
        "stored_fitness_mean": float(stored.mean()),
        "fresh_fitness_mean": float(fresh.mean()),
    }
    for name, (_, kind, unit, _) in QUANTITIES.items():
        values = o.values[name][0]
        if kind == "share":
            out[name] = proportion(o.count(name), len(values))
        else:
            out[name] = f"median {median_text(values, unit)}"
        out[f"{name}_per_repetition"] = [round(float(v), 3) for v in per_repetition(o, name)]
    return out


def difference(a: Outcome, b: Outcome, name: str) -> Difference:
    """B - A of one quantity over the agents: shares by Fisher's exact test, medians by Mann-Whitney."""
    (x, _), (y, _) = a.values[name], b.values[name]
    delta = QUANTITIES[name][3]
    if QUANTITIES[name][1] == "share":
        return share_difference(a.count(name), len(x), b.count(name), len(y), delta)
    return median_difference(x, y, delta, resampler())


def table(a: Outcome, b: Outcome) -> str:
    """B against A (the reference) as a Markdown table (docs/evolution.md): per quantity both arms, the
    difference B - A over the agents with its interval, test, p, minimum effect and call, then the
    repetitions' own values and the permutation test over them (3 against 3: p >= 0.1; exact up to
    ``MAX_PERMUTATION_VALUES`` repetitions, Monte Carlo beyond)."""
    lines = [
        f"| quantity | {a.arm.name} | {b.arm.name} | B - A [95 % CI] | test, p | minimum | call "
        "| per repetition A; B | permutation p |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (label, kind, unit, _) in QUANTITIES.items():
        cells = []
        for o in (a, b):
            values = o.values[name][0]
            if kind == "share":
                cells.append(proportion(o.count(name), len(values)))
            else:
                cells.append(median_text(values, unit))
        d = difference(a, b, name)
        lines.append(table_row(label, cells, d, [per_repetition(o, name) for o in (a, b)]))
    return "\n".join(lines)


def table_row(label: str, cells: Sequence[str], d: Difference, reps: Sequence[np.ndarray]) -> str:
    """One row of a comparison table: the arms' cells, the difference B - A with its interval, test,
    minimum and call, the repetitions' own values and the permutation test over them."""
    shown = "; ".join(" ".join(f"{v:.2f}" for v in r) for r in reps)
    return (
        f"| {label} | {cells[0]} | {cells[1]} | {d.estimate:+.2f} [{d.low:+.2f}, {d.high:+.2f}] | "
        f"{d.test}, {d.p:.2g} | {d.delta:g} | {d.call} | {shown} | {permutation_p(*reps, resampler()):.2g} |"
    )


def traits(arms: list[Arm]) -> list[tuple[str, float, float, float, int]]:
    """Spearman rho, p and Holm's p (across the nine) of each of the nine measures with the fresh
    separation, over the distinct genomes of the arms' judged agents: which traits go with a steerable
    body."""
    rows: dict[str, tuple[dict[str, float], float]] = {}
    for arm in arms:
        for agent, m in zip(arm.judged, outcome(arm).values["separation"][0], strict=True):
            rows.setdefault(agent.genome, (agent.measures, float(m)))
    m = np.array([value for _, value in rows.values()])
    found = []
    for name in PAPER_MEASURES:
        x = np.array([measures[name] for measures, _ in rows.values()])
        rho, p = stats.spearmanr(x, m) if len(x) > 2 and np.ptp(x) > 0 else (math.nan, math.nan)
        found.append((name, float(rho), float(p)))
    p = np.array([row[2] for row in found])
    adjusted = np.full_like(p, math.nan)
    adjusted[np.isfinite(p)] = holm(p[np.isfinite(p)])
    return [(name, rho, p_i, float(q), len(m)) for (name, rho, p_i), q in zip(found, adjusted, strict=True)]


def export(db: str, arm: str, folder: Path) -> None:
    """The arm's fresh replicates as a trajectory folder, renumbered 0..FRESH-1 (fresh replicate 1
    becomes the folder's replicate 0), its judged agents only: ``morphevo verdicts`` judges exactly the
    runs judged here and ``morphevo cascade`` runs Table I on fresh runs."""
    loaded = load_arm(db, arm)
    if loaded is None:
        raise SystemExit(f"no study of {arm} yet")
    for agent in loaded.judged:
        for gain, runs in agent.fresh.items():
            for k, run in enumerate(runs):
                write_trajectory(folder, agent.id, gain, run, agent.measures, k)
    say(f"{folder}: {len(loaded.judged)} robots x 3 gains x {FRESH} replicates")


def analyse(db: str, as_json: bool) -> None:
    """Every studied arm's numbers, then each arm against the displacement arm (the reference)."""
    arms = [a for name in ARMS if (a := load_arm(db, name)) is not None]
    missing = [name for name in ARMS if name not in {a.name for a in arms}]
    outcomes = [outcome(a) for a in arms]
    results = [describe(o) for o in outcomes]
    correlations = traits(arms)
    tables = {o.arm.name: table(outcomes[0], o) for o in outcomes[1:]}
    if as_json:
        print(json.dumps({"arms": results, "tables": tables, "traits": correlations, "not_studied": missing},
                         indent=2, default=str))  # fmt: skip
        return
    say(f"common: {COMMON}, seed {SEED}, fresh replicates 1..{FRESH}")
    for r in results:
        say(f"\n{r['arm']}: {r['individuals_evaluated']} individuals, {r['simulated_seconds']:,.0f} sim. s")
        say(f"  {r['evaluation_wall_seconds']:,.0f} s evaluating (wall, from the run log)")
        say(f"  agents {r['agents']} (judged {r['judged']}, distinct genomes {r['distinct_genomes']})")
        say(f"  verdicts {r['verdicts']}; failed fresh runs {r['failed_fresh_runs']}: {r['failures']}")
        for name, (label, *_) in QUANTITIES.items():
            say(f"  {label}: {r[name]}; per repetition {r[name + '_per_repetition']}")
        say(f"  fitness: stored {r['stored_fitness_mean']:.3f}, fresh {r['fresh_fitness_mean']:.3f} (means)")
    for name, text in tables.items():
        say(f"\n{name} against {outcomes[0].arm.name}:\n{text}")
    if missing:
        say(f"\nnot studied yet: {', '.join(missing)}")
    say("\nmeasure vs fresh separation (Spearman, distinct genomes of all arms):")
    for name, rho, p, q, n in correlations:
        say(f"  {name:24s} rho {rho:+.2f}  p {p:.3f}  Holm p {q:.3f}  n {n}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=("evolve", "study", "all", "analyse", "export"))
    parser.add_argument("arm", nargs="?", choices=tuple(ARMS), help="the arm of evolve, study, export")
    parser.add_argument("--arms", nargs="+", choices=tuple(ARMS), default=list(ARMS), help="all: these arms")
    parser.add_argument("--db", default="runs/steerable-comparison.sqlite")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out", type=Path, help="export: the trajectory folder to write")
    args = parser.parse_args(argv)
    if args.step in ("evolve", "study", "export") and args.arm is None:
        parser.error(f"{args.step} needs an arm ({', '.join(ARMS)})")
    Path(args.db).parent.mkdir(parents=True, exist_ok=True)
    if args.step == "export":
        export(args.db, args.arm, args.out)
    else:
        run_step(args, args.arms, evolve, study, analyse)
    return 0


def run_step(
    args: argparse.Namespace,
    arms: Sequence[str],
    evolve: Callable[[str, str, int], None],
    study: Callable[[str, str], None],
    analyse: Callable[[str, bool], None],
) -> None:
    """A comparison's step: ``all`` (evolve and study every arm, then analyse), ``analyse``, or
    ``evolve`` / ``study`` of ``args.arm``."""
    if args.step == "all":
        for arm in arms:
            evolve(args.db, arm, args.workers)
            study(args.db, arm)
        analyse(args.db, args.json)
    elif args.step == "analyse":
        analyse(args.db, args.json)
    elif args.step == "evolve":
        evolve(args.db, args.arm, args.workers)
    else:
        study(args.db, args.arm)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
