"""The agent a goto run steers: its body and CPG, where the input enters, the gain that turns it left,
and the seeds of its replicates.

An agent comes from a store as ``DB_URL:EXPERIMENT:ROBOT`` (split at the last two ':', since URLs hold
':'; ROBOT is the individual's id, as in the trajectory folders) or from a genome or phenotype file.
A stored agent runs in its experiment's dynamics and physics and takes, unless both are given, its
evolved sensory channel with the experiment's gain (an experiment that evolved its channel: docs/cpg.md,
"Sensory channel"; no calibration needed) or its calibrated input hinge and gain (``morphevo
calibrate``); a file carries no calibration, so its gain must be given (a genome with an evolved channel
feeds s through it).
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.orm import Session

from morphevo.body.body import Body
from morphevo.brain.cpg import CpgBrain, check_dynamics
from morphevo.brain.perturb import replicate_brain
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_SEED
from morphevo.physics import physics_settings
from morphevo.steering.steer import EVOLVED_CHANNEL, experiment_dynamics, experiment_settings, with_input
from morphevo.store.db import Store, find_experiment, open_store
from morphevo.store.schema import Calibration, Experiment, Individual, Repetition


@dataclass(frozen=True)
class Choice:
    """Where s enters (``input_hinge``, or ``EVOLVED_CHANNEL``) and the signed gain that turns the agent
    left (``left_gain``); ``source`` says where they come from ("calibrated", "given", "evolved channel"
    or "paper protocol")."""

    input_hinge: int
    left_gain: float
    source: str

    def __post_init__(self) -> None:
        hinge = self.input_hinge
        if isinstance(hinge, bool) or not isinstance(hinge, int) or hinge < EVOLVED_CHANNEL:
            raise MorphevoError(f"input hinge must be a hinge index >= 0, not {hinge!r}")
        gain = float(self.left_gain)
        if not math.isfinite(gain) or gain == 0:
            raise MorphevoError(f"the left gain must be a finite number other than 0, not {self.left_gain!r}")
        object.__setattr__(self, "left_gain", gain)


class NoHinge(MorphevoError):
    """An agent whose body has no hinge: nothing can receive the sensory input."""


@dataclass(frozen=True)
class SteeredAgent:
    """A body and its CPG (in the dynamics to run), the steering choice, and the replicate seeds.

    ``name`` labels it in output; ``individual_id`` and ``seed`` seed its replicates
    (``brain.perturb``: replicate 0 is the unperturbed CPG).
    """

    name: str
    body: Body
    cpg: CpgBrain
    choice: Choice
    physics: str
    seed: int
    individual_id: int

    def __post_init__(self) -> None:
        hinges = len(self.body.hinges)
        if hinges == 0:
            raise NoHinge(f"{self.name}: the body has no hinge, nothing can receive the sensory input")
        if self.choice.input_hinge >= hinges:
            raise MorphevoError(
                f"{self.name}: input hinge {self.choice.input_hinge} does not exist (the body has "
                f"{hinges} hinge{'s' if hinges > 1 else ''}, numbered from 0 in depth-first order)"
            )
        if self.choice.input_hinge == EVOLVED_CHANNEL and self.cpg.input_weights is None:
            raise MorphevoError(f"{self.name}: the brain has no evolved sensory channel: give an input hinge")
        physics_settings(self.physics)

    def replicate(self, replicate: int) -> CpgBrain:
        """The CPG of one replicate, its input at the chosen hinge (or its evolved channel) and no gain of
        its own."""
        brain = dataclasses.replace(with_input(self.cpg, self.choice.input_hinge), sensory_gain=0.0)
        return replicate_brain(brain, self.seed, self.individual_id, replicate)


def split_agent_spec(spec: str) -> tuple[str, str, str] | None:
    """(URL, experiment, robot) of ``DB_URL:EXPERIMENT:ROBOT``, or None when ``spec`` names a file or has
    fewer than two ':'."""
    if os.path.exists(spec) or spec.count(":") < 2:  # os.path: False for a name too long
        return None
    url, experiment, robot = spec.rsplit(":", 2)
    if not url or not experiment or not robot:
        raise MorphevoError(f"agent {spec!r}: expected DB_URL:EXPERIMENT:ROBOT, with none of the three empty")
    return url, experiment, robot


def calibrated_choice(session: Session, individual_id: int, dynamics: str, physics: str) -> Choice | None:
    """The latest qualified calibration of this individual in this dynamics and physics, else None."""
    query = (
        select(Calibration)
        .where(
            Calibration.individual_id == individual_id,
            Calibration.dynamics == dynamics,
            Calibration.physics == physics,
            Calibration.qualified.is_(True),
        )
        .order_by(Calibration.id.desc())
    )
    found = session.scalars(query).first()
    return None if found is None else Choice(found.input_hinge, found.gain, "calibrated")


def experiment_individual(session: Session, experiment: Experiment, robot: int | str) -> Individual:
    """Individual ``robot`` (its id) of ``experiment``, else ``MorphevoError``."""
    text = str(robot)
    if not (text.isascii() and text.isdigit() and int(text) <= MAX_SEED):  # ids are signed 64-bit
        raise MorphevoError(f"robot {text[:40]!r} is not an individual id (a whole number below 2^63)")
    individual = session.get(Individual, int(text))
    repetition = None if individual is None else session.get(Repetition, individual.repetition_id)
    if repetition is None or repetition.experiment_id != experiment.id:
        raise MorphevoError(f"experiment {experiment.name!r} has no individual {text}")
    return individual


def evolved_choice(experiment: Experiment) -> Choice | None:
    """The choice of an experiment that evolved its sensory channel: that channel, with the targeted
    fitness's gain as the left gain (the feedback learns what each command does: docs/goto.md); None for
    an experiment with the paper's channel."""
    settings = experiment_settings(experiment)
    if settings.channel != "evolved":
        return None
    return Choice(EVOLVED_CHANNEL, settings.fitness_gain, "evolved channel")


def experiment_setup(experiment: Experiment) -> tuple[str, str]:
    """The CPG dynamics and the physics preset an experiment's agents run in."""
    return check_dynamics(experiment_dynamics(experiment)), experiment.settings.get("physics", "paper")


def no_calibration(experiment: Experiment, robots: list[int]) -> MorphevoError:
    """The error for stored agents without a qualified calibration."""
    dynamics, physics = experiment_setup(experiment)
    return MorphevoError(
        f"robot(s) {', '.join(map(str, robots))} of experiment {experiment.name!r} have no qualified "
        f"calibration in dynamics {dynamics!r}, physics {physics!r}: run `morphevo calibrate --experiment "
        f"{experiment.name}` first, or give both the input hinge and the left gain"
    )


def stored_agent(
    session: Session, experiment: Experiment, individual: Individual, choice: Choice | None
) -> SteeredAgent:
    """The agent of a stored individual in its experiment's dynamics and physics; ``choice`` None takes
    its evolved channel or else its calibration (``MorphevoError`` when it has none)."""
    dynamics, physics = experiment_setup(experiment)
    choice = (
        choice or evolved_choice(experiment) or calibrated_choice(session, individual.id, dynamics, physics)
    )
    if choice is None:
        raise no_calibration(experiment, [individual.id])
    try:
        body, cpg = experiment_settings(experiment).develop(individual.genome, dynamics)
    except MorphevoError as exc:
        raise MorphevoError(f"robot {individual.id}: cannot develop its genome: {exc}") from None
    name = f"{experiment.name}:{individual.id}"
    return SteeredAgent(name, body, cpg, choice, physics, int(experiment.seed), int(individual.id))


def load_stored_agent(url: str, experiment: str, robot: str, choice: Choice | None) -> SteeredAgent:
    """The agent ``robot`` of ``experiment`` in the store at ``url`` (opened read-only in intent)."""
    store: Store = open_store(url, create=False)
    try:
        with store.session() as session:
            found = find_experiment(session, experiment)
            return stored_agent(session, found, experiment_individual(session, found, robot), choice)
    finally:
        store.close()


def phenotype_agent(
    name: str,
    body: Body,
    brain: object,
    choice: Choice | None,
    *,
    dynamics: str = "continuous",
    physics: str = "paper",
    seed: int = 0,
) -> SteeredAgent:
    """The agent of a genome or phenotype file's body and brain; its replicates are seeded by ``seed``
    (individual id 0). ``MorphevoError`` without a choice (a file carries no calibration) or a CPG."""
    if choice is None:
        raise MorphevoError(f"{name}: a genome or phenotype file carries no calibration: give the left gain")
    if not isinstance(brain, CpgBrain):
        raise MorphevoError(
            f"{name}: a goto run needs a CPG brain: give a genome or phenotype file, not a body"
        )
    cpg = dataclasses.replace(brain, dynamics=check_dynamics(dynamics))
    return SteeredAgent(name, body, cpg, choice, physics, seed, 0)
