"""The report's analysis of one steering setup's trajectory folder: Figs. 6, 10-13, Table I, verdicts.

Each part is a level-3 section with a caption that explains its figure; ``analyse_setup`` also returns
a ``SetupDigest`` (verdict counts per criterion, the strongest correlations of Table I) for the summary
at the top of the report. With replicates, all of this is replicate 0's (the paper's protocol view);
``report.replicates`` adds the statistical verdict and dose-response after it.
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
    cascade_caption,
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
from morphevo.report.html import Figure, Section, Table, number
from morphevo.report.terms import (
    PRIMARY_CRITERION,
    criterion_definitions,
    interval_note,
    verdict_definitions,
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
    single-run verdict counts by criterion (word -> count), the statistical verdict's counts (word ->
    count; empty with one run per gain), Table I's strongest cells; ``missing`` says why there is no
    analysis."""

    description: str
    gains: tuple[float, ...]
    n_chosen: int
    replicates: int = 1
    n_robots: int = 0
    verdicts: dict[str, dict[str, int]] = field(default_factory=dict)
    significance: dict[str, int] = field(default_factory=dict)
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


def _undefined(data: SteeringData, table: CascadeTable) -> list[str]:
    """Why cells of Table I are n/a: a column with fewer than 2 robots, a measure constant over the robots
    used, or robots' correlations all equal (Pearson r needs variation in both)."""
    per_robot = robot_correlations(data, table.encoding)
    reasons, constant = [], {}
    for metric in table.metrics:
        label = METRIC_LABELS[metric]
        kept = [r for r in data.robots if math.isfinite(per_robot[r][metric])]
        if len(kept) < 2:
            reasons.append(
                f"{label}: n/a in every row, because only {len(kept)} robot(s) have a defined r(gain, "
                f"{label}) (for the others the final value is the same at every gain); a correlation across "
                "robots needs at least 2."
            )
            continue
        for name in PAPER_MEASURES:
            if not math.isnan(table.cells[name][metric].r):
                continue
            values = {data.robots[r].measures[name] for r in kept}
            if len(values) == 1:
                constant.setdefault((name, number(values.pop()), len(kept)), []).append(label)
            else:
                reasons.append(f"{name}: n/a in {label}, because the robots' r(gain, {label}) are all equal.")
    reasons += [
        f"{name}: n/a in {', '.join(columns)}, because the measure is constant ({value} for all {n} robots "
        "used) and Pearson r needs variation in both."
        for (name, value, n), columns in constant.items()
    ]
    return reasons


def _cascade_section(data: SteeringData, table: CascadeTable, path: Path, seed: int) -> Section:
    header, rows = cascade_rows(table)
    first = table.cells[PAPER_MEASURES[0]]
    counts = [f"{first[m].n_robots} ({first[m].n_dropped})" for m in table.metrics]
    weak = [first[m].n_robots < MIN_ROBOTS_FOR_INTERVAL for m in table.metrics]
    rows = [
        [row[0], *(cell + "†" if "[" in cell and w else cell for cell, w in zip(row[1:], weak, strict=True))]
        for row in rows
    ]
    flag = any(cell.endswith("†") for row in rows for cell in row[1:])
    with_intervals = [
        first[m].n_robots for m in table.metrics if first[m].n_robots >= 2 and table.n_bootstrap
    ]
    caption = (
        f"Table I: Pearson r (dimensionless, -1 to 1) across robots of each morphological measure (rows) "
        f"with each robot's own r of the gain with a final value (columns). {cascade_caption(table)} "
        "Dropped: robots whose final value is the same at every gain (their own r is undefined)."
        + (f" †: uninformative interval (fewer than {MIN_ROBOTS_FOR_INTERVAL} robots)." if flag else "")
    )
    section = Section(
        "Table I: correlation cascade",
        [
            f"{N_BOOTSTRAP} bootstrap resamples of the robots (seed {seed}) give each 95% interval. "
            "A strong r here says that robots with more of a measure respond differently to the gain; "
            "it rests on as many points as there are robots."
        ],
        [Table(header, [*rows, ["robots used (dropped)", *counts]], caption)],
        [
            Figure(
                path,
                "Table I as a heat map: red positive, blue negative r (colour bar at the right); each "
                "cell's r, its 95% bootstrap interval below it (†: uninformative, fewer than "
                f"{MIN_ROBOTS_FOR_INTERVAL} robots); grey n/a: undefined, see above.",
            )
        ],
        level=3,
    )
    note = interval_note(min(with_intervals)) if with_intervals else ""
    section.notes += [note] if note else []
    section.notes += _undefined(data, table)
    return section


def _verdicts_section(data: SteeringData) -> tuple[Section, dict[str, dict[str, int]]]:
    criteria = [PRIMARY_CRITERION, "heading"] if data.has_heading else [PRIMARY_CRITERION]
    steered = [gain for gain in data.gains if gain != 0]
    results = {criterion: steering_verdicts(data, criterion) for criterion in criteria}
    header = ["robot"]
    for criterion in criteria:
        unit = CRITERION_UNITS[criterion]
        primary = ", primary" if criterion == PRIMARY_CRITERION else ""
        header += [f"verdict ({criterion}{primary})", *(f"gain {g:g}: {criterion} ({unit})" for g in steered)]
    rows = []
    for k, robot in enumerate(data.robots):
        row: list[object] = [robot]
        for criterion in criteria:
            verdict = results[criterion][k]
            row += [str(verdict.verdict), *(verdict.deviations[g] for g in steered)]
        rows.append(row)
    counts = {c: Counter(str(v.verdict) for v in results[c]) for c in criteria}
    tally = {c: {str(word): counts[c][str(word)] for word in Verdict} for c in criteria}
    summary = "; ".join(f"{c}: " + ", ".join(f"{n} {word}" for word, n in tally[c].items()) for c in criteria)
    section = Section(
        "verdicts (one run per gain)",
        [
            "Each steered run's deviation from the zero-gain run of the same robot, left positive, and the "
            f"verdict it gives. Counts: {summary}. The verdict words:"
        ],
        [
            Table(
                header,
                rows,
                f"Per robot: the verdict and the deviation of each steered run by criterion "
                f"({', '.join(f'{c} in {CRITERION_UNITS[c]}' for c in criteria)}).",
            )
        ],
        definitions=[*verdict_definitions(str(v) for v in Verdict), *criterion_definitions(criteria)],
        notes=[
            "One run per gain: a verdict is the sign of a single draw. The gaits are chaotic (moving the "
            "core 1e-9 m at the start changes a 30-s fitness by 5.5 % in the median, docs/physics.md), so "
            "these words alone do not show that the input steers: with no effect at all, two independent "
            "fair signs give “as intended” and “swapped” a quarter of the time each."
            + (
                f" Here replicate 0 of {data.replicates} (the paper's protocol: its unperturbed runs); the "
                "verdicts over replicates below judge them all."
                if data.replicates > 1
                else ""
            )
        ],
        level=3,
    )
    return section, tally


def analyse_setup(data: SteeringData, folder: Path, seed: int, digest: SetupDigest) -> list[Section]:
    """Figs. 6, 10-13, Table I and the verdicts of one trajectory folder (PNGs into ``folder``); fills
    ``digest`` for the summary."""
    table = correlation_cascade(data, "numeric", rng=np.random.default_rng(seed), n_bootstrap=N_BOOTSTRAP)
    paths = {name: folder / f"{name}.png" for name in ("sensory-input", "paths", "correlations", "cascade")}
    sections = []
    gains = ", ".join(f"{g:g}" for g in data.gains)
    if data.has_s:
        plot_sensory_input(data, paths["sensory-input"]).clear()
        caption = (
            "Fig. 6: the sensory input s = atan2(Fy, Fx) (Fx + Fy) × gain (paper Eq. 3; F: the core IMU's "
            f"specific force in m/s²) over time (s), one panel per robot, one line per gain ({gains}); "
            "dotted: its mean over the run, band: mean ± one standard deviation. At gain 0 s is 0 throughout."
        )
        sections.append(
            Section("Fig. 6: sensory input", figures=[Figure(paths["sensory-input"], caption)], level=3)
        )
    plot_paths(data, paths["paths"]).clear()
    plot_robot_correlations(data, paths["correlations"], "numeric").clear()
    plot_cascade(table, paths["cascade"]).clear()
    metrics = ", ".join(METRIC_LABELS[m] for m in table.metrics)
    paths_caption = (
        "Figs. 10, 12: per robot, left the core's path in the plane (x, y in m), right θ = atan2(y, x) (deg) "
        "of its position over time (s): the polar angle of where the robot is, not its heading; gaps where "
        "θ wraps at ±180°. Gains: negative vermillion dashed, zero black solid, positive blue dash-dotted "
        "(several gains of one sign fade with smaller magnitude). + marks the start, a dot each run's end "
        "in its gain's colour. Every panel has its own legend."
    )
    three = len(data.gains) == 3
    correlations_caption = (
        f"Figs. 11, 13: per robot, Pearson r of the gain (numeric: {gains}) with each final value "
        f"({metrics}; angles as the change from the zero-gain run, wrapped to ±180°); n/a: the final value "
        "did not change with the gain."
        + (
            " With 3 gains each r rests on 3 points: with no effect at all (normal scatter) |r| > 0.9 "
            "occurs for 29% of robots (the exact distribution of r for 3 points), so a single bar says "
            "little."
            if three
            else ""
        )
    )
    sections += [
        Section("Figs. 10, 12: paths and θ", figures=[Figure(paths["paths"], paths_caption)], level=3),
        Section(
            "Figs. 11, 13: per-robot correlations",
            figures=[Figure(paths["correlations"], correlations_caption)],
            level=3,
        ),
        _cascade_section(data, table, paths["cascade"], seed),
    ]
    verdicts, tally = _verdicts_section(data)
    sections.append(verdicts)
    digest.n_robots = len(data.robots)
    digest.verdicts.update(tally)
    digest.headlines = headlines(table)
    return sections
