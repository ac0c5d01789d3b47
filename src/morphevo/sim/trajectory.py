"""The trajectory of one evaluation: the core's path sampled at 5 Hz and the sensory value s per control tick.

Fitness is the core's displacement in the plane between the first and the last sample (paper Eq. 4).
A CSV file holds one row per sample, columns ``t,x,y,z,heading,theta`` and, when the controller reports
one, ``s``: the value of the latest control tick at or before the sample (so only the samples' s survive
a round trip through CSV).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.files import read_text

#: CSV columns of the samples; ``s`` follows when present.
SAMPLE_COLUMNS = ("t", "x", "y", "z", "heading", "theta")


@dataclass(frozen=True)
class Trajectory:
    """Samples ``t, x, y, z, heading, theta`` (each (n_samples,)) and per control tick ``tick_t, s``.

    ``x, y, z``: the core's position in m; ``heading``: the core's yaw in rad; ``theta``:
    degrees(atan2(y, x)) of the position (the paper's polar angle, not the heading). ``s`` (n_ticks,)
    is the controller's sensory value at each tick, NaN where it reports none.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    theta: np.ndarray
    tick_t: np.ndarray
    s: np.ndarray

    @property
    def fitness(self) -> float:
        """sqrt(dx^2 + dy^2) of the core between the first and the last sample (paper Eq. 4)."""
        return math.hypot(float(self.x[-1] - self.x[0]), float(self.y[-1] - self.y[0]))

    @property
    def has_s(self) -> bool:
        """True when the controller reported a sensory value at some tick."""
        return bool(np.any(np.isfinite(self.s)))

    def sample_s(self) -> np.ndarray:
        """(n_samples,) s of the latest control tick at or before each sample (NaN before the first)."""
        index = np.searchsorted(self.tick_t, self.t + 1e-9, side="right") - 1
        out = np.full(self.t.shape, np.nan)
        valid = index >= 0
        out[valid] = self.s[index[valid]]
        return out

    def summary(self) -> dict[str, float]:
        """Final position, heading and theta, the fitness, the duration, sample count and mean s."""
        return {
            "duration": float(self.t[-1] - self.t[0]),
            "samples": len(self.t),
            "final_x": float(self.x[-1]),
            "final_y": float(self.y[-1]),
            "final_heading": float(self.heading[-1]),
            "final_theta": float(self.theta[-1]),
            "fitness": self.fitness,
            "mean_s": float(np.nanmean(self.s)) if self.has_s else math.nan,
        }

    def to_csv(self, path: str | Path) -> None:
        """Write one row per sample at full float precision (``MorphevoError`` if it cannot)."""
        columns = [getattr(self, name) for name in SAMPLE_COLUMNS]
        header = list(SAMPLE_COLUMNS)
        if self.has_s:
            columns.append(self.sample_s())
            header.append("s")
        try:
            with open(path, "w", newline="") as handle:
                writer = csv.writer(handle)
                writer.writerow(header)
                writer.writerows(zip(*(c.tolist() for c in columns), strict=True))
        except OSError as exc:
            raise MorphevoError(f"{path}: cannot write trajectory ({exc.strerror})") from None

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        """Read a file written by ``to_csv`` (the samples' s become the ticks'); errors name the file."""
        try:
            rows = list(csv.reader(io.StringIO(read_text(path, "trajectory"), newline="")))
        except csv.Error as exc:
            raise MorphevoError(f"{path}: malformed CSV ({exc})") from None
        if not rows:
            raise MorphevoError(f"{path}: empty trajectory file")
        header, body = rows[0], rows[1:]
        missing = [c for c in SAMPLE_COLUMNS if c not in header]
        if missing:
            found = ",".join(header)
            raise MorphevoError(f"{path}: missing column(s) {', '.join(missing)} (header: {found})")
        if not body:
            raise MorphevoError(f"{path}: no samples")
        values = np.empty((len(body), len(header)))
        for line, row in enumerate(body, start=2):
            if len(row) != len(header):
                raise MorphevoError(f"{path}: line {line} has {len(row)} fields, the header {len(header)}")
            try:
                values[line - 2] = [float(v) for v in row]
            except ValueError:
                raise MorphevoError(f"{path}: line {line} holds a value that is not a number") from None
        column = {name: values[:, header.index(name)] for name in header}
        t = column["t"]
        if np.any(np.diff(t) <= 0):
            raise MorphevoError(f"{path}: t must increase from row to row")
        s = column.get("s", np.full(t.shape, np.nan))
        return cls(*(column[name] for name in SAMPLE_COLUMNS), tick_t=t.copy(), s=s)

    def __eq__(self, other: object) -> bool:
        """Equal when every array is equal element by element (NaN equals NaN)."""
        if not isinstance(other, Trajectory):
            return NotImplemented
        pairs = ((getattr(self, f.name), getattr(other, f.name)) for f in fields(self))
        return all(np.array_equal(a, b, equal_nan=True) for a, b in pairs)
