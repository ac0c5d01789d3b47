"""``morphevo presets``: list the shipped evolution presets."""

from __future__ import annotations

import argparse

from morphevo.evolve.settings import PRESET_NAMES, preset


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "presets", help="list the evolution presets (morphevo evolve --preset NAME)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    width = max(len(name) for name in PRESET_NAMES)
    print(f"{'name':{width}s}   mu lambda  gens  reps   evals  sim s elitism physics  fitness")
    for name in PRESET_NAMES:
        s = preset(name)
        evaluations = s.repetitions * s.evaluations_until(s.generations)
        print(
            f"{name:{width}s} {s.population_size:4d} {s.offspring_size:6d} {s.generations:5d} "
            f"{s.repetitions:5d} {evaluations:7d} {s.duration:6g} {'on' if s.elitism else 'off':7s} "
            f"{s.physics:8s} {s.fitness}"
        )
    return 0
