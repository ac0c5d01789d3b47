"""Which fitness predicts the goto evaluation? (docs/evolution.md, "The arrival fitness").

Every agent of the named experiments (``STORE:EXPERIMENT``) with a stored ``goto-eval`` (the default
design, K replicates) is scored under the fitness seeds ``WINNER_SEEDS`` of ``targeted_comparison``
(other bearings and replicates than its evolution's) by the ``targeted`` fitness of its experiment and
by the ``arrival`` fitness (the ``arrival-quick`` preset's duration, the experiment's other settings);
the mean of each against the directions it reached, by Spearman's rank correlation::

    python benchmarks/fitness_prediction.py runs/g.sqlite:tq-gecko runs/s.sqlite:tq-spider --replicates 3
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from functools import partial

import numpy as np
from scipy import stats
from sqlalchemy import select

from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import default_workers
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.goto.evaluate import GotoDesign, goto_results
from morphevo.store.db import find_experiment, individual_genome, open_store
from morphevo.store.schema import GotoEvaluation
from targeted_comparison import WINNER_SEEDS, fresh_score


def agents(db: str, name: str, replicates: int) -> list[tuple[str, int, int, dict, EvolutionSettings]]:
    """(experiment, robot, directions reached, genome, settings) of every agent of experiment ``name``
    in store ``db`` with a stored goto-eval."""
    design = GotoDesign()
    store = open_store(db, create=False)
    found = []
    try:
        with store.session() as session:
            experiment = find_experiment(session, name)
            settings = EvolutionSettings.from_dict(experiment.settings).replace(fitness_evaluations=1)
            key = design.key(settings.dynamics, settings.physics)
            evaluation = session.scalar(
                select(GotoEvaluation).where(
                    GotoEvaluation.experiment_id == experiment.id, GotoEvaluation.design == key
                )
            )
            for result in (
                [] if evaluation is None else goto_results(session, evaluation.id, design, replicates)
            ):
                genome = individual_genome(session, result.robot)
                found.append((name, result.robot, result.successes(result.feedback), genome, settings))
    finally:
        store.close()
    return found


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="+", metavar="STORE:EXPERIMENT")
    parser.add_argument("--replicates", type=int, default=3, help="the goto-eval's replicates per target")
    parser.add_argument("--workers", type=int, default=default_workers())
    args = parser.parse_args(argv)
    arrival_duration = preset("arrival-quick").duration
    bad = [source for source in args.sources if ":" not in source]
    if bad:
        print(f"error: STORE:EXPERIMENT expected, not {bad[0]!r}", file=sys.stderr)
        return 2
    try:
        found = [a for source in args.sources for a in agents(*source.rsplit(":", 1), args.replicates)]
    except MorphevoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for name, robot, reached, genome, targeted in found:
            arrival = targeted.replace(fitness="arrival", duration=arrival_duration, fitness_distance=1.0)
            means = [
                float(np.mean(list(pool.map(partial(fresh_score, s, genome), WINNER_SEEDS))))
                for s in (arrival, targeted)
            ]
            rows.append((reached, *means))
            print(f"{name} {robot}: goto {reached} of 8, arrival F {means[0]:.3f}, targeted F {means[1]:.3f}")
    if len(rows) < 3:
        print(f"error: {len(rows)} agents with a stored goto-eval; at least 3 are needed", file=sys.stderr)
        return 2
    reached, arrival_f, targeted_f = map(np.array, zip(*rows, strict=True))
    for label, values in (("arrival", arrival_f), ("targeted", targeted_f)):
        rho, p = stats.spearmanr(reached, values)
        print(
            f"Spearman, directions reached against the mean {label} F: {rho:.2f} "
            f"(p = {p:.2g}, {len(rows)} agents)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
