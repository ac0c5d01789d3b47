"""The summary at the top of the report: what ran, how long, the verdict counts, the headline correlations.

Built from one ``ExperimentDigest`` per experiment (filled while its sections are written) and, for a
job (``morphevo paper``), its record and wall time; every verdict word it counts is defined beside it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from morphevo.analysis.significance import SteeringVerdict
from morphevo.analysis.statistics import METRIC_LABELS
from morphevo.analysis.verdicts import Verdict
from morphevo.report.calibration import HELD_OUT_WORDS, CalibrationDigest, rates_sentence
from morphevo.report.figures import MIN_ROBOTS_FOR_INTERVAL
from morphevo.report.html import Section, Table
from morphevo.report.steering import SetupDigest
from morphevo.report.terms import (
    HELD_OUT,
    PRIMARY_CRITERION,
    SINGLE_RUN,
    STATISTICAL,
    criterion_definitions,
    describe_physics,
    interval_note,
    verdict_definitions,
)


@dataclass
class ExperimentDigest:
    """One experiment for the summary: its settings as stored, its evaluation time (s, from the run log),
    the best fitness of its final populations (m), the agents chosen, its steering setups and its
    calibrations."""

    name: str
    settings: Mapping[str, Any]
    seconds: float
    best_fitness: float
    n_chosen: int
    setups: list[SetupDigest] = field(default_factory=list)
    calibrations: list[CalibrationDigest] = field(default_factory=list)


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


def _steering_table(digests: Sequence[ExperimentDigest]) -> Table:
    single = [str(v) for v in Verdict]
    statistical = [str(v) for v in SteeringVerdict]
    header = [
        "experiment",
        "steering setup",
        "gains",
        "replicates",
        "robots analysed",
        *(f"one run: {w}" for w in single),
        *(f"replicates: {w}" for w in statistical),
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
        "Steering: per setup the verdict counts over the robots with a successful run at every gain and "
        "replicate. One run: the single-run verdict of replicate 0 (the paper's protocol) by the primary "
        f"criterion, {PRIMARY_CRITERION}; replicates: the statistical verdict over all replicates (-: one "
        "run per gain; n/a: no analysis, the setup's section says why). The words are defined above."
    )
    return Table(header, rows, caption)


def _calibration_table(digests: Sequence[ExperimentDigest]) -> Table:
    word = str(SteeringVerdict.AS_INTENDED)
    rows = []
    for d in digests:
        for c in d.calibrations:

            def share(count: int, n: int = c.agents) -> str:
                return f"{count} of {n} ({count / n:.0%})" if n else "0 of 0"

            rows.append(
                [
                    d.name,
                    c.description,
                    c.agents,
                    c.qualified,
                    share(c.paper[word]),
                    share(c.calibrated[word]),
                    ", ".join(f"{n} {w}" for w, n in c.paper.items() if w != word),
                    ", ".join(f"{n} {w}" for w, n in c.calibrated.items() if w != word),
                ]
            )
    return Table(
        [
            "experiment",
            "calibration",
            "agents",
            "choices qualified",
            f"{word}: paper protocol",
            f"{word}: calibrated",
            "others: paper protocol",
            "others: calibrated",
        ],
        rows,
        "Calibration: the rates “as intended” (held out) on the held-out replicates, under the paper's "
        "protocol (hinge 0, ±0.05) and with each agent's calibrated input hinge and gain, of the agents "
        "judged; qualified: choices that steered on the calibration replicates (else the paper's protocol).",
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
    if job.get("physics") is not None:  # the job's one physics (job.settings.JobSettings.physics)
        rows.append(
            ["physics (every evolution, steering and calibration run)", describe_physics(job["physics"])]
        )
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
        "replicates: runs per agent and gain (replicate 0 unperturbed).",
    )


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
    definitions = [
        *verdict_definitions((str(v) for v in Verdict), SINGLE_RUN, labelled=True),
        *criterion_definitions([PRIMARY_CRITERION]),
    ]
    if any(s.replicates > 1 for d in digests for s in d.setups):
        definitions += verdict_definitions((str(v) for v in SteeringVerdict), STATISTICAL, labelled=True)
    steering = Section(
        "Steering and verdicts",
        ["Verdict words and the criterion counted:"],
        [_steering_table(digests)],
        definitions=definitions,
        level=3,
    )
    sections = [ran, steering]
    if any(d.calibrations for d in digests):
        steering.paragraphs.append(
            " ".join(f"{d.name}: {rates_sentence(c)}" for d in digests for c in d.calibrations)
        )
        sections.append(
            Section(
                "Calibration",
                [
                    "Each agent's own input hinge and gain against the paper's protocol, both judged on "
                    "replicates the choice was not made on. The held-out verdict words:"
                ],
                [_calibration_table(digests)],
                definitions=verdict_definitions(HELD_OUT_WORDS, HELD_OUT),
                level=3,
            )
        )
    analysed = [s.n_robots for d in digests for s in d.setups if s.headlines]
    if analysed:
        headline = Section("Headline correlations", tables=[_headline_table(digests)], level=3)
        if min(analysed) < MIN_ROBOTS_FOR_INTERVAL:
            headline.notes.append(interval_note(min(analysed)))
        sections.append(headline)
    if job is not None:
        sections.append(Section("Job settings", tables=[_job_table(job)], level=3))
    return sections
