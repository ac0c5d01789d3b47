"""Can one run per command predict the statistical verdict (docs/evolution.md, "Targeted locomotion")?

For stored agents with an evolved channel (``DB:ROBOT``, each experiment's own settings): the agent
steered at -g, 0, +g in replicates 1..12 (20 s, simulated, not stored, as ``fixed_body_ladder.py``
steers); the statistical verdict on the held-out replicates 7-12 (Holm across the agents), and from
replicate 1 alone (then the means of 1-2 and 1-3) the ordering score

    O = max(min(r(+g) - r(0), r(0) - r(-g)), min(r(0) - r(+g), r(-g) - r(0)))

of the course turning rates r (deg/s; ``morphevo.evolve.fitness.ordering``, what the arrival fitness's
ordering term scores): > 0 when the two commands turn the course to opposite sides of
gain 0's, as the verdict asks. Printed: the agents steerable on 7-12, the AUC of O for them against the
others (Mann-Whitney, one-sided), and how many of each have O > 0. What a fitness term measured in
the evaluation from one run per command would see::

    python benchmarks/verdict_signal.py runs/gecko-s1.sqlite:571 runs/gecko-s1.sqlite:909 ...
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.stats import mannwhitneyu

from fixed_body_ladder import steering_runs
from morphevo.analysis.significance import STEERED, judge_values
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness import ordering
from morphevo.sim.course import course_turning_rate
from morphevo.steering.steer import experiment_settings
from morphevo.store.db import open_store
from morphevo.store.schema import Individual

REPLICATES = range(1, 13)
#: The replicates the verdict is judged on (the score never sees them).
HELD_OUT = slice(6, 12)


def rates(spec: str) -> dict[float, list[float]]:
    """The course turning rate of each replicate at each command of the agent ``DB:ROBOT``."""
    url, _, robot = spec.rpartition(":")
    if not url or not robot.isdigit():
        raise MorphevoError(f"{spec!r}: give an agent as DB:ROBOT")
    store = open_store(url, create=False)
    try:
        with store.session() as session:
            settings = experiment_settings(session.get_one(Individual, int(robot)).repetition.experiment)
    finally:
        store.close()
    runs = steering_runs(url, settings, int(robot), REPLICATES)
    return {gain: [course_turning_rate(run) for run in group] for gain, group in runs.items()}


def command_ordering(mean: dict[float, float]) -> float:
    """The ordering score O of the commands' mean rates (``morphevo.evolve.fitness.ordering``)."""
    left, zero, right = (mean[g] for g in sorted(mean, reverse=True))
    return ordering(left, zero, right)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("error: give two agents or more as DB:ROBOT", file=sys.stderr)
        return 2
    try:
        found = {spec: rates(spec) for spec in argv}
    except MorphevoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    held = {spec: {g: values[HELD_OUT] for g, values in r.items()} for spec, r in found.items()}
    verdicts = {v.robot_id: v.verdict in STEERED for v in judge_values(held)}
    print(f"steerable on replicates 7-12: {sum(verdicts.values())} of {len(verdicts)}")
    for n in (1, 2, 3):
        score = {
            spec: command_ordering({g: float(np.mean(v[:n])) for g, v in r.items()})
            for spec, r in found.items()
        }
        yes = [score[s] for s in found if verdicts[s]]
        no = [score[s] for s in found if not verdicts[s]]
        if not yes or not no:
            print(f"replicates 1-{n}: one group is empty, no AUC")
            continue
        test = mannwhitneyu(yes, no, alternative="greater")
        print(
            f"replicates 1-{n}: AUC {test.statistic / (len(yes) * len(no)):.2f} (p = {test.pvalue:.2g}); "
            f"O > 0 for {sum(v > 0 for v in yes)} of {len(yes)} steerable, {sum(v > 0 for v in no)} of "
            f"{len(no)} others"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
