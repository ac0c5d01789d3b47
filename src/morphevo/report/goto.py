"""The goto evaluation for the report, made from the store: the success table and the paths figure of
each evaluation, and for the summary the directions every agent reached (``GotoDigest``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib import colormaps
from matplotlib.figure import Figure
from sqlalchemy import inspect, select
from sqlalchemy.orm import Session

from morphevo.errors import MorphevoError
from morphevo.goto.evaluate import (
    ANY_DIRECTION,
    DIRECTIONS,
    GOAL_DIRECTIONS,
    AgentResult,
    GotoDesign,
    goto_results,
)
from morphevo.goto.path import draw_target, targets_around
from morphevo.report import html
from morphevo.report.terms import physics
from morphevo.store.schema import GotoAgent, GotoEvaluation, GotoRun

#: Agents per row of the figure.
AGENTS_PER_ROW = 3
#: Colours of the 8 directions (a cyclic map), and of the open loop.
_CMAP = "hsv"
_OPEN_LOOP = "0.55"


def stored_replicates(session: Session, evaluation_id: int) -> int:
    """The replicates every agent of the evaluation has (the least over its agents; 0 without runs)."""
    agents = list(session.scalars(select(GotoAgent.id).where(GotoAgent.evaluation_id == evaluation_id)))
    counts = []
    for agent_id in agents:
        replicates = session.scalars(select(GotoRun.replicate).where(GotoRun.agent_id == agent_id)).all()
        if replicates:
            counts.append(max(replicates) + 1)
    return min(counts, default=0)


def evaluations(session: Session, experiment_id: int) -> list[GotoEvaluation]:
    """The experiment's goto evaluations, oldest first (none in a store that predates their tables)."""
    if not inspect(session.get_bind()).has_table(GotoEvaluation.__tablename__):
        return []
    query = (
        select(GotoEvaluation)
        .where(GotoEvaluation.experiment_id == experiment_id)
        .order_by(GotoEvaluation.id)
    )
    return list(session.scalars(query))


def plot_goto_paths(
    session: Session, evaluation: GotoEvaluation, path: str | Path, replicate: int = 0
) -> Path:
    """Per agent, the feedback paths of ``replicate`` to the 8 targets (one colour each, the target's
    arrival circle dashed) and the open-loop path (grey)."""
    design = GotoDesign.from_key(evaluation.design)
    rows = list(
        session.scalars(
            select(GotoAgent).where(GotoAgent.evaluation_id == evaluation.id).order_by(GotoAgent.id)
        )
    )
    rows = [row for row in rows if row.distance is not None and row.distance >= design.min_distance]
    if not rows:
        raise MorphevoError(f"goto evaluation {evaluation.id} has no agent with paths yet")
    columns = min(len(rows), AGENTS_PER_ROW)
    fig = Figure(figsize=(4.2 * columns, 4.0 * math.ceil(len(rows) / AGENTS_PER_ROW)), layout="constrained")
    cmap = colormaps[_CMAP]
    for index, row in enumerate(rows):
        axes = fig.add_subplot(math.ceil(len(rows) / AGENTS_PER_ROW), columns, index + 1)
        runs = session.scalars(
            select(GotoRun).where(GotoRun.agent_id == row.id, GotoRun.replicate == replicate)
        )
        targets = targets_around(row.distance, DIRECTIONS)
        for run in runs:
            if run.failure is not None:
                continue
            if run.direction == ANY_DIRECTION:
                if run.gain == 0:
                    axes.plot(run.x, run.y, color=_OPEN_LOOP, linewidth=1.2, label="open loop")
            else:
                axes.plot(run.x, run.y, color=cmap(run.direction / DIRECTIONS), linewidth=0.9)
        for direction, target in enumerate(targets):
            draw_target(axes, target, design.radius * row.distance, cmap(direction / DIRECTIONS))
        axes.plot(0, 0, "k+", markersize=9)
        axes.set_aspect("equal", adjustable="datalim")
        axes.set(
            title=f"robot {row.individual_id} (D = {row.distance:.2f} m)", xlabel="x (m)", ylabel="y (m)"
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


@dataclass
class GotoDigest:
    """One stored goto evaluation: its id, its design in words, the replicates every agent has, and each
    agent's result."""

    evaluation_id: int
    description: str
    replicates: int
    results: list[AgentResult]

    def reached(self) -> dict[str, tuple[int, int]]:
        """Robot id -> the directions reached by feedback and by the open loop."""
        return {
            str(r.robot): (r.successes(r.feedback), r.successes(r.open_loop))
            for r in self.results
            if r.distance
        }

    def goal(self, pick: str) -> int:
        """How many agents reached at least ``GOAL_DIRECTIONS`` directions by ``pick`` ("feedback",
        "open_loop")."""
        return sum(r.successes(getattr(r, pick)) >= GOAL_DIRECTIONS for r in self.results)


def goto_digest(session: Session, evaluation: GotoEvaluation, replicates: int | None = None) -> GotoDigest:
    """The evaluation's results (every stored replicate unless ``replicates``) and its design in words."""
    design = GotoDesign.from_key(evaluation.design)
    key = json.loads(evaluation.design)
    replicates = replicates or stored_replicates(session, evaluation.id)
    description = (
        f"evaluation {evaluation.id}: {design.duration:g} s per run, {replicates} replicate(s), arrival "
        f"radius {design.radius:g} D, fixed gains ×{', ×'.join(f'{g:g}' for g in design.fixed)}, dynamics "
        f"{key['dynamics']}, physics {physics(key['physics'])}"
    )
    return GotoDigest(
        evaluation.id, description, replicates, goto_results(session, evaluation.id, design, replicates)
    )


def _table(digest: GotoDigest, name: str) -> html.Table:
    rows = []
    for result in digest.results:
        data = result.as_dict()
        best = data["best_fixed_gain"]
        rows.append(
            [
                result.robot,
                result.choice.input_hinge,
                f"{result.choice.left_gain:g} ({result.choice.source})",
                result.distance,
                f"{data['successes']} of 8",
                f"{data['baseline_successes']} of 8",
                "-" if best is None else f"{data['best_fixed_successes']} of 8 ({best:g})",
                data["success_rate"],
                data["note"] or "",
            ]
        )
    header = [
        "robot",
        "input hinge",
        "left gain",
        f"{html.term('goto-d', 'D')} (m)",
        "feedback",
        "open loop",
        "best fixed gain",
        "feedback rate",
        "note",
    ]
    caption = (
        f"Goto evaluation {digest.evaluation_id} of {name}: per agent the directions "
        f"{html.term('goto-reached', 'reached')} of 8."
    )
    reading = (
        "Feedback, the open loop and the best fixed gain (the gain in brackets) on the "
        "same targets and replicates; feedback rate: the share of feedback runs that reached their target."
    )
    return html.Table(header, rows, caption, kind="the goto table", reading=reading)


def goto_table(session: Session, evaluation: GotoEvaluation, replicates: int | None = None) -> html.Table:
    """The success table: per agent its choice, D, and directions reached by feedback, open loop and the
    best fixed gain (each: reached by at least half of the replicates)."""
    return _table(goto_digest(session, evaluation, replicates), evaluation.experiment.name)


def goto_section(
    session: Session, evaluation: GotoEvaluation, folder: str | Path, digest: GotoDigest | None = None
) -> html.Section:
    """The report's section of one goto evaluation: the success table and the paths figure (written into
    ``folder``); ``digest``: its results where already read."""
    digest = digest or goto_digest(session, evaluation)
    name = evaluation.experiment.name
    figure = plot_goto_paths(session, evaluation, Path(folder) / f"goto-{evaluation.id}.png")
    return html.Section(
        f"goto {digest.description}",
        paragraphs=[f"The {html.term('goto', 'goto evaluation')} of {len(digest.results)} agent(s)."],
        tables=[_table(digest, name)],
        figures=[
            html.Figure(
                figure,
                f"Goto evaluation {evaluation.id} of {name}: per agent the feedback paths (replicate 0) to "
                "the 8 targets.",
                kind="the goto paths",
                reading="Each target in its colour with its arrival circle (dashed); grey: the open loop; "
                "+ the start.",
            )
        ],
        level=3,
    )


def goto_sections(
    session: Session, experiment_id: int, name: str, folder: Path
) -> tuple[list[html.Section], list[GotoDigest]]:
    """The experiment's goto part: a section per stored evaluation (none stored: no part), and their
    digests for the summary."""
    sections, digests = [], []
    for evaluation in evaluations(session, experiment_id):
        digest = goto_digest(session, evaluation)
        try:
            sections.append(goto_section(session, evaluation, folder, digest))
        except MorphevoError as exc:
            sections.append(
                html.Section(f"goto {digest.description}", [f"No paths to show: {exc}."], level=3)
            )
        digests.append(digest)
    if not sections:
        return [], []
    intro = html.Section(
        f"{name}: steering to a target (goto)",
        [f"Stored {html.term('goto', 'goto evaluations')} of {name}'s agents (docs/goto.md)."],
    )
    return [intro, *sections], digests


def goal_rows(name: str, digests: Sequence[GotoDigest]) -> list[list[object]]:
    """The summary's rows of an experiment's evaluations: agents, and how many reached the goal by
    feedback and by the open loop."""
    return [
        [
            name,
            d.description,
            len(d.results),
            f"{d.goal('feedback')} of {len(d.results)}",
            f"{d.goal('open_loop')} of {len(d.results)}",
        ]
        for d in digests
    ]
