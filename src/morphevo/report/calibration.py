"""The report's calibration part: per agent the calibrated choice and both held-out verdicts
(``steering.calibrate``), and for the summary the counts of each protocol's held-out verdicts.

Everything comes from the store: each stored choice (``calibration`` table) and the held-out runs,
judged again by ``calibrate.stored_calibration`` (nothing is simulated or written). A choice depends on
the gain magnitudes and the calibration replicates (its stored design); the held-out replicates are not
stored with it, so they come from the job's record where it has a calibration of that design, else they
are every held-out replicate stored for all the agents (the most a ``morphevo calibrate`` of these runs
could have used).
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy import select

from morphevo.analysis.significance import SteeringVerdict
from morphevo.report.html import Section, Table, term
from morphevo.report.replicates import effect_cell
from morphevo.report.terms import FAILED, HELD_OUT, family, physics, verdict
from morphevo.steering.calibrate import (
    PAPER_GAIN,
    PAPER_HINGE,
    AgentCalibration,
    CalibrationResult,
    Design,
    Judgement,
    held_out_keys,
    stored_calibration,
)
from morphevo.steering.steer import SteeringSetup, input_label
from morphevo.store.db import Store
from morphevo.store.schema import Calibration, ChosenAgent, Experiment, SteeringRun

#: The held-out verdict words, in the order the report counts them.
HELD_OUT_WORDS: tuple[str, ...] = (*(str(v) for v in SteeringVerdict), FAILED)


@dataclass
class CalibrationDigest:
    """One calibration for the summary: its setup and design in words, the agents judged, how many
    choices qualified, the held-out verdict counts (word -> count) of both protocols, and each agent's
    held-out verdict of its calibrated choice (robot id -> word)."""

    description: str
    agents: int
    qualified: int
    paper: dict[str, int] = field(default_factory=dict)
    calibrated: dict[str, int] = field(default_factory=dict)
    by_robot: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class _Group:
    """The stored choices of one calibration: dynamics, physics, duration and design key."""

    dynamics: str
    physics: str
    duration: float
    key: str

    @property
    def setup(self) -> SteeringSetup:
        return SteeringSetup(PAPER_HINGE, self.physics, self.duration, self.dynamics)


def _groups(store: Store, chosen: Sequence[ChosenAgent]) -> dict[_Group, list[Calibration]]:
    ids = [agent.individual_id for agent in chosen]
    with store.session() as session:
        rows = session.scalars(
            select(Calibration).where(Calibration.individual_id.in_(ids)).order_by(Calibration.id)
        ).all()
    groups: dict[_Group, list[Calibration]] = {}
    for row in rows:
        groups.setdefault(_Group(row.dynamics, row.physics, row.duration, row.design), []).append(row)
    return groups


def _stored_held_out(store: Store, group: _Group, rows: Sequence[Calibration], start: int) -> int:
    """The held-out replicates start, start + 1, ... every choice of ``rows`` has all its runs for."""
    setup = group.setup
    condition = (
        (SteeringRun.dynamics == setup.dynamics)
        & (SteeringRun.physics == setup.physics)
        & (SteeringRun.duration == setup.duration)
    )
    with store.session() as session:
        query = select(
            SteeringRun.individual_id, SteeringRun.input_hinge, SteeringRun.gain, SteeringRun.replicate
        ).where(SteeringRun.individual_id.in_([r.individual_id for r in rows]), condition)
        stored = {(i, h, g + 0.0, r) for i, h, g, r in session.execute(query)}
    counts = []
    for row in rows:
        k = 0
        while all(
            (row.individual_id, *key) in stored
            for key in held_out_keys(row.input_hinge, row.gain, range(start + k, start + k + 1))
        ):
            k += 1
        counts.append(k)
    return min(counts)


def _design(
    store: Store, group: _Group, rows: Sequence[Calibration], job: Mapping[str, Any] | None
) -> Design | str:
    """The calibration's design, or why it cannot be judged."""
    calibration = int(json.loads(group.key)["calibration_replicates"])
    settings = (job or {}).get("calibration")
    if (
        settings
        and (job or {}).get("physics") == group.physics
        and float(settings["duration"]) == group.duration
        and Design.from_key(group.key, 2).key() == _job_design(settings, 2).key()
    ):
        return _job_design(settings, settings["held_out_replicates"])
    held_out = _stored_held_out(store, group, rows, calibration)
    if held_out < 2:
        return (
            f"fewer than 2 held-out replicates (from replicate {calibration} on) are stored for every agent: "
            "run `morphevo calibrate` with these settings to judge the choices"
        )
    return Design.from_key(group.key, held_out)


def _job_design(settings: Mapping[str, Any], held_out: int) -> Design:
    """The design of a job record's ``calibration`` table with ``held_out`` replicates (a record of a
    job before screens has none)."""
    return Design(
        tuple(settings["magnitudes"]),
        settings["calibration_replicates"],
        held_out,
        settings.get("screen_replicates", 0),
        settings.get("kept_candidates", 0),
    )


def _gain(gain: float) -> str:
    return f"{gain:+g}"


def _candidate(agent: AgentCalibration) -> str:
    """The chosen candidate's calibration effects at +|g| and -|g| (deg/s), or '-' (not qualified)."""
    choice = agent.choice
    if not choice.qualified:
        return "-"
    for c in choice.candidates:
        if c.get("stage") == "screen":
            continue
        if c["input_hinge"] == choice.input_hinge and c["magnitude"] == abs(choice.gain):
            return f"{c['effect_plus']:+.2f} / {c['effect_minus']:+.2f} (kept {c['kept']:.2f})"
    return "-"


def _tried(candidates: Sequence[Mapping[str, Any]]) -> int:
    """How many candidates a calibration tried: those of its screen when it screened, else all."""
    screened = [c for c in candidates if c.get("stage") == "screen"]
    return len(screened or candidates)


def _judgement_cells(judgement: Judgement) -> list[object]:
    """Verdict, Holm-corrected p and the left and opposite gains' effects [CI] of one protocol."""
    by_gain = {e.gain: e for e in judgement.effects}
    left, right = judgement.gains
    effects = [effect_cell(by_gain[g]) if g in by_gain else "n/a" for g in (left, right)]
    shown = verdict(judgement.verdict, HELD_OUT)
    return [shown, "n/a" if judgement.p_adjusted is None else judgement.p_adjusted, *effects]


def held_out_counts(agents: Sequence[AgentCalibration], protocol: str) -> dict[str, int]:
    """The held-out verdict counts (word -> count, every word) of ``protocol`` ("paper" or "calibrated")."""
    found = Counter(getattr(a, protocol).verdict for a in agents)
    return {word: found[word] for word in HELD_OUT_WORDS}


def _section(result: CalibrationResult, description: str, name: str) -> tuple[Section, CalibrationDigest]:
    design = result.design
    agents = result.agents
    digest = CalibrationDigest(
        description,
        len(agents),
        sum(a.choice.qualified for a in agents),
        held_out_counts(agents, "paper"),
        held_out_counts(agents, "calibrated"),
        {str(a.robot): a.calibrated.verdict for a in agents if a.calibrated is not None},
    )
    calibration, held = design.calibration_replicates, design.held_out_replicates
    magnitudes = ", ".join(f"{m:g}" for m in design.magnitudes)
    held_out = term("held-out", "held out")
    screened = (
        f" (every candidate on 0-{design.screen - 1}, the {design.keep} best of them on all)"
        if design.screen
        else ""
    )
    section = Section(
        f"calibration, {description}",
        [
            f"Gains ±{magnitudes} on calibration replicates {calibration.start}-{calibration.stop - 1}"
            f"{screened}, {held_out}: {held.start}-{held.stop - 1}; {len(agents)} agents.",
            f"Choices {term('qualified', 'qualified')}: {digest.qualified} of {len(agents)}.",
        ],
        notes=list(result.notes),
        level=3,
    )
    choices = [
        [
            a.robot,
            a.hinges,
            _tried(a.choice.candidates),
            input_label(a.choice.input_hinge),
            _gain(a.choice.gain),
            "yes" if a.choice.qualified else "no (paper's protocol)",
            _candidate(a),
        ]
        for a in agents
    ]
    section.tables.append(
        Table(
            [
                "robot",
                "hinges",
                "candidates",
                "input hinge",
                "gain g (left)",
                "qualified",
                "calibration effect at +|g| / -|g| (deg/s)",
            ],
            choices,
            f"The calibrated choice per agent of {name}.",
            kind="the calibrated choices",
            reading="Candidates: hinge × magnitude, both signs; the gain chosen is signed so that it turns "
            f"the robot left; its {term('effect', 'effects')} on the calibration replicates with the "
            f"{term('displacement-kept', 'displacement kept')} (the smaller of the two signs').",
        )
    )
    held_rows = []
    for a in agents:
        assert a.paper is not None and a.calibrated is not None
        held_rows.append([a.robot, *_judgement_cells(a.paper), *_judgement_cells(a.calibrated)])
    section.tables.append(
        Table(
            [
                "robot",
                term("paper-protocol", "paper protocol"),
                "p, Holm",
                f"+{PAPER_GAIN:g}: effect (deg/s) [95% CI]",
                f"-{PAPER_GAIN:g}: effect [95% CI]",
                "calibrated",
                "p, Holm",
                "g: effect (deg/s) [95% CI]",
                "-g: effect [95% CI]",
            ],
            held_rows,
            f"Replicates {held.start}-{held.stop - 1} of {name}, {held_out}: per agent the "
            f"{family(HELD_OUT, 'held-out verdict')} of both protocols.",
            kind="the held-out verdicts",
            reading="p: Holm-corrected across the agents; effects on the course turning rate (deg/s, left "
            "positive) of the left gain and its opposite, with Welch's 95% intervals.",
        )
    )
    return section, digest


def calibration_sections(
    store: Store,
    experiment: Experiment,
    chosen: Sequence[ChosenAgent],
    job: Mapping[str, Any] | None = None,
) -> tuple[list[Section], list[CalibrationDigest]]:
    """The experiment's calibration part, a section per calibration stored for its chosen agents (no
    calibration: no part), and their digests for the summary."""
    sections = [
        Section(
            f"{experiment.name}: calibration",
            [
                f"The {term('calibration', 'calibration')} of the chosen agents, beside "
                + term("paper-protocol", "the paper's protocol")
                + "."
            ],
        )
    ]
    digests = []
    for group, rows in _groups(store, chosen).items():
        key = json.loads(group.key)
        description = (
            f"dynamics {group.dynamics}, physics {physics(group.physics)}, {group.duration:g} s per run, "
            f"magnitudes {', '.join(f'{m:g}' for m in key['magnitudes'])}, {key['calibration_replicates']} "
            "calibration replicates"
        )
        design = _design(store, group, rows, job)
        if isinstance(design, str):
            sections.append(Section(f"calibration, {description}", [f"Not judged: {design}."], level=3))
            continue
        g = group
        result = stored_calibration(
            store, experiment.id, design, dynamics=g.dynamics, physics=g.physics, duration=g.duration
        )
        section, digest = _section(result, description, experiment.name)
        sections.append(section)
        digests.append(digest)
    return (sections if len(sections) > 1 else []), digests
