"""Rung (a) of targeted locomotion on any fixed bodies (docs/evolution.md, "Targeted locomotion"): brains
and sensory channels evolved on each body, each repetition's best sent to targets in 8 directions.

For every body (a standard body's name, or a body, genome or phenotype file: ``morphevo develop --db DB
--experiment NAME --robot ID --out-body b.json`` writes an evolved agent's) and seed: ``morphevo evolve
--preset PRESET --body BODY --seed S --repetitions R`` into ``DIR/<body>-s<S>.sqlite`` (the experiment
named after the preset; ``--config FILE`` a settings file's instead; a seed gives every body the same
initial genomes), then ``goto-eval --best``
(the best member of each repetition's final population by the fitness selection used; its stored F) with K
replicates (docs/goto.md: targets at the agent's own 30-s zero-gain distance D, bearings no evolution
used), and both steering verdicts on fresh replicates (simulated, not stored: the evolved channel at -g, 0,
+g, replicates 1..6 of 20 s, as the targeted comparison's study; the statistical verdict and the command
verdict, docs/steering-analysis.md, each Holm-corrected across a body's bests). Printed: per repetition F,
directions reached by feedback and by the open loop, D, the two verdicts; then the share of bests reaching
>= 7 and >= 6 of 8 and of those steerable and turning both ways (Clopper-Pearson), Spearman's rho of F
against the directions, and the shares when each body and seed keeps only its repetition of highest F.

Resumable (the same command continues; goto-eval skips stored runs)::

    nice -n 5 python benchmarks/fixed_body_ladder.py --bodies gecko spider runs/b5820.json --seeds 1 2 \\
        --dir runs/ladder
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from scipy.stats import spearmanr

from morphevo.analysis.commands import CommandVerdict, judge_commands
from morphevo.analysis.groups import clopper_pearson
from morphevo.analysis.significance import STEERED, judge
from morphevo.errors import MorphevoError
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import PRESET_NAMES, EvolutionSettings, load_settings, preset, read_body
from morphevo.goto.evaluate import run_goto_eval
from morphevo.sim.batch import iter_batch
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.steering.steer import EVOLVED_CHANNEL, run_brain
from morphevo.store.db import find_experiment, open_store, repetition_bests
from morphevo.store.schema import Individual

#: Directions of 8 that rung (a) asks for.
GOAL = 7
#: The steering verdicts' fresh replicates and seconds (the targeted comparison's study).
FRESH = range(1, 7)
STEERING_DURATION = 20.0


@dataclass(frozen=True)
class Best:
    """One repetition's best and what goto-eval found for it."""

    body: str
    seed: int
    repetition: int
    robot: int
    fitness: float
    successes: int
    open_loop: int
    distance: float | None
    verdict: str = ""
    commands: str = ""

    @property
    def steerable(self) -> bool:
        return self.verdict in STEERED

    @property
    def both_ways(self) -> bool:
        return self.commands == CommandVerdict.BOTH_WAYS


def bests(url: str, experiment: str) -> list[tuple[int, int, float]]:
    """(repetition, robot, F) of the best final member of each repetition."""
    store = open_store(url, create=False)
    try:
        with store.session() as session:
            members = repetition_bests(session, find_experiment(session, experiment).id)
            return [(m.individual.repetition.index, m.individual.id, m.fitness) for m in members]
    finally:
        store.close()


def steering_runs(
    url: str, settings: EvolutionSettings, robot: int, replicates: range = FRESH
) -> dict[float, list[Trajectory]]:
    """The stored individual ``robot`` steered through its evolved channel at -g, 0, +g (g the fitness's
    gain) in ``replicates`` (seeded as ``morphevo steer`` seeds them), simulated, not stored."""
    store = open_store(url, create=False)
    try:
        with store.session() as session:
            individual = session.get_one(Individual, robot)
            seed = individual.repetition.experiment.seed
            body, brain = settings.develop(individual.genome, settings.dynamics)
    finally:
        store.close()
    gains = (-settings.fitness_gain, 0.0, settings.fitness_gain)
    plans = [(g, r) for g in gains for r in replicates]
    brains = [run_brain(brain, seed, robot, g, r, EVOLVED_CHANNEL) for g, r in plans]
    runs: dict[float, list[Trajectory]] = {g: [] for g in gains}
    outcomes = iter_batch(Simulator(body, settings.physics), brains, STEERING_DURATION)
    for (gain, _), outcome in zip(plans, outcomes, strict=True):
        if not isinstance(outcome, Trajectory):
            raise MorphevoError(f"robot {robot}: a steering run failed: {outcome}")
        runs[gain].append(outcome)
    return runs


def with_verdicts(found: list[Best], runs: dict[int, dict[float, list[Trajectory]]]) -> list[Best]:
    """``found`` with both verdicts of each best, Holm-corrected across the bests of one body."""
    out = []
    for body in dict.fromkeys(b.body for b in found):
        own = [b for b in found if b.body == body]
        groups = {str(b.robot): runs[b.robot] for b in own}
        verdicts = {v.robot_id: str(v.verdict) for v in judge(groups)}
        commands = {v.robot_id: str(v.verdict) for v in judge_commands(groups)}
        out += [replace(b, verdict=verdicts[str(b.robot)], commands=commands[str(b.robot)]) for b in own]
    return out


def ladder(args: argparse.Namespace) -> list[Best]:
    """Evolve and evaluate every body and seed (what is stored is continued, not redone)."""
    out: list[Best] = []
    runs: dict[int, dict[float, list[Trajectory]]] = {}
    args.dir.mkdir(parents=True, exist_ok=True)
    base = load_settings(args.config) if args.config else preset(args.preset)
    for spec in args.bodies:
        label = Path(spec).stem
        settings = base.replace(body=read_body(spec), repetitions=args.repetitions)
        for seed in args.seeds:
            url = str(args.dir / f"{label}-s{seed}.sqlite")
            run_experiment(settings, url, seed=seed, workers=args.workers, resume=True, progress=False)
            found = bests(url, settings.name)
            store = open_store(url, create=False)
            try:
                summary = run_goto_eval(
                    store, settings.name, replicates=args.replicates, robots=[robot for _, robot, _ in found]
                )
            finally:
                store.close()
            results = {result.robot: result for result in summary.results}
            for r, robot, fitness in found:
                result = results[robot]
                runs[robot] = steering_runs(url, settings, robot)
                out.append(
                    Best(
                        label,
                        seed,
                        r,
                        robot,
                        fitness,
                        result.successes(result.feedback),
                        result.successes(result.open_loop),
                        result.distance,
                    )
                )
    out = with_verdicts(out, runs)
    for best in out:
        print(
            f"{best.body} seed {best.seed} repetition {best.repetition}: robot {best.robot}, F "
            f"{best.fitness:.2f}, {best.successes} of 8 (open loop {best.open_loop}), D "
            + ("-" if best.distance is None else f"{best.distance:.2f} m")
            + f", {best.verdict}, {best.commands}",
            flush=True,
        )
    return out


def share(count: int, n: int) -> str:
    low, high = clopper_pearson(count, n)
    return f"{count} of {n} ({100 * count / n:.0f} % [{100 * low:.0f}, {100 * high:.0f}])"


def summarise(found: list[Best]) -> None:
    """The shares at 7 and 6 of 8 and by either verdict, F against the directions, the best-F repetition
    of each body and seed."""
    n = len(found)
    print(f"bests at >= {GOAL} of 8: {share(sum(b.successes >= GOAL for b in found), n)}")
    print(f"bests at >= 6 of 8: {share(sum(b.successes >= 6 for b in found), n)}")
    print(f'bests steerable ("as intended" or "swapped"): {share(sum(b.steerable for b in found), n)}')
    print(f"bests turning both ways (command verdict): {share(sum(b.both_ways for b in found), n)}")
    print(
        f"mean directions: feedback {sum(b.successes for b in found) / n:.2f}, open loop "
        f"{sum(b.open_loop for b in found) / n:.2f}"
    )
    if n >= 3 and len({b.fitness for b in found}) > 1:
        rho, p = spearmanr([b.fitness for b in found], [b.successes for b in found])
        print(f"F against directions: Spearman rho {rho:.2f} (p = {p:.2g})")
    kept: dict[tuple[str, int], Best] = {}
    for b in found:
        key = (b.body, b.seed)
        if key not in kept or b.fitness > kept[key].fitness:
            kept[key] = b
    best = list(kept.values())
    print(
        f"best-F repetition of each body and seed: at >= {GOAL} "
        f"{share(sum(b.successes >= GOAL for b in best), len(best))}, steerable "
        f"{share(sum(b.steerable for b in best), len(best))}, both ways "
        f"{share(sum(b.both_ways for b in best), len(best))}"
    )


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bodies", nargs="+", required=True, metavar="NAME|FILE")
    parser.add_argument("--seeds", nargs="+", type=int, default=[1], metavar="S")
    parser.add_argument("--repetitions", type=int, default=3)
    settings = parser.add_mutually_exclusive_group()
    settings.add_argument("--preset", default="arrival-amplitude-quick", choices=PRESET_NAMES)
    settings.add_argument("--config", type=Path, help="a settings file instead of --preset")
    parser.add_argument("--replicates", type=int, default=3, help="goto-eval's K")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--dir", type=Path, required=True, help="where the stores go")
    try:
        summarise(ladder(parser.parse_args(argv)))
    except MorphevoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
