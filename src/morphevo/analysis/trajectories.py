"""Trajectory folders of the steering tests (paper section III, Figs. 10-13, Table I).

One CSV per robot, sensory gain and replicate: replicate 0 (the unperturbed run, the paper's protocol) is
named ``<robot id>_<gain>_input_xy_theta_morphMeasures.csv``, the layout of the data published with the
paper (``data/paper`` in the repository); replicate k >= 1 is
``<robot id>_<gain>_rep<k>_input_xy_theta_morphMeasures.csv``. One row per 5-Hz sample;
columns ``x``, ``y`` (core position, m), ``theta`` (degrees(atan2(y, x)) of that position, *not* the
heading) and the nine morphological measures (constant per file). Our own exports add ``t`` (s),
``heading`` (true yaw, rad) and, where known, ``s`` (the sensory input of Eq. 3). The published files also
carry per-run constants (energy, efficiency, fitness); they are kept in ``Trajectory.run_values``.

``read_steering_folder`` validates a whole folder (the same gains and replicates 0..K-1 for every robot,
the same measures in all of a robot's files, the same number of samples everywhere, numbers that parse
and are finite) and raises ``MorphevoError`` naming the file; ``write_run`` writes one file of the same
layout from plain arrays.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from morphevo.body.measures import PAPER_MEASURES
from morphevo.errors import MorphevoError
from morphevo.files import read_text
from morphevo.limits import MAX_GAIN, MAX_TABLE_VALUE
from morphevo.sim import trajectory as sim

RUN_VALUE_NAMES = ("energy_used_mean", "energy_used_max", "efficiency_mean", "efficiency_max", "fitness")
"""Per-run constants of the published files (not written by our exports)."""

SAMPLE_RATE_HZ = 5.0
"""Trajectory sampling rate (docs/paper-notes.md section 5); gives ``t`` for files without a ``t`` column."""

FILE_SUFFIX = "_input_xy_theta_morphMeasures.csv"
_ROBOT_ID = re.compile(r"[A-Za-z0-9-]+")
_FILE_NAME = re.compile(
    r"(?P<robot>[^_]*)_(?P<gain>[^_]*)(?:_rep(?P<replicate>[0-9]+))?" + re.escape(FILE_SUFFIX)
)
_NAME_FORMS = f"<robot id>_<gain>{FILE_SUFFIX} or <robot id>_<gain>_rep<k>{FILE_SUFFIX}"
_REQUIRED = ("x", "y", "theta")
_OPTIONAL_SERIES = ("t", "heading", "s")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One steering run: arrays of shape (n,) sampled at 5 Hz, first sample at t = 0."""

    gain: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    """Polar angle of the core position, degrees(atan2(y, x)) in (-180, 180]; not the heading."""
    heading: np.ndarray | None = None
    """True yaw of the core, radians; None for the published data."""
    s: np.ndarray | None = None
    """Sensory input of Eq. 3 at each sample; None where not recorded."""
    run_values: Mapping[str, float] = field(default_factory=dict)
    replicate: int = 0
    """Replicate index: 0 the unperturbed run, k >= 1 a perturbed repetition (docs/steering-analysis.md)."""


@dataclass(frozen=True, eq=False)
class RobotRuns:
    """All steering runs of one robot, keyed by gain (ascending), and its morphological measures.

    ``runs[gain]`` is replicate 0 (what Table I, the figures and the single-run verdict use);
    ``replicates[gain]`` holds every replicate of that gain, indexed by replicate (``[0]`` is ``runs[gain]``).
    """

    robot_id: str
    measures: Mapping[str, float]
    runs: Mapping[float, Trajectory]
    replicates: Mapping[float, tuple[Trajectory, ...]]


@dataclass(frozen=True, eq=False)
class SteeringData:
    """A validated trajectory folder: every robot has replicates 0..K-1 for every gain in ``gains``."""

    robots: Mapping[str, RobotRuns]
    gains: tuple[float, ...]
    folder: Path
    replicates: int = 1
    """Replicates per robot and gain, K (1 for the published data)."""

    def _first_run(self) -> Trajectory:
        return next(iter(self.robots.values())).runs[0.0]

    @property
    def has_heading(self) -> bool:
        """Whether the runs carry the true heading (our exports do, the published data do not)."""
        return self._first_run().heading is not None

    @property
    def has_s(self) -> bool:
        """Whether the runs carry the sensory input s (the folder's reader checked all runs agree)."""
        return self._first_run().s is not None


def _check_replicate(replicate: int) -> int:
    if isinstance(replicate, bool) or not isinstance(replicate, int | np.integer) or replicate < 0:
        raise MorphevoError(f"replicate must be a whole number >= 0, not {replicate!r}")
    return int(replicate)


def run_file_name(robot_id: str, gain: float, replicate: int = 0) -> str:
    """``<robot id>_<gain>_input_xy_theta_morphMeasures.csv`` for replicate 0 (the published name),
    ``<robot id>_<gain>_rep<k>_input_xy_theta_morphMeasures.csv`` for replicate k >= 1; whole gains are
    written as integers ("0")."""
    gain = float(gain) + 0.0  # -0.0 -> 0.0
    text = str(int(gain)) if gain.is_integer() else repr(gain)
    replicate = _check_replicate(replicate)
    tag = f"_rep{replicate}" if replicate else ""
    return f"{robot_id}_{text}{tag}{FILE_SUFFIX}"


def _robot_sort_key(robot_id: str) -> tuple[int, int, str]:
    return (0, int(robot_id), "") if robot_id.isdigit() else (1, 0, robot_id)


def _parse_table(path: Path) -> dict[str, np.ndarray]:
    """Columns of one CSV file as float arrays; any defect raises ``MorphevoError`` naming the file."""
    text = read_text(path, "trajectory")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise MorphevoError(f"{path}: malformed CSV ({exc})") from None
    lines = [(number, row) for number, row in enumerate(rows, start=1) if row]
    if not lines:
        raise MorphevoError(f"{path}: empty file (expected a header and one row per sample)")
    header = [name.strip() for name in lines[0][1]]
    duplicated = sorted({name for name in header if header.count(name) > 1})
    if duplicated:
        raise MorphevoError(f"{path}: column(s) {duplicated} appear more than once in the header")
    missing = [name for name in (*_REQUIRED, *PAPER_MEASURES) if name not in header]
    if missing:
        raise MorphevoError(f"{path}: missing column(s) {missing}")
    if len(lines) < 2:
        raise MorphevoError(f"{path}: no samples (only a header)")
    values = np.empty((len(lines) - 1, len(header)))
    for index, (number, row) in enumerate(lines[1:]):
        if len(row) != len(header):
            raise MorphevoError(f"{path}: line {number} has {len(row)} fields, the header {len(header)}")
        for column, cell in enumerate(row):
            try:
                values[index, column] = float(cell)
            except ValueError:
                raise MorphevoError(
                    f"{path}: line {number}, column {header[column]!r}: {cell!r} is not a number"
                ) from None
        if not np.all(np.abs(values[index]) <= MAX_TABLE_VALUE):  # NaN too
            column = int(np.flatnonzero(~(np.abs(values[index]) <= MAX_TABLE_VALUE))[0])
            raise MorphevoError(
                f"{path}: line {number}, column {header[column]!r} is not finite or beyond "
                f"+-{MAX_TABLE_VALUE:g} (docs/limits.md)"
            )
    return {name: values[:, i] for i, name in enumerate(header)}


def _constant(path: Path, table: Mapping[str, np.ndarray], name: str) -> float:
    column = table[name]
    if np.any(column != column[0]):
        raise MorphevoError(f"{path}: {name!r} must be constant over the file (one value per run)")
    return float(column[0])


def read_run(path: Path, gain: float, replicate: int = 0) -> tuple[Trajectory, dict[str, float]]:
    """One file: its trajectory and the robot's measures."""
    table = _parse_table(path)
    measures = {name: _constant(path, table, name) for name in PAPER_MEASURES}
    run_values = {name: _constant(path, table, name) for name in RUN_VALUE_NAMES if name in table}
    n = len(table["x"])
    t = table.get("t", np.arange(n) / SAMPLE_RATE_HZ)
    if n > 1 and np.any(np.diff(t) <= 0):
        raise MorphevoError(f"{path}: 't' must increase from sample to sample")
    run = Trajectory(
        gain=gain,
        t=t,
        x=table["x"],
        y=table["y"],
        theta=table["theta"],
        heading=table.get("heading"),
        s=table.get("s"),
        run_values=run_values,
        replicate=replicate,
    )
    return run, measures


def _series_present(run: Trajectory) -> tuple[bool, bool]:
    return run.heading is not None, run.s is not None


Files = dict[str, dict[tuple[float, int], Path]]
"""A folder's files: robot id -> (gain, replicate) -> path."""


def _replicate_of(path: Path, text: str | None) -> int:
    """The replicate index in a file name: none for replicate 0, ``rep<k>`` (k >= 1, no leading 0) else."""
    if text is None:
        return 0
    if text != str(int(text)) or int(text) == 0:
        raise MorphevoError(
            f"{path}: replicate {text!r} in the file name: replicate 0 has no _rep part and k >= 1 is "
            "written without leading zeros (rep1, rep2, ...)"
        )
    return int(text)


def _index_folder(folder: Path) -> Files:
    if not os.path.exists(folder):  # os.path: False for a name too long, not an error
        raise MorphevoError(f"{folder}: does not exist (expected a folder of steering trajectories)")
    if not os.path.isdir(folder):
        raise MorphevoError(f"{folder}: not a folder of steering trajectories")
    files: Files = {}
    try:
        paths = sorted(folder.iterdir())
    except OSError as exc:
        raise MorphevoError(f"{folder}: cannot read the folder ({exc.strerror or exc})") from None
    for path in paths:
        if not path.name.endswith(FILE_SUFFIX):
            continue
        match = _FILE_NAME.fullmatch(path.name)
        if not match or not _ROBOT_ID.fullmatch(match["robot"]):
            raise MorphevoError(f"{path}: name is not {_NAME_FORMS}")
        try:
            gain = float(match["gain"]) + 0.0
        except ValueError:
            gain = math.nan
        if not abs(gain) <= MAX_GAIN:  # NaN too
            raise MorphevoError(
                f"{path}: gain {match['gain']!r} in the file name is not a finite number within "
                f"+-{MAX_GAIN:g} (docs/limits.md)"
            )
        replicate = _replicate_of(path, match["replicate"])
        runs = files.setdefault(match["robot"], {})
        if (gain, replicate) in runs:
            raise MorphevoError(
                f"{path}: a second file for robot {match['robot']}, gain {gain:g} and replicate {replicate} "
                f"(the other is {runs[gain, replicate].name})"
            )
        runs[gain, replicate] = path
    if not files:
        raise MorphevoError(f"{folder}: no *{FILE_SUFFIX} files")
    return files


def _missing(folder: Path, robot_id: str, keys: list[tuple[float, int]]) -> str:
    shown = ", ".join(str(folder / run_file_name(robot_id, gain, rep)) for gain, rep in keys[:5])
    return shown + (f" and {len(keys) - 5} more" if len(keys) > 5 else "")


def _check_design(folder: Path, files: Files) -> tuple[tuple[float, ...], int]:
    """The folder's gains and replicate count K: every robot needs every gain with replicates 0..K-1."""
    gains = tuple(sorted({gain for runs in files.values() for gain, _ in runs}))
    for robot_id, runs in files.items():
        lacking = [(gain, 0) for gain in gains if not any(g == gain for g, _ in runs)]
        if lacking:
            missing = _missing(folder, robot_id, lacking)
            raise MorphevoError(f"robot {robot_id} lacks a gain the other robots have: missing {missing}")
    if 0.0 not in gains or gains[0] >= 0 or gains[-1] <= 0:
        raise MorphevoError(
            f"{folder}: the gains {[f'{g:g}' for g in gains]} need a zero gain and at least one negative "
            "and one positive gain (the paper's -0.05, 0, 0.05)"
        )
    count = 1 + max(rep for runs in files.values() for _, rep in runs)
    for robot_id, runs in files.items():
        lacking = [(gain, rep) for gain in gains for rep in range(count) if (gain, rep) not in runs]
        if lacking:
            raise MorphevoError(
                f"robot {robot_id} lacks replicate(s) the folder's other files imply (every robot and gain "
                f"needs replicates 0..{count - 1}): missing {_missing(folder, robot_id, lacking)}"
            )
    return gains, count


class _FolderChecks:
    """What every file of a folder must share with the first one read, and a robot's files with its first."""

    def __init__(self) -> None:
        self.reference: tuple[Path, Trajectory] | None = None
        self.measures: tuple[Path, dict[str, float]] | None = None

    def check(self, path: Path, run: Trajectory, measures: dict[str, float]) -> None:
        if self.reference is None:
            self.reference = (path, run)
        elif len(run.x) != len(self.reference[1].x):
            first, n = self.reference[0], len(self.reference[1].x)
            raise MorphevoError(f"{path}: {len(run.x)} samples, but {first} has {n}")
        elif _series_present(run) != _series_present(self.reference[1]):
            raise MorphevoError(
                f"{path}: columns 'heading'/'s' present in {self.reference[0]} but not here, or the reverse"
            )
        if self.measures is None:
            self.measures = (path, measures)
            return
        differing = [name for name in PAPER_MEASURES if measures[name] != self.measures[1][name]]
        if differing:
            raise MorphevoError(
                f"{path}: measure(s) {differing} differ from those in {self.measures[0]} "
                "(one robot has one set of measures)"
            )


def read_steering_folder(folder: str | Path) -> SteeringData:
    """Load and validate a trajectory folder; any defect raises ``MorphevoError`` naming the file."""
    folder = Path(folder)
    files = _index_folder(folder)
    gains, count = _check_design(folder, files)
    robots: dict[str, RobotRuns] = {}
    checks = _FolderChecks()
    for robot_id in sorted(files, key=_robot_sort_key):
        checks.measures = None
        replicates: dict[float, tuple[Trajectory, ...]] = {}
        for gain in gains:
            runs = []
            for replicate in range(count):
                path = files[robot_id][gain, replicate]
                run, measures = read_run(path, gain, replicate)
                checks.check(path, run, measures)
                runs.append(run)
            replicates[gain] = tuple(runs)
        assert checks.measures is not None
        robots[robot_id] = RobotRuns(
            robot_id=robot_id,
            measures=checks.measures[1],
            runs={gain: runs[0] for gain, runs in replicates.items()},
            replicates=replicates,
        )
    return SteeringData(robots=robots, gains=gains, folder=folder, replicates=count)


def _series(name: str, values: Sequence[float] | np.ndarray, n: int) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (n,):
        raise MorphevoError(f"{name}: shape {array.shape}, expected ({n},) like t")
    if not np.all(np.isfinite(array)):
        raise MorphevoError(f"{name}: not finite")
    return array


def write_run(
    folder: str | Path,
    robot_id: str | int,
    gain: float,
    *,
    replicate: int = 0,
    t: Sequence[float] | np.ndarray,
    x: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    heading: Sequence[float] | np.ndarray,
    measures: Mapping[str, float],
    s: Sequence[float] | np.ndarray | None = None,
) -> Path:
    """Write one steering run in the published layout and return its path (``run_file_name``).

    ``replicate`` 0 is the unperturbed run (the published name), k >= 1 a perturbed repetition. ``t``
    (s), ``x``, ``y`` (m), ``heading`` (rad) and ``s`` are arrays of one length; ``measures`` holds
    exactly the nine ``PAPER_MEASURES``. ``theta`` is computed as degrees(atan2(y, x)), as published.
    """
    robot_id = str(robot_id)
    if not _ROBOT_ID.fullmatch(robot_id):
        raise MorphevoError(f"robot id {robot_id!r}: use letters, digits and '-' only")
    if not math.isfinite(gain):
        raise MorphevoError(f"robot {robot_id}: gain {gain!r} is not finite")
    replicate = _check_replicate(replicate)
    if set(measures) != set(PAPER_MEASURES):
        raise MorphevoError(
            f"robot {robot_id}: measures must be exactly {list(PAPER_MEASURES)}, got {sorted(measures)}"
        )
    times = np.asarray(t, dtype=float)
    if times.ndim != 1 or len(times) == 0:
        raise MorphevoError(f"robot {robot_id}, gain {gain:g}: t must be a non-empty 1-D array")
    n = len(times)
    label = f"robot {robot_id}, gain {gain:g}" + (f", replicate {replicate}" if replicate else "")
    columns = {
        "t": _series(f"{label}: t", times, n),
        "x": _series(f"{label}: x", x, n),
        "y": _series(f"{label}: y", y, n),
    }
    if np.any(np.diff(columns["t"]) <= 0):
        raise MorphevoError(f"{label}: t must increase from sample to sample")
    columns["theta"] = np.degrees(np.arctan2(columns["y"], columns["x"]))
    columns["heading"] = _series(f"{label}: heading", heading, n)
    if s is not None:
        columns["s"] = _series(f"{label}: s", s, n)
    for name in PAPER_MEASURES:
        value = float(measures[name])
        if not math.isfinite(value):
            raise MorphevoError(f"robot {robot_id}: measure {name!r} is not finite")
        columns[name] = np.full(n, value)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / run_file_name(robot_id, gain, replicate)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows(zip(*(map(repr, column.tolist()) for column in columns.values()), strict=True))
    return path


def write_trajectory(
    folder: str | Path,
    robot_id: str | int,
    gain: float,
    trajectory: sim.Trajectory,
    measures: Mapping[str, float],
    replicate: int = 0,
) -> Path:
    """``write_run`` of a simulator's ``sim.trajectory.Trajectory``: its samples, and s of the latest
    tick at each."""
    return write_run(
        folder,
        robot_id,
        gain,
        replicate=replicate,
        t=trajectory.t,
        x=trajectory.x,
        y=trajectory.y,
        heading=trajectory.heading,
        measures=measures,
        s=trajectory.sample_s(),
    )
