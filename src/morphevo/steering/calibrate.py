"""Per-robot calibration of steering: which hinge gets the input, and which gain, judged on held-out runs.

For every chosen agent (docs/steering-study.md, "calibrate"):

1. **Calibration** on replicates 0..Kc-1: every hinge h as the input (an agent with an evolved sensory
   channel: that channel only, docs/cpg.md), every magnitude m of
   ``magnitudes`` with both signs, against the zero-gain replicates. A candidate (h, m) steers when both
   +m and -m change the course turning rate (``significance.course_turning_rate``, deg/s, left
   positive) significantly (Welch, two-sided, p < ``ALPHA`` each, not corrected: the held-out test is
   the one that counts), in opposite directions, each by at least ``MIN_EFFECT``, and both keep at least
   ``MIN_KEPT`` of the zero-gain displacement (mean fitness, paper Eq. 4). The chosen candidate has the
   largest smaller |effect| of its two signs; its gain is signed so that it turns the robot left. When
   none steers, the choice is the paper's protocol (hinge 0, +0.05), marked not qualified.
   **Screened** (``Design.screen`` S >= 2): every candidate first runs on replicates 0..S-1 only,
   against all Kc zero-gain replicates; the ``keep`` candidates whose two signs move the course in
   opposite directions by the largest smaller |effect| (``screen``, no test) go on to replicates
   S..Kc-1, and the choice is made among them as above on all Kc replicates. The held-out test is
   untouched, so the verdict stays honest; what the screen costs in power is computed
   (``steering.power``, docs/paper-job.md, "The calibration's size").
2. **Held out**, replicates Kc..Kc+Kh-1 (other seeds: ``brain.perturb``): the zero-gain runs, the paper's
   protocol (hinge 0, gains -0.05 and +0.05) and the calibrated choice (its gain and the opposite).
   Each is judged by ``significance.judge``, Holm-corrected across the agents: "as intended" when the
   left gain turns left and its opposite right. ``rate_paper_protocol`` and ``rate_calibrated`` are the
   shares of agents "as intended" (of all agents: one whose runs failed counts as not).

A zero-gain run does not depend on the input hinge (s enters as gain x IMU signal: 0 at gain 0, bit
for bit the same run at any hinge), so it is simulated once, stored under input hinge 0, and shared by
every hinge. Runs per agent with n hinges: Kc (1 + 2 n M) for calibration (M magnitudes; screened
Kc + 2 n M S + 2 min(T, n M) (Kc - S)) plus at most 5 Kh held out (``runs_per_agent``); all of one
agent's runs of a phase go through one ``iter_batch``.
Runs live in ``steering_run`` (resumable like ``steer``: stored runs are skipped, runs are committed in
a fixed order), each agent's choice in ``calibration``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from sqlalchemy import select

from morphevo.analysis.commands import judge_commands
from morphevo.analysis.significance import (
    ALPHA,
    MIN_EFFECT,
    GainEffect,
    RobotSignificance,
    SteeringVerdict,
    course_turning_rate,
    judge,
    welch,
)
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_REPLICATES, check_count
from morphevo.sim.batch import check_threads
from morphevo.sim.course import COURSE_WINDOW_S
from morphevo.steering.steer import (
    EVOLVED_CHANNEL,
    Agent,
    PlannedRun,
    SteeringSetup,
    check_gains,
    new_runs_setup,
    steer_agent,
    steerable_agents,
    stored_replicates,
    trajectory,
)
from morphevo.store.db import Store, find_experiment
from morphevo.store.schema import Calibration, SteeringRun

#: The design sized by power (``steering.power.sized_design``; docs/paper-job.md, "The calibration's
#: size"): the paper's gain at every hinge, with both signs, screened on the first 3 replicates, the 2
#: best candidates on all 12 the choice is made on, judged on 14 more (other seeds): the fewest runs
#: that find a steering hinge of the largest body (29 hinges) moving the course by +-6 deg/s with 80 %
#: power at the measured scatter (and of any smaller body).
DEFAULT_MAGNITUDES: tuple[float, ...] = (0.05,)
DEFAULT_CALIBRATION_REPLICATES = 12
DEFAULT_HELD_OUT_REPLICATES = 14
#: Simulated seconds of every calibration run, as the paper's steering runs.
DEFAULT_DURATION = 30.0
#: Smallest share of the zero-gain displacement a steering gain must keep.
MIN_KEPT = 0.5
#: The paper's protocol: s into hinge 0 with gains -0.05 and +0.05.
PAPER_HINGE, PAPER_GAIN = 0, 0.05
#: Most magnitudes of one calibration (each costs 2 n Kc runs per agent of n hinges).
MAX_MAGNITUDES = 10
#: The screen of the sized design: every candidate on replicates 0..S-1, the T best on all Kc (0, 0:
#: every candidate on all Kc).
DEFAULT_SCREEN_REPLICATES = 3
DEFAULT_KEPT_CANDIDATES = 2
#: Most candidates a screen keeps.
MAX_KEPT_CANDIDATES = 1_000
#: Shortest run the course turning rate measures: two windows and one 5-Hz sample more (s).
MIN_DURATION = 2 * COURSE_WINDOW_S + 0.2


@dataclass(frozen=True)
class Design:
    """What a calibration tries: gain ``magnitudes`` (each with both signs) at every hinge, on
    ``calibration`` replicates 0..Kc-1, judged on ``held_out`` replicates Kc..Kc+Kh-1; with ``screen``
    S >= 2 every candidate first on replicates 0..S-1 and the ``keep`` best of them on the rest (0, 0:
    no screen; ``DEFAULT_DESIGN`` is the design sized by power, screened)."""

    magnitudes: tuple[float, ...] = DEFAULT_MAGNITUDES
    calibration: int = DEFAULT_CALIBRATION_REPLICATES
    held_out: int = DEFAULT_HELD_OUT_REPLICATES
    screen: int = 0
    keep: int = 0

    def __post_init__(self) -> None:
        magnitudes = check_gains(self.magnitudes)
        if any(m <= 0 for m in magnitudes):
            raise MorphevoError(f"gain magnitudes must be > 0 (both signs are tried), not {list(magnitudes)}")
        check_count("the number of magnitudes", len(magnitudes), MAX_MAGNITUDES)
        for name in ("calibration", "held_out"):
            # Welch's test needs two replicates per group.
            check_count(
                f"{name.replace('_', '-')} replicates", getattr(self, name), MAX_REPLICATES, minimum=2
            )
        check_count("replicates in all", self.calibration + self.held_out, MAX_REPLICATES)
        check_count("screen replicates", self.screen, self.calibration - 1, minimum=0)
        if self.screen == 1:  # the screen's effects come from Welch's test, like the calibration's
            raise MorphevoError("screen replicates must be 0 (no screen) or >= 2, not 1")
        if self.screen:
            check_count("kept candidates", self.keep, MAX_KEPT_CANDIDATES)
        elif self.keep != 0:
            raise MorphevoError(f"kept candidates ({self.keep}) need screen replicates (>= 2)")
        object.__setattr__(self, "magnitudes", tuple(sorted(magnitudes)))

    @property
    def calibration_replicates(self) -> range:
        return range(self.calibration)

    @property
    def held_out_replicates(self) -> range:
        return range(self.calibration, self.calibration + self.held_out)

    @property
    def screen_replicates(self) -> range:
        """The replicates every candidate runs on: 0..S-1 when screened, else all Kc."""
        return range(self.screen or self.calibration)

    def key(self) -> str:
        """What the choice depends on, as stored in ``calibration.design``."""
        screened = {"screen_replicates": self.screen, "kept_candidates": self.keep} if self.screen else {}
        return json.dumps(
            {"magnitudes": list(self.magnitudes), "calibration_replicates": self.calibration} | screened
        )

    @classmethod
    def from_key(cls, key: str, held_out: int) -> Design:
        """The design stored as ``key`` (``Design.key``) with ``held_out`` held-out replicates."""
        found = json.loads(key)
        return cls(
            tuple(found["magnitudes"]),
            int(found["calibration_replicates"]),
            held_out,
            int(found.get("screen_replicates", 0)),
            int(found.get("kept_candidates", 0)),
        )

    def calibration_runs(self, hinges: int) -> int:
        """Calibration runs of one agent of ``hinges`` hinges: Kc zero-gain runs and 2 n M per replicate
        of every candidate, or when screened 2 n M S and 2 min(T, n M) (Kc - S) for the kept ones."""
        candidates = max(hinges, 1) * len(self.magnitudes)
        if not self.screen:
            return self.calibration * (1 + 2 * candidates)
        rest = self.calibration - self.screen
        return self.calibration + 2 * candidates * self.screen + 2 * min(self.keep, candidates) * rest

    def runs_per_agent(self, hinges: int) -> int:
        """The most runs one agent of ``hinges`` hinges costs: ``calibration_runs`` + 5 Kh."""
        return self.calibration_runs(hinges) + 5 * self.held_out


#: The design sized by power (the defaults above): what ``morphevo calibrate`` and the paper job run.
DEFAULT_DESIGN = Design(
    DEFAULT_MAGNITUDES,
    DEFAULT_CALIBRATION_REPLICATES,
    DEFAULT_HELD_OUT_REPLICATES,
    DEFAULT_SCREEN_REPLICATES,
    DEFAULT_KEPT_CANDIDATES,
)


@dataclass(frozen=True)
class Candidate:
    """Input hinge and gain magnitude, with the effects of +m and -m on the calibration replicates and
    the smaller share of the zero-gain displacement the two keep."""

    input_hinge: int
    magnitude: float
    plus: GainEffect
    minus: GainEffect
    kept: float

    @property
    def steers(self) -> bool:
        """Both signs significant, opposite, large enough, and the robot still walks."""
        effects = (self.plus, self.minus)
        return (
            all(e.p < ALPHA and abs(e.effect) >= MIN_EFFECT for e in effects)
            and self.plus.effect * self.minus.effect < 0
            and self.kept >= MIN_KEPT
        )

    @property
    def score(self) -> float:
        return min(abs(self.plus.effect), abs(self.minus.effect))

    @property
    def left_gain(self) -> float:
        """The signed gain that turns the robot left (positive effect)."""
        return self.magnitude if self.plus.effect > 0 else -self.magnitude

    def record(self) -> dict[str, float]:
        return {
            "input_hinge": self.input_hinge,
            "magnitude": self.magnitude,
            "effect_plus": self.plus.effect,
            "p_plus": self.plus.p,
            "effect_minus": self.minus.effect,
            "p_minus": self.minus.p,
            "kept": self.kept,
        }


@dataclass(frozen=True)
class Judgement:
    """One protocol's held-out verdict of an agent: the gains used (left one first), their effects
    (deg/s, with CIs and uncorrected p) and the Holm-corrected p; ``verdict`` "failed" when runs failed.
    ``commands``: the command verdict of the same runs, gain 0 and both gains as commands
    (``analysis.commands``: whether the feedback of goto has a command for each side)."""

    input_hinge: int
    gains: tuple[float, float]
    verdict: str
    p_adjusted: float | None = None
    effects: tuple[GainEffect, ...] = ()
    commands: str = "failed"

    def record(self) -> dict:
        return {
            "input_hinge": self.input_hinge,
            "gains": list(self.gains),
            "verdict": self.verdict,
            "p_adjusted": self.p_adjusted,
            "commands": self.commands,
            "effects": [
                {"gain": e.gain, "effect": e.effect, "low": e.low, "high": e.high, "p": e.p}
                for e in self.effects
            ],
        }


@dataclass
class AgentCalibration:
    """One agent's calibration: its choice (and whether it qualified) and both held-out judgements."""

    robot: int
    hinges: int
    choice: Calibration
    calibrated: Judgement | None = None
    paper: Judgement | None = None

    def record(self) -> dict:
        assert self.calibrated is not None and self.paper is not None
        return {
            "robot": self.robot,
            "hinges": self.hinges,
            "input_hinge": self.choice.input_hinge,
            "gain": self.choice.gain,
            "qualified": self.choice.qualified,
            "verdict": self.calibrated.verdict,
            "calibrated": self.calibrated.record(),
            "paper_protocol": self.paper.record(),
            "candidates": self.choice.candidates,
        }


@dataclass
class CalibrationResult:
    """What ``run_calibration`` did and found."""

    experiment: str
    setup: SteeringSetup
    design: Design
    agents: list[AgentCalibration] = field(default_factory=list)
    ran: int = 0
    already_stored: int = 0
    notes: list[str] = field(default_factory=list)

    def rate(self, protocol: str) -> float:
        """Share of the agents "as intended" under ``protocol`` ("calibrated" or "paper")."""
        verdicts = [getattr(a, protocol).verdict for a in self.agents]
        return (
            sum(v == SteeringVerdict.AS_INTENDED for v in verdicts) / len(verdicts) if verdicts else math.nan
        )

    def record(self) -> dict:
        return {
            "experiment": self.experiment,
            "setup": self.setup.describe(),
            "design": {
                "magnitudes": list(self.design.magnitudes),
                "calibration_replicates": list(self.design.calibration_replicates),
                "held_out_replicates": list(self.design.held_out_replicates),
                "alpha": ALPHA,
                "min_effect_deg_per_s": MIN_EFFECT,
                "min_kept": MIN_KEPT,
            },
            "runs_simulated": self.ran,
            "runs_already_stored": self.already_stored,
            "agents": [a.record() for a in self.agents],
            "rate_paper_protocol": self.rate("paper"),
            "rate_calibrated": self.rate("calibrated"),
            "notes": self.notes,
        }


#: Stored runs of one agent: (input hinge, gain, replicate) -> row.
_Runs = dict[tuple[int, float, int], SteeringRun]


def _key(hinge: int, gain: float, replicate: int) -> tuple[int, float, int]:
    """Where a run is stored: a zero-gain run under hinge 0 (it is the same run at every hinge)."""
    return (hinge if gain != 0 else PAPER_HINGE, gain, replicate)


def tried_inputs(agent: Agent) -> list[int]:
    """Where a calibration tries the input: the agent's evolved channel when it has one, else every
    hinge."""
    assert agent.body is not None and agent.brain is not None
    if agent.brain.input_weights is not None:
        return [EVOLVED_CHANNEL]
    return list(range(len(agent.body.hinges)))


def _stored(store: Store, agent: Agent, setup: SteeringSetup) -> _Runs:
    """Every stored run of the agent under ``setup``'s dynamics, physics and duration, at the inputs it
    is calibrated at and at the paper's hinge (the zero-gain runs, the paper's protocol)."""
    runs: _Runs = {}
    with store.session() as session:
        for hinge in sorted({PAPER_HINGE, *tried_inputs(agent)}):
            individual = agent.chosen.individual_id
            own = stored_replicates(session, [individual], SteeringSetup(hinge, *_rest(setup)))
            runs.update({(hinge, gain, r): run for (_, gain, r), run in own.items()})
    return runs


def _rest(setup: SteeringSetup) -> tuple[str, float, str]:
    return setup.physics, setup.duration, setup.dynamics


def _simulate(
    store: Store,
    agent: Agent,
    setup: SteeringSetup,
    wanted: Sequence[tuple[int, float, int]],
    seed: int,
    threads: int | None,
    result: CalibrationResult,
    tick: Callable[[], None],
) -> _Runs:
    """Simulate the runs of ``wanted`` (hinge, gain, replicate) not stored yet, in that order; return
    every run of the agent under ``setup``'s dynamics, physics and duration."""
    done = _stored(store, agent, setup)
    keys = list(dict.fromkeys(_key(*k) for k in wanted))
    todo = [k for k in keys if k not in done]
    result.already_stored += len(keys) - len(todo)
    planned = [PlannedRun(SteeringSetup(h, *_rest(setup)), g, r) for h, g, r in todo]
    for run in steer_agent(store, agent, planned, seed, threads):
        done[(run.input_hinge, run.gain, run.replicate)] = run
        result.ran += 1
        tick()
    return done


def _group(runs: _Runs, hinge: int, gain: float, replicates: range) -> list[SteeringRun] | None:
    """The runs of one (hinge, gain) over ``replicates``, or None when one failed."""
    group = [runs[_key(hinge, gain, r)] for r in replicates]
    return None if any(run.failure for run in group) else group


def _rates(group: Sequence[SteeringRun]) -> list[float]:
    return [course_turning_rate(trajectory(run)) for run in group]


def _effect(gain: float, steered: Sequence[SteeringRun], zero: Sequence[SteeringRun]) -> GainEffect:
    effect, low, high, p = welch(_rates(steered), _rates(zero))
    return GainEffect(gain, effect, low, high, p, len(steered), len(zero))


#: A candidate before its effects: (input hinge, gain magnitude).
Input = tuple[int, float]


def candidates(
    runs: _Runs, inputs: Sequence[Input], replicates: range, zero_replicates: range
) -> tuple[list[Candidate], list[str]]:
    """Every (input hinge, magnitude) of ``inputs`` with its effects on ``replicates`` against the
    zero-gain runs of ``zero_replicates``, and a note per candidate left out because a run failed.
    ``MorphevoError`` when a zero-gain run failed (nothing to compare with)."""
    zero = _group(runs, PAPER_HINGE, 0.0, zero_replicates)
    if zero is None:
        raise MorphevoError("a zero-gain calibration run failed")
    walked = float(np.mean([run.fitness for run in zero]))
    found, notes = [], []
    for hinge, m in inputs:
        plus, minus = _group(runs, hinge, m, replicates), _group(runs, hinge, -m, replicates)
        if plus is None or minus is None:
            notes.append(f"hinge {hinge}, gain +-{m:g}: a run failed, not a candidate")
            continue
        kept = min(np.mean([r.fitness for r in group]) for group in (plus, minus))
        share = float(kept / walked) if walked > 0 else 0.0
        found.append(Candidate(hinge, m, _effect(m, plus, zero), _effect(-m, minus, zero), share))
    return found, notes


def screen(found: Sequence[Candidate], keep: int) -> list[Candidate]:
    """The ``keep`` candidates whose two signs move the course in opposite directions by the largest
    smaller |effect| (no test; the first on ties)."""
    opposite = [c for c in found if c.plus.effect * c.minus.effect < 0]
    return sorted(opposite, key=lambda c: -c.score)[:keep]


def finalists(
    runs: _Runs, inputs: Sequence[Input], design: Design
) -> tuple[list[Input], list[Candidate], list[str]]:
    """The inputs that run on all Kc calibration replicates (all of ``inputs`` unless ``design`` screens:
    then the ``screen``'s), the candidates of the screen (none unscreened) and its notes.
    ``MorphevoError`` as ``candidates``."""
    if not design.screen:
        return list(inputs), [], []
    found, notes = candidates(runs, inputs, design.screen_replicates, design.calibration_replicates)
    return [(c.input_hinge, c.magnitude) for c in screen(found, design.keep)], found, notes


def choose(found: Sequence[Candidate]) -> Candidate | None:
    """The steering candidate with the largest smaller |effect| (the first on ties), or None."""
    steering = [c for c in found if c.steers]
    return max(steering, key=lambda c: c.score) if steering else None


def _stored_choice(store: Store, individual: int, setup: SteeringSetup, design: Design) -> Calibration | None:
    """The agent's choice stored under ``setup``'s dynamics, physics and duration and ``design``."""
    where = (
        (Calibration.individual_id == individual)
        & (Calibration.dynamics == setup.dynamics)
        & (Calibration.physics == setup.physics)
        & (Calibration.duration == setup.duration)
        & (Calibration.design == design.key())
    )
    with store.session() as session:
        return session.scalar(select(Calibration).where(where))


def _choice(
    store: Store,
    agent: Agent,
    setup: SteeringSetup,
    design: Design,
    runs: _Runs,
    notes: list[str],
    screened: tuple[list[Input], list[Candidate], list[str]],
) -> Calibration:
    """The agent's stored choice, or the one its calibration runs give among the ``screened`` inputs
    (``finalists``; then stored; candidates left out are noted in ``notes``)."""
    individual = agent.chosen.individual_id
    stored = _stored_choice(store, individual, setup, design)
    if stored is not None:
        return stored
    kept, screened_out, left_out = screened
    replicates = design.calibration_replicates
    found, failed = candidates(runs, kept, replicates, replicates)
    notes += [f"individual {individual}, {note}" for note in left_out + failed]
    best = choose(found)
    choice = Calibration(
        individual_id=individual,
        dynamics=setup.dynamics,
        physics=setup.physics,
        duration=setup.duration,
        design=design.key(),
        input_hinge=PAPER_HINGE if best is None else best.input_hinge,
        gain=PAPER_GAIN if best is None else best.left_gain,
        qualified=best is not None,
        candidates=[c.record() for c in found] + [c.record() | {"stage": "screen"} for c in screened_out],
    )
    with store.transaction() as session:
        session.add(choice)
    return choice


def _judge(
    agents: Sequence[AgentCalibration],
    runs: Mapping[int, _Runs],
    design: Design,
    protocol: Callable[[AgentCalibration], tuple[int, float]],
) -> list[Judgement]:
    """Each agent's held-out judgement under ``protocol`` (agent -> input hinge, left gain), Holm across
    the agents whose runs all succeeded. The gains enter ``judge`` as commands: +|g| for the left gain,
    -|g| for its opposite, so "as intended" means the left gain turns left and the other right."""
    replicates = design.held_out_replicates
    groups = {}
    for agent in agents:
        hinge, left = protocol(agent)
        own = runs[agent.robot]
        zero, lefts = _group(own, PAPER_HINGE, 0.0, replicates), _group(own, hinge, left, replicates)
        rights = _group(own, hinge, -left, replicates)
        if zero is not None and lefts is not None and rights is not None:
            groups[str(agent.robot)] = {0.0: [trajectory(r) for r in zero]} | {
                abs(left): [trajectory(r) for r in lefts],
                -abs(left): [trajectory(r) for r in rights],
            }
    verdicts: dict[str, RobotSignificance] = {v.robot_id: v for v in judge(groups)} if groups else {}
    commands = {v.robot_id: str(v.verdict) for v in judge_commands(groups)} if groups else {}
    judged = []
    for agent in agents:
        hinge, left = protocol(agent)
        found = verdicts.get(str(agent.robot))
        if found is None:
            judged.append(Judgement(hinge, (left, -left), "failed"))
            continue
        sign = math.copysign(1.0, left)
        effects = tuple(
            GainEffect(e.gain * sign, e.effect, e.low, e.high, e.p, e.n, e.n_zero) for e in found.effects
        )
        verdict, turns = str(found.verdict), commands[str(agent.robot)]
        judged.append(Judgement(hinge, (left, -left), verdict, found.p_adjusted, effects, turns))
    return judged


def run_calibration(
    store: Store,
    experiment: int | str,
    design: Design | None = None,
    *,
    dynamics: str | None = None,
    physics: str | None = None,
    duration: float = DEFAULT_DURATION,
    threads: int | None = None,
    progress: Callable[[], None] = lambda: None,
) -> CalibrationResult:
    """Calibrate every chosen agent of ``experiment`` by ``design`` (default ``DEFAULT_DESIGN``) and judge
    the choice and the paper's protocol on held-out replicates (module docstring). ``dynamics`` and
    ``physics`` None take the experiment's. All input is checked before the first run; ``progress`` is
    called after every run simulated."""
    design = design or DEFAULT_DESIGN
    check_threads(threads)
    with store.session() as session:
        found = find_experiment(session, experiment)
        setup = new_runs_setup(found, PAPER_HINGE, physics, duration, dynamics)
        check_measurable(setup.duration)
        steerable, notes = steerable_agents(session, found, setup)
    result = CalibrationResult(found.name, setup, design, notes=notes)
    runs: dict[int, _Runs] = {}
    for agent in steerable:
        individual = agent.chosen.individual_id
        if agent.body is None:
            result.notes.append(f"individual {individual} left out: {agent.problem}")
            continue
        hinges = len(agent.body.hinges)
        inputs = candidate_inputs(agent, design)
        wanted = [(0, 0.0, r) for r in design.calibration_replicates] + both_signs(
            inputs, design.screen_replicates
        )
        own = _simulate(store, agent, setup, wanted, found.seed, threads, result, progress)
        try:
            screened = finalists(own, inputs, design)
            if design.screen:
                rest = both_signs(screened[0], range(design.screen, design.calibration))
                own = _simulate(store, agent, setup, rest, found.seed, threads, result, progress)
            choice = _choice(store, agent, setup, design, own, result.notes, screened)
        except MorphevoError as exc:
            result.notes.append(f"individual {individual} left out: {exc}")
            continue
        held = held_out_keys(choice.input_hinge, choice.gain, design.held_out_replicates)
        runs[individual] = _simulate(store, agent, setup, held, found.seed, threads, result, progress)
        result.agents.append(AgentCalibration(individual, hinges, choice))
    return _judge_all(result, runs)


def candidate_inputs(agent: Agent, design: Design) -> list[Input]:
    """Every (input hinge, magnitude) a calibration of ``agent`` by ``design`` tries."""
    return [(h, m) for h in tried_inputs(agent) for m in design.magnitudes]


def both_signs(inputs: Sequence[Input], replicates: range) -> list[tuple[int, float, int]]:
    """(input hinge, gain, replicate) of both signs of every input over ``replicates``."""
    return [(h, sign * m, r) for h, m in inputs for sign in (1, -1) for r in replicates]


def held_out_keys(input_hinge: int, gain: float, replicates: range) -> list[tuple[int, float, int]]:
    """Where the held-out runs of a choice (``input_hinge``, left ``gain``) are stored, as (input hinge,
    gain, replicate): the zero-gain runs, the paper's protocol and the choice, over ``replicates``."""
    return list(
        dict.fromkeys(
            _key(hinge, g, r)
            for hinge, left in ((PAPER_HINGE, PAPER_GAIN), (input_hinge, gain))
            for g in (0.0, left, -left)
            for r in replicates
        )
    )


def _judge_all(result: CalibrationResult, runs: Mapping[int, _Runs]) -> CalibrationResult:
    """Both held-out judgements of every agent of ``result`` (each protocol Holm-corrected across them)."""
    design = result.design
    calibrated = _judge(result.agents, runs, design, lambda a: (a.choice.input_hinge, a.choice.gain))
    paper = _judge(result.agents, runs, design, lambda a: (PAPER_HINGE, PAPER_GAIN))
    for agent, mine, theirs in zip(result.agents, calibrated, paper, strict=True):
        agent.calibrated, agent.paper = mine, theirs
    return result


def stored_calibration(
    store: Store,
    experiment: int | str,
    design: Design,
    *,
    dynamics: str | None = None,
    physics: str | None = None,
    duration: float = DEFAULT_DURATION,
) -> CalibrationResult:
    """What ``run_calibration`` answers for what is stored, simulating and writing nothing (for the
    report): every chosen agent with a choice stored under ``design`` and all its held-out runs, judged
    as there; the others are noted (not calibrated, or held-out runs missing)."""
    with store.session() as session:
        found = find_experiment(session, experiment)
        setup = new_runs_setup(found, PAPER_HINGE, physics, duration, dynamics)
        steerable, notes = steerable_agents(session, found, setup)
    result = CalibrationResult(found.name, setup, design, notes=notes)
    runs: dict[int, _Runs] = {}
    for agent in steerable:
        individual = agent.chosen.individual_id
        choice = None if agent.body is None else _stored_choice(store, individual, setup, design)
        if agent.body is None or choice is None:
            result.notes.append(f"individual {individual}: no calibration stored")
            continue
        own = _stored(store, agent, setup)
        held = held_out_keys(choice.input_hinge, choice.gain, design.held_out_replicates)
        missing = [key for key in held if key not in own]
        if missing:
            result.notes.append(f"individual {individual}: {len(missing)} held-out runs not stored")
            continue
        runs[individual] = own
        result.agents.append(AgentCalibration(individual, len(agent.body.hinges), choice))
    return _judge_all(result, runs)


def check_measurable(duration: float, purpose: str = "to calibrate") -> None:
    """Refuse runs too short for the course turning rate (two windows and a sample): ``MorphevoError``
    saying what they were too short for (``purpose``)."""
    if duration < MIN_DURATION:
        raise MorphevoError(
            f"duration {duration:g} s is too short {purpose}: the course turning rate needs "
            f"at least {MIN_DURATION:g} s (two {COURSE_WINDOW_S:g}-s windows and a sample)"
        )
