"""The summary at the top of the report: what ran, how long, the verdict counts, the headline correlations.

Built from one ``ExperimentDigest`` per experiment (filled while its sections are written) and, for a
job (``morphevo paper``), its record and wall time; every verdict word it counts is defined beside it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from morphevo.study.figures import MIN_ROBOTS_FOR_INTERVAL
from morphevo.study.html import Section, Table
from morphevo.study.report_steering import SetupDigest
from morphevo.study.report_terms import (
    PRIMARY_CRITERION,
    criterion_definitions,
    describe_physics,
    interval_note,
    verdict_definitions,
)
from morphevo.study.statistics import METRIC_LABELS
from morphevo.study.verdicts import Verdict


@dataclass
class ExperimentDigest:
    """One experiment for the summary: its settings as stored, its evaluation time (s, from the run log),
    the best fitness of its final populations (m), the agents chosen and its steering setups."""

    name: str
    settings: Mapping[str, Any]
    seconds: float
    best_fitness: float
    n_chosen: int
    setups: list[SetupDigest] = field(default_factory=list)


def _job_lines(
    job: Mapping[str, Any] | None, elapsed_s: float | None, digests: Sequence[ExperimentDigest]
) -> list[str]:
    lines = []
    if job is not None:
        lines.append(
            f"Job {job.get('name')!r} (morphevo paper, seed {job.get('seed')}); its record job.json is "
            "summarised at the end of this section."
        )
    evaluating = sum(d.seconds for d in digests)
    how_long = f"How long: evaluating took {evaluating:.0f} s of wall-clock time in all (the run log)"
    if elapsed_s is not None:
        how_long += (
            f"; this run of the job took {elapsed_s:.0f} s before this report (evolution, choice of agents, "
            "steering; a continued job counts from where it continued)"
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
        "best final fitness (m)",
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
                s["physics"],
                s.get("dynamics", "continuous"),
                f"{d.seconds:.0f}",
                d.best_fitness,
                d.n_chosen,
            ]
        )
    physics = "; ".join(
        describe_physics(name) for name in dict.fromkeys(d.settings["physics"] for d in digests)
    )
    return Table(
        header,
        rows,
        "What ran. Evaluation: simulated seconds per fitness evaluation; fitness: the xy displacement from "
        "start to end (paper Eq. 4); evaluating took: wall-clock seconds spent evaluating, from the store's "
        f"run log (one batch of generations at a time). Physics presets (morphevo presets): {physics}.",
    )


def _steering_table(digests: Sequence[ExperimentDigest]) -> tuple[Table, list[str]]:
    words = [str(v) for v in Verdict]
    header = ["experiment", "steering setup", "gains", "robots analysed", *words]
    rows: list[list[object]] = []
    for d in digests:
        for setup in d.setups:
            counts = setup.verdicts.get(PRIMARY_CRITERION, {})
            rows.append(
                [
                    d.name,
                    setup.description,
                    ", ".join(f"{g:g}" for g in setup.gains),
                    f"{setup.n_robots} of {setup.n_chosen}",
                    *(counts.get(w, "n/a") for w in words),
                ]
            )
        if not d.setups:
            rows.append([d.name, "not steered yet", "", "", *([""] * len(words))])
    caption = (
        f"Steering: the verdict counts by the primary criterion, {PRIMARY_CRITERION} (defined above), over "
        "the robots with a successful run at every gain (n/a: no analysis, the setup's section says why)."
    )
    return Table(header, rows, caption), words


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
                        interval + (" uninformative" if weak else ""),
                        cell.n_robots,
                    ]
                )
    return Table(
        ["experiment", "measure", "per-robot correlation", "r", "95% interval", "robots"],
        rows,
        "Headline correlations: the strongest cells of each Table I (Pearson r across robots, "
        "dimensionless), with their bootstrap interval.",
    )


def _job_table(job: Mapping[str, Any]) -> Table:
    rows = []
    for key in ("selection", "steering"):
        for name, value in (job.get(key) or {}).items():
            if name == "duration":
                value = f"{value:g} s per run"
            elif name == "physics" and value is not None:
                value = describe_physics(value)
            elif isinstance(value, list):
                value = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
            rows.append([f"{key} {name}", value if value is not None else "each experiment's own"])
    if "physics" not in (job.get("steering") or {}):
        rows.append(["steering physics", "each experiment's own"])
    return Table(["job setting", "value"], rows, "The job's choice of agents and steering runs (job.json).")


def summary_sections(
    digests: Sequence[ExperimentDigest],
    store_url: str,
    job: Mapping[str, Any] | None = None,
    elapsed_s: float | None = None,
) -> list[Section]:
    """The report's first sections: what ran and how long; steering and verdicts; headline
    correlations; the job's settings."""
    names = ", ".join(d.name for d in digests)
    ran = Section(
        "Summary",
        [
            f"This page reports {len(digests)} experiment(s), {names}, read from {store_url}.",
            *_job_lines(job, elapsed_s, digests),
            "Units: positions and fitness in m, times in s (simulated unless said otherwise), angles in deg; "
            "correlations (Pearson r) are dimensionless.",
        ],
        [_ran_table(digests, _presets(job))],
    )
    table, words = _steering_table(digests)
    sections = [
        ran,
        Section(
            "Steering and verdicts",
            ["Verdict words and the criterion counted:"],
            [table],
            definitions=[*verdict_definitions(words), *criterion_definitions([PRIMARY_CRITERION])],
            level=3,
        ),
    ]
    analysed = [s.n_robots for d in digests for s in d.setups if s.headlines]
    if analysed:
        headline = Section("Headline correlations", tables=[_headline_table(digests)], level=3)
        if min(analysed) < MIN_ROBOTS_FOR_INTERVAL:
            headline.notes.append(interval_note(min(analysed)))
        sections.append(headline)
    if job is not None:
        sections.append(Section("Job settings", tables=[_job_table(job)], level=3))
    return sections
