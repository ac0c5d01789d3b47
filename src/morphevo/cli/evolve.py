"""``morphevo evolve``: run (or resume) an evolutionary experiment into a database."""

from __future__ import annotations

import argparse
import contextlib
import sys

from morphevo.body.io import standard_body_names
from morphevo.cli._common import (
    add_db_argument,
    add_executor_arguments,
    executor_from_args,
    positive_int,
    same_command,
    seed,
)
from morphevo.evolve.run import run_experiment
from morphevo.evolve.settings import PRESET_NAMES, EvolutionSettings, load_settings, preset, read_body

GROUP = "evolution"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "evolve",
        help="evolve bodies and brains (steady-state (mu + lambda), paper section G) into a database",
        description="Run every repetition of an experiment, one committed generation at a time. "
        "Interrupted runs continue with --resume and end exactly as an uninterrupted run; --resume with "
        "more --generations extends a run (unless agents are chosen from its final generation or another "
        "experiment starts from it), ending as a run that had them from the start.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--preset", metavar="NAME", help=f"a preset: {', '.join(PRESET_NAMES)}")
    source.add_argument("--config", metavar="FILE", help="a settings TOML file (see docs/evolution.md)")
    add_db_argument(parser)
    parser.add_argument("--name", help="the experiment's name (default: the settings' name)")
    parser.add_argument("--repetitions", type=positive_int, metavar="N", help="override the repetitions")
    parser.add_argument(
        "--generations",
        type=positive_int,
        metavar="N",
        help="override the generations (with --resume: extend the stored run to N)",
    )
    parser.add_argument(
        "--body",
        metavar="NAME|FILE",
        help="evolve brains (and channels) on this fixed body instead of evolving bodies too: a standard "
        f"body ({', '.join(standard_body_names())}) or a body, genome or phenotype file (its body is "
        "stored with the settings; `morphevo develop --db DB --experiment E --robot ID --out-body F` "
        "writes a stored individual's)",
    )
    parser.add_argument(
        "--initial-body",
        action="append",
        metavar="NAME|FILE",
        help="evolve bodies as module trees starting from this body (repeatable: each random genome "
        "starts from one, drawn uniformly), not grown by the GRN: a standard body or a body, genome or "
        'phenotype file (docs/evolution.md, "Bodies as trees")',
    )
    parser.add_argument(
        "--initial-population",
        metavar="EXPERIMENT",
        help="start each repetition from the final population of this experiment's (same store) "
        "instead of random genomes",
    )
    parser.add_argument(
        "--fitness-evaluations",
        type=positive_int,
        metavar="M",
        help="score each survivor again, on fresh replicates, in every generation it survives until it "
        "has M scores; its fitness is their mean (default: the settings', 1 = scored once)",
    )
    add_executor_arguments(parser)
    parser.add_argument(
        "--seed", type=seed, help="the random seed (default: a fresh one, or the stored on resume)"
    )
    parser.add_argument("--resume", action="store_true", help="continue the experiment of this name")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    parser.set_defaults(func=run, continue_with=continue_command)


def continue_command(argv: list[str]) -> str:
    """The command that continues an interrupted ``evolve``: the same with ``--resume``."""
    return same_command(argv if "--resume" in argv else [*argv, "--resume"])


def settings_from_args(args: argparse.Namespace) -> EvolutionSettings:
    """The preset or config file, with the command line's overrides applied (validated)."""
    settings = preset(args.preset) if args.preset is not None else load_settings(args.config)
    overrides = {
        key: getattr(args, key)
        for key in ("name", "repetitions", "generations", "initial_population", "fitness_evaluations")
    }
    if args.body is not None:
        overrides["body"] = read_body(args.body, source="--body")
    if args.initial_body is not None:
        overrides["initial_bodies"] = tuple(
            read_body(spec, source="--initial-body") for spec in args.initial_body
        )
    return settings.replace(**{key: value for key, value in overrides.items() if value is not None})


def run(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    with contextlib.ExitStack() as stack:
        executor = executor_from_args(stack, args)
        experiment_id = run_experiment(
            settings,
            args.db,
            seed=args.seed,
            workers=args.workers,
            executor=executor,
            resume=args.resume,
            progress=not args.quiet,
        )
    if not args.quiet:
        print(f"experiment {settings.name!r} (id {experiment_id}) complete in {args.db}", file=sys.stderr)
    return 0
