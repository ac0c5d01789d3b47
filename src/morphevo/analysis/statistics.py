"""Statistics of the steering tests: per-robot correlations and the correlation cascade (Table I).

Per robot (paper section III, "Sensory Input Testing"): Pearson correlation of the sensory gain with the
final x, final y and final theta of the three runs (and with the final true heading where recorded).
Across robots ("correlation cascade", Table I): Pearson correlation of each morphological measure with
each of those per-robot correlations.

Two encodings (docs/paper-notes.md section 9):

- ``numeric`` (default): the gains as numbers (-0.05, 0, 0.05); angles as the signed change from the
  zero-gain run's final angle, wrapped to (-180, 180] degrees, so that a path crossing the +-180 line is
  not read as a jump of 360 degrees.
- ``paper``: what the published analysis did and what reproduces Table I: gains as the categories
  {0 -> 0, -0.05 -> 1, +0.05 -> 2} and final angles taken mod 360.

Robots whose correlation is undefined (a constant final value over the gains) are dropped from the
cascade and counted. Bootstrap confidence intervals resample robots with a ``numpy.random.Generator``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from morphevo.analysis.trajectories import RobotRuns, SteeringData
from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError

Encoding = Literal["numeric", "paper"]
ENCODINGS: tuple[Encoding, ...] = ("numeric", "paper")
PAPER_GAIN_CODES = {0.0: 0.0, -0.05: 1.0, 0.05: 2.0}
"""The published analysis's gain categories (docs/paper-notes.md section 9)."""

POSITION_METRICS = ("final_x", "final_y", "final_theta")
HEADING_METRIC = "final_heading"
METRIC_LABELS = {
    "final_x": "Final X",
    "final_y": "Final Y",
    "final_theta": "Final θ",
    HEADING_METRIC: "Final heading",
}
"""Column titles of Table I (``final_heading``: ours, from the true yaw)."""


def pearson(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Pearson's r of two equal-length samples; NaN where undefined (fewer than 2 points, or a constant)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) != len(b):
        raise ValueError(f"samples of different lengths {len(a)} and {len(b)}")
    if len(a) < 2 or np.all(a == a[0]) or np.all(b == b[0]):
        return math.nan
    da, db = a - a.mean(), b - b.mean()
    # Scaled to a maximum of 1 first, so the products neither underflow nor overflow.
    da, db = da / np.abs(da).max(), db / np.abs(db).max()
    return float(np.clip(da @ db / math.sqrt((da @ da) * (db @ db)), -1.0, 1.0))


def _pearson_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson's r of each row pair of two (m, n) arrays; NaN for rows where either is constant."""
    constant = np.all(a == a[:, :1], axis=1) | np.all(b == b[:, :1], axis=1)
    da, db = a - a.mean(axis=1, keepdims=True), b - b.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        da, db = da / np.abs(da).max(axis=1, keepdims=True), db / np.abs(db).max(axis=1, keepdims=True)
        r = np.einsum("ij,ij->i", da, db) / np.sqrt(
            np.einsum("ij,ij->i", da, da) * np.einsum("ij,ij->i", db, db)
        )
    return np.where(constant, np.nan, np.clip(r, -1.0, 1.0))


def gain_codes(gains: Sequence[float], encoding: Encoding) -> np.ndarray:
    """The gains as the numbers correlated with the final values."""
    if encoding == "numeric":
        return np.asarray(gains, dtype=float)
    if encoding == "paper":
        unknown = [g for g in gains if g not in PAPER_GAIN_CODES]
        if unknown:
            raise MorphevoError(
                f"--encoding paper knows only the gains -0.05, 0, 0.05, not {[f'{g:g}' for g in unknown]}"
            )
        return np.array([PAPER_GAIN_CODES[g] for g in gains])
    raise MorphevoError(f"unknown encoding {encoding!r} (one of {list(ENCODINGS)})")


def _final_angles(angles: np.ndarray, zero: float, encoding: Encoding) -> np.ndarray:
    """Final angles (degrees): mod 360 (paper), or the wrapped change from the zero-gain run (numeric)."""
    if encoding == "paper":
        return np.mod(angles, 360.0)
    return 180.0 - np.mod(180.0 - (angles - zero), 360.0)


def metric_names(data: SteeringData) -> tuple[str, ...]:
    """The per-robot metrics a folder supports: the paper's three, plus the true heading where recorded."""
    return (*POSITION_METRICS, HEADING_METRIC) if data.has_heading else POSITION_METRICS


def final_values(robot: RobotRuns, gains: Sequence[float], encoding: Encoding) -> dict[str, np.ndarray]:
    """Final x, y (m), theta (deg) and, where recorded, heading (deg) per gain, as the encoding reads them."""
    runs = [robot.runs[gain] for gain in gains]
    zero = robot.runs[0.0]
    values = {
        "final_x": np.array([run.x[-1] for run in runs]),
        "final_y": np.array([run.y[-1] for run in runs]),
        "final_theta": _final_angles(np.array([run.theta[-1] for run in runs]), zero.theta[-1], encoding),
    }
    if zero.heading is not None:
        headings = np.degrees([run.heading[-1] for run in runs])
        values[HEADING_METRIC] = _final_angles(headings, math.degrees(zero.heading[-1]), encoding)
    return values


def robot_correlations(data: SteeringData, encoding: Encoding = "numeric") -> dict[str, dict[str, float]]:
    """Per robot, Pearson's r of the gain with each final value (Figs. 11, 13); NaN where undefined."""
    codes = gain_codes(data.gains, encoding)
    return {
        robot_id: {
            metric: pearson(codes, values)
            for metric, values in final_values(robot, data.gains, encoding).items()
        }
        for robot_id, robot in data.robots.items()
    }


@dataclass(frozen=True)
class CascadeCell:
    """One value of Table I: r over ``n_robots`` robots (``n_dropped`` had no defined correlation)."""

    r: float
    n_robots: int
    n_dropped: int
    ci_low: float = math.nan
    ci_high: float = math.nan


@dataclass(frozen=True)
class CascadeTable:
    """Table I: ``cells[measure][metric]``; intervals at ``confidence`` from ``n_bootstrap`` resamples."""

    encoding: Encoding
    metrics: tuple[str, ...]
    cells: Mapping[str, Mapping[str, CascadeCell]]
    confidence: float
    n_bootstrap: int


def _bootstrap(
    measure: np.ndarray, correlations: np.ndarray, draws: np.ndarray | None, confidence: float
) -> tuple[float, float]:
    if draws is None:
        return math.nan, math.nan
    r = _pearson_rows(measure[draws], correlations[draws])
    r = r[np.isfinite(r)]
    if len(r) == 0:
        return math.nan, math.nan
    low, high = np.quantile(r, [(1 - confidence) / 2, (1 + confidence) / 2])
    return float(low), float(high)


def correlation_cascade(
    data: SteeringData,
    encoding: Encoding = "numeric",
    *,
    rng: np.random.Generator | None = None,
    n_bootstrap: int = 1000,
    confidence: float = 0.95,
) -> CascadeTable:
    """Table I: Pearson's r of each measure with each per-robot correlation, across robots.

    With ``rng``, a percentile bootstrap over robots (``n_bootstrap`` resamples; resamples where r is
    undefined are skipped) gives the ``confidence`` interval; without it the intervals are NaN.
    """
    if not 0 < confidence < 1:
        raise MorphevoError(f"confidence {confidence} must lie strictly between 0 and 1")
    if n_bootstrap < 1:
        raise MorphevoError(f"n_bootstrap {n_bootstrap} must be >= 1")
    per_robot = robot_correlations(data, encoding)
    metrics = metric_names(data)
    robot_ids = list(data.robots)
    cells: dict[str, dict[str, CascadeCell]] = {name: {} for name in PAPER_MEASURES}
    for metric in metrics:
        correlations = np.array([per_robot[robot_id][metric] for robot_id in robot_ids])
        kept = np.isfinite(correlations)
        n = int(kept.sum())
        draws = rng.integers(0, n, size=(n_bootstrap, n)) if rng is not None and n >= 2 else None
        for name in PAPER_MEASURES:
            measure = np.array([data.robots[robot_id].measures[name] for robot_id in robot_ids])[kept]
            r = pearson(measure, correlations[kept])
            low, high = _bootstrap(measure, correlations[kept], draws, confidence)
            cells[name][metric] = CascadeCell(r, n, len(robot_ids) - n, low, high)
    return CascadeTable(encoding, metrics, cells, confidence, n_bootstrap if rng is not None else 0)


def _number(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.4f}"


def _interval(cell: CascadeCell) -> str:
    if math.isnan(cell.ci_low):
        return ""
    return f" [{cell.ci_low:.2f}, {cell.ci_high:.2f}]"


def cascade_caption(table: CascadeTable) -> str:
    """A line saying the encoding, the robots behind each column and the bootstrap settings."""
    first = table.cells[PAPER_MEASURES[0]]
    counts = ", ".join(
        f"{METRIC_LABELS[m]}: {first[m].n_robots} robots ({first[m].n_dropped} dropped)"
        for m in table.metrics
    )
    interval = (
        f"; brackets: {table.confidence:.0%} bootstrap interval ({table.n_bootstrap} resamples)"
        if table.n_bootstrap
        else ""
    )
    return f"Gain encoding: {table.encoding}; {counts}{interval}."


def cascade_rows(table: CascadeTable) -> tuple[list[str], list[list[str]]]:
    """Table I as text cells: a header and one row per measure (r to 4 decimals, interval in brackets)."""
    header = ["Morphological measure", *(METRIC_LABELS[m] for m in table.metrics)]
    rows = [
        [name, *(_number(row[m].r) + _interval(row[m]) for m in table.metrics)]
        for name, row in table.cells.items()
    ]
    return header, rows


def cascade_to_markdown(table: CascadeTable) -> str:
    """Table I as a Markdown table, with the robots behind each column and the encoding below it."""
    header, rows = cascade_rows(table)
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * len(table.metrics)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join([*lines, "", cascade_caption(table)]) + "\n"


def cascade_to_csv(table: CascadeTable) -> str:
    """Table I as CSV, one row per (measure, metric): r, interval, robots used and dropped."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["measure", "metric", "r", "ci_low", "ci_high", "n_robots", "n_dropped", "encoding"])
    for name, row in table.cells.items():
        for metric in table.metrics:
            cell = row[metric]
            numbers = [cell.r, cell.ci_low, cell.ci_high, cell.n_robots, cell.n_dropped]
            writer.writerow([name, metric, *numbers, table.encoding])
    return out.getvalue()


def cascade_to_json(table: CascadeTable) -> str:
    """Table I as JSON: ``{measure: {"final_x": r, "final_y": r, "final_theta": r}}`` (null: undefined)."""
    data = {
        name: {metric: None if math.isnan(row[metric].r) else row[metric].r for metric in table.metrics}
        for name, row in table.cells.items()
    }
    return json.dumps(data, indent=2) + "\n"


CASCADE_FORMATS = {
    "markdown": cascade_to_markdown,
    "csv": cascade_to_csv,
    "json": cascade_to_json,
}
