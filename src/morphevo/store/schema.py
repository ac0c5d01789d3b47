"""The database schema (SQLAlchemy 2 ORM): experiments, their evolution, and the steering study.

Evolution fills ``experiment``, ``repetition``, ``generation``, ``individual``, ``population_member``
and ``rescore`` (the results, identical for a run and the same run interrupted and resumed) and
``run_log`` (wall-clock timings, which differ from run to run and are left out of any comparison). The
steering study fills ``chosen_agent``, ``steering_run`` and ``calibration``; the goto evaluation
``goto_evaluation``, ``goto_agent`` and ``goto_run``; ``schema_version`` holds the version of this schema
(``store.migrate`` upgrades older stores).

Trajectories of evolution's evaluations are not stored: the genome and the deterministic simulator
reproduce any of them, and the behaviour summary (final x, y, heading, displacement) is kept.
Steering runs store theirs, as little-endian float64 arrays (``Float64Array``).
"""

from __future__ import annotations

import datetime
from typing import Any

import numpy as np
from sqlalchemy import (
    DDL,
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Double,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
    event,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


class Float64Array(TypeDecorator):
    """A 1-D float64 NumPy array stored as its little-endian bytes."""

    impl = LargeBinary
    cache_ok = True

    def process_bind_param(self, value: Any, dialect: Any) -> bytes | None:
        if value is None:
            return None
        return np.ascontiguousarray(value, dtype="<f8").ravel().tobytes()

    def process_result_value(self, value: Any, dialect: Any) -> np.ndarray | None:
        return None if value is None else np.frombuffer(bytes(value), dtype="<f8").copy()


class Base(DeclarativeBase):
    """Base of every table of the store."""


class Experiment(Base):
    """One configuration run for some repetitions: its full settings, seed and the code that ran it."""

    __tablename__ = "experiment"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    settings: Mapped[dict[str, Any]] = mapped_column(JSON)
    seed: Mapped[int] = mapped_column(BigInteger)
    code_version: Mapped[str] = mapped_column(String(100))

    repetitions: Mapped[list[Repetition]] = relationship(
        back_populates="experiment", order_by="Repetition.index"
    )


class Repetition(Base):
    """One independent evolutionary run of an experiment (``index`` from 0)."""

    __tablename__ = "repetition"
    __table_args__ = (UniqueConstraint("experiment_id", "index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiment.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)

    experiment: Mapped[Experiment] = relationship(back_populates="repetitions")
    generations: Mapped[list[Generation]] = relationship(
        back_populates="repetition", order_by="Generation.index"
    )


class Generation(Base):
    """One generation of a repetition: 0 is the initial population, then one per offspring batch."""

    __tablename__ = "generation"
    __table_args__ = (UniqueConstraint("repetition_id", "index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    repetition_id: Mapped[int] = mapped_column(ForeignKey("repetition.id"), index=True)
    index: Mapped[int] = mapped_column(Integer)

    repetition: Mapped[Repetition] = relationship(back_populates="generations")
    members: Mapped[list[PopulationMember]] = relationship(order_by="PopulationMember.slot")


class Individual(Base):
    """One evaluated genotype: where it was born, its parents, fitness (paper Eq. 4) and behaviour.

    ``serial`` is the birth order within the repetition. ``fitness`` is 0 for a failed evaluation, whose
    ``failure`` says why (its behaviour columns are then NULL). ``measures`` holds the body's
    morphological measures (``morphevo.body.measures``), NULL where the body could not be developed.
    """

    __tablename__ = "individual"
    __table_args__ = (UniqueConstraint("repetition_id", "serial"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    repetition_id: Mapped[int] = mapped_column(ForeignKey("repetition.id"), index=True)
    serial: Mapped[int] = mapped_column(Integer)
    generation_id: Mapped[int] = mapped_column(ForeignKey("generation.id"), index=True)
    genome: Mapped[dict[str, Any]] = mapped_column(JSON)
    parent1_id: Mapped[int | None] = mapped_column(ForeignKey("individual.id"))
    parent2_id: Mapped[int | None] = mapped_column(ForeignKey("individual.id"))
    fitness: Mapped[float] = mapped_column(Double)
    failure: Mapped[str | None] = mapped_column(Text)
    final_x: Mapped[float | None] = mapped_column(Double)
    final_y: Mapped[float | None] = mapped_column(Double)
    heading: Mapped[float | None] = mapped_column(Double)
    displacement: Mapped[float | None] = mapped_column(Double)
    measures: Mapped[dict[str, float] | None] = mapped_column(JSON)

    repetition: Mapped[Repetition] = relationship()
    generation: Mapped[Generation] = relationship()


class PopulationMember(Base):
    """Individual ``individual_id`` is in the population of generation ``generation_id`` at ``slot``,
    with the ``fitness`` selection gave it there: the mean of its ``scores`` scores so far (its
    ``individual.fitness`` and its ``rescore`` rows; one score, the individual's fitness, unless the
    experiment sets ``fitness_evaluations``)."""

    __tablename__ = "population_member"

    generation_id: Mapped[int] = mapped_column(ForeignKey("generation.id"), primary_key=True)
    slot: Mapped[int] = mapped_column(Integer, primary_key=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    fitness: Mapped[float] = mapped_column(Double)
    scores: Mapped[int] = mapped_column(Integer)

    individual: Mapped[Individual] = relationship()


class Rescore(Base):
    """The n-th score again (``number`` n >= 1, ``Fitness.rescore``) of individual ``individual_id``,
    run with the children of generation ``generation_id``: its fitness (0 when it failed, ``failure``
    says why)."""

    __tablename__ = "rescore"
    __table_args__ = (UniqueConstraint("individual_id", "number"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    generation_id: Mapped[int] = mapped_column(ForeignKey("generation.id"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    fitness: Mapped[float] = mapped_column(Double)
    failure: Mapped[str | None] = mapped_column(Text)


class RunLog(Base):
    """Wall-clock facts of one committed generation (not results: they differ between equal runs)."""

    __tablename__ = "run_log"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    generation_id: Mapped[int] = mapped_column(ForeignKey("generation.id"), index=True)
    committed_at: Mapped[datetime.datetime] = mapped_column(DateTime(timezone=True))
    seconds: Mapped[float] = mapped_column(Double)
    evaluations: Mapped[int] = mapped_column(Integer)
    workers: Mapped[str] = mapped_column(String(200))


class ChosenAgent(Base):
    """An individual chosen for the steering tests (docs/paper-notes.md section 8), with its ``rank``.

    ``measures`` is the measure vector the choice used (measure name -> value); ``diversity`` its mean
    distance to the others, where the method computes one.
    """

    __tablename__ = "chosen_agent"
    __table_args__ = (UniqueConstraint("experiment_id", "rank"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiment.id"), index=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    rank: Mapped[int] = mapped_column(Integer)
    measures: Mapped[dict[str, float]] = mapped_column(JSON)
    diversity: Mapped[float | None] = mapped_column(Double)

    experiment: Mapped[Experiment] = relationship()
    individual: Mapped[Individual] = relationship()


class SteeringRun(Base):
    """One re-simulation of an individual with a sensory gain (docs/paper-notes.md section 9), its trajectory.

    ``input_hinge`` is the index (depth-first order) of the hinge whose oscillator gets s; ``dynamics``
    the CPG dynamics (``morphevo.brain.cpg.DYNAMICS``, or ``store.migrate.LEGACY_DYNAMICS`` for runs of a
    migrated store); ``replicate`` the index of the start-state perturbation (``morphevo.brain.perturb``;
    0 = none). ``t, x, y, z, heading`` are the 5 Hz samples, ``tick_t, s`` the sensory value per control
    tick (paper Eq. 3). ``fitness`` is paper Eq. 4 of the trajectory; 0 with ``failure`` set when the run
    failed. One row per (individual, gain, input hinge, dynamics, physics, duration, replicate).
    """

    __tablename__ = "steering_run"
    __table_args__ = (
        Index(
            "steering_run_key",
            "individual_id",
            "gain",
            "input_hinge",
            "dynamics",
            "physics",
            "duration",
            "replicate",
            unique=True,
        ),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    chosen_agent_id: Mapped[int | None] = mapped_column(ForeignKey("chosen_agent.id"), index=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    gain: Mapped[float] = mapped_column(Double)
    input_hinge: Mapped[int] = mapped_column(Integer)
    physics: Mapped[str] = mapped_column(String(100))
    duration: Mapped[float] = mapped_column(Double)
    replicate: Mapped[int] = mapped_column(Integer)
    dynamics: Mapped[str] = mapped_column(String(100))
    t: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    x: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    y: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    z: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    heading: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    tick_t: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    s: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    fitness: Mapped[float] = mapped_column(Double)
    failure: Mapped[str | None] = mapped_column(Text)

    chosen_agent: Mapped[ChosenAgent | None] = relationship()
    individual: Mapped[Individual] = relationship()


class Calibration(Base):
    """The steering setting chosen for one agent by ``steering.calibrate`` on its calibration replicates.

    ``design`` names what the choice depends on besides the agent and the setup (``dynamics``,
    ``physics``, ``duration``): the gain magnitudes tried and the calibration replicates (JSON text).
    ``input_hinge`` and ``gain`` are the choice (``gain`` signed so that it turns the robot left),
    ``qualified`` whether any candidate passed (else the paper's protocol, hinge 0 and gain 0.05), and
    ``candidates`` every candidate's effects (deg/s), p-values and displacement kept.
    """

    __tablename__ = "calibration"
    __table_args__ = (UniqueConstraint("individual_id", "dynamics", "physics", "duration", "design"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    dynamics: Mapped[str] = mapped_column(String(100))
    physics: Mapped[str] = mapped_column(String(100))
    duration: Mapped[float] = mapped_column(Double)
    design: Mapped[str] = mapped_column(String(1000))
    input_hinge: Mapped[int] = mapped_column(Integer)
    gain: Mapped[float] = mapped_column(Double)
    qualified: Mapped[bool] = mapped_column(Boolean)
    candidates: Mapped[list[dict[str, Any]]] = mapped_column(JSON)

    individual: Mapped[Individual] = relationship()


class SchemaVersion(Base):
    """The version of this schema the store holds (one row; ``store.migrate`` upgrades older ones)."""

    __tablename__ = "schema_version"

    version: Mapped[int] = mapped_column(Integer, primary_key=True)


#: The version of the schema above: 1 added ``steering_run.replicate`` and ``.dynamics``, ``calibration``
#: and ``schema_version``; 2 ``population_member.fitness`` and ``.scores`` and ``rescore``.
SCHEMA_VERSION = 2
event.listen(
    SchemaVersion.__table__,
    "after_create",
    DDL(f"INSERT INTO {SchemaVersion.__tablename__} (version) VALUES ({SCHEMA_VERSION})"),
)


class GotoEvaluation(Base):
    """One design of the goto evaluation of an experiment's agents (``goto.evaluate``).

    ``design`` is the design as canonical JSON text (duration, arrival radius, distance rule, fixed
    gains, feedback law, dynamics, physics); the number of replicates is not part of it, so more
    replicates extend an evaluation.
    """

    __tablename__ = "goto_evaluation"
    __table_args__ = (UniqueConstraint("experiment_id", "design"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiment.id"), index=True)
    design: Mapped[str] = mapped_column(String(2000))

    experiment: Mapped[Experiment] = relationship()


class GotoAgent(Base):
    """An individual in a goto evaluation with its steering choice: the input hinge, the signed gain that
    turns it left and where they come from (``source``). ``distance`` is D, its 30-s zero-gain
    displacement capped by the design (NULL until measured); ``failure`` why D could not be measured.
    """

    __tablename__ = "goto_agent"
    __table_args__ = (UniqueConstraint("evaluation_id", "individual_id", "input_hinge", "left_gain"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    evaluation_id: Mapped[int] = mapped_column(ForeignKey("goto_evaluation.id"), index=True)
    individual_id: Mapped[int] = mapped_column(ForeignKey("individual.id"), index=True)
    input_hinge: Mapped[int] = mapped_column(Integer)
    left_gain: Mapped[float] = mapped_column(Double)
    source: Mapped[str] = mapped_column(String(100))
    distance: Mapped[float | None] = mapped_column(Double)
    failure: Mapped[str | None] = mapped_column(Text)

    evaluation: Mapped[GotoEvaluation] = relationship()
    individual: Mapped[Individual] = relationship()


class GotoRun(Base):
    """One run of a goto evaluation: feedback to target ``direction`` (0..7), or a fixed ``gain`` with
    ``direction`` -1 (such a run does not depend on the target, so one serves all eight). For feedback
    runs ``gain`` is the turning gain. ``t, x, y`` the core's path at 5 Hz; ``failure`` why a run failed.
    """

    __tablename__ = "goto_run"
    __table_args__ = (UniqueConstraint("agent_id", "direction", "gain", "replicate"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    agent_id: Mapped[int] = mapped_column(ForeignKey("goto_agent.id"), index=True)
    direction: Mapped[int] = mapped_column(Integer)
    gain: Mapped[float] = mapped_column(Double)
    replicate: Mapped[int] = mapped_column(Integer)
    t: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    x: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    y: Mapped[np.ndarray | None] = mapped_column(Float64Array)
    failure: Mapped[str | None] = mapped_column(Text)

    agent: Mapped[GotoAgent] = relationship()


class WriterLock(Base):
    """The process writing one experiment, by name (it may not exist yet): ``morphevo.store.lock``."""

    __tablename__ = "writer_lock"

    experiment: Mapped[str] = mapped_column(String(100), primary_key=True)
    token: Mapped[str] = mapped_column(String(32))
    host: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int] = mapped_column(Integer)
    command: Mapped[str] = mapped_column(String(500))
    since: Mapped[datetime.datetime] = mapped_column(DateTime(timezone=True))


#: The tables whose rows are results (everything but ``run_log`` and ``writer_lock``).
RESULT_TABLES: tuple[str, ...] = tuple(
    name for name in Base.metadata.tables if name not in (RunLog.__tablename__, WriterLock.__tablename__)
)
