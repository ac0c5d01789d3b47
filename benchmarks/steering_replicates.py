"""Real steering replicates for docs/steering-analysis.md: the null spread of the steering measures and
the effect of the gain, on the standard bodies and a few random genomes.

``run`` writes a trajectory folder with replicates (``morphevo.analysis.trajectories``): per agent, gain
and replicate r one 30-s run under the noise model of the steering runs (``brain.perturb``): replicate
0 starts the CPG in its usual start state, r >= 1 adds N(0, (1e-3 A)^2) to every component, drawn for
(seed, agent index, r), the same perturbation at every gain (a paired design). Files already written
are skipped, so an interrupted run resumes. ``analyse`` prints, per agent, the spread of each measure
over the zero-gain replicates, the effect of every gain (mean difference from gain 0, in units of that
spread), the significance verdicts and the dose-response.

Run (2-5 s per run on a busy 2-core laptop; 6 agents x 7 gains x 8 replicates, 20-40 min)::

    nice -n 15 python benchmarks/steering_replicates.py run --out /tmp/steer-K8 --strength 0.4
    python benchmarks/steering_replicates.py analyse /tmp/steer-K8

``--strength`` is the steering strength kappa, the constant-input shift s*lambda/(omega*A) per unit s
(docs/cpg.md): 0.4 is the authors' (the default), 0.016 the continuous Eq. 2 with lambda = 0.1 in
seconds (the older stores). ``--dynamics paper-code`` runs the authors' per-tick map.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np

from morphevo.analysis.dose import dose_response, fitness
from morphevo.analysis.significance import (
    ALPHA,
    MIN_EFFECT,
    SteeringVerdict,
    course_turning_rate,
    steering_significance,
)
from morphevo.analysis.trajectories import (
    FILE_SUFFIX,
    SteeringData,
    read_steering_folder,
    run_file_name,
    write_trajectory,
)
from morphevo.analysis.verdicts import lateral_deviation
from morphevo.body.io import standard_body
from morphevo.body.measures import PAPER_MEASURES, compute_measures
from morphevo.brain.cpg import DYNAMICS, random_cpg_brain
from morphevo.brain.perturb import replicate_brain
from morphevo.errors import EvaluationError
from morphevo.genome.genome import develop, random_genome
from morphevo.sim.simulate import Simulator

STANDARD = ("spider", "snake", "gecko")
GAINS = (-0.5, -0.2, -0.05, 0.0, 0.05, 0.2, 0.5)


def agents(n_random: int, hinges: tuple[int, int] = (4, 12)) -> dict[str, tuple]:
    """Robot id -> (body, brain): the standard bodies with random CPG brains (seed 3),
    then the first ``n_random`` random genomes (seeds 0, 1, ...) whose body has 4 to 12 hinges (a
    larger body costs minutes per run on a shared laptop)."""
    found = {name: standard_body(name) for name in STANDARD}
    out = {name: (body, random_cpg_brain(body, np.random.default_rng(3))) for name, body in found.items()}
    seed = 0
    while len(out) < len(STANDARD) + n_random:
        body, brain = develop(random_genome(np.random.default_rng(seed)))
        if hinges[0] <= len(body.hinges) <= hinges[1]:
            out[f"random-{seed}"] = (body, brain)
        seed += 1
    return out


def run(args: argparse.Namespace) -> None:
    out = Path(args.out)
    for index, (robot, (body, brain)) in enumerate(agents(args.random).items()):
        brain = dataclasses.replace(brain, steering_strength=args.strength, dynamics=args.dynamics)
        simulator = Simulator(body, "paper")
        measures = {name: compute_measures(body)[name] for name in PAPER_MEASURES}
        for replicate in range(args.replicates):
            start = replicate_brain(brain, args.seed, index, replicate)
            for gain in args.gains:
                if (out / run_file_name(robot, gain, replicate)).exists():
                    continue
                try:
                    trajectory = simulator.run(dataclasses.replace(start, sensory_gain=gain), args.duration)
                except EvaluationError as exc:
                    print(f"{robot} gain {gain:g} replicate {replicate}: failed ({exc})", flush=True)
                    continue
                write_trajectory(out, robot, gain, trajectory, measures, replicate)
                print(f"{robot} gain {gain:g} replicate {replicate}: {trajectory.fitness:.2f} m", flush=True)


def _spread_and_effects(
    values: dict[float, np.ndarray], null: np.ndarray
) -> tuple[float, float, dict[float, float]]:
    """The null mean and SD and every steered gain's mean difference from the null in units of the SD."""
    spread = float(np.std(null, ddof=1))
    mean = float(np.mean(null))
    d = {g: (float(np.mean(v)) - mean) / spread if spread else math.nan for g, v in values.items() if g}
    return mean, spread, d


def _subset(folder: Path, gains: list[float], into: Path) -> Path:
    """Links to the files of ``gains`` only (a gain whose runs blew up leaves the folder incomplete)."""
    wanted = {run_file_name("x", g).split("_")[1] for g in gains}
    for path in folder.glob(f"*{FILE_SUFFIX}"):
        if path.name.split("_")[1] in wanted:
            (into / path.name).symlink_to(path.resolve())
    return into


def analyse(args: argparse.Namespace) -> None:
    folder = Path(args.folder)
    files = Counter(float(path.name.split("_")[1]) for path in folder.glob(f"*{FILE_SUFFIX}"))
    written = ", ".join(f"{g:g}: {files[g]}" for g in sorted(files))
    print(f"runs written per gain (the others failed): {written}")
    with tempfile.TemporaryDirectory() as subset:
        data = read_steering_folder(_subset(folder, args.gains, Path(subset)) if args.gains else folder)
        report(args.folder, data)


def report(name: str, data: SteeringData) -> None:
    """Null spreads and effects of each measure, the verdicts, the dose-response (markdown)."""
    gains = [f"{g:g}" for g in data.gains]
    print(f"{name}: {len(data.robots)} agents, gains {gains}, K = {data.replicates}\n")
    measures = {
        "course rate (deg/s)": course_turning_rate,
        "1-s course rate (deg/s)": lambda run: course_turning_rate(run, window_s=1.0),
        "heading rate (deg/s)": lambda run: (
            math.degrees(np.unwrap(run.heading)[-1] - run.heading[0]) / run.t[-1]
        ),
    }
    steered = [g for g in data.gains if g]
    print(
        "| agent | fitness at 0 (m) | measure | null mean | null SD | "
        + " | ".join(f"d at {g:g}" for g in steered)
        + " |"
    )
    print("|---|---:|---|---:|---:|" + "---:|" * len(steered))
    for robot_id, robot in data.robots.items():
        zero = robot.replicates[0.0]
        moved = np.mean([fitness(run) for run in zero])
        # the final lateral offset from the unperturbed zero-gain run's line; its null: replicates 1..K-1
        lateral = {
            g: np.array([lateral_deviation(zero[0], r) for r in runs]) for g, runs in robot.replicates.items()
        }
        rows = {"final lateral offset (m)": _spread_and_effects(lateral, lateral[0.0][1:])}
        for name, measure in measures.items():
            values = {g: np.array([measure(r) for r in runs]) for g, runs in robot.replicates.items()}
            rows[name] = _spread_and_effects(values, values[0.0])
        for name, (mean, spread, effects) in rows.items():
            cells = " | ".join(f"{effects[g]:+.1f}" for g in steered)
            print(f"| {robot_id} | {moved:.2f} | {name} | {mean:+.3g} | {spread:.3g} | {cells} |")
    print(f"\nverdicts (Welch, Holm over agents, alpha {ALPHA}, minimum effect {MIN_EFFECT} deg/s):")
    for gains in [None, *([(-g, g)] for g in steered if g > 0 and -g in steered)]:
        chosen = None if gains is None else gains[0]
        label = "every steered gain" if chosen is None else f"gains {chosen[0]:g}, {chosen[1]:g}"
        results = steering_significance(data, chosen)
        counts = {str(v): sum(r.verdict is v for r in results) for v in SteeringVerdict}
        print(f"- {label}: {counts}")
    print("\neffects (deg/s) [95% CI], Welch p, displacement kept [95% CI]:")
    for response in dose_response(data):
        cells = [
            f"{p.gain:+g}: {p.effect:+.1f} [{p.effect_low:+.1f}, {p.effect_high:+.1f}] p {p.p:.2g}, "
            f"kept {p.kept:.2f}"
            for p in response.points
            if p.gain
        ]
        print(f"- {response.robot_id}: " + "; ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    commands = parser.add_subparsers(required=True)
    runner = commands.add_parser("run")
    runner.add_argument("--out", required=True)
    runner.add_argument("--replicates", type=int, default=8)
    runner.add_argument("--gains", type=float, nargs="+", default=GAINS)
    runner.add_argument("--strength", type=float, default=0.4, help="steering strength kappa (docs/cpg.md)")
    runner.add_argument("--dynamics", choices=DYNAMICS, default="continuous")
    runner.add_argument("--duration", type=float, default=30.0)
    runner.add_argument("--random", type=int, default=3, help="how many random genomes")
    runner.add_argument("--seed", type=int, default=0)
    runner.set_defaults(func=run)
    analyser = commands.add_parser("analyse")
    analyser.add_argument("folder")
    analyser.add_argument("--gains", type=float, nargs="+", help="analyse these gains only")
    analyser.set_defaults(func=analyse)
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
