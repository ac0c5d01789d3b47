"""``morphevo develop``: grow a genome's body and brain (a genome file's, or a stored individual's); write
them as a phenotype file and/or a body file, and a stored genome as a genome file."""

from __future__ import annotations

import argparse

import numpy as np

from morphevo.body.body import Body
from morphevo.body.io import save_body
from morphevo.brain.cpg import CpgBrain
from morphevo.cli._common import index
from morphevo.errors import MorphevoError
from morphevo.files import check_output, json_text, write_text
from morphevo.genome.genome import Genome, develop
from morphevo.genome.phenotype import phenotype_to_dict
from morphevo.genome.serialize import genome_from_dict, load_genome, save_genome
from morphevo.goto.agent import experiment_individual
from morphevo.limits import MAX_SEED
from morphevo.steering.steer import experiment_settings
from morphevo.store.db import find_experiment, open_store

GROUP = "bodies and brains"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "develop",
        help="develop a genome file into a phenotype file (body and brain) or a body file",
        description="Grow the genome's GRN into a body and query its CPPN for the CPG weights. --out "
        "writes both as a phenotype file, which simulate, video, view, draw and measures read like the "
        "genome itself; --out-body writes the body alone (the brain is not in a body file), which "
        "`evolve --body FILE` evolves brains on. Instead of a genome file, --db, --experiment and --robot "
        "name a stored individual, developed as its experiment does (its fixed body, CPG dynamics and "
        "sensing); --out-genome writes its genome file.",
    )
    parser.add_argument("genome", nargs="?", metavar="GENOME.json", help="a genome file")
    parser.add_argument("--db", metavar="URL", help="the store of --robot (an SQLite file path or a URL)")
    parser.add_argument("--experiment", metavar="ID", help="the experiment of --robot (id or name)")
    parser.add_argument("--robot", type=index(MAX_SEED), metavar="ID", help="a stored individual's id")
    parser.add_argument("--out-genome", metavar="GENOME.json", help="the genome file to write (with --robot)")
    parser.add_argument(
        "--out", metavar="PHENOTYPE.json", help="the phenotype file to write (body and brain)"
    )
    parser.add_argument("--out-body", metavar="BODY.json", help="the body file to write (the body only)")
    parser.set_defaults(func=run)


def describe_channel(channel: np.ndarray) -> str:
    """Which oscillators an evolved sensory channel feeds and how strongly: ``sensory channel: hinge 0
    +0.93, hinge 1 -0.67, ...`` (v_i with |v_i| >= 0.01; docs/cpg.md)."""
    listening = [f"hinge {i} {v:+.2f}" for i, v in enumerate(channel) if abs(v) >= 0.01]
    quiet = len(channel) - len(listening)
    rest = f"; {quiet} hinge(s) below 0.01" if quiet else ""
    return f"sensory channel (v_i): {', '.join(listening) or 'none'}{rest}"


def stored_genome(url: str, experiment: str, robot: int) -> tuple[Genome, Body, CpgBrain, bool]:
    """A stored individual's genome, its body and brain as its experiment develops them, and whether
    that body is the experiment's fixed one (not the one the genome grows)."""
    store = open_store(url, create=False)
    try:
        with store.session() as session:
            found = find_experiment(session, experiment)
            genome = experiment_individual(session, found, robot).genome
            settings = experiment_settings(found)
            body, brain = settings.develop(genome)
    finally:
        store.close()
    return genome_from_dict(genome), body, brain, settings.body is not None


def run(args: argparse.Namespace) -> int:
    stored = [name for name in ("db", "experiment", "robot") if getattr(args, name) is not None]
    if (args.genome is None) == (not stored) or 0 < len(stored) < 3:
        raise MorphevoError(
            "name one genome: a genome file, or a stored one with --db, --experiment, --robot"
        )
    if args.out_genome and not stored:
        raise MorphevoError("--out-genome writes a stored genome: name it with --db, --experiment, --robot")
    if not args.out and not args.out_body and not args.out_genome:
        raise MorphevoError(
            "name what to write: --out PHENOTYPE.json (body and brain), --out-body BODY.json"
            + (", --out-genome GENOME.json" if stored else "")
        )
    files = ((args.out, "phenotype file"), (args.out_body, "body file"), (args.out_genome, "genome file"))
    for path, kind in files:
        if path:
            check_output(path, kind)
    if stored:
        genome, body, brain, fixed = stored_genome(args.db, args.experiment, args.robot)
    else:
        body, brain, fixed = *develop(load_genome(args.genome)), False
    if args.out_genome:
        save_genome(genome, args.out_genome)
        grows = "; its experiment's fixed body is not in it (it grows its GRN's)" if fixed else ""
        print(f"{args.out_genome}: the genome of robot {args.robot}{grows}")
    coupled = int((brain.weights != 0).sum())
    shape = f"{body.num_modules} modules, {len(body.hinges)} hinges, {coupled} non-zero CPG weights"
    if args.out:
        write_text(args.out, json_text(phenotype_to_dict(body, brain)), "phenotype file")
        print(f"{args.out}: {shape}")
    if brain.input_weights is not None:
        print(describe_channel(brain.input_weights))
    if args.out_body:
        save_body(body, args.out_body)
        kept = f"; the brain is in {args.out}" if args.out else " (the brain is not kept: add --out P.json)"
        print(f"{args.out_body}: {body.num_modules} modules, {len(body.hinges)} hinges{kept}")
    return 0
