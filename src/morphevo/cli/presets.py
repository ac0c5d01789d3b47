"""``morphevo presets``: list the shipped evolution presets and job presets, with what each runs."""

from __future__ import annotations

import argparse

from morphevo.evolve.settings import PRESET_NAMES, EvolutionSettings, preset
from morphevo.job.settings import JOB_PRESET_NAMES, job_preset

GROUP = "evolution"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "presets",
        help="list the evolution presets (evolve --preset NAME) and job presets (paper --preset NAME)",
        description="The evolution presets, and the job presets with the one physics each runs in "
        "(evolution and steering alike; the job record job.json and the report show the same).",
    )
    parser.set_defaults(func=run)


def _evaluations(s: EvolutionSettings) -> int:
    return s.repetitions * s.evaluations_until(s.generations)


def run(args: argparse.Namespace) -> int:
    width = max(len(name) for name in PRESET_NAMES)
    physics = max(len("physics"), *(len(preset(name).physics) for name in PRESET_NAMES))
    print("evolution presets (morphevo evolve --preset NAME):")
    print(
        f"{'name':{width}s}   mu lambda  gens  reps   evals  sim s elitism {'physics':{physics}s} "
        "dynamics    fitness"
    )
    for name in PRESET_NAMES:
        s = preset(name)
        print(
            f"{name:{width}s} {s.population_size:4d} {s.offspring_size:6d} {s.generations:5d} "
            f"{s.repetitions:5d} {_evaluations(s):7d} {s.duration:6g} {'on' if s.elitism else 'off':7s} "
            f"{s.physics:{physics}s} {s.dynamics:11s} {s.fitness}"
            + (", evolved channel" if s.channel == "evolved" else "")
            + (f", s into the {s.sensory_entry}" if s.sensory_entry != "state" else "")
            + (f", {s.fitness_evaluations} scores per survivor" if s.fitness_evaluations > 1 else "")
            + (f", walk {s.fitness_walk:g} m" if s.fitness_walk else "")
            + (f", ordering {s.fitness_ordering:g} deg/s" if s.fitness_ordering else "")
            + (f" ({s.fitness_ordering_form})" if s.fitness_ordering_form != "ordered" else "")
        )
    print(
        "\njob presets (morphevo paper --preset NAME), every evolution and steering run in the job's physics:"
    )
    width = max(len(name) for name in JOB_PRESET_NAMES)
    physics = max(len("physics"), *(len(job_preset(name).physics) for name in JOB_PRESET_NAMES))
    print(
        f"{'name':{width}s} {'physics':{physics}s}  evals  {'steering':42s} experiments: evolution preset "
        "(mu + lambda)"
    )
    for name in JOB_PRESET_NAMES:
        job = job_preset(name)
        evaluations = sum(_evaluations(e.settings) for e in job.experiments)
        steering = (
            f"{job.selection.n} agents x {len(job.steering.gains)} gains x {job.steering.replicates} reps "
            f"x {job.steering.duration:g} s"
        )
        experiments = ", ".join(
            f"{e.label}: {e.evolution} ({e.settings.population_size} + {e.settings.offspring_size})"
            for e in job.experiments
        )
        print(f"{name:{width}s} {job.physics:{physics}s} {evaluations:6d}  {steering:42s} {experiments}")
    return 0
