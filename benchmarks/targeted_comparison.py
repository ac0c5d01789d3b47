"""Evolved for targeted locomotion against evolved for displacement, on fresh replicates and targets
(docs/evolution.md, "Targeted locomotion").

Two arms, one experiment each, with the same sizes, seed, physics, dynamics and duration (the same
number of individuals evaluated; the simulated seconds differ and are reported):

- ``displacement``: the paper's Eq. 4 with the paper's channel; its chosen agents are calibrated
  (``steering.calibrate``: every hinge, both signs, chosen on calibration replicates, judged on held-out
  ones) and sent to targets with their calibrated choice, those without a qualified calibration with
  the paper's channel and gain (``PAPER``);
- ``targeted``: the targeted fitness with the evolved sensory channel (the ``targeted-quick`` preset's
  fitness); its chosen agents are steered through their evolved channel at +-g on fresh replicates and
  sent to targets through it, no calibration.
- ``staged``: evolution in two stages of half the generations each, the same number of individuals
  evaluated but for the second stage's first generation (evaluated anew): displacement (the
  ``displacement`` arm's settings, paper channel) for the first half, then the ``targeted`` arm's
  settings started from its final populations (``initial_population``; the channel added to every
  genome); its agents are studied as the targeted arm's.
- ``rescored`` and ``staged-rescored``: the ``targeted`` and ``staged`` arms with every survivor scored
  again until it has ``RESCORES`` scores, its fitness their mean (``fitness_evaluations``,
  docs/evolution.md, "Re-scoring survivors"): the same individuals, more simulated seconds (reported).
- ``arrival`` and ``staged-arrival``: the ``targeted`` and ``staged`` arms with the ``arrival`` fitness
  (the ``arrival-quick`` preset's: targets at the agent's own zero-gain distance, scored by arriving,
  40-s runs; docs/evolution.md, "Fitness"): the same individuals, more simulated seconds (reported).
- ``amplitude``: the ``targeted`` arm with s entering the hinges' amplitude instead of the oscillators'
  state (the ``targeted-amplitude-quick`` preset's entry and gain; docs/cpg.md, "Sensory channel"):
  a command damps one side of the channel and never adds to the CPG's state.
- ``amplitude-arrival``: the ``amplitude`` arm with the ``arrival`` fitness (both changes at once).
- ``walk-arrival``: the ``amplitude-arrival`` arm with a walk W = ``WALK`` m (``fitness_walk``): a
  replicate that walks less than W at gain 0 is not sent and scores D / W - 1, so a random body that
  barely moves is ranked by how far it walks until it walks W, then by arriving.
- ``tree-arrival``: the ``amplitude-arrival`` arm with bodies as module trees that start as the gecko
  or the spider (``initial_bodies`` = ``TREE_BODIES``, docs/evolution.md "Bodies as trees"): bodies and
  brains co-evolved from the bodies rung (a) steers, instead of from random GRN bodies.
- ``tree-ordered``: the ``tree-arrival`` arm with the ordering term (``fitness_ordering`` = ``ORDERING``
  deg/s, the ``arrival-ordered-quick`` preset's: each replicate also runs the commands held, and a sent
  replicate scores at most tanh(O / O_s); docs/evolution.md, "The ordering term"); the same control.
- ``tree-ordered-slow``: the ``tree-ordered`` arm with the body mutated in a share ``SLOW_BODY`` of
  the mutated children only (``body_mutation_probability``; the brain in every one): a brain gets
  generations to learn a body before the body changes; the same control.
- ``tree-sides-slow``: the ``tree-ordered-slow`` arm with the ordering term on both sides of 0
  (``fitness_ordering_form`` = "both-sides"): a sent replicate scores at most tanh(B / O_s), B how far
  one command turns the course left and another right, what the feedback needs to reach targets on
  both sides; the same control.
- ``tree-both-slow``: the ``tree-ordered-slow`` arm with both at once (``fitness_ordering_form`` =
  "ordered-both-sides"): a sent replicate scores at most tanh(min(O, B) / O_s), so -g and +g must turn
  the course to opposite sides of gain 0's (what the statistical verdict asks) and of straight (what the
  feedback needs); the same control.
- ``tree-both-walk``: the ``tree-both-slow`` arm with a walk W = ``TREE_WALK`` m (``fitness_walk``):
  under a term that is < 0 for a walker whose commands do not yet straddle both courses, a body that
  stands still scores 0 and beats it; with the walk it scores -1 and is ranked by how far it walks.
- ``tree-both-strong``: the ``tree-both-walk`` arm with the ordering scale ``STRONG_ORDERING`` deg/s
  instead of ``ORDERING``: tanh(m / O_s) rises until the commands turn the course by about 2 O_s each
  way, so selection goes on asking for stronger turns than the 10 deg/s at which O_s = 5 saturates.
- ``tree-both-walk-longer``: ``tree-both-walk``'s final populations (``initial_population``) evolved
  ``LONGER`` generations more with the same fitness: a larger search for its strongest turners each way,
  the ones that arrive; its budget is ``tree-both-walk``'s and ``LONGER`` generations more (reported);
  its control is ``tree-displacement-longer``, searched as long.
- ``tree-both-walk-longest``: ``tree-both-walk-longer``'s final populations evolved ``LONGER``
  generations more with the same fitness (three times ``tree-both-walk``'s search); its control is
  ``tree-displacement-longest``, searched as long.
- ``tree-both-strong-longer``: ``tree-both-walk``'s final populations evolved ``LONGER`` generations
  more with ``tree-both-strong``'s fitness: among bodies and brains that already turn both ways, a
  scale at which tanh(m / O_s) still rises up to about 20 deg/s, the turn each way of the agents that
  arrive; the same start, budget and control as ``tree-both-walk-longer``.
- ``tree-sides-walk``: the ``tree-sides-slow`` arm with ``tree-both-walk``'s walk.
- ``tree-both-then-sides``: ``tree-both-walk``'s final populations evolved ``LONGER`` generations more
  with ``tree-sides-walk``'s fitness: among bodies and brains that already turn both ways in order, the
  turn each way (B, what the feedback needs) asked without the order; the same start, budget and
  control as ``tree-both-walk-longer``.
- ``tree-both-sides-both``: ``tree-both-then-sides``'s final populations evolved ``LONGER`` generations
  more with ``tree-both-walk``'s fitness again: among bodies and brains that turn the course both ways,
  some in order and some not, the order asked back (min(O, B)); its control is
  ``tree-displacement-longest``, searched as long.
- ``tree-sides-both-strong``: ``tree-both-sides-both``'s final populations evolved ``LONGER``
  generations more with ``tree-both-strong``'s fitness: among bodies and brains that turn the course
  both ways in order, most by less than the 10 deg/s each way of the agents that arrive, a scale at
  which tanh(min(O, B) / O_s) still rises up to about 20 deg/s; its control is
  ``tree-displacement-fourth``, searched as long.
- ``tree-both-sides-rescored``: ``tree-both-sides-both`` with every survivor scored again until it has
  ``RESCORES`` scores, its fitness their mean (``fitness_evaluations``): the same start, fitness and
  generations, so the agents chosen (the fittest of the final populations) are the fittest by six
  replicates, not by two; as many individuals born, more simulated seconds (reported), the same
  control.
- ``tree-staged-ordered``: ``tree-arrival``'s final populations (``initial_population``) evolved
  ``STAGE`` generations more with the ordering term (the ``tree-ordered`` arm's fitness): selection for
  commands that order among bodies and brains that already arrive; its budget is ``tree-arrival``'s
  and ``STAGE`` generations more (reported); the same control.
- ``tree-displacement``: its control, the ``displacement`` arm with the same trees (``TREE_BODIES``):
  what evolving for displacement makes of the same start; studied as the ``displacement`` arm.
- ``tree-displacement-longer``: ``tree-displacement``'s final populations evolved ``LONGER`` generations
  more for displacement: the control of ``tree-both-walk-longer`` with the same budget;
  ``tree-displacement-longest`` its final populations ``LONGER`` generations more, that of
  ``tree-both-walk-longest``, and ``tree-displacement-fourth`` its final populations ``LONGER``
  generations more again, that of ``tree-sides-both-strong``.

The study of an arm: ``choose_agents`` (diverse agents of the final populations), then the steering
verdict on replicates the evolution never ran (the displacement arm: the calibration's held-out
verdict of its choice; the targeted arm: ``steering.steer`` at -g, 0, +g in replicates 1..FRESH,
judged by ``significance.judge``, Holm across the arm's agents; and the command verdict of the same
runs, ``commands.judge_commands``: a command that turns the agent left and one that turns it right),
then ``goto-eval`` (8 directions 45
deg apart at the agent's own 30-s zero-gain distance D, K replicates of 60 s; the evolution's targets
were at random bearings drawn per genome, never these). Compared, each arm against its control
(``CONTROLS``; ``displacement`` unless named there; ``morphevo.analysis.groups``, each quantity against
its minimum effect): the share of agents steerable ("as intended" or "swapped"), turning both ways, the share
reaching >= 6 of 8 directions by feedback, the directions reached, the zero-gain displacement D. The
nine measures of the steerable agents (by either verdict) against the others (Mann-Whitney, Holm across
the nine; each genome of a seed once, though two arms chose it) say which traits go with being
steerable. ``--seed`` evolves the arms of a store on another seed (default ``SEED``; one store per
seed).

Run everything and print the analysis (resumable: the same command continues)::

    nice -n 5 python benchmarks/targeted_comparison.py all --db runs/targeted-comparison.sqlite

``analyse --db ...`` prints the analysis of what is stored (each agent of an evolved arm with its mean
course turning rates at -g, 0, +g on the fresh replicates and their O and B, ``morphevo.evolve.fitness``;
the smaller turn each way, min(O, B), of the agents that arrive against the others'; an arm whose
agents come from one repetition is listed, not compared; ``--json`` for all numbers). ``winners --db
...`` measures the winner's curse of the evolved arms: each repetition's best, its stored F against its
F under ``WINNER_SEEDS`` other fitness seeds (other bearings and replicates; simulated, not stored).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
from scipy import stats
from sqlalchemy import select

from morphevo.analysis.commands import CommandVerdict, judge_commands
from morphevo.analysis.groups import median_difference, share_difference
from morphevo.analysis.significance import STEERED, SteeringVerdict, holm, judge
from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import default_workers, evaluate_genome
from morphevo.evolve.fitness import genome_digest, ordered_sides, ordering, sides
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.goto.agent import Choice
from morphevo.goto.evaluate import GotoDesign, goto_results, run_goto_eval
from morphevo.sim.course import course_turning_rate
from morphevo.steering.calibrate import PAPER_GAIN, PAPER_HINGE, Design, run_calibration, stored_calibration
from morphevo.steering.choose import choose_agents, chosen_agents
from morphevo.steering.steer import (
    EVOLVED_CHANNEL,
    SteeringSetup,
    run_steering,
    stored_replicates,
    trajectory,
)
from morphevo.store.db import Store, find_experiment, open_store, repetition_bests
from morphevo.store.schema import GotoEvaluation
from steerable_comparison import (
    StoredArm,
    median_text,
    per_repetition_values,
    proportion,
    resampler,
    run_evolution,
    run_step,
    say,
    stored_arm,
    table_row,
)

#: The common settings: targeted-quick's sizes, physics, dynamics and duration (the targeted arm scored
#: on the worse of 2 replicates), 60 generations of 3 repetitions.
COMMON = {"repetitions": 3, "generations": 60}
SEED = 18
#: Agents chosen per arm, and the steering replicates 1..FRESH judged (0 is the evolution's own run).
AGENTS = 9
FRESH = 6
#: The calibration of the displacement arm: the paper's gain and 4x it at every hinge, on replicates
#: 0-2, judged on 3-8 (the steering verdict's FRESH replicates, other seeds than the evolution's).
CALIBRATION = Design(magnitudes=(0.05, 0.2), calibration=3, held_out=FRESH)
#: Simulated seconds of a steering run: long enough for the course turning rate's windows (the verdict).
STEERING_DURATION = 20.0
#: goto-eval's replicates per target (a direction is reached when 2 of the 3 reach it).
GOTO_REPLICATES = 3
#: How a displacement agent without a qualified calibration is sent: the paper's channel and gain (the
#: feedback learns which way each sign turns it: docs/goto.md).
PAPER = Choice(PAPER_HINGE, PAPER_GAIN, "paper protocol")
ARMS = (
    "displacement",
    "targeted",
    "staged",
    "rescored",
    "staged-rescored",
    "arrival",
    "staged-arrival",
    "amplitude",
    "amplitude-arrival",
    "walk-arrival",
    "tree-arrival",
    "tree-ordered",
    "tree-ordered-slow",
    "tree-sides-slow",
    "tree-both-slow",
    "tree-both-walk",
    "tree-both-strong",
    "tree-both-walk-longer",
    "tree-both-walk-longest",
    "tree-both-strong-longer",
    "tree-sides-walk",
    "tree-both-then-sides",
    "tree-both-sides-both",
    "tree-sides-both-strong",
    "tree-both-sides-rescored",
    "tree-staged-ordered",
    "tree-displacement",
    "tree-displacement-longer",
    "tree-displacement-longest",
    "tree-displacement-fourth",
)
#: Scores per survivor in the re-scored arms.
RESCORES = 3
#: The fitness seeds a repetition's best is scored under again (``winners``): the experiment's is 18.
WINNER_SEEDS = range(1000, 1006)
#: The arms evolved for displacement with the paper's channel (studied by calibration).
DISPLACEMENT_ARMS = (
    "displacement",
    "tree-displacement",
    "tree-displacement-longer",
    "tree-displacement-longest",
    "tree-displacement-fourth",
)
#: The arms that take the evolved channel (studied without calibration).
EVOLVED_ARMS = tuple(arm for arm in ARMS if arm not in DISPLACEMENT_ARMS)
#: The arm each arm is compared with, where it is not ``displacement``: the same start, for displacement
#: (every arm whose bodies are trees from ``TREE_BODIES``), searched as long for the longer searches.
CONTROLS = {arm: "tree-displacement" for arm in EVOLVED_ARMS if arm.startswith("tree-")} | {
    "tree-both-walk-longer": "tree-displacement-longer",
    "tree-both-walk-longest": "tree-displacement-longest",
    "tree-both-strong-longer": "tree-displacement-longer",
    "tree-both-then-sides": "tree-displacement-longer",
    "tree-both-sides-both": "tree-displacement-longest",
    "tree-sides-both-strong": "tree-displacement-fourth",
    "tree-both-sides-rescored": "tree-displacement-longest",
}
#: What the arrival arms change of the targeted arms: the ``arrival-quick`` preset's fitness.
ARRIVAL = {key: getattr(preset("arrival-quick"), key) for key in ("fitness", "duration")}
#: What the amplitude arm changes of the targeted arm: the ``targeted-amplitude-quick`` preset's entry.
AMPLITUDE = {
    key: getattr(preset("targeted-amplitude-quick"), key) for key in ("sensory_entry", "fitness_gain")
}
#: The walk of the ``walk-arrival`` arm, m in the arrival fitness's 20-s zero-gain run: above the 0.25-0.46
#: m the best random bodies of the displacement arm walk in 20 s.
WALK = 0.5
#: The bodies the ``tree-arrival`` arm's trees start from: those whose brains rung (a) steers.
TREE_BODIES = ("gecko", "spider")
#: The ordering scale of the ``tree-ordered`` arm (deg/s): the ``arrival-ordered-quick`` preset's.
ORDERING = preset("arrival-ordered-quick").fitness_ordering
#: The share of mutated children whose body the ``tree-ordered-slow`` arm mutates (their brain: all).
SLOW_BODY = 0.25
#: The walk of the ``tree-both-walk`` arm, m in the 20-s zero-gain run: rung (a)'s walk with the ordering
#: term (docs/evolution.md, "The ordering term with a walk").
TREE_WALK = 0.3
#: The ordering scale of the ``tree-both-strong`` arm (deg/s): twice ``ORDERING``, for the 15-25 deg/s
#: each way of the tree agents that reach 8 of 8 (docs/evolution.md, "Targeted locomotion").
STRONG_ORDERING = 2 * ORDERING
#: The generations the ``tree-staged-ordered`` arm adds to ``tree-arrival``'s.
STAGE = 30
#: The generations each longer arm adds to the arm it continues: that arm's first search once more.
LONGER = COMMON["generations"]
#: The arms that continue another arm's final populations (``initial_population``, that arm evolved
#: before them, and its own source before it): the arm they start from, the arm whose fitness they
#: take, the generations they add.
CONTINUES = {
    "tree-staged-ordered": ("tree-arrival", "tree-ordered", STAGE),
    "tree-both-walk-longer": ("tree-both-walk", "tree-both-walk", LONGER),
    "tree-both-walk-longest": ("tree-both-walk-longer", "tree-both-walk", LONGER),
    "tree-both-strong-longer": ("tree-both-walk", "tree-both-strong", LONGER),
    "tree-both-then-sides": ("tree-both-walk", "tree-sides-walk", LONGER),
    "tree-both-sides-both": ("tree-both-then-sides", "tree-both-walk", LONGER),
    "tree-sides-both-strong": ("tree-both-sides-both", "tree-both-strong", LONGER),
    "tree-both-sides-rescored": ("tree-both-then-sides", "tree-both-walk-rescored", LONGER),
    "tree-displacement-longer": ("tree-displacement", "tree-displacement", LONGER),
    "tree-displacement-longest": ("tree-displacement-longer", "tree-displacement", LONGER),
    "tree-displacement-fourth": ("tree-displacement-longest", "tree-displacement", LONGER),
}


def settings(arm: str) -> EvolutionSettings:
    """The evolution settings of one arm (``staged``: its second stage; ``staged-first``: its first)."""
    base = preset("targeted-quick").replace(name=f"targeted-compare-{arm}", **COMMON)
    half = COMMON["generations"] // 2
    if arm == "targeted":
        return base
    if arm == "rescored":
        return base.replace(fitness_evaluations=RESCORES)
    if arm == "arrival":
        return base.replace(**ARRIVAL)
    if arm == "amplitude":
        return base.replace(**AMPLITUDE)
    if arm == "amplitude-arrival":
        return base.replace(**AMPLITUDE, **ARRIVAL)
    if arm == "walk-arrival":
        return base.replace(**AMPLITUDE, **ARRIVAL, fitness_walk=WALK)
    if arm == "tree-arrival":
        return base.replace(**AMPLITUDE, **ARRIVAL, initial_bodies=TREE_BODIES)
    if arm == "tree-ordered":
        return settings("tree-arrival").replace(name=base.name, fitness_ordering=ORDERING)
    if arm == "tree-ordered-slow":
        return settings("tree-ordered").replace(name=base.name, body_mutation_probability=SLOW_BODY)
    if arm == "tree-sides-slow":
        return settings("tree-ordered-slow").replace(name=base.name, fitness_ordering_form="both-sides")
    if arm == "tree-both-slow":
        strict = "ordered-both-sides"
        return settings("tree-ordered-slow").replace(name=base.name, fitness_ordering_form=strict)
    if arm == "tree-both-walk":
        return settings("tree-both-slow").replace(name=base.name, fitness_walk=TREE_WALK)
    if arm == "tree-both-strong":
        return settings("tree-both-walk").replace(name=base.name, fitness_ordering=STRONG_ORDERING)
    if arm == "tree-sides-walk":
        return settings("tree-sides-slow").replace(name=base.name, fitness_walk=TREE_WALK)
    if arm == "tree-both-walk-rescored":  # the fitness ``tree-both-sides-rescored`` takes, not an arm
        return settings("tree-both-walk").replace(name=base.name, fitness_evaluations=RESCORES)
    if arm in CONTINUES:
        source, fitness_of, generations = CONTINUES[arm]
        return settings(fitness_of).replace(
            name=base.name,
            initial_bodies=None,
            initial_population=settings(source).name,
            generations=generations,
        )
    if arm == "staged-arrival":
        return settings("staged").replace(name=base.name, **ARRIVAL)
    if arm == "staged-rescored":
        return settings("staged").replace(name=base.name, fitness_evaluations=RESCORES)
    if arm == "staged":
        return base.replace(generations=half, initial_population=settings("staged-first").name)
    displacement = EvolutionSettings.from_dict(
        {
            k: v
            for k, v in base.to_dict().items()
            if not k.startswith("fitness")
            and k not in ("channel", "sensory_limit", "carrier", "sensory_entry")
        }
        | {"fitness": "displacement"}
    )
    if arm == "tree-displacement":
        return displacement.replace(initial_bodies=TREE_BODIES)
    return displacement.replace(generations=half) if arm == "staged-first" else displacement


def evolve(db: str, arm: str, workers: int, seed: int = SEED) -> None:
    if arm.startswith("staged"):
        run_evolution(db, settings("staged-first"), seed, workers)
    if arm in CONTINUES:
        evolve(db, CONTINUES[arm][0], workers, seed)
    run_evolution(db, settings(arm), seed, workers)


def chosen_ids(store: Store, name: str) -> list[int]:
    """The individual ids of the experiment's chosen agents."""
    with store.session() as session:
        return [c.individual_id for c in chosen_agents(session, find_experiment(session, name).id)]


def study(db: str, arm: str) -> None:
    """Choose, judge the steering on fresh replicates, and run goto-eval (every step resumable)."""
    s = settings(arm)
    store = open_store(db)
    try:
        if not chosen_ids(store, s.name):
            choose_agents(store, s.name, n=AGENTS, top=30, min_distance=0.5)
        if arm in EVOLVED_ARMS:
            gains = (-s.fitness_gain, 0.0, s.fitness_gain)
            summary = run_steering(store, s.name, gains, replicates=FRESH + 1, duration=STEERING_DURATION)
            say(f"steer {s.name}: {summary.ran} runs simulated, {summary.already_stored} stored")
        else:
            result = run_calibration(store, s.name, CALIBRATION, duration=STEERING_DURATION)
            say(f"calibrate {s.name}: {result.ran} runs simulated, {result.already_stored} stored")
        try:
            goto = run_goto_eval(store, s.name, replicates=GOTO_REPLICATES)
            say(f"goto-eval {s.name}: {goto.ran} runs simulated, {goto.already_stored} stored")
            uncalibrated = goto.uncalibrated
        except MorphevoError as exc:  # no chosen agent has a qualified calibration
            say(f"goto-eval {s.name}: {exc}")
            uncalibrated = chosen_ids(store, s.name)
        for robot in uncalibrated:  # sent as the paper would send them
            try:
                goto = run_goto_eval(store, s.name, replicates=GOTO_REPLICATES, robots=[robot], choice=PAPER)
                say(f"goto-eval {s.name} robot {robot} (paper protocol): {goto.ran} runs simulated")
            except MorphevoError as exc:
                say(f"goto-eval {s.name} robot {robot}: {exc}")
    finally:
        store.close()


@dataclass
class Agent:
    """One chosen agent: its repetition, genome (sha256 of its canonical JSON), measures, steering verdict
    and command verdict on fresh replicates ("failed" when a fresh run failed), goto directions reached
    (feedback, open loop), D and the mean course turning rates at -g, 0, +g on the fresh replicates
    (deg/s, NaN when not judged so)."""

    id: int
    seed: int
    repetition: int
    genome: str
    measures: dict[str, float]
    verdict: str
    commands: str
    successes: int
    baseline: int
    distance: float
    rates: tuple[float, float, float]

    @property
    def steerable(self) -> bool:
        return self.verdict in STEERED

    @property
    def turns_both_ways(self) -> bool:
        return self.commands == CommandVerdict.BOTH_WAYS


#: The rates of an agent judged without them (by calibration), or whose fresh runs failed.
NO_RATES = (math.nan,) * 3
#: What ``_verdicts`` gives an agent whose fresh runs failed.
FAILED = ("failed", "failed", NO_RATES)


def _verdicts(found: StoredArm, s: EvolutionSettings, arm: str) -> dict[int, tuple[str, str, tuple]]:
    """Each chosen agent's steering verdict, command verdict (``analysis.commands``: gain 0 and both
    gains as commands) and mean course turning rates at -g, 0, +g (deg/s; NaN for the displacement arms,
    judged by calibration) on fresh replicates, from what is stored."""
    if arm in DISPLACEMENT_ARMS:
        result = stored_calibration(found.store, s.name, CALIBRATION, duration=STEERING_DURATION)
        verdicts = {a.robot: (a.calibrated.verdict, a.calibrated.commands, NO_RATES) for a in result.agents}
        return {c.individual_id: verdicts.get(c.individual_id, FAILED) for c in found.chosen}
    setup = SteeringSetup(EVOLVED_CHANNEL, s.physics, STEERING_DURATION, s.dynamics)
    runs = stored_replicates(found.session, [c.individual_id for c in found.chosen], setup)
    gains = (-s.fitness_gain, 0.0, s.fitness_gain)
    groups = {}
    for c in found.chosen:
        own = {g: [runs.get((c.individual_id, g, r)) for r in range(1, FRESH + 1)] for g in gains}
        if not any(run is None or run.failure for group in own.values() for run in group):
            groups[str(c.individual_id)] = {g: [trajectory(r) for r in group] for g, group in own.items()}
    if not groups:
        return {c.individual_id: FAILED for c in found.chosen}
    rates = {
        int(robot): tuple(float(np.mean([course_turning_rate(run) for run in own[g]])) for g in gains)
        for robot, own in groups.items()
    }
    commands = {int(v.robot_id): str(v.verdict) for v in judge_commands(groups)}
    judged = {
        int(v.robot_id): (str(v.verdict), commands[int(v.robot_id)], rates[int(v.robot_id)])
        for v in judge(groups)
    }
    return {c.individual_id: judged.get(c.individual_id, FAILED) for c in found.chosen}


def distinct(agents: list[Agent]) -> list[Agent]:
    """One agent per genome of a seed, the first of ``agents`` (a genome chosen in two arms, which a
    continuation keeps, counts once where agents are pooled across arms)."""
    first: dict[tuple[int, str], Agent] = {}
    for agent in agents:
        first.setdefault((agent.seed, agent.genome), agent)
    return list(first.values())


def load_arm(db: str, arm: str) -> list[Agent] | None:
    """The arm's agents after its study (None before its goto evaluation is stored), read from the store."""
    s = settings(arm)
    design = GotoDesign()
    with stored_arm(db, s.name) as found:
        if found is None:
            return None
        key = design.key(s.dynamics, s.physics)
        evaluation = found.session.scalar(
            select(GotoEvaluation).where(
                GotoEvaluation.experiment_id == found.experiment.id, GotoEvaluation.design == key
            )
        )
        if evaluation is None:
            return None
        results = {r.robot: r for r in goto_results(found.session, evaluation.id, design, GOTO_REPLICATES)}
        verdicts = _verdicts(found, s, arm)
        individuals = {c.individual_id: c.individual for c in found.chosen}
        agents = []
        for robot, (verdict, commands, rates) in verdicts.items():
            result, individual = results.get(robot), individuals[robot]
            agents.append(
                Agent(
                    robot,
                    found.experiment.seed,
                    individual.repetition.index,
                    genome_digest(individual.genome),
                    {m: individual.measures[m] for m in PAPER_MEASURES},
                    verdict,
                    commands,
                    0 if result is None else result.successes(result.feedback),
                    0 if result is None else result.successes(result.open_loop),
                    math.nan if result is None or result.distance is None else result.distance,
                    rates,
                )
            )
        return agents


#: Compared quantities: name -> (label, share or median, unit, minimum effect, per-agent value).
QUANTITIES = {
    "steerable": ('steerable ("as intended" or "swapped")', "share", "", 0.30, lambda a: a.steerable),
    "both ways": ("turns both ways (command verdict)", "share", "", 0.30, lambda a: a.turns_both_ways),
    "goal": ("reaches >= 6 of 8 directions (feedback)", "share", "", 0.30, lambda a: a.successes >= 6),
    "successes": ("directions reached of 8 (feedback)", "median", "", 2.0, lambda a: a.successes),
    "baseline": ("directions reached of 8 (open loop)", "median", "", 2.0, lambda a: a.baseline),
    "distance": ("zero-gain displacement D (30 s)", "median", "m", 0.10, lambda a: a.distance),
}


def _values(agents: list[Agent], name: str) -> np.ndarray:
    return np.array([float(QUANTITIES[name][4](a)) for a in agents])


def _repetitions(agents: list[Agent]) -> np.ndarray:
    """Each agent's repetition as "seed:repetition" (an arm pools the repetitions of several seeds)."""
    return np.array([f"{g.seed}:{g.repetition}" for g in agents])


def table(a: list[Agent], b: list[Agent], names: tuple[str, str]) -> str:
    """B against A (their arms' ``names``): each quantity over the agents with the difference's
    interval, test, p, minimum effect and call, the repetitions' own values and the permutation test;
    or why not, when an arm's agents come from one repetition (the permutation test over the
    repetitions, and a median's interval, take 2 values a group)."""
    counts = {name: len(set(_repetitions(g))) for name, g in zip(names, (a, b), strict=True)}
    short = [
        f"{name}'s agents come from {n} repetition{'' if n == 1 else 's'}"
        for name, n in counts.items()
        if n < 2
    ]
    if short:
        return f"{names[1]} against {names[0]}: not compared ({'; '.join(short)}, 2 needed)"
    lines = [
        f"| quantity | {names[0]} | {names[1]} | B - A [95 % CI] | test, p | minimum | call "
        "| per repetition A; B | permutation p |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (label, kind, unit, delta, _) in QUANTITIES.items():
        x, y = _values(a, name), _values(b, name)
        if kind == "share":
            cells = [proportion(int(v.sum()), len(v)) for v in (x, y)]
            d = share_difference(int(x.sum()), len(x), int(y.sum()), len(y), delta)
        else:
            cells = [median_text(v[np.isfinite(v)], unit) for v in (x, y)]
            d = median_difference(x[np.isfinite(x)], y[np.isfinite(y)], delta, resampler())
        reps = [per_repetition_values(v, _repetitions(agents), kind) for v, agents in ((x, a), (y, b))]
        lines.append(table_row(label, cells, d, reps))
    return "\n".join(lines)


#: The two verdicts the traits are read against: name -> whether an agent passes it.
VERDICTS = {
    "steerable": lambda a: a.steerable,
    "turns both ways": lambda a: a.turns_both_ways,
}


def traits(agents: list[Agent], verdict: str = "steerable") -> list[tuple[str, float, float, float, float]]:
    """Each of the nine measures: the medians of the agents that pass ``verdict`` (``VERDICTS``) and the
    others (all arms), the Mann-Whitney p and Holm's p across the nine: which traits those bodies share."""
    passes = VERDICTS[verdict]
    yes = [a for a in agents if passes(a)]
    no = [a for a in agents if not passes(a)]
    found = []
    for name in PAPER_MEASURES:
        x, y = np.array([a.measures[name] for a in yes]), np.array([a.measures[name] for a in no])
        p = stats.mannwhitneyu(x, y).pvalue if len(x) and len(y) and np.ptp(np.r_[x, y]) > 0 else math.nan
        median = [float(np.median(v)) if len(v) else math.nan for v in (x, y)]
        found.append((name, *median, float(p)))
    p = np.array([row[3] for row in found])
    adjusted = np.full_like(p, math.nan)
    adjusted[np.isfinite(p)] = holm(p[np.isfinite(p)])
    return [(*row, float(q)) for row, q in zip(found, adjusted, strict=True)]


#: goto-eval's directions (of 8) an agent reaches to count as arriving (the goal's share).
ARRIVES = 6


def turns_and_arriving(agents: list[Agent]) -> dict[str, float]:
    """The smaller turn each way, min(O, B) of the mean rates (``ordered_sides``, deg/s), of the agents
    that reach >= ``ARRIVES`` of 8 directions against the others' (medians, the Mann-Whitney p) and its
    Spearman rho with the directions reached: over the agents with rates."""
    rated = [a for a in agents if all(map(math.isfinite, a.rates))]
    found = [(ordered_sides(a.rates[2], a.rates[1], a.rates[0]), a.successes) for a in rated]
    turns = np.array([t for t, _ in found])
    reached = np.array([n for _, n in found])
    yes, no = turns[reached >= ARRIVES], turns[reached < ARRIVES]
    if not (len(yes) and len(no)):
        return {"arriving": len(yes), "others": len(no)}
    rho, rho_p = stats.spearmanr(turns, reached)
    return {
        "arriving": len(yes),
        "others": len(no),
        "median_arriving": float(np.median(yes)),
        "median_others": float(np.median(no)),
        "p": float(stats.mannwhitneyu(yes, no).pvalue),
        "rho": float(rho),
        "rho_p": float(rho_p),
    }


def _rates_text(rates: tuple[float, float, float]) -> str:
    """ ", rates -g/0/+g a/b/c deg/s (O o, B b)": the ordering score O and its form on both sides B of
    the mean rates (``morphevo.evolve.fitness``); empty when there are none."""
    if not all(map(math.isfinite, rates)):
        return ""
    right, zero, left = rates
    return (
        f", rates -g/0/+g {right:.1f}/{zero:.1f}/{left:.1f} deg/s "
        f"(O {ordering(left, zero, right):.1f}, B {sides(left, zero, right):.1f})"
    )


def analyse(dbs: Sequence[str], as_json: bool) -> None:
    """Each studied arm's agents (pooled over the stores ``dbs``, one seed each), each other arm against
    its control (when studied), and the traits of the agents that pass either verdict, of all of them
    (``distinct``: each genome of a seed once)."""
    arms: dict[str, list[Agent]] = {}
    for db in dbs:
        for arm in ARMS:
            agents = load_arm(db, arm)
            if agents is None:
                continue
            twice = {a.seed for a in agents} & {a.seed for a in arms.get(arm, [])}
            if twice:
                raise MorphevoError(f"{db}: the {arm} arm of seed {min(twice)} is in an earlier store too")
            arms.setdefault(arm, []).extend(agents)
    missing = [arm for arm in ARMS if arm not in arms]
    if missing:  # beside the JSON document, not in it
        print(f"not studied yet: {', '.join(missing)}", file=sys.stderr if as_json else sys.stdout)
    if not arms:
        return
    everyone = [agent for agents in arms.values() for agent in agents]
    cost = {
        arm: {"simulated_s_per_evaluation": settings(arm).simulated_seconds_per_evaluation} for arm in arms
    }
    once = distinct(everyone)
    found_traits = {verdict: traits(once, verdict) for verdict in VERDICTS}
    turns = turns_and_arriving(once)
    if as_json:
        data = {arm: [vars(agent) for agent in agents] for arm, agents in arms.items()}
        document = {"agents": data, "cost": cost, "traits": found_traits, "turns": turns}
        print(json.dumps(document, indent=2, default=str))
        return
    arm_seeds = {arm: sorted({a.seed for a in agents}) for arm, agents in arms.items()}
    say(f"common: {COMMON}, seeds {arm_seeds}, {AGENTS} agents per arm, fresh replicates 1..{FRESH}")
    for arm, agents in arms.items():
        verdicts = {str(v): sum(x.verdict == v for x in agents) for v in (*SteeringVerdict, "failed")}
        commands = {str(v): sum(x.commands == v for x in agents) for v in (*CommandVerdict, "failed")}
        say(
            f"{arm}: {len(agents)} agents; verdicts {verdicts}; command verdicts {commands}; cost {cost[arm]}"
        )
        for agent in agents:
            say(
                f"  robot {agent.id} (seed {agent.seed}, repetition {agent.repetition}): {agent.verdict}, "
                f"{agent.commands}, "
                f"goto {agent.successes}/8 (open loop {agent.baseline}/8), D {agent.distance:.2f} m"
                + _rates_text(agent.rates)
            )
    for arm in [arm for arm in arms if arm != "displacement"]:
        control = CONTROLS.get(arm, "displacement")
        if control in arms:
            say("\n" + table(arms[control], arms[arm], (control, arm)))
    for verdict, rows in found_traits.items():
        header = (
            f"\nthe nine measures of the {len(once)} distinct genomes, agents {verdict} against the others "
            "(Mann-Whitney, Holm across the nine)"
        )
        if all(math.isnan(row[3]) for row in rows):
            say(header + ": no comparison (a group is empty, or no measure varies)")
            continue
        say(header + ":")
        for name, yes, no, p, q in rows:
            say(f"  {name:24s} median {yes:.3f} vs {no:.3f}  p {p:.3f}  Holm p {q:.3f}")
    say(
        "\nthe smaller turn each way, min(O, B) of the mean rates, of the "
        f"{turns['arriving']} distinct agents reaching >= {ARRIVES} of 8 against the {turns['others']} others"
        + (
            f": median {turns['median_arriving']:.1f} vs {turns['median_others']:.1f} deg/s, Mann-Whitney"
            f" p {turns['p']:.2g}; Spearman rho with the directions reached {turns['rho']:.2f}"
            f" (p {turns['rho_p']:.2g})"
            if "p" in turns
            else ": no comparison (a group is empty)"
        )
    )


def fresh_score(s: EvolutionSettings, genome: dict, seed: int) -> float:
    """The fitness of ``genome`` under ``s`` in an experiment of ``seed`` (simulated, not stored)."""
    fitness = s.fitness_function(seed)
    return evaluate_genome(genome, s.physics, s.duration, s.dynamics, fitness, s.body).fitness


def winners(db: str, workers: int) -> None:
    """Each evolved arm's best individual per repetition: stored F against F under ``WINNER_SEEDS``."""
    store = open_store(db)
    try:
        with store.session() as session, ProcessPoolExecutor(workers) as pool:
            for arm in EVOLVED_ARMS:
                s = settings(arm)
                try:
                    members = repetition_bests(session, find_experiment(session, s.name).id)
                except MorphevoError:
                    continue  # an arm not evolved in this store
                for r, member in enumerate(members):
                    best = member.individual
                    fresh = list(pool.map(partial(fresh_score, s, best.genome), WINNER_SEEDS))
                    say(
                        f"{arm} repetition {r}: best {best.id} (born generation {best.generation.index}) "
                        f"F {member.fitness:.3f} (mean of {member.scores} score(s)), under {len(fresh)} "
                        f"other seeds mean {np.mean(fresh):.3f} [{min(fresh):.3f}, {max(fresh):.3f}]"
                    )
    finally:
        store.close()


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=("evolve", "study", "all", "analyse", "winners"))
    parser.add_argument("arm", nargs="?", choices=ARMS, help="the arm of evolve, study")
    parser.add_argument(
        "--db",
        nargs="+",
        default=["runs/targeted-comparison.sqlite"],
        help="the store (analyse: one or more, one seed each, their arms' agents pooled)",
    )
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seed", type=int, default=SEED, help=f"the evolutions' seed (default {SEED})")
    args = parser.parse_args(argv)
    if args.step in ("evolve", "study") and args.arm is None:
        parser.error(f"{args.step} needs an arm ({', '.join(ARMS)})")
    if args.step not in ("evolve", "study") and args.arm is not None:
        parser.error(f"{args.step} takes no arm (all runs every arm; evolve, then study, runs one)")
    if args.step != "analyse" and len(args.db) > 1:
        parser.error(f"{args.step} takes one store (only analyse pools several)")
    dbs, args.db = args.db, args.db[0]
    Path(args.db).parent.mkdir(parents=True, exist_ok=True)
    try:
        if args.step == "winners":
            winners(args.db, args.workers)
        else:
            run_step(args, ARMS, partial(evolve, seed=args.seed), study, lambda _, js: analyse(dbs, js))
    except MorphevoError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
