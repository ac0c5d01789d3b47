"""Steering runs (docs/paper-notes.md section 9): each chosen agent re-simulated with each gain, K times.

The sensory signal s (paper Eq. 3, scaled by the gain) enters the oscillator of hinge ``input_hinge``
(depth-first order; 0 is "the first joint attached to the core") through Eq. 2 (or the authors' map,
``dynamics``), or, with ``input_hinge`` ``EVOLVED_CHANNEL``, every oscillator with the weight of the
agent's evolved sensory channel (docs/cpg.md, "Sensory channel"). Agents are developed as their
experiment made them (``EvolutionSettings.develop``: a fixed body, the sensory limit). Replicate 0 is the
paper's unperturbed run; replicate r >= 1 starts the CPG a seeded 1e-3 step off
(``morphevo.brain.perturb``), the same step at every gain. A run is identified by its individual, gain,
replicate and ``SteeringSetup`` (input hinge, dynamics, physics, duration); one already stored is not run
again, so an interrupted ``run_steering`` resumes where it stopped and stores the very rows (ids
included) an uninterrupted one does: runs are committed one by one, in a fixed order (agent by rank,
replicate, gain as given). The runs of one body go through ``sim.batch.iter_batch`` (threads).

A run that fails (diverging physics, a brain that blows up, a genome that cannot develop) is stored with
fitness 0 and its reason, reported as failed whenever it is asked for again, and run again only with
``retry_failed`` (its row updated in place). A body without hinges cannot receive the input and is
skipped with a note.

``export_runs`` writes stored runs as a trajectory folder in the published layout
(``morphevo.analysis.trajectories``), so our runs and the paper's go through one analysis.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sqlalchemy import ColumnElement, select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo.analysis.trajectories import FILE_SUFFIX, run_file_name, write_trajectory
from morphevo.body.body import Body
from morphevo.body.measures import PAPER_MEASURES
from morphevo.brain.cpg import DYNAMICS, CpgBrain
from morphevo.brain.perturb import replicate_brain
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.evolve.settings import EvolutionSettings
from morphevo.limits import (
    MAX_GAIN,
    MAX_GAINS,
    MAX_REPLICATES,
    MAX_STEERING_RUNS,
    check_at_most,
    check_count,
    check_duration,
    check_magnitude,
)
from morphevo.physics import SAMPLE_RATE, recorded_physics
from morphevo.sim.batch import check_threads, iter_batch
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.steering.choose import chosen_agents
from morphevo.store.db import Store, find_experiment
from morphevo.store.migrate import LEGACY_DYNAMICS
from morphevo.store.schema import ChosenAgent, Experiment, SteeringRun

#: The paper's gains: negative, none, positive (the "division by 20" with a sign).
DEFAULT_GAINS: tuple[float, ...] = (-0.05, 0.0, 0.05)
#: Simulated seconds of a steering run, as in the paper.
DEFAULT_DURATION = 30.0
#: Longest failure reason kept.
MAX_REASON = 1000
#: A run within a setup: (individual id, gain, replicate).
RunKey = tuple[int, float, int]
#: The ``input_hinge`` of a setup (and of a stored run) whose s enters through the agent's evolved
#: sensory channel instead of one hinge.
EVOLVED_CHANNEL = -1


def experiment_settings(experiment: Experiment) -> EvolutionSettings:
    """The settings an experiment evolved with (those a store made before a setting existed take its
    default)."""
    return EvolutionSettings.from_dict(experiment.settings, f"experiment {experiment.name!r}")


def experiment_dynamics(experiment: Experiment) -> str:
    """The CPG dynamics an experiment evolved with: its settings' ``dynamics``, "continuous" when absent
    (stores made before the option existed)."""
    return experiment.settings.get("dynamics", "continuous")


def default_input(experiment: Experiment) -> int:
    """Where s enters unless told: ``EVOLVED_CHANNEL`` for an experiment that evolved its channel, else
    the paper's hinge 0."""
    return EVOLVED_CHANNEL if experiment.settings.get("channel") == "evolved" else 0


def describe_input(input_hinge: int) -> str:
    """``input hinge 3``, or ``the evolved channel``."""
    return "the evolved channel" if input_hinge == EVOLVED_CHANNEL else f"input hinge {input_hinge}"


def input_label(input_hinge: int) -> int | str:
    """A table cell for where s enters: the hinge, or ``evolved channel``."""
    return "evolved channel" if input_hinge == EVOLVED_CHANNEL else input_hinge


@dataclass(frozen=True)
class SteeringSetup:
    """What decides a steering run besides the individual, the gain and the replicate: where s enters,
    the physics preset, the simulated seconds and the CPG dynamics (``DYNAMICS``, or
    ``LEGACY_DYNAMICS`` for the runs of a migrated store)."""

    input_hinge: int = 0
    physics: str = "paper"
    duration: float = DEFAULT_DURATION
    dynamics: str = "continuous"

    def __post_init__(self) -> None:
        hinge = self.input_hinge
        if isinstance(hinge, bool) or not isinstance(hinge, int) or hinge < EVOLVED_CHANNEL:
            raise MorphevoError(
                f"input hinge must be a hinge index >= 0 (or the evolved channel), not {hinge!r}"
            )
        object.__setattr__(self, "physics", recorded_physics(self.physics))
        periods = self.duration * SAMPLE_RATE
        if not (math.isfinite(periods) and periods >= 1 - 1e-9 and abs(periods - round(periods)) < 1e-6):
            raise MorphevoError(
                f"duration {self.duration!r} s is not a positive multiple of {1 / SAMPLE_RATE:g} s"
            )
        object.__setattr__(self, "duration", float(self.duration))
        if self.dynamics not in (*DYNAMICS, LEGACY_DYNAMICS):
            raise MorphevoError(f"unknown CPG dynamics {self.dynamics!r} (known: {', '.join(DYNAMICS)})")

    def matches(self) -> ColumnElement[bool]:
        """The SQL condition selecting the steering runs of this setup."""
        return (
            (SteeringRun.input_hinge == self.input_hinge)
            & (SteeringRun.dynamics == self.dynamics)
            & (SteeringRun.physics == self.physics)
            & (SteeringRun.duration == self.duration)
        )

    def describe(self) -> str:
        """A one-line description, e.g. ``input hinge 0, dynamics 'continuous', physics 'paper', 30 s``."""
        return (
            f"{describe_input(self.input_hinge)}, dynamics {self.dynamics!r}, physics {self.physics!r}, "
            f"{self.duration:g} s"
        )


@dataclass(frozen=True)
class Export:
    """A written trajectory folder: the robots (individual ids) in it, its files, and who was left out."""

    folder: Path
    robots: list[int]
    files: list[Path]
    notes: list[str]


@dataclass
class SteeringSummary:
    """What ``run_steering`` did: runs simulated now (``retried`` of them failed before), runs found
    stored, every failed run of the request (new or stored: ``failed_before`` of them were stored failed
    and not run again), and notes."""

    experiment: str
    setup: SteeringSetup
    gains: tuple[float, ...]
    replicates: int = 1
    ran: int = 0
    already_stored: int = 0
    retried: int = 0
    failed_before: int = 0
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    export: Export | None = None


@dataclass(frozen=True)
class Agent:
    """A chosen agent's phenotype (developed with the setup's dynamics), or why it has none."""

    chosen: ChosenAgent
    body: Body | None
    brain: CpgBrain | None
    problem: str | None


def check_gains(gains: Sequence[float]) -> tuple[float, ...]:
    """The gains as floats (-0.0 as 0.0), in the order given; ``MorphevoError`` for none, a value that is
    not a finite number or beyond ``limits.MAX_GAIN``, or one given twice."""
    values = []
    for gain in gains:
        try:
            value = float(gain) + 0.0
        except (TypeError, ValueError):
            raise MorphevoError(f"gain {gain!r} is not a number") from None
        if not math.isfinite(value):
            raise MorphevoError(f"gain {gain!r} is not finite")
        check_magnitude("gain", value, MAX_GAIN)
        if value in values:
            raise MorphevoError(f"gain {value:g} is given twice")
        values.append(value)
    if not values:
        raise MorphevoError("no gains given (the paper's: -0.05 0 0.05)")
    return tuple(values)


def check_request(gains: Sequence[float], replicates: int) -> tuple[float, ...]:
    """The gains of a steering request (``check_gains``, at most ``limits.MAX_GAINS``, 0 among them: the
    analysis compares every steered run with the run without input); ``MorphevoError`` also for a
    replicate count that is not a whole number in 1..``limits.MAX_REPLICATES``."""
    values = check_gains(gains)
    check_at_most("the number of gains", len(values), MAX_GAINS)
    if 0.0 not in values:
        raise MorphevoError(
            f"the gains {' '.join(f'{g:g}' for g in values)} lack 0: the analysis compares every steered "
            "run with the run without input"
        )
    check_count("replicates", replicates, MAX_REPLICATES)
    return values


def check_new_runs(setup: SteeringSetup) -> None:
    """Refuse a setup new runs cannot have: a legacy dynamics label or a duration above the limit."""
    if setup.dynamics not in DYNAMICS:
        raise MorphevoError(
            f"dynamics {setup.dynamics!r} labels the runs of an older morphevo (kept as they were); new "
            f"runs use one of: {', '.join(DYNAMICS)}"
        )
    check_duration(setup.duration)


def new_runs_setup(
    experiment: Experiment,
    input_hinge: int | None,
    physics: str | None,
    duration: float,
    dynamics: str | None,
) -> SteeringSetup:
    """The setup of new runs of ``experiment`` (``input_hinge``, ``physics`` and ``dynamics`` None: the
    experiment's, ``default_input`` for the input), checked as ``check_new_runs`` does."""
    setup = SteeringSetup(
        default_input(experiment) if input_hinge is None else input_hinge,
        physics or experiment.settings.get("physics", "paper"),
        duration,
        dynamics or experiment_dynamics(experiment),
    )
    check_new_runs(setup)
    return setup


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"[:MAX_REASON]


def _phenotype(chosen: ChosenAgent, settings: EvolutionSettings, dynamics: str) -> Agent:
    try:
        body, brain = settings.develop(chosen.individual.genome, dynamics)
    except Exception as exc:
        return Agent(chosen, None, None, f"cannot develop the genome: {_reason(exc)}")
    return Agent(chosen, body, brain, None)


def steerable_agents(
    session: Session, experiment: Experiment, setup: SteeringSetup
) -> tuple[list[Agent], list[str]]:
    """The chosen agents that can be steered, and a note for each body without hinges.

    ``MorphevoError`` when there is no choice yet, a body with hinges lacks ``setup.input_hinge``, or
    the setup's input is the evolved channel and the experiment has none.
    """
    chosen = chosen_agents(session, experiment.id)
    if not chosen:
        raise MorphevoError(
            f"experiment {experiment.name!r} has no chosen agents: run "
            f"`morphevo select --experiment {experiment.name}` first"
        )
    settings = experiment_settings(experiment)
    if setup.input_hinge == EVOLVED_CHANNEL and settings.channel != "evolved":
        raise MorphevoError(
            f"experiment {experiment.name!r} did not evolve a sensory channel (its channel is "
            f"{settings.channel!r}): give an input hinge"
        )
    agents, notes, lacking = [], [], []
    for agent in (_phenotype(c, settings, setup.dynamics) for c in chosen):
        hinges = None if agent.body is None else len(agent.body.hinges)
        if hinges == 0:
            notes.append(
                f"individual {agent.chosen.individual_id} skipped: its body has no hinge, so nothing can "
                "receive the sensory input"
            )
        elif hinges is not None and setup.input_hinge >= hinges:
            lacking.append(f"{agent.chosen.individual_id} ({hinges} hinge{'s' if hinges > 1 else ''})")
        else:
            agents.append(agent)
    if lacking:
        raise MorphevoError(
            f"input hinge {setup.input_hinge} does not exist in the bodies of individual(s) "
            f"{', '.join(lacking)} (hinges are numbered from 0 in depth-first order)"
        )
    return agents, notes


def stored_replicates(
    session: Session, individual_ids: Sequence[int], setup: SteeringSetup
) -> dict[RunKey, SteeringRun]:
    """The stored runs of these individuals under ``setup``, keyed by (individual id, gain, replicate)."""
    query = select(SteeringRun).where(SteeringRun.individual_id.in_(individual_ids), setup.matches())
    return {(run.individual_id, run.gain + 0.0, run.replicate): run for run in session.scalars(query)}


def stored_runs(
    session: Session, individual_ids: Sequence[int], setup: SteeringSetup
) -> dict[tuple[int, float], SteeringRun]:
    """The stored unperturbed runs (replicate 0, the paper's) of these individuals under ``setup``, keyed
    by (individual id, gain)."""
    runs = stored_replicates(session, individual_ids, setup)
    return {(individual, gain): run for (individual, gain, replicate), run in runs.items() if replicate == 0}


def with_input(brain: CpgBrain, input_hinge: int) -> CpgBrain:
    """``brain`` with s entering ``input_hinge`` (the paper's channel), or through its own evolved
    channel for ``EVOLVED_CHANNEL``."""
    if input_hinge == EVOLVED_CHANNEL:
        if brain.input_weights is None:
            raise MorphevoError("this brain has no evolved sensory channel: give an input hinge")
        return brain
    return dataclasses.replace(brain, input_hinge=input_hinge, input_weights=None)


def run_brain(
    brain: CpgBrain, seed: int, individual_id: int, gain: float, replicate: int, input_hinge: int
) -> CpgBrain:
    """The brain of one run: ``brain`` perturbed for the replicate (``replicate_brain``), with s of
    ``gain`` entering ``input_hinge`` (``with_input``)."""
    perturbed = replicate_brain(with_input(brain, input_hinge), seed, individual_id, replicate)
    return dataclasses.replace(perturbed, sensory_gain=gain)


@dataclass(frozen=True)
class PlannedRun:
    """A run to simulate: its setup, gain and replicate, and the id of the failed row it replaces."""

    setup: SteeringSetup
    gain: float
    replicate: int
    replaces: int | None = None


def _simulator(agent: Agent, setup: SteeringSetup) -> Simulator | str:
    """The agent's MuJoCo model, built once for all its runs, or why it cannot be."""
    if agent.body is None:
        assert agent.problem is not None
        return agent.problem
    try:
        return Simulator(agent.body, setup.physics)
    except Exception as exc:
        return f"cannot build the MuJoCo model: {_reason(exc)}"


def _outcomes(
    agent: Agent, planned: Sequence[PlannedRun], seed: int, threads: int | None
) -> Iterator[Trajectory | str]:
    """Each run's trajectory or failure reason, in order, as soon as it is known."""
    model = _simulator(agent, planned[0].setup)
    if isinstance(model, str):
        yield from (model for _ in planned)
        return
    assert agent.brain is not None
    individual = agent.chosen.individual_id
    brains = [
        run_brain(agent.brain, seed, individual, p.gain, p.replicate, p.setup.input_hinge) for p in planned
    ]
    for outcome in iter_batch(model, brains, planned[0].setup.duration, threads):
        yield _reason(outcome) if isinstance(outcome, EvaluationError) else outcome


def steer_agent(
    store: Store, agent: Agent, planned: Sequence[PlannedRun], seed: int, threads: int | None = None
) -> Iterator[SteeringRun]:
    """Simulate the runs of one agent (setups that differ at most in the input hinge) on one model in
    ``iter_batch`` and commit each, in order, as soon as it is done; yield each stored row.

    ``seed`` is the experiment's (it seeds the replicates' perturbations). A run that replaces a failed
    row updates that row (its id stays).
    """
    if not planned:
        return
    first = planned[0].setup
    if any(dataclasses.replace(p.setup, input_hinge=first.input_hinge) != first for p in planned):
        raise MorphevoError("the runs of one batch must share their dynamics, physics and duration")
    for plan, outcome in zip(planned, _outcomes(agent, planned, seed, threads), strict=True):
        with store.transaction() as session:
            if plan.replaces is not None:
                run = session.get_one(SteeringRun, plan.replaces)
            else:
                run = SteeringRun(
                    chosen_agent_id=agent.chosen.id,
                    individual_id=agent.chosen.individual_id,
                    gain=plan.gain,
                    input_hinge=plan.setup.input_hinge,
                    dynamics=plan.setup.dynamics,
                    physics=plan.setup.physics,
                    duration=plan.setup.duration,
                    replicate=plan.replicate,
                )
            _fill(run, outcome)
            session.add(run)
        yield run


def _fill(run: SteeringRun, outcome: Trajectory | str) -> None:
    """Put a run's trajectory and fitness (paper Eq. 4), or its failure and fitness 0, into its row."""
    failed = isinstance(outcome, str)
    for name in ("t", "x", "y", "z", "heading", "tick_t", "s"):
        setattr(run, name, None if failed else getattr(outcome, name))
    run.fitness = 0.0 if failed else outcome.fitness
    run.failure = outcome if failed else None


def _describe(run: SteeringRun) -> str:
    """``individual 3, gain 0.05`` (and ``, replicate 2`` where that is not 0)."""
    return f"individual {run.individual_id}, gain {_label(run.gain, run.replicate)}"


def _plan(
    agent: Agent,
    done: dict[RunKey, SteeringRun],
    setup: SteeringSetup,
    gains: Sequence[float],
    replicates: int,
    retry_failed: bool,
    summary: SteeringSummary,
) -> list[PlannedRun]:
    """The agent's runs not stored yet (and the failed ones with ``retry_failed``), replicate by replicate
    and gain by gain; counts the others in ``summary``."""
    planned = []
    for replicate in range(replicates):
        for gain in gains:
            run = done.get((agent.chosen.individual_id, gain, replicate))
            if run is None or (retry_failed and run.failure):
                planned.append(PlannedRun(setup, gain, replicate, None if run is None else run.id))
                summary.retried += run is not None
                continue
            summary.already_stored += 1
            if run.failure:
                summary.failed_before += 1
                summary.failures.append(f"{_describe(run)}: {run.failure}")
    return planned


def check_export_folder(folder: Path, expected: set[str]) -> None:
    """Refuse an export folder that is a file, lies under a file or in a folder that cannot be written,
    or holds trajectory files this export would not overwrite (they would mix in)."""
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        where = "is" if existing == folder else f"lies under {existing}, which is"
        raise MorphevoError(f"cannot export to {folder}: it {where} a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise MorphevoError(f"cannot export to {folder}: {existing} is not writable")
    if existing == folder:
        foreign = sorted(p.name for p in folder.glob(f"*{FILE_SUFFIX}") if p.name not in expected)
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise MorphevoError(
                f"{folder} already holds other trajectory files ({shown}); export into an empty folder"
            )


def run_steering(
    store: Store,
    experiment: int | str,
    gains: Sequence[float] = DEFAULT_GAINS,
    *,
    replicates: int = 1,
    input_hinge: int | None = None,
    dynamics: str | None = None,
    physics: str | None = None,
    duration: float = DEFAULT_DURATION,
    export: str | Path | None = None,
    retry_failed: bool = False,
    threads: int | None = None,
    progress: bool = False,
) -> SteeringSummary:
    """Run every chosen agent of ``experiment`` with every gain in replicates 0..``replicates``-1,
    skipping runs already stored (and failed ones unless ``retry_failed``).

    ``input_hinge``, ``dynamics`` and ``physics`` None take the experiment's own (``default_input``:
    its evolved channel, else hinge 0). Each body's runs go through
    ``iter_batch`` with ``threads`` (default one per core). With ``export``, the runs of these gains and
    replicates are then written as a trajectory folder there (see ``export_runs``). All input is checked
    before the first run: bad input raises ``MorphevoError`` and writes nothing.
    """
    values = check_request(gains, replicates)
    check_threads(threads)
    with store.session() as session:
        found = find_experiment(session, experiment)
        setup = new_runs_setup(found, input_hinge, physics, duration, dynamics)
        agents, notes = steerable_agents(session, found, setup)
        runs = len(agents) * len(values) * replicates
        check_at_most("steering runs (agents x gains x replicates)", runs, MAX_STEERING_RUNS)
        done = stored_replicates(session, [a.chosen.individual_id for a in agents], setup)
    if export is not None:
        ids = [str(a.chosen.individual_id) for a in agents]
        check_export_folder(
            Path(export), {run_file_name(i, g, r) for i in ids for g in values for r in range(replicates)}
        )
    summary = SteeringSummary(found.name, setup, values, replicates, notes=notes)
    plan = [(agent, _plan(agent, done, setup, values, replicates, retry_failed, summary)) for agent in agents]
    _relink(store, agents, done)
    total = sum(len(planned) for _, planned in plan)
    with tqdm(total=total, unit="run", desc=f"steer {found.name}", disable=not progress) as bar:
        for agent, planned in plan:
            for run in steer_agent(store, agent, planned, found.seed, threads):
                if run.failure:
                    summary.failures.append(f"{_describe(run)}: {run.failure}")
                summary.ran += 1
                bar.update()
    if export is not None:
        with store.session() as session:
            summary.export = export_runs(session, found.id, setup, values, export, replicates)
    return summary


def _relink(store: Store, agents: list[Agent], done: dict[RunKey, SteeringRun]) -> None:
    """Link stored runs left without a chosen agent (by ``--replace``) to the agent now chosen."""
    agent_of = {a.chosen.individual_id: a.chosen.id for a in agents}
    orphans = [run.id for run in done.values() if run.chosen_agent_id is None]
    if not orphans:
        return
    with store.transaction() as session:
        for run in session.scalars(select(SteeringRun).where(SteeringRun.id.in_(orphans))):
            run.chosen_agent_id = agent_of[run.individual_id]


def export_runs(
    session: Session,
    experiment_id: int,
    setup: SteeringSetup,
    gains: Sequence[float],
    folder: str | Path,
    replicates: int = 1,
) -> Export:
    """Write the stored runs of the chosen agents under ``setup`` as a trajectory folder.

    One file per robot (its individual id), gain and replicate 0..``replicates``-1, with ``t``, ``x``,
    ``y``, ``heading``, ``s`` (the per-tick s at each 5 Hz sample: that of the latest tick at or before
    it) and the robot's nine measures. A robot lacking a successful run for one of ``gains`` in one of
    the replicates is left out whole, with a note, so that every robot of the folder has every run.
    """
    folder = Path(folder)
    chosen = chosen_agents(session, experiment_id)
    runs = stored_replicates(session, [c.individual_id for c in chosen], setup)
    robots, files, notes = [], [], []
    for agent in chosen:
        keys = [(gain, r) for r in range(replicates) for gain in gains]
        own = {key: runs.get((agent.individual_id, *key)) for key in keys}
        missing = [_label(*key) for key, run in own.items() if run is None]
        failed = [f"{_label(*key)} ({run.failure})" for key, run in own.items() if run and run.failure]
        if len(missing) == len(keys):
            problems = ["no run stored"]
        else:
            problems = [f"no run stored for gain(s) {', '.join(missing)}"] if missing else []
        problems += [f"failed at gain(s) {', '.join(failed)}"] if failed else []
        if problems:
            notes.append(f"individual {agent.individual_id} left out: {'; '.join(problems)}")
            continue
        measures = {name: agent.individual.measures[name] for name in PAPER_MEASURES}
        files += [_write(folder, agent.individual_id, run, measures) for run in own.values()]
        robots.append(agent.individual_id)
    return Export(folder, robots, files, notes)


def _label(gain: float, replicate: int) -> str:
    """A gain, with its replicate where that is not 0: ``0.05`` or ``0.05 (replicate 3)``."""
    return f"{gain:g}" + (f" (replicate {replicate})" if replicate else "")


def trajectory(run: SteeringRun) -> Trajectory:
    """The simulator's ``Trajectory`` of a successful stored run."""
    if run.failure is not None or run.t is None:
        raise MorphevoError(f"steering run {run.id} failed, it has no trajectory: {run.failure}")
    theta = np.degrees(np.arctan2(run.y, run.x))
    return Trajectory(run.t, run.x, run.y, run.z, run.heading, theta, run.tick_t, run.s)


def _write(folder: Path, robot_id: int, run: SteeringRun, measures: dict[str, float]) -> Path:
    """One run as a file of the published layout."""
    return write_trajectory(folder, robot_id, run.gain, trajectory(run), measures, run.replicate)
