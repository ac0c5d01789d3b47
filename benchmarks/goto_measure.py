"""The numbers of docs/goto.md: the goto evaluation of a job's calibrated agents under several feedback
laws, with the open-loop and fixed-gain baselines, and the figure of the paths.

Run (after ``morphevo calibrate`` on the store's experiments):
``python benchmarks/goto_measure.py --db runs/quick/morphevo.sqlite --experiment quick-pop10
--experiment quick-pop50 --replicates 2 --magnitude 1 2 --out goto-figures/``

Each law is an evaluation of its own in the store (resumable: run it again to finish an interrupted
measurement; stored runs are never simulated again). Prints per agent and law the directions reached
(of 8) by feedback, by the open loop and by the best fixed gain, and the shares of agents reaching
>= 6 of 8; writes one figure per experiment and law.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from morphevo.goto.control import DEFAULT_LAW
from morphevo.goto.evaluate import GotoDesign, run_goto_eval
from morphevo.report.goto import plot_goto_paths
from morphevo.store.db import find_experiment, open_store
from morphevo.store.schema import GotoEvaluation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", required=True)
    parser.add_argument("--experiment", action="append", required=True)
    parser.add_argument("--replicates", type=int, default=2)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--magnitude", type=float, nargs="+", default=[DEFAULT_LAW.magnitude])
    parser.add_argument("--threads", type=int)
    parser.add_argument("--out", default="goto-figures")
    args = parser.parse_args()
    store = open_store(args.db, create=False)
    try:
        for experiment in args.experiment:
            for magnitude in args.magnitude:
                law = dataclasses.replace(DEFAULT_LAW, magnitude=magnitude)
                design = GotoDesign(args.duration, law=law)
                summary = run_goto_eval(
                    store, experiment, design=design, replicates=args.replicates, threads=args.threads
                )
                data = summary.as_dict()
                print(f"{experiment}, magnitude {magnitude:g}, K = {args.replicates}: cost {data['cost']}")
                for agent in data["agents"]:
                    print(
                        f"  robot {agent['robot']:>4} hinge {agent['input_hinge']:>2} left gain "
                        f"{agent['left_gain']:+g} D {agent['distance']:.2f} m: "
                        f"feedback {agent['successes']}/8 "
                        f"(rate {agent['success_rate']:.2f}), open loop {agent['baseline_successes']}/8, "
                        f"best fixed {agent['best_fixed_successes']}/8"
                    )
                print(
                    f"  share >= 6 of 8: feedback {data['share_6_of_8']}, open loop "
                    f"{data['baseline_share_6_of_8']}, best fixed {data['best_fixed_share_6_of_8']}; "
                    f"uncalibrated {data['uncalibrated']}"
                )
                with store.session() as session:
                    found = find_experiment(session, experiment)
                    evaluation = session.get(GotoEvaluation, summary.evaluation_id)
                    figure = Path(args.out) / f"goto-{found.name}-m{magnitude:g}.png"
                    print(f"  figure {plot_goto_paths(session, evaluation, figure)}")
    finally:
        store.close()


if __name__ == "__main__":
    main()
