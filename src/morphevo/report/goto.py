"""The goto evaluation for the report, made from the store: the success table and the paths figure."""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib import colormaps
from matplotlib.figure import Figure
from sqlalchemy import select
from sqlalchemy.orm import Session

from morphevo.errors import MorphevoError
from morphevo.goto.evaluate import ANY_DIRECTION, DIRECTIONS, GotoDesign, goto_results
from morphevo.goto.path import draw_target, targets_around
from morphevo.report import html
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
    """The experiment's goto evaluations, oldest first."""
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


def goto_table(session: Session, evaluation: GotoEvaluation, replicates: int | None = None) -> html.Table:
    """The success table: per agent its choice, D, and directions reached by feedback, open loop and the
    best fixed gain (each: reached by at least half of the replicates)."""
    design = GotoDesign.from_key(evaluation.design)
    replicates = replicates or stored_replicates(session, evaluation.id)
    rows = []
    for result in goto_results(session, evaluation.id, design, replicates):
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
        "D (m)",
        "feedback",
        "open loop",
        "best fixed gain",
        "feedback rate",
        "note",
    ]
    caption = (
        f"Targets at D in 8 directions, {replicates} replicate(s) each, {design.duration:g} s per run; a "
        f"direction counts when at least half of its replicates come within {design.radius:g} D of it."
    )
    return html.Table(header, rows, caption)


def goto_section(session: Session, evaluation: GotoEvaluation, folder: str | Path) -> html.Section:
    """The report's section of one goto evaluation: the success table and the paths figure (written into
    ``folder``)."""
    figure = plot_goto_paths(session, evaluation, Path(folder) / f"goto-{evaluation.id}.png")
    caption = (
        "Feedback paths (replicate 0) to the 8 targets, each in its colour with its arrival circle (dashed); "
        "grey: the open loop."
    )
    return html.Section(
        "Steering to a target by feedback",
        paragraphs=["The feedback law and the evaluation are described in docs/goto.md."],
        tables=[goto_table(session, evaluation)],
        figures=[html.Figure(figure, caption)],
    )
