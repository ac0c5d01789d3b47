"""The report's analysis of one steering setup's trajectory folder: Figs. 6, 10-13, Table I, verdicts.

Each part is a level-3 section; a figure's or table's caption says what it shows of this setup, and
how to read one of its kind is said once on the page (``html.Figure.reading``); the words link to the
glossary (``report.terms``). ``analyse_setup`` also fills a ``SetupDigest`` (verdicts per robot and
their counts per criterion, the strongest correlations of Table I) for the summary at the top of the
report. With replicates, all of this is replicate 0's (the paper's protocol view); ``report.replicates``
adds the statistical verdict and dose-response after it.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from morphevo.analysis.statistics import (
    METRIC_LABELS,
    CascadeCell,
    CascadeTable,
    cascade_rows,
    correlation_cascade,
    robot_correlations,
)
from morphevo.analysis.trajectories import SteeringData
from morphevo.analysis.verdicts import CRITERION_UNITS, Verdict, steering_verdicts
from morphevo.body.measures import PAPER_MEASURES
from morphevo.report.figures import (
    MIN_ROBOTS_FOR_INTERVAL,
    plot_cascade,
    plot_paths,
    plot_robot_correlations,
    plot_sensory_input,
)
from morphevo.report.html import Figure, Section, Table, number, term
from morphevo.report.terms import (
    PRIMARY_CRITERION,
    SINGLE_RUN,
    STATISTICAL,
    criterion,
    family,
    interval_note,
    verdict,
)

#: Bootstrap resamples of Table I's intervals.
N_BOOTSTRAP = 1000
#: Cells of Table I the summary names.
HEADLINE_CELLS = 3


@dataclass(frozen=True)
class Headline:
    """One cell of Table I: Pearson r across robots of ``measure`` with the robots' own r(gain, metric)."""

    measure: str
    metric: str
    cell: CascadeCell


@dataclass
class SetupDigest:
    """What one steering setup gave, for the summary: the replicates analysed, robots analysed, the
    single-run verdict counts by criterion (word -> count) and each robot's by the primary criterion, the
    statistical verdict's counts and each robot's and the command verdict's counts (empty with one run
    per gain), Table I's strongest cells; ``missing`` says why there is no analysis."""

    description: str
    gains: tuple[float, ...]
    n_chosen: int
    replicates: int = 1
    n_robots: int = 0
    verdicts: dict[str, dict[str, int]] = field(default_factory=dict)
    single: dict[str, str] = field(default_factory=dict)
    significance: dict[str, int] = field(default_factory=dict)
    statistical: dict[str, str] = field(default_factory=dict)
    commands: dict[str, int] = field(default_factory=dict)
    headlines: list[Headline] = field(default_factory=list)
    missing: str = ""


def headlines(table: CascadeTable, k: int = HEADLINE_CELLS) -> list[Headline]:
    """The ``k`` cells of Table I with the largest |r| (defined ones only)."""
    cells = [
        Headline(name, metric, table.cells[name][metric])
        for name in PAPER_MEASURES
        for metric in table.metrics
        if not math.isnan(table.cells[name][metric].r)
    ]
    return sorted(cells, key=lambda h: -abs(h.cell.r))[:k]


def _undefined(data: SteeringData, table: CascadeTable, label: str) -> list[str]:
    """Why cells of Table I are n/a (``term-table-i-na``): a column with fewer than 2 robots, a measure
    constant over the robots used, or robots' correlations all equal."""
    per_robot = robot_correlations(data, table.encoding)
    empty, reasons, constant = [], [], {}
    for metric in table.metrics:
        label_ = METRIC_LABELS[metric]
        kept = [r for r in data.robots if math.isfinite(per_robot[r][metric])]
        if len(kept) < 2:
            empty.append(f"{label_} ({len(kept)})")
            continue
        for name in PAPER_MEASURES:
            if not math.isnan(table.cells[name][metric].r):
                continue
            values = {data.robots[r].measures[name] for r in kept}
            if len(values) == 1:
                constant.setdefault((name, number(values.pop()), len(kept)), []).append(label_)
            else:
                reasons.append(
                    f"In {label}, {name} is n/a in {label_}: the robots' r(gain, {label_}) are all equal."
                )
    na = term("table-i-na", "n/a")
    if empty:
        reasons.insert(
            0,
            f"In {label}, {na} in every row of {', '.join(empty)}: fewer than 2 robots (in brackets) have a "
            "defined r(gain, value).",
        )
    reasons += [
        f"In {label}, {name} is {na} in {', '.join(columns)}: it is {value} for all {n} robots used."
        for (name, value, n), columns in constant.items()
    ]
    return reasons


def _cascade_section(data: SteeringData, table: CascadeTable, path: Path, seed: int, label: str) -> Section:
    header, rows = cascade_rows(table)
    first = table.cells[PAPER_MEASURES[0]]
    counts = [f"{first[m].n_robots} ({first[m].n_dropped})" for m in table.metrics]
    weak = [first[m].n_robots < MIN_ROBOTS_FOR_INTERVAL for m in table.metrics]
    rows = [
        [row[0], *(cell + "†" if "[" in cell and w else cell for cell, w in zip(row[1:], weak, strict=True))]
        for row in rows
    ]
    with_intervals = [
        first[m].n_robots for m in table.metrics if first[m].n_robots >= 2 and table.n_bootstrap
    ]
    caption = (
        f"{term('table-i', 'Table I')} of {label}, gain encoding {table.encoding}: measures (rows) against "
        "each robot's r(gain, final value) (columns)."
    )
    reading = (
        "Brackets: the 95% bootstrap interval; †: "
        f"{term('uninformative', 'uninformative')}; {term('table-i-na', 'n/a')}: undefined. The last row "
        "counts the robots used and, in brackets, those dropped."
    )
    section = Section(
        "Table I: correlation cascade",
        [f"{N_BOOTSTRAP} bootstrap resamples of the robots (seed {seed}) give each 95% interval."],
        [
            Table(
                header, [*rows, ["robots used (dropped)", *counts]], caption, kind="Table I", reading=reading
            )
        ],
        [
            Figure(
                path,
                f"Table I of {label} as a heat map.",
                kind="the heat map of Table I",
                reading="Red positive, blue negative r (colour bar at the right); each cell's r with its "
                "95% bootstrap interval below it (†: uninformative); grey: n/a.",
            )
        ],
        level=3,
    )
    note = interval_note(min(with_intervals)) if with_intervals else ""
    section.notes += [note] if note else []
    section.notes += _undefined(data, table, label)
    return section


def _verdicts_section(data: SteeringData, label: str, digest: SetupDigest) -> Section:
    criteria = [PRIMARY_CRITERION, "heading"] if data.has_heading else [PRIMARY_CRITERION]
    steered = [gain for gain in data.gains if gain != 0]
    results = {c: steering_verdicts(data, c) for c in criteria}
    header = ["robot"]
    for c in criteria:
        unit = CRITERION_UNITS[c]
        primary = ", primary" if c == PRIMARY_CRITERION else ""
        header += [f"verdict ({criterion(c)}{primary})", *(f"gain {g:g}: {c} ({unit})" for g in steered)]
    rows = []
    for k, robot in enumerate(data.robots):
        row: list[object] = [robot]
        for c in criteria:
            judged = results[c][k]
            row += [verdict(str(judged.verdict)), *(judged.deviations[g] for g in steered)]
        rows.append(row)
    counts = {c: Counter(str(v.verdict) for v in results[c]) for c in criteria}
    digest.verdicts.update({c: {str(word): counts[c][str(word)] for word in Verdict} for c in criteria})
    digest.single = {
        robot: str(v.verdict) for robot, v in zip(data.robots, results[PRIMARY_CRITERION], strict=True)
    }
    units = ", ".join(f"{c} in {CRITERION_UNITS[c]}" for c in criteria)
    section = Section(
        "verdicts (one run per gain)",
        tables=[
            Table(
                header,
                rows,
                f"Per robot of {label}: the {family(SINGLE_RUN, 'verdict of one run per gain')} by criterion "
                f"and each steered run's {term('deviation', 'deviation')} ({units}).",
                kind="the single-run verdicts",
            )
        ],
        level=3,
    )
    if data.replicates > 1:
        section.notes.append(
            f"Replicate 0 of {data.replicates}; the {family(STATISTICAL, 'verdicts over replicates')} below "
            "use all."
        )
    return section


def analyse_setup(
    data: SteeringData, folder: Path, seed: int, digest: SetupDigest, label: str = "this setup"
) -> list[Section]:
    """Figs. 6, 10-13, Table I and the verdicts of one trajectory folder (PNGs into ``folder``), its
    captions naming it ``label`` (its experiment); fills ``digest`` for the summary."""
    table = correlation_cascade(data, "numeric", rng=np.random.default_rng(seed), n_bootstrap=N_BOOTSTRAP)
    paths = {name: folder / f"{name}.png" for name in ("sensory-input", "paths", "correlations", "cascade")}
    sections = []
    gains = ", ".join(f"{g:g}" for g in data.gains)
    styles = term("gain-styles", "gains as drawn")
    if data.has_s:
        plot_sensory_input(data, paths["sensory-input"]).clear()
        figure = Figure(
            paths["sensory-input"],
            f"Fig. 6 of {label}: {term('sensory-input', 's')} over time (s) per robot, a line per gain "
            f"({gains}).",
            kind="Fig. 6",
            reading=f"Dotted: the mean of s over the run, band: mean ± one standard deviation; {styles}.",
        )
        sections.append(Section("Fig. 6: sensory input", figures=[figure], level=3))
    plot_paths(data, paths["paths"]).clear()
    plot_robot_correlations(data, paths["correlations"], "numeric").clear()
    plot_cascade(table, paths["cascade"]).clear()
    metrics = ", ".join(METRIC_LABELS[m] for m in table.metrics)
    paths_figure = Figure(
        paths["paths"],
        f"Figs. 10, 12 of {label}: per robot its path and {term('theta', 'θ')} over time, per gain "
        f"({gains}).",
        kind="Figs. 10, 12",
        reading="Left the core's path in the plane (x, y in m), right θ (deg) over time (s), with gaps where "
        f"θ wraps at ±180°; {styles}. + marks the start, a dot each run's end in its gain's colour. Every "
        "panel has its own legend.",
    )
    three = (
        f" With 3 gains each r {term('three-points', 'rests on 3 points')}." if len(data.gains) == 3 else ""
    )
    correlations_figure = Figure(
        paths["correlations"],
        f"Figs. 11, 13 of {label}: per robot, Pearson r of the gain ({gains}) with each final value "
        f"({metrics}).{three}",
        kind="Figs. 11, 13",
        reading="Angles are the change from the zero-gain run, wrapped to ±180°; n/a: the final value did "
        "not change with the gain.",
    )
    sections += [
        Section("Figs. 10, 12: paths and θ", figures=[paths_figure], level=3),
        Section("Figs. 11, 13: per-robot correlations", figures=[correlations_figure], level=3),
        _cascade_section(data, table, paths["cascade"], seed, label),
        _verdicts_section(data, label, digest),
    ]
    digest.n_robots = len(data.robots)
    digest.headlines = headlines(table)
    return sections
