"""``morphevo plot KIND``: figures from a store. Kinds: ``fitness`` (the paper's Fig. 5)."""

from __future__ import annotations

import argparse

from morphevo.cli._common import PICTURES, add_db_argument, add_experiment_argument, output_file
from morphevo.errors import MorphevoError
from morphevo.evolve.fitness_plot import fitness_curves, plot_fitness
from morphevo.store.db import experiments, find_experiment, open_store

GROUP = "report"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("plot", help="figures from a database (kinds: fitness)")
    kinds = parser.add_subparsers(dest="kind", metavar="KIND", required=True)
    fitness = kinds.add_parser(
        "fitness",
        help="Fig. 5: max and mean fitness per generation, mean +- std over repetitions",
        description="One panel per experiment: the population's max and mean fitness per generation, "
        "mean +- std over the repetitions (paper Fig. 5).",
    )
    add_db_argument(fitness)
    add_experiment_argument(fitness, repeatable=True)
    fitness.add_argument(
        "--out",
        required=True,
        type=output_file("picture", PICTURES, make_folders=True),
        metavar="PNG",
        help="the image to write",
    )
    fitness.set_defaults(func=run_fitness)


def run_fitness(args: argparse.Namespace) -> int:
    store = open_store(args.db, create=False)
    try:
        with store.session() as session:
            chosen = [find_experiment(session, e) for e in args.experiment or []] or experiments(session)
            curves = [fitness_curves(session, experiment) for experiment in chosen]
    finally:
        store.close()
    if not curves:
        raise MorphevoError(f"{args.db} holds no experiment")
    try:
        plot_fitness(curves, args.out)
    except (OSError, ValueError) as exc:
        raise MorphevoError(f"cannot write {args.out}: {exc}") from None
    print(f"wrote {args.out}")
    return 0
