"""``morphevo select``: choose diverse agents of a stored experiment for the steering tests."""

from __future__ import annotations

import argparse

from morphevo.body.measures import PAPER_MEASURES
from morphevo.cli._common import add_db_argument, add_experiment_argument, at_most, finite_float
from morphevo.limits import MAX_CHOSEN
from morphevo.steering.choose import Selection, choose_agents
from morphevo.steering.select import SCALINGS
from morphevo.store.db import find_experiment, open_store
from morphevo.store.lock import check_unlocked

GROUP = "steering study"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "select",
        help="choose diverse agents of an experiment's final generation (docs/steering-study.md)",
        description="From the final generation of every repetition: the most diverse agents by their "
        "morphological measures (mean distance to all others), none closer than --min-distance to one "
        "kept. The choice is recorded in the database for `morphevo steer`.",
    )
    add_db_argument(parser)
    add_experiment_argument(parser)
    parser.add_argument("--n", type=at_most(MAX_CHOSEN), default=10, help="agents to choose (default 10)")
    parser.add_argument(
        "--top", type=at_most(MAX_CHOSEN), default=30, help="most diverse candidates scanned (default 30)"
    )
    parser.add_argument(
        "--min-distance",
        type=finite_float,
        default=0.5,
        help="least distance between two chosen (default 0.5)",
    )
    parser.add_argument(
        "--scaling", choices=SCALINGS, default="raw", help="measures raw (default) or as z-scores"
    )
    parser.add_argument(
        "--measures",
        default=",".join(PAPER_MEASURES),
        metavar="A,B,C",
        help="comma-separated measure names (default: the paper's nine)",
    )
    parser.add_argument("--replace", action="store_true", help="replace the experiment's earlier choice")
    parser.set_defaults(func=run)


def _print(selection: Selection) -> None:
    names = list(selection.chosen[0].measures) if selection.chosen else []
    print(
        f"experiment {selection.experiment_name!r}: {len(selection.chosen)} agents chosen from "
        f"{selection.candidates} final individuals"
    )
    if selection.without_measures:
        print(f"left out (no measures, body not developed): {selection.without_measures}")
    print("\t".join(["rank", "individual", "repetition", "fitness", "diversity", *names]))
    for c in selection.chosen:
        numbers = [f"{v:.4f}" for v in (c.fitness, c.diversity, *c.measures.values())]
        print("\t".join([str(c.rank), str(c.individual_id), str(c.repetition), *numbers]))


def run(args: argparse.Namespace) -> int:
    store = open_store(args.db, create=False)
    try:
        with store.session() as session:
            name = find_experiment(session, args.experiment).name
        # Not while evolve or a job writes it; this only reads, so that every refusal writes nothing.
        check_unlocked(store, name)
        selection = choose_agents(
            store,
            name,
            n=args.n,
            top=args.top,
            min_distance=args.min_distance,
            scaling=args.scaling,
            measures=[m.strip() for m in args.measures.split(",") if m.strip()],
            replace=args.replace,
        )
    finally:
        store.close()
    _print(selection)
    return 0
