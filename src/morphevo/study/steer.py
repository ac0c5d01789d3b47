"""Steering runs (paper-notes section 9): every chosen agent re-simulated with each sensory gain.

The sensory signal s (paper Eq. 3, scaled by the gain) enters the oscillator of hinge ``input_hinge``
(depth-first order; 0 is "the first joint attached to the core") through Eq. 2. A run is identified by
its individual, gain and ``SteeringSetup`` (input hinge, physics, duration); one already stored is never
run again, so an interrupted ``run_steering`` resumes where it stopped. Each run is committed on its
own. A run that fails (diverging physics, a brain that blows up, a genome that cannot develop) is stored
with fitness 0 and its reason; a body without hinges cannot receive the input and is skipped with a note.

``export_runs`` writes stored runs as a trajectory folder in the published layout
(``morphevo.study.trajectories``), so our runs and the paper's go through one analysis.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sqlalchemy import ColumnElement, select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo.body.body import Body
from morphevo.body.measures import PAPER_MEASURES
from morphevo.brain.cpg import CpgBrain
from morphevo.errors import MorphevoError
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.physics import SAMPLE_RATE, physics_settings
from morphevo.sim.simulate import Simulator
from morphevo.sim.trajectory import Trajectory
from morphevo.store.db import Store, find_experiment
from morphevo.store.schema import ChosenAgent, Experiment, SteeringRun
from morphevo.study.choose import chosen_agents
from morphevo.study.trajectories import FILE_SUFFIX, run_file_name, write_run

#: The paper's gains: negative, none, positive (the "division by 20" with a sign).
DEFAULT_GAINS: tuple[float, ...] = (-0.05, 0.0, 0.05)
#: Simulated seconds of a steering run, as in the paper.
DEFAULT_DURATION = 30.0
#: Longest failure reason kept.
MAX_REASON = 1000


@dataclass(frozen=True)
class SteeringSetup:
    """What decides a steering run besides the individual and the gain: where s enters, the physics
    preset and the simulated seconds."""

    input_hinge: int = 0
    physics: str = "paper"
    duration: float = DEFAULT_DURATION

    def __post_init__(self) -> None:
        hinge = self.input_hinge
        if isinstance(hinge, bool) or not isinstance(hinge, int) or hinge < 0:
            raise MorphevoError(f"input hinge must be a hinge index >= 0, not {hinge!r}")
        physics_settings(self.physics)
        periods = self.duration * SAMPLE_RATE
        if not (math.isfinite(periods) and periods >= 1 - 1e-9 and abs(periods - round(periods)) < 1e-6):
            raise MorphevoError(
                f"duration {self.duration!r} s is not a positive multiple of {1 / SAMPLE_RATE:g} s"
            )
        object.__setattr__(self, "duration", float(self.duration))

    def matches(self) -> ColumnElement[bool]:
        """The SQL condition selecting the steering runs of this setup."""
        return (
            (SteeringRun.input_hinge == self.input_hinge)
            & (SteeringRun.physics == self.physics)
            & (SteeringRun.duration == self.duration)
        )

    def describe(self) -> str:
        """A one-line description, e.g. ``input hinge 0, physics 'paper', 30 s``."""
        return f"input hinge {self.input_hinge}, physics {self.physics!r}, {self.duration:g} s"


@dataclass(frozen=True)
class Export:
    """A written trajectory folder: the robots (individual ids) in it, its files, and who was left out."""

    folder: Path
    robots: list[int]
    files: list[Path]
    notes: list[str]


@dataclass
class SteeringSummary:
    """What ``run_steering`` did: runs simulated now, runs found stored, failures and notes."""

    experiment: str
    setup: SteeringSetup
    gains: tuple[float, ...]
    ran: int = 0
    already_stored: int = 0
    failures: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    export: Export | None = None


@dataclass(frozen=True)
class _Agent:
    """A chosen agent's phenotype, or why it has none."""

    chosen: ChosenAgent
    body: Body | None
    brain: CpgBrain | None
    problem: str | None


def check_gains(gains: Sequence[float]) -> tuple[float, ...]:
    """The gains as floats (-0.0 as 0.0), in the order given; ``MorphevoError`` for none, a value that is
    not a finite number, or one given twice."""
    values = []
    for gain in gains:
        try:
            value = float(gain) + 0.0
        except (TypeError, ValueError):
            raise MorphevoError(f"gain {gain!r} is not a number") from None
        if not math.isfinite(value):
            raise MorphevoError(f"gain {gain!r} is not finite")
        if value in values:
            raise MorphevoError(f"gain {value:g} is given twice")
        values.append(value)
    if not values:
        raise MorphevoError("no gains given (the paper's: -0.05 0 0.05)")
    return tuple(values)


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"[:MAX_REASON]


def _phenotype(chosen: ChosenAgent) -> _Agent:
    try:
        body, brain = develop(genome_from_dict(chosen.individual.genome))
    except Exception as exc:
        return _Agent(chosen, None, None, f"cannot develop the genome: {_reason(exc)}")
    return _Agent(chosen, body, brain, None)


def _agents(session: Session, experiment: Experiment, setup: SteeringSetup) -> tuple[list[_Agent], list[str]]:
    """The chosen agents that can be steered, and a note for each body without hinges.

    ``MorphevoError`` when there is no choice yet or a body with hinges lacks ``setup.input_hinge``.
    """
    chosen = chosen_agents(session, experiment.id)
    if not chosen:
        raise MorphevoError(
            f"experiment {experiment.name!r} has no chosen agents: run "
            f"`morphevo select --experiment {experiment.name}` first"
        )
    agents, notes, lacking = [], [], []
    for agent in map(_phenotype, chosen):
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


def stored_runs(
    session: Session, individual_ids: Sequence[int], setup: SteeringSetup
) -> dict[tuple[int, float], SteeringRun]:
    """The stored runs of these individuals under ``setup``, keyed by (individual id, gain)."""
    query = select(SteeringRun).where(SteeringRun.individual_id.in_(individual_ids), setup.matches())
    return {(run.individual_id, run.gain + 0.0): run for run in session.scalars(query)}


def _simulate(model: Simulator | str, agent: _Agent, gain: float, setup: SteeringSetup) -> SteeringRun:
    """One steering run as a row: the trajectory and s per tick, or fitness 0 and the reason (``model``
    is the agent's simulator, or why it has none)."""
    run = SteeringRun(
        chosen_agent_id=agent.chosen.id,
        individual_id=agent.chosen.individual_id,
        gain=gain,
        input_hinge=setup.input_hinge,
        physics=setup.physics,
        duration=setup.duration,
        fitness=0.0,
    )
    if isinstance(model, str):
        run.failure = model
        return run
    assert agent.brain is not None
    brain = dataclasses.replace(agent.brain, sensory_gain=gain, input_hinge=setup.input_hinge)
    try:
        trajectory = model.run(brain, setup.duration)
    except Exception as exc:
        run.failure = _reason(exc)
        return run
    for name in ("t", "x", "y", "z", "heading", "tick_t", "s"):
        setattr(run, name, getattr(trajectory, name))
    run.fitness = trajectory.fitness
    return run


def _simulator(agent: _Agent, setup: SteeringSetup) -> Simulator | str:
    """The agent's MuJoCo model, built once for all its gains, or why it cannot be."""
    if agent.body is None:
        assert agent.problem is not None
        return agent.problem
    try:
        return Simulator(agent.body, setup.physics)
    except Exception as exc:
        return f"cannot build the MuJoCo model: {_reason(exc)}"


def _check_export_folder(folder: Path, expected: set[str]) -> None:
    """Refuse a folder holding trajectory files this export would not overwrite (they would mix in)."""
    if folder.exists() and not folder.is_dir():
        raise MorphevoError(f"{folder} is not a folder")
    if folder.is_dir():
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
    input_hinge: int = 0,
    physics: str | None = None,
    duration: float = DEFAULT_DURATION,
    export: str | Path | None = None,
    progress: bool = False,
) -> SteeringSummary:
    """Run every chosen agent of ``experiment`` with every gain, skipping runs already stored.

    ``physics`` None takes the experiment's own. With ``export``, the runs of these gains are then
    written as a trajectory folder there (see ``export_runs``). All input is checked before the first
    run: bad input raises ``MorphevoError`` and writes nothing.
    """
    values = check_gains(gains)
    with store.session() as session:
        found = find_experiment(session, experiment)
        setup = SteeringSetup(input_hinge, physics or found.settings.get("physics", "paper"), duration)
        agents, notes = _agents(session, found, setup)
        done = stored_runs(session, [a.chosen.individual_id for a in agents], setup)
    if export is not None:
        expected = {run_file_name(str(a.chosen.individual_id), g) for a in agents for g in values}
        _check_export_folder(Path(export), expected)
    summary = SteeringSummary(found.name, setup, values, notes=notes)
    todo = [(a, g) for a in agents for g in values if (a.chosen.individual_id, g) not in done]
    summary.already_stored = len(agents) * len(values) - len(todo)
    _relink(store, agents, done)
    with tqdm(total=len(todo), unit="run", desc=f"steer {found.name}", disable=not progress) as bar:
        for agent in agents:
            gains_left = [g for a, g in todo if a is agent]
            if not gains_left:
                continue
            model = _simulator(agent, setup)
            for gain in gains_left:
                run = _simulate(model, agent, gain, setup)
                with store.session() as session, session.begin():
                    session.add(run)
                if run.failure:
                    summary.failures.append(f"individual {run.individual_id}, gain {gain:g}: {run.failure}")
                summary.ran += 1
                bar.update()
    if export is not None:
        with store.session() as session:
            summary.export = export_runs(session, found.id, setup, values, export)
    return summary


def _relink(store: Store, agents: list[_Agent], done: dict[tuple[int, float], SteeringRun]) -> None:
    """Link stored runs left without a chosen agent (by ``--replace``) to the agent now chosen."""
    agent_of = {a.chosen.individual_id: a.chosen.id for a in agents}
    orphans = [run.id for run in done.values() if run.chosen_agent_id is None]
    if not orphans:
        return
    with store.session() as session, session.begin():
        for run in session.scalars(select(SteeringRun).where(SteeringRun.id.in_(orphans))):
            run.chosen_agent_id = agent_of[run.individual_id]


def export_runs(
    session: Session,
    experiment_id: int,
    setup: SteeringSetup,
    gains: Sequence[float],
    folder: str | Path,
) -> Export:
    """Write the stored runs of the chosen agents under ``setup`` as a trajectory folder.

    One file per robot (its individual id) and gain, with ``t``, ``x``, ``y``, ``heading``, ``s`` (the
    per-tick s at each 5 Hz sample: that of the latest tick at or before it) and the robot's nine
    measures. A robot lacking a successful run for one of ``gains`` is left out whole, with a note, so
    that every robot of the folder has every gain.
    """
    folder = Path(folder)
    chosen = chosen_agents(session, experiment_id)
    runs = stored_runs(session, [c.individual_id for c in chosen], setup)
    robots, files, notes = [], [], []
    for agent in chosen:
        own = {gain: runs.get((agent.individual_id, gain)) for gain in gains}
        missing = [f"{gain:g}" for gain, run in own.items() if run is None]
        failed = [f"{gain:g} ({run.failure})" for gain, run in own.items() if run and run.failure]
        problems = [f"no run stored for gain(s) {', '.join(missing)}"] if missing else []
        problems += [f"failed at gain(s) {', '.join(failed)}"] if failed else []
        if problems:
            notes.append(f"individual {agent.individual_id} left out: {'; '.join(problems)}")
            continue
        measures = {name: agent.individual.measures[name] for name in PAPER_MEASURES}
        files += [_write(folder, agent.individual_id, run, measures) for run in own.values()]
        robots.append(agent.individual_id)
    return Export(folder, robots, files, notes)


def trajectory(run: SteeringRun) -> Trajectory:
    """The simulator's ``Trajectory`` of a successful stored run."""
    if run.failure is not None or run.t is None:
        raise MorphevoError(f"steering run {run.id} failed, it has no trajectory: {run.failure}")
    theta = np.degrees(np.arctan2(run.y, run.x))
    return Trajectory(run.t, run.x, run.y, run.z, run.heading, theta, run.tick_t, run.s)


def _write(folder: Path, robot_id: int, run: SteeringRun, measures: dict[str, float]) -> Path:
    """One run as a file of the published layout."""
    s = trajectory(run).sample_s()
    return write_run(
        folder, robot_id, run.gain, t=run.t, x=run.x, y=run.y, heading=run.heading, measures=measures, s=s
    )
