"""The summary at the top of the report: one figure that answers the study's question at a glance, then
the counts (verdicts, calibration, goto, headline correlations); and the settings chapter below the
results (what ran, the job's settings).

Built from one ``ExperimentDigest`` per experiment (filled while its sections are written) and, for a
job (``morphevo paper``), its record and wall time. The words link to the glossary (``report.terms``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from morphevo.analysis.commands import CommandVerdict
from morphevo.analysis.significance import SteeringVerdict
from morphevo.analysis.statistics import METRIC_LABELS
from morphevo.analysis.verdicts import Verdict
from morphevo.report.calibration import CalibrationDigest
from morphevo.report.figures import MIN_ROBOTS_FOR_INTERVAL
from morphevo.report.glance import ExperimentGlance, plot_glance
from morphevo.report.goto import GotoDigest, goal_rows
from morphevo.report.html import Figure, Section, Table, term
from morphevo.report.steering import SetupDigest
from morphevo.report.terms import (
    COMMANDS,
    HELD_OUT,
    PRIMARY_CRITERION,
    SINGLE_RUN,
    STATISTICAL,
    criterion,
    family,
    interval_note,
    physics,
    verdict,
)


@dataclass
class ExperimentDigest:
    """One experiment for the summary: its settings as stored, its evaluation time (s, from the run log),
    the best fitness of its final populations (m), the agents chosen, its steering setups, calibrations
    and goto evaluations, and its row of the summary figure (None: nothing to draw)."""

    name: str
    settings: Mapping[str, Any]
    seconds: float
    best_fitness: float
    n_chosen: int
    setups: list[SetupDigest] = field(default_factory=list)
    calibrations: list[CalibrationDigest] = field(default_factory=list)
    goto: list[GotoDigest] = field(default_factory=list)
    glance: ExperimentGlance | None = None


def _job_lines(
    job: Mapping[str, Any] | None, elapsed_s: float | None, digests: Sequence[ExperimentDigest]
) -> list[str]:
    lines = []
    if job is not None:
        lines.append(
            f"Job {job.get('name')!r} (morphevo paper, seed {job.get('seed')}); its record job.json is in "
            "[Settings](#settings)."
        )
    evaluating = sum(d.seconds for d in digests)
    how_long = f"How long: evaluating took {evaluating:.0f} s of wall-clock time in all (the run log)"
    if elapsed_s is not None:
        how_long += (
            f"; this run of the job took {elapsed_s:.0f} s before this report (evolution, choice of agents, "
            "steering, calibration; a continued job counts from where it continued)"
        )
    return [*lines, how_long + "."]


def _presets(job: Mapping[str, Any] | None) -> dict[str, str]:
    """Experiment name -> the evolution preset and overrides the job made it from."""
    if job is None:
        return {}
    shown = {}
    for entry in job.get("experiments", []):
        overrides = ", ".join(f"{k} = {v}" for k, v in (entry.get("overrides") or {}).items())
        shown[f"{job.get('name')}-{entry.get('label')}"] = entry.get("evolution", "?") + (
            f" with {overrides}" if overrides else ""
        )
    return shown


def _ran_table(digests: Sequence[ExperimentDigest], presets: Mapping[str, str]) -> Table:
    header = [
        "experiment",
        *(["evolution preset"] if presets else []),
        "μ + λ",
        "generations × repetitions",
        "evaluations",
        "evaluation (s)",
        "physics",
        "CPG dynamics",
        "evaluating took (s)",
        f"best final {term('fitness', 'fitness')} (m)",
        "agents chosen",
    ]
    rows = []
    for d in digests:
        s = d.settings
        evaluations = s["repetitions"] * (s["population_size"] + s["generations"] * s["offspring_size"])
        rows.append(
            [
                d.name,
                *([presets.get(d.name, "")] if presets else []),
                f"{s['population_size']}\u00a0+\u00a0{s['offspring_size']}",
                f"{s['generations']}\u00a0×\u00a0{s['repetitions']}",
                evaluations,
                f"{s['duration']:g}",
                physics(s["physics"]),
                s.get("dynamics", "continuous"),
                f"{d.seconds:.0f}",
                d.best_fitness,
                d.n_chosen,
            ]
        )
    return Table(
        header,
        rows,
        "What ran. Evaluation: simulated seconds per fitness evaluation; evaluating took: wall-clock seconds "
        "spent evaluating, from the store's run log (one batch of generations at a time).",
    )


def _steering_table(digests: Sequence[ExperimentDigest]) -> Table:
    single = [str(v) for v in Verdict]
    statistical = [str(v) for v in SteeringVerdict]
    header = [
        "experiment",
        "steering setup",
        "gains",
        "replicates",
        "robots analysed",
        *(f"one run: {verdict(w, SINGLE_RUN)}" for w in single),
        *(f"replicates: {verdict(w, STATISTICAL)}" for w in statistical),
    ]
    rows: list[list[object]] = []
    for d in digests:
        for setup in d.setups:
            counts = setup.verdicts.get(PRIMARY_CRITERION, {})
            judged = setup.significance
            rows.append(
                [
                    d.name,
                    setup.description,
                    ", ".join(f"{g:g}" for g in setup.gains),
                    setup.replicates,
                    f"{setup.n_robots} of {setup.n_chosen}",
                    *(counts.get(w, "n/a") for w in single),
                    *(judged.get(w, "n/a" if setup.replicates > 1 else "-") for w in statistical),
                ]
            )
        if not d.setups:
            rows.append([d.name, "not steered yet", *([""] * (len(header) - 2))])
    caption = (
        "Verdict counts per steering setup over the robots with a successful run at every gain and "
        f"replicate. One run: the {family(SINGLE_RUN, 'verdict of one run per gain')} of replicate 0 by the "
        f"{criterion(PRIMARY_CRITERION)} criterion; replicates: the "
        f"{family(STATISTICAL, 'verdict over replicates')} (-: one run per gain; n/a: no analysis, the "
        "setup's section says why)."
    )
    return Table(header, rows, caption)


def _commands_table(digests: Sequence[ExperimentDigest]) -> Table | None:
    """The command verdict's counts of every steering setup with replicates (None: no such setup)."""
    words = [str(v) for v in CommandVerdict]
    rows: list[list[object]] = [
        [d.name, setup.description, *(setup.commands[w] for w in words)]
        for d in digests
        for setup in d.setups
        if setup.commands
    ]
    if not rows:
        return None
    caption = (
        f"The {family(COMMANDS, 'command verdict')} of the same robots and replicates: does one gain turn "
        "the course left and another right?"
    )
    return Table(["experiment", "steering setup", *(verdict(w, COMMANDS) for w in words)], rows, caption)


def _calibration_table(digests: Sequence[ExperimentDigest]) -> Table:
    word = str(SteeringVerdict.AS_INTENDED)
    rows = []
    for d in digests:
        for c in d.calibrations:

            def share(count: int, n: int = c.agents) -> str:
                return f"{count} of {n} ({count / n:.0%})" if n else "0 of 0"

            def others(counts: Mapping[str, int]) -> str:
                return ", ".join(f"{n} {verdict(w, HELD_OUT)}" for w, n in counts.items() if w != word)

            rows.append(
                [
                    d.name,
                    c.description,
                    c.agents,
                    c.qualified,
                    share(c.paper[word]),
                    share(c.calibrated[word]),
                    others(c.paper),
                    others(c.calibrated),
                ]
            )
    shown = verdict(word, HELD_OUT)
    return Table(
        [
            "experiment",
            "calibration",
            "agents",
            f"choices {term('qualified', 'qualified')}",
            f"{shown}: {term('paper-protocol', 'paper protocol')}",
            f"{shown}: calibrated",
            "others: paper protocol",
            "others: calibrated",
        ],
        rows,
        f"Calibration: the {family(HELD_OUT, 'held-out verdicts')} of the agents judged, under the "
        "paper's protocol and with each agent's calibrated input hinge and gain.",
    )


def _goto_table(digests: Sequence[ExperimentDigest]) -> Table:
    rows = [row for d in digests for row in goal_rows(d.name, d.goto)]
    return Table(
        ["experiment", "evaluation", "agents", "goal: feedback", "goal: open loop"],
        rows,
        f"Goto: the agents that {term('goto-reached', 'reached')} the goal by feedback and by the open loop "
        f"({term('goto', 'goto evaluation')}).",
    )


def _headline_table(digests: Sequence[ExperimentDigest]) -> Table:
    rows = []
    for d in digests:
        for setup in d.setups:
            for h in setup.headlines:
                cell = h.cell
                interval = "n/a" if math.isnan(cell.ci_low) else f"[{cell.ci_low:.2f}, {cell.ci_high:.2f}]"
                weak = cell.n_robots < MIN_ROBOTS_FOR_INTERVAL and interval != "n/a"
                rows.append(
                    [
                        d.name,
                        h.measure,
                        f"r(gain, {METRIC_LABELS[h.metric]})",
                        cell.r,
                        interval + (f" {term('uninformative', 'uninformative')}" if weak else ""),
                        cell.n_robots,
                    ]
                )
    return Table(
        ["experiment", "measure", "per-robot correlation", "r", "95% interval", "robots"],
        rows,
        f"Headline correlations: the strongest cells of each {term('table-i', 'Table I')}, with their "
        "bootstrap interval.",
    )


def _job_table(job: Mapping[str, Any]) -> Table:
    rows = []
    if job.get("physics") is not None:  # the job's one physics (job.settings.JobSettings.physics)
        rows.append(["physics (every evolution, steering and calibration run)", physics(job["physics"])])
    for key in ("selection", "steering", "calibration"):
        for name, value in (job.get(key) or {}).items():
            if name == "duration":
                value = f"{value:g} s per run"
            elif isinstance(value, list):
                value = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
            rows.append([f"{key} {name}", value if value is not None else "each experiment's own"])
    if job.get("physics") is None and "physics" not in (job.get("steering") or {}):
        rows.append(["steering physics", "each experiment's own"])
    if "calibration" not in job:
        rows.append(["calibration", "none"])
    return Table(
        ["job setting", "value"],
        rows,
        "The job's physics, its choice of agents, its steering runs and its calibration (job.json); "
        f"{term('replicate', 'replicates')}: runs per agent and gain.",
    )


def _glance_figure(digests: Sequence[ExperimentDigest], folder: Path) -> Figure | None:
    """The summary figure of every experiment with something to draw (None: none has)."""
    rows = [d.glance for d in digests if d.glance is not None and d.glance.agents]
    if not rows:
        return None
    path = folder / "summary.png"
    plot_glance(rows, path).clear()
    below = []
    if any(a.calibrated for row in rows for a in row.agents):
        below.append(f"the {family(HELD_OUT, 'held-out verdict')} of the agent's calibrated choice")
    if any(a.goto for row in rows for a in row.agents):
        below.append(
            f"the goto directions {term('goto-reached', 'reached')} of 8 by feedback and by the open loop"
        )
    caption = (
        "At a glance: per experiment, each chosen agent's paths at the gains (replicate 0, "
        f"{term('gain-styles', 'gains as drawn')}) and, in its title, its verdict: "
        f"{family(STATISTICAL, 'over replicates')} where its setup has replicates, else "
        f"{family(SINGLE_RUN, 'of one run per gain')} ({criterion(PRIMARY_CRITERION)})."
        + (f" Below a panel, where stored: {' and '.join(below)}." if below else "")
    )
    return Figure(path, caption)


def summary_sections(
    digests: Sequence[ExperimentDigest],
    store_url: str,
    folder: Path,
    job: Mapping[str, Any] | None = None,
    elapsed_s: float | None = None,
) -> list[Section]:
    """The report's first sections: the summary figure (its PNG into ``folder``) and what ran; then the
    counts: verdicts, calibration, goto, headline correlations."""
    names = ", ".join(d.name for d in digests)
    summary = Section(
        "Summary",
        [
            f"This page reports {len(digests)} experiment(s), {names}, read from {store_url}.",
            *_job_lines(job, elapsed_s, digests),
            "Units: positions and fitness in m, times in s (simulated unless said otherwise), angles in deg; "
            "correlations (Pearson r) are dimensionless. A linked word is defined in the "
            "[Glossary](#glossary) at the end; the settings follow the results.",
        ],
    )
    figure = _glance_figure(digests, folder)
    if figure is None:
        summary.paragraphs.append("No experiment has steering runs to show yet.")
    else:
        summary.figures.append(figure)
    commands = _commands_table(digests)
    tables = [_steering_table(digests), *([commands] if commands else [])]
    sections = [summary, Section("Steering verdicts", tables=tables, level=3)]
    if any(d.calibrations for d in digests):
        sections.append(Section("Calibration", tables=[_calibration_table(digests)], level=3))
    if any(d.goto for d in digests):
        sections.append(Section("Goto", tables=[_goto_table(digests)], level=3))
    analysed = [s.n_robots for d in digests for s in d.setups if s.headlines]
    if analysed:
        headline = Section("Headline correlations", tables=[_headline_table(digests)], level=3)
        note = interval_note(min(analysed))
        headline.notes += [note] if note else []
        sections.append(headline)
    return sections


def settings_sections(
    digests: Sequence[ExperimentDigest], job: Mapping[str, Any] | None = None
) -> list[Section]:
    """The settings chapter's first parts: what ran, and the job's settings (with a job)."""
    sections = [
        Section(
            "Settings", ["What ran and with which settings, as the store (and the job's record) hold them."]
        ),
        Section("What ran", tables=[_ran_table(digests, _presets(job))], level=3),
    ]
    if job is not None:
        sections.append(Section("Job settings", tables=[_job_table(job)], level=3))
    return sections
