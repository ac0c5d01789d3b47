"""The goto evaluation (docs/goto.md): does feedback bring an agent to targets in 8 directions?

Per agent: D is its displacement after ``distance_duration`` (30) s at gain 0 (replicate 0, the
unperturbed run), at most ``max_distance`` (3 m); the targets lie at D from the start in 8 directions
45 deg apart. A run reaches a target when the core comes within ``radius`` x D of it (5 Hz samples)
within ``duration`` s. Per direction the feedback runs to that target, K replicates; the baselines are
the open loop (gain 0) and each fixed gain of ``fixed`` (multiples of the turning gain), on the same
replicates. A fixed-gain run does not depend on the target, so one run per replicate serves all eight
targets: an agent costs 1 run of ``distance_duration`` plus (8 + 1 + len(fixed)) x K runs of
``duration``. A direction counts as a success when at least half of its K replicates reach it;
``compare`` tests feedback against the open loop on the same (target, replicate) pairs.

Everything is stored (``goto_evaluation``, ``goto_agent``, ``goto_run``); stored runs are never run
again, so an interrupted evaluation resumes. All input is checked before anything is written.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import binomtest
from sqlalchemy import select
from sqlalchemy.orm import Session
from tqdm import tqdm

from morphevo.brain.feedback import DEFAULT_LAW, FeedbackLaw
from morphevo.errors import EvaluationError, MorphevoError
from morphevo.evolve.targeted import ARRIVAL_RADIUS, MAX_OWN_DISTANCE, MIN_OWN_DISTANCE
from morphevo.goto.agent import (
    Choice,
    NoHinge,
    SteeredAgent,
    calibrated_choice,
    evolved_choice,
    experiment_individual,
    experiment_setup,
    no_calibration,
    stored_agent,
)
from morphevo.goto.path import RunSpec, iter_agent, reaches, targets_around
from morphevo.limits import MAX_CHOSEN, MAX_GAINS, MAX_REPLICATES, check_at_most, check_count, check_duration
from morphevo.sim.batch import check_threads
from morphevo.sim.simulate import Simulator, control_ticks
from morphevo.sim.trajectory import Trajectory
from morphevo.steering.choose import chosen_agents
from morphevo.steering.steer import EVOLVED_CHANNEL
from morphevo.store.db import Store, find_experiment
from morphevo.store.schema import Experiment, GotoAgent, GotoEvaluation, GotoRun

#: Target directions, 45 deg apart from +x.
DIRECTIONS = 8
#: The fixed-gain run's ``direction``: it serves every target.
ANY_DIRECTION = -1
#: An agent reaching at least this many of the 8 directions counts toward ``share_6_of_8``.
GOAL_DIRECTIONS = 6
#: Level of the paired test of feedback against the open loop, and the least difference of the shares of
#: runs reaching their target that counts (2 of 8 directions).
ALPHA = 0.05
MIN_EFFECT = 0.25
#: Longest failure reason kept.
MAX_REASON = 1000
#: The tables of the goto evaluation (created in a store that predates them).
TABLES = (GotoEvaluation.__table__, GotoAgent.__table__, GotoRun.__table__)


@dataclass(frozen=True)
class GotoDesign:
    """What an evaluation's runs depend on besides the agent, its choice and the replicate index."""

    duration: float = 60.0
    radius: float = ARRIVAL_RADIUS
    max_distance: float = MAX_OWN_DISTANCE
    distance_duration: float = 30.0
    fixed: tuple[float, ...] = (-1.0, 1.0)
    law: FeedbackLaw = DEFAULT_LAW
    min_distance: float = MIN_OWN_DISTANCE

    def __post_init__(self) -> None:
        for name in ("duration", "distance_duration"):
            value = check_duration(getattr(self, name), name.replace("_", " "))
            control_ticks(value)
            object.__setattr__(self, name, value)
        for name in ("radius", "max_distance", "min_distance"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < math.inf:
                raise MorphevoError(f"{name} must be a finite number >= 0, not {value!r}")
        if self.radius == 0 or self.max_distance == 0:
            raise MorphevoError("radius and max_distance must be > 0")
        fixed = tuple(float(m) + 0.0 for m in self.fixed)
        check_at_most("the number of fixed gains", len(fixed), MAX_GAINS)
        if not all(math.isfinite(m) and m != 0 for m in fixed) or len(set(fixed)) != len(fixed):
            raise MorphevoError(
                f"fixed gains must be distinct finite multiples other than 0, not {self.fixed!r}"
            )
        object.__setattr__(self, "fixed", fixed)

    def key(self, dynamics: str, physics: str) -> str:
        """The design as canonical JSON text, with the dynamics and physics it runs in."""
        data = {
            "duration": self.duration,
            "radius": self.radius,
            "max_distance": self.max_distance,
            "distance_duration": self.distance_duration,
            "fixed": list(self.fixed),
            "law": self.law.as_dict(),
            "min_distance": self.min_distance,
            "dynamics": dynamics,
            "physics": physics,
        }
        return json.dumps(data, sort_keys=True)

    @classmethod
    def from_key(cls, key: str) -> GotoDesign:
        """The design of a stored ``key``."""
        data = json.loads(key)
        fields = {name: data[name] for name in ("duration", "radius", "max_distance", "distance_duration")}
        law = FeedbackLaw(**data["law"])
        return cls(**fields, fixed=tuple(data["fixed"]), law=law, min_distance=data["min_distance"])

    def runs_per_agent(self, replicates: int) -> int:
        """Runs of ``duration`` per agent: (8 feedback targets + open loop + fixed gains) x K."""
        return (DIRECTIONS + 1 + len(self.fixed)) * replicates


@dataclass(frozen=True)
class Comparison:
    """Feedback against the open loop on the same 8 x K (target, replicate) pairs: the difference of the
    shares of runs reaching their target with its 95 % confidence interval (paired, Wald), and the
    exact McNemar test (two-sided binomial on the discordant pairs: ``feedback_only``, ``open_loop_only``)."""

    difference: float
    low: float
    high: float
    p: float
    feedback_only: int
    open_loop_only: int

    def as_dict(self) -> dict[str, object]:
        return {
            "difference": self.difference,
            "ci95": [self.low, self.high],
            "p": self.p,
            "feedback_only": self.feedback_only,
            "open_loop_only": self.open_loop_only,
            "min_effect": MIN_EFFECT,
            "significant": bool(self.p < ALPHA and self.low > 0 and self.difference >= MIN_EFFECT),
        }


def compare(feedback: np.ndarray, open_loop: np.ndarray) -> Comparison:
    """The paired comparison of two (8, K) arrays of reached (bool) on the same targets and replicates."""
    n = feedback.size
    only_feedback = int((feedback & ~open_loop).sum())
    only_open = int((open_loop & ~feedback).sum())
    difference = (only_feedback - only_open) / n
    spread = math.sqrt(max(only_feedback + only_open - n * difference**2, 0.0)) / n
    discordant = only_feedback + only_open
    p = 1.0 if discordant == 0 else float(binomtest(only_feedback, discordant).pvalue)
    return Comparison(
        difference, difference - 1.96 * spread, difference + 1.96 * spread, p, only_feedback, only_open
    )


@dataclass(frozen=True)
class AgentResult:
    """One agent's outcome: per controller an (8, K) array, True where replicate k reached target d."""

    robot: int
    choice: Choice
    distance: float | None
    feedback: np.ndarray
    open_loop: np.ndarray
    fixed: dict[float, np.ndarray]
    failed_runs: int
    note: str | None = None

    @staticmethod
    def successes(reached: np.ndarray) -> int:
        """Directions reached by at least half of the replicates."""
        return int((reached.mean(axis=1) >= 0.5).sum())

    @property
    def best_fixed_gain(self) -> float | None:
        """The fixed gain reaching most directions (then the highest share of runs; then the first)."""
        if not self.fixed:
            return None
        return max(self.fixed, key=lambda g: (self.successes(self.fixed[g]), float(self.fixed[g].mean())))

    def as_dict(self) -> dict[str, object]:
        """The JSON object of ``goto-eval``."""
        best = self.best_fixed_gain
        return {
            "robot": self.robot,
            "input_hinge": self.choice.input_hinge,
            "channel": "evolved" if self.choice.input_hinge == EVOLVED_CHANNEL else "paper",
            "left_gain": self.choice.left_gain,
            "source": self.choice.source,
            "distance": self.distance,
            "successes": self.successes(self.feedback),
            "baseline_successes": self.successes(self.open_loop),
            "best_fixed_gain": best,
            "best_fixed_successes": None if best is None else self.successes(self.fixed[best]),
            "success_rate": float(self.feedback.mean()),
            "baseline_success_rate": float(self.open_loop.mean()),
            "per_direction": [float(r) for r in self.feedback.mean(axis=1)],
            "baseline_per_direction": [float(r) for r in self.open_loop.mean(axis=1)],
            "versus_open_loop": compare(self.feedback, self.open_loop).as_dict(),
            "failed_runs": self.failed_runs,
            "note": self.note,
        }


@dataclass
class GotoSummary:
    """What ``run_goto_eval`` did and found; ``uncalibrated`` and ``without_hinges``: chosen agents left
    out (no calibration; a body without a hinge)."""

    experiment: str
    evaluation_id: int
    key: str
    replicates: int
    uncalibrated: list[int] = field(default_factory=list)
    without_hinges: list[int] = field(default_factory=list)
    ran: int = 0
    already_stored: int = 0
    results: list[AgentResult] = field(default_factory=list)

    @property
    def design(self) -> GotoDesign:
        """The evaluation's design."""
        return GotoDesign.from_key(self.key)

    def share(self, pick: Callable[[AgentResult], int]) -> float | None:
        """Fraction of agents with ``pick(result)`` >= 6 directions (None without agents)."""
        if not self.results:
            return None
        return sum(pick(r) >= GOAL_DIRECTIONS for r in self.results) / len(self.results)

    def as_dict(self) -> dict[str, object]:
        """The JSON object of ``goto-eval``."""
        agents = [r.as_dict() for r in self.results]

        def best(r: AgentResult) -> int:
            gain = r.best_fixed_gain
            return 0 if gain is None else r.successes(r.fixed[gain])

        return {
            "experiment": self.experiment,
            "evaluation": self.evaluation_id,
            "design": json.loads(self.key) | {"replicates": self.replicates},
            "cost": cost(self.design, self.replicates),
            "ran": self.ran,
            "already_stored": self.already_stored,
            "agents": agents,
            "uncalibrated": self.uncalibrated,
            "without_hinges": self.without_hinges,
            "share_6_of_8": self.share(lambda r: r.successes(r.feedback)),
            "baseline_share_6_of_8": self.share(lambda r: r.successes(r.open_loop)),
            "best_fixed_share_6_of_8": self.share(best),
        }


def cost(design: GotoDesign, replicates: int) -> dict[str, float]:
    """Runs and simulated seconds per agent: the D run plus (8 + 1 + fixed gains) x K runs."""
    runs = design.runs_per_agent(replicates)
    return {
        "runs_per_agent": runs + 1,
        "simulated_s_per_agent": runs * design.duration + design.distance_duration,
    }


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"[:MAX_REASON]


def _agents(
    session: Session, experiment: Experiment, robots: Sequence[int] | None, choice: Choice | None
) -> tuple[list[SteeredAgent], list[int], list[int]]:
    """The agents to evaluate, the chosen agents left out for want of a qualified calibration, and those
    left out for want of a hinge.

    ``choice`` None takes each agent's evolved channel (an experiment that evolved it: no calibration
    needed), else its calibration: ``robots`` (individual ids) must then all be calibrated; of the chosen
    agents those without a calibration are left out, unless none has one, and so are those whose body
    has no hinge (a named robot without one is an error). Everything is checked before any run.
    """
    if robots is None:
        individuals = [c.individual for c in chosen_agents(session, experiment.id)]
        if not individuals:
            raise MorphevoError(
                f"experiment {experiment.name!r} has no chosen agents: run `morphevo select --experiment "
                f"{experiment.name}` first, or name robots"
            )
    else:
        check_count("robots", len(robots), MAX_CHOSEN)
        individuals = [experiment_individual(session, experiment, r) for r in dict.fromkeys(robots)]
    dynamics, physics = experiment_setup(experiment)
    agents, uncalibrated, without_hinges, problems = [], [], [], []
    for individual in individuals:
        own = (
            choice
            or evolved_choice(experiment)
            or calibrated_choice(session, individual.id, dynamics, physics)
        )
        if own is None:
            uncalibrated.append(individual.id)
            continue
        try:
            agents.append(stored_agent(session, experiment, individual, own))
        except NoHinge as exc:
            if robots is not None:
                problems.append(str(exc))
            else:
                without_hinges.append(individual.id)
        except MorphevoError as exc:
            problems.append(str(exc))
    if problems:
        raise MorphevoError("; ".join(problems))
    if uncalibrated and (robots is not None or not agents):
        raise no_calibration(experiment, uncalibrated)
    return agents, uncalibrated, without_hinges


def _evaluation(store: Store, experiment: Experiment, key: str) -> int:
    """The id of the evaluation of this design, created when new."""
    with store.transaction() as session:
        found = session.scalar(
            select(GotoEvaluation).where(
                GotoEvaluation.experiment_id == experiment.id, GotoEvaluation.design == key
            )
        )
        if found is None:
            found = GotoEvaluation(experiment_id=experiment.id, design=key)
            session.add(found)
            session.flush()
        return found.id


def _agent_row(store: Store, evaluation_id: int, agent: SteeredAgent) -> GotoAgent:
    """The stored row of this agent and choice in the evaluation, created when new."""
    choice = agent.choice
    with store.transaction() as session:
        row = session.scalar(
            select(GotoAgent).where(
                GotoAgent.evaluation_id == evaluation_id,
                GotoAgent.individual_id == agent.individual_id,
                GotoAgent.input_hinge == choice.input_hinge,
                GotoAgent.left_gain == choice.left_gain,
            )
        )
        if row is None:
            row = GotoAgent(
                evaluation_id=evaluation_id,
                individual_id=agent.individual_id,
                input_hinge=choice.input_hinge,
                left_gain=choice.left_gain,
                source=choice.source,
            )
            session.add(row)
        return row


def _measure_distance(
    store: Store, row: GotoAgent, agent: SteeredAgent, design: GotoDesign, model: Simulator
) -> None:
    """D of the agent (its unperturbed zero-gain displacement after ``distance_duration``), stored."""
    (outcome,) = iter_agent(agent, [RunSpec(0)], design.distance_duration, simulator=model)
    with store.transaction() as session:
        stored = session.get(GotoAgent, row.id)
        assert stored is not None
        if isinstance(outcome, EvaluationError):
            stored.failure = _reason(outcome)
        else:
            stored.distance = min(outcome.fitness, design.max_distance)
        row.distance, row.failure = stored.distance, stored.failure


def _planned(row: GotoAgent, design: GotoDesign, replicates: int) -> list[tuple[int, float, int]]:
    """(direction, gain, replicate) of every run: the 8 feedback targets, the open loop, the fixed gains."""
    turning = row.left_gain * design.law.magnitude
    feedback = [(d, turning, r) for d in range(DIRECTIONS) for r in range(replicates)]
    fixed = [
        (ANY_DIRECTION, g, r) for g in (0.0, *(m * turning for m in design.fixed)) for r in range(replicates)
    ]
    return feedback + fixed


def _stored_keys(session: Session, agent_id: int) -> set[tuple[int, float, int]]:
    rows = session.execute(
        select(GotoRun.direction, GotoRun.gain, GotoRun.replicate).where(GotoRun.agent_id == agent_id)
    )
    return {(d, g + 0.0, r) for d, g, r in rows}


def _spec(key: tuple[int, float, int], targets: list[tuple[float, float]]) -> RunSpec:
    direction, gain, replicate = key
    if direction == ANY_DIRECTION:
        return RunSpec(replicate, None, gain)
    return RunSpec(replicate, targets[direction])


def _row(agent_id: int, key: tuple[int, float, int], outcome: Trajectory | EvaluationError) -> GotoRun:
    direction, gain, replicate = key
    run = GotoRun(agent_id=agent_id, direction=direction, gain=gain, replicate=replicate)
    if isinstance(outcome, EvaluationError):
        run.failure = _reason(outcome)
    else:
        run.t, run.x, run.y = outcome.t, outcome.x, outcome.y
    return run


def run_goto_eval(
    store: Store,
    experiment: int | str,
    *,
    design: GotoDesign = GotoDesign(),
    replicates: int = 3,
    robots: Sequence[int] | None = None,
    choice: Choice | None = None,
    threads: int | None = None,
    progress: bool = False,
) -> GotoSummary:
    """Evaluate every chosen agent (or ``robots``) of ``experiment``, skipping runs already stored; the
    summary's results are those agents'.

    ``choice`` None takes each agent's qualified calibration: chosen agents without one are left out
    (``uncalibrated``), named ``robots`` without one are an error, as is no calibrated agent at all.
    A ``choice`` is used for every agent. All input is checked before the first write.
    """
    replicates = check_count("replicates", replicates, MAX_REPLICATES)
    check_threads(threads)
    with store.session() as session:
        found = find_experiment(session, experiment)
        agents, uncalibrated, without_hinges = _agents(session, found, robots, choice)
    dynamics, physics = experiment_setup(found)
    for table in TABLES:
        table.create(store.engine, checkfirst=True)
    design_key = design.key(dynamics, physics)
    summary = GotoSummary(
        found.name,
        _evaluation(store, found, design_key),
        design_key,
        replicates,
        uncalibrated,
        without_hinges,
    )
    rows = [_agent_row(store, summary.evaluation_id, agent) for agent in agents]
    total = len(agents) * design.runs_per_agent(replicates)
    with tqdm(total=total, unit="run", desc=f"goto-eval {found.name}", disable=not progress) as bar:
        for agent, row in zip(agents, rows, strict=True):
            model = Simulator(agent.body, agent.physics)
            if row.distance is None and row.failure is None:
                _measure_distance(store, row, agent, design, model)
            planned = _planned(row, design, replicates)
            if row.distance is None or row.distance < design.min_distance:
                bar.update(len(planned))
                continue
            with store.session() as session:
                done = _stored_keys(session, row.id)
            todo = [key for key in planned if key not in done]
            summary.already_stored += len(planned) - len(todo)
            bar.update(len(planned) - len(todo))
            targets = targets_around(row.distance, DIRECTIONS)
            specs = [_spec(key, targets) for key in todo]
            outcomes = iter_agent(agent, specs, design.duration, design.law, threads, model)
            for key, outcome in zip(todo, outcomes, strict=True):
                with store.transaction() as session:
                    session.add(_row(row.id, key, outcome))
                summary.ran += 1
                bar.update()
    with store.session() as session:
        summary.results = [agent_result(session, row, design, replicates) for row in rows]
    return summary


def _reached(
    runs: Sequence[GotoRun],
    feedback: bool,
    gain: float,
    targets: list[tuple[float, float]],
    radius: float,
    replicates: int,
) -> np.ndarray:
    """(8, K) True where replicate k of one controller (feedback, or fixed ``gain``) reaches target d (a
    failed or missing run reaches none)."""
    reached = np.zeros((len(targets), replicates), dtype=bool)
    for run in runs:
        if (run.direction != ANY_DIRECTION) != feedback or run.gain != gain or run.failure is not None:
            continue
        if feedback:
            reached[run.direction, run.replicate] = reaches(run.x, run.y, targets[run.direction], radius)
        else:
            reached[:, run.replicate] = [reaches(run.x, run.y, target, radius) for target in targets]
    return reached


def agent_result(session: Session, row: GotoAgent, design: GotoDesign, replicates: int) -> AgentResult:
    """One stored agent's outcome over replicates 0..``replicates``-1."""
    choice = Choice(row.input_hinge, row.left_gain, row.source)
    turning = row.left_gain * design.law.magnitude
    gains = [m * turning for m in design.fixed]
    if row.distance is None or row.distance < design.min_distance:
        none = np.zeros((DIRECTIONS, replicates), dtype=bool)
        note = (
            f"D not measured: {row.failure}" if row.distance is None else f"D = {row.distance:.3g} m: no walk"
        )
        return AgentResult(
            row.individual_id, choice, row.distance, none, none, dict.fromkeys(gains, none), 0, note
        )
    query = select(GotoRun).where(GotoRun.agent_id == row.id, GotoRun.replicate < replicates)
    runs = list(session.scalars(query))
    targets = targets_around(row.distance, DIRECTIONS)
    radius = design.radius * row.distance

    def reached(feedback: bool, gain: float) -> np.ndarray:
        return _reached(runs, feedback, gain, targets, radius, replicates)

    fixed = {gain: reached(False, gain) for gain in gains}
    failed = sum(run.failure is not None for run in runs)
    return AgentResult(
        row.individual_id, choice, row.distance, reached(True, turning), reached(False, 0.0), fixed, failed
    )


def goto_results(
    session: Session, evaluation_id: int, design: GotoDesign, replicates: int
) -> list[AgentResult]:
    """Every agent of a stored evaluation, in the order they were added."""
    query = select(GotoAgent).where(GotoAgent.evaluation_id == evaluation_id).order_by(GotoAgent.id)
    return [agent_result(session, row, design, replicates) for row in session.scalars(query)]
