"""The calibration sized by power: the null scatter of the course turning rate of evolved agents, measured,
and per body size the design with the fewest runs that finds a steering hinge with 80 % power.

1. Scatter. Each of the evolved-like genomes shipped with morphevo (``morphevo.job.estimate.
   evolved_sample``; or ``--db``: distinct phenotypes of those stores' final populations) is run in the
   paper job's setting (``paper-code`` dynamics, ``--physics``, ``--duration`` s) in ``--replicates``
   replicates of the steering noise model (``brain.perturb.replicate_brain``, seed ``--seed``, key the
   genome's index; replicate 0 unperturbed) at gain 0 and at -0.05 and +0.05 into hinge 0. Per agent
   and gain: the standard deviation of the course turning rate (``sim.course``, deg/s) over the
   replicates; the agents that barely move (zero-gain rate spread 0: every chord under 1 cm) are shown
   and left out of the summary.
2. Scatter summary: the root mean square of the moving agents' spreads at gain 0 and at +-0.05 (the
   equal-variance pooled spread of each), and that of one zero-against-steered comparison,
   sqrt((zero^2 + steered^2) / 2): what ``steering.power.SIZED_SD`` records.
3. Design. ``steering.power.sized_design`` per body size, at the effect ``--effect`` deg/s and the
   scatter ``--sd`` (defaults ``SIZED_EFFECT``, ``SIZED_SD``), magnitudes ``--magnitudes``, among the
   screens of ``steering.power.SCREENS`` (none, or S = 2..5 screen replicates keeping T = 1..4), each
   design's cost the runs per agent of the paper job's steering and calibration with it
   (``job.estimate.sized_study``: as many steering replicates as the design has); and the power of the
   paper preset's design per body size and effect, at that scatter and at the largest spread measured.

Run: ``nice -n 15 python benchmarks/calibration_power.py [--replicates 8] [--physics default]
[--effect 6] [--sd 3.8]``; ``--design-only`` skips step 1 (no simulation: steps 3 and 4 at ``--sd``,
the largest spread taken as ``SIZED_SD`` x 1.4, the noisiest agent's of step 1).
"""

from __future__ import annotations

import argparse
import dataclasses
import os

import numpy as np

from morphevo.brain.perturb import replicate_brain
from morphevo.errors import EvaluationError
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.job.estimate import agent_runs, evolved_sample, sized_study
from morphevo.job.settings import job_preset
from morphevo.sim.batch import run_batch
from morphevo.sim.course import course_turning_rate
from morphevo.sim.simulate import Simulator
from morphevo.steering.calibrate import Design
from morphevo.steering.power import SCREENS, SIZED_EFFECT, SIZED_SD, calibration_power, sized_design

GAINS = (-0.05, 0.0, 0.05)
BODY_SIZES = (1, 2, 4, 8, 12, 16, 20, 24, 28, 29)
EFFECTS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
#: The noisiest agent's spread over the pooled one, as step 1 measured it (5.3 against 3.8 deg/s).
NOISIEST = 1.4


def rates(genome: dict, key: int, args: argparse.Namespace) -> tuple[int, dict[float, list[float]], int]:
    """(hinges, per gain the course turning rates of the replicates, failed steered runs)."""
    body, brain = develop(genome_from_dict(genome), "paper-code")
    simulator = Simulator(body, args.physics)
    brains, labels = [], []
    for gain in GAINS:
        for r in range(args.replicates):
            steered = dataclasses.replace(brain, sensory_gain=gain, input_hinge=0)
            brains.append(replicate_brain(steered, args.seed, key, r))
            labels.append(gain)
    found: dict[float, list[float]] = {g: [] for g in GAINS}
    failed = 0
    for gain, outcome in zip(labels, run_batch(simulator, brains, args.duration), strict=True):
        if isinstance(outcome, EvaluationError):
            failed += gain != 0
        else:
            found[gain].append(course_turning_rate(outcome))
    return len(body.hinges), found, failed


def scatter(args: argparse.Namespace) -> float:
    """Step 1 and 2: the course turning rate's spread per agent and gain, printed with its summary;
    returns the largest spread at gain 0 of a moving agent."""
    print(f"load average before: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(
        f"course turning rate (deg/s) over {args.replicates} replicates, {args.duration:g} s, "
        f"{args.physics} physics, paper-code dynamics; gains {GAINS} into hinge 0"
    )
    print(
        "| agent | hinges | mean at 0 | sd at 0 | sd at -0.05 | sd at +0.05 | effect -0.05 | effect +0.05 |",
        end="",
    )
    print(" failed |")
    print("|---|---|---|---|---|---|---|---|---|")
    spreads: dict[float, list[float]] = {g: [] for g in GAINS}
    failures = runs = 0
    for key, entry in enumerate(evolved_sample()):
        hinges, found, failed = rates(entry["genome"], key, args)
        sd = {g: float(np.std(v, ddof=1)) if len(v) > 1 else float("nan") for g, v in found.items()}
        mean = {g: float(np.mean(v)) if v else float("nan") for g, v in found.items()}
        label = f"{entry['experiment']}:{entry['individual']}"
        print(
            f"| {label} | {hinges} | {mean[0.0]:+.2f} | {sd[0.0]:.2f} | {sd[-0.05]:.2f} | {sd[0.05]:.2f} "
            f"| {mean[-0.05] - mean[0.0]:+.2f} | {mean[0.05] - mean[0.0]:+.2f} | {failed} |"
        )
        failures, runs = failures + failed, runs + 2 * args.replicates
        if sd[0.0] > 0:  # a body that moves
            for gain, value in sd.items():
                if np.isfinite(value):
                    spreads[gain].append(value)
    print(f"load average after: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    zero = float(np.sqrt(np.mean(np.square(spreads[0.0]))))
    steered = float(np.sqrt(np.mean(np.square(spreads[-0.05] + spreads[0.05]))))
    print(
        f"pooled spread of the moving agents: {zero:.2f} deg/s at gain 0 ({len(spreads[0.0])} agents; "
        f"range {min(spreads[0.0]):.2f}-{max(spreads[0.0]):.2f}), {steered:.2f} at +-0.05 "
        f"({len(spreads[-0.05]) + len(spreads[0.05])} groups); one comparison: "
        f"{np.sqrt((zero**2 + steered**2) / 2):.2f}; steered runs failed: {failures} of {runs}"
    )
    return max(spreads[0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replicates", type=int, default=8)
    parser.add_argument("--physics", default="default")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--effect", type=float, default=SIZED_EFFECT, help="the effect to detect, deg/s")
    parser.add_argument("--sd", type=float, default=SIZED_SD, help="the scatter to size at, deg/s")
    parser.add_argument("--magnitudes", type=float, nargs="+", default=[0.05])
    parser.add_argument("--design-only", action="store_true", help="size at --sd, simulating nothing")
    args = parser.parse_args()

    widest = NOISIEST * args.sd if args.design_only else scatter(args)
    spread = args.sd

    job = job_preset("paper")
    magnitudes = tuple(args.magnitudes)
    print(
        f"fewest runs per agent with 80 % power for +-{args.effect:g} deg/s at sd {spread:.2f} deg/s, "
        f"alpha 0.05, magnitudes {magnitudes} (runs: per agent, the paper job's steering and calibration "
        "with the design)"
    )
    print(
        "| hinges | screen replicates | kept | calibration replicates | held-out replicates | runs | power |"
    )
    print("|---|---|---|---|---|---|---|")
    for hinges in BODY_SIZES:

        def cost(design: Design, hinges: int = hinges) -> int:
            return agent_runs(sized_study(job, design), hinges)

        design = sized_design(hinges, args.effect, spread, cost, magnitudes, screens=SCREENS)
        if design is None:
            print(f"| {hinges} | - | - | - | - | - | below 0.8 with up to 24 replicates per phase |")
            continue
        power = calibration_power(design, hinges, args.effect, spread)
        print(
            f"| {hinges} | {design.screen or '-'} | {design.keep or '-'} | {design.calibration} | "
            f"{design.held_out} | {cost(design)} | {power:.2f} |"
        )

    preset = job.calibration.design
    print(
        f"power of the paper preset's design (magnitudes {preset.magnitudes}, {preset.calibration} + "
        f"{preset.held_out} replicates, screen {preset.screen} keeping {preset.keep}), by effect (deg/s):"
    )
    print("| body, scatter | " + " | ".join(f"{e:g}" for e in EFFECTS) + " |")
    print("|---|" + "---|" * len(EFFECTS))
    for sd in (spread, widest):
        for hinges in (8, 28):
            cells = [f"{calibration_power(preset, hinges, e, sd):.2f}" for e in EFFECTS]
            print(f"| {hinges} hinges, sd {sd:.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
