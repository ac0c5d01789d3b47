"""The largest sizes and the ranges of the numbers a person may give, in one place: every entry point
checks its input here.

A value beyond its limit is refused with a ``MorphevoError`` naming the setting, the value and the
limit, before anything is computed, allocated or stored. ``docs/limits.md`` lists every limit and why
it has its value; each lies well above the paper's study (docs/paper-job.md) and well below what would
exhaust a laptop's memory, run for years, or carry a number (or one derived from it) past the range of
a float.
"""

from __future__ import annotations

import decimal
import math
import numbers
from typing import Any

from morphevo.errors import MorphevoError

#: Simulated seconds of one simulation (an evaluation, a steering run, ``simulate``, ``view``).
MAX_DURATION = 3600.0
#: Seconds of one video (20 frames per second: 12,000 frames).
MAX_VIDEO_DURATION = 600.0
#: Steps of the single-oscillator demo (``cpg-demo``: duration / dt): three float64 arrays, 240 MB.
MAX_OSCILLATOR_STEPS = 10_000_000
#: Points of the oscillator sweep (``cpg-sweep --points``), and its RK4 steps, which grow with s-max.
MAX_SWEEP_POINTS = 100_000
MAX_SWEEP_STEPS = 1_000_000

#: Evolution: mu, lambda, generations after the first, repetitions, tournament size.
MAX_POPULATION_SIZE = 10_000
MAX_OFFSPRING_SIZE = 10_000
MAX_GENERATIONS = 100_000
MAX_REPETITIONS = 1_000
MAX_TOURNAMENT_SIZE = 10_000
#: Bodies a tree-body experiment starts from (``initial_bodies``), each held in its settings.
MAX_INITIAL_BODIES = 100
#: Individuals one experiment holds in memory at once: repetitions x (mu + lambda), about 10 kB each.
MAX_LIVING_INDIVIDUALS = 100_000
#: Evaluations of one experiment: repetitions x (mu + generations x lambda).
MAX_EVALUATIONS = 10_000_000
#: Steering runs of one request or job: agents x gains x replicates (30-s runs: as many core-years as
#: evaluations).
MAX_STEERING_RUNS = MAX_EVALUATIONS
#: Random genomes a job times for its estimate.
MAX_TIMING_SAMPLE = 1_000
#: Local worker processes.
MAX_WORKERS = 1_024

#: Steering: gains of one study, replicates per gain.
MAX_GAINS = 100
MAX_REPLICATES = 1_000
#: Evolution: the most scores one individual's fitness averages (``fitness_evaluations``).
MAX_FITNESS_EVALUATIONS = 100
#: Targeted fitness: targets per replicate, and their farthest distance from the start (m; no body
#: walks that far in an evaluation of ``MAX_DURATION``).
MAX_TARGETS = 360
MAX_TARGET_DISTANCE = 1000.0
#: The arrival fitness's largest ordering scale O_s, deg/s (``fitness_ordering``): a quarter turn per
#: second; a body's course turns by a few deg/s.
MAX_ORDERING_SCALE = 90.0
#: Agents chosen for steering (``select --n``) and candidates scanned (``--top``).
MAX_CHOSEN = 1_000
#: Final individuals the selection compares pairwise: n^2 distances, 1.2 GB at this limit.
MAX_SELECTION_CANDIDATES = 10_000
#: Bootstrap resamples of Table I.
MAX_BOOTSTRAP = 100_000

#: Genome bounds, enforced by mutation and crossover and when reading (docs/genotypes.md): values of
#: the body's GRN genome (a random one has 151), hidden nodes and links of the brain's CPPN.
MAX_BODY_GENES = 1_000
MAX_BRAIN_HIDDEN = 100
MAX_BRAIN_LINKS = 1_000
#: Bytes of any file read: a body, genome, phenotype, settings, job or trajectory file, a job record
#: (a genome at the bounds is about 60 kB, a 3600-s trajectory file about 4 MB).
MAX_FILE_BYTES = 10_000_000
#: Seeds and ids are stored as signed 64-bit integers.
MAX_SEED = 2**63 - 1

#: The numbers of Eq. 2 (the oscillators of ``cpg-demo``, ``cpg-sweep`` and a brain): omega and A lie in
#: [MIN, MAX]; |lambda|, |s|, a start x0, y0, a brain's |weights| and |steering_strength| at most MAX.
#: A^4, omega^2, 1 / (2 A^2), 2 pi / omega and the equilibrium's cubic then stay far inside float range.
MIN_OSCILLATOR_PARAMETER = 1e-3
MAX_OSCILLATOR_PARAMETER = 1e3
#: The shortest RK4 substep of a brain under ``continuous`` (``max_step``), s: at most 50 substeps per
#: 50-ms control tick, 25 x the default's 2.
MIN_CPG_STEP = 1e-3
#: The largest |sensory gain| (Eq. 3): 2 x 10^7 x the paper's 0.05; far beyond the gain at which every
#: CPG blows up (a failed run), and s lambda stays finite.
MAX_GAIN = 1e6
#: A sensory channel's largest |v_i| (the CPPN's lie in [-1, 1]; a phenotype file's may be larger), and
#: the range of the saturation S of s (docs/cpg.md): below MIN it is a sign function, above MAX it
#: saturates nothing a run gives.
MAX_INPUT_WEIGHT = 100.0
MIN_SENSORY_LIMIT = 1e-6
MAX_SENSORY_LIMIT = 1e6
#: The shortest physics timestep, s (500 MuJoCo steps per control tick, 10 x the paper's), and the
#: most constraint-solver iterations per step (10 x MuJoCo's default).
MIN_TIMESTEP = 1e-4
MAX_SOLVER_ITERATIONS = 1_000
#: The largest |coordinate| or distance a person gives (a target, an arrival radius), m.
MAX_DISTANCE = 1e6
#: The largest |number| in a trajectory file (positions, angles, times, measures, s): their squares
#: and sums over a file stay far inside float range.
MAX_TABLE_VALUE = 1e12
#: The widest and tallest picture or video frame, pixels: the offscreen buffer every model declares
#: (an RGB frame of 6 MB).
MAX_PICTURE_SIZE = (1920, 1080)

_DOCS = "docs/limits.md"
#: JSON's NaN and infinities, which the file readers keep as these names (``files.parse_json``).
_NOT_FINITE_NAMES = ("NaN", "Infinity", "-Infinity")


def check_count(name: str, value: Any, maximum: int, minimum: int = 1) -> int:
    """``value`` as a whole number in [``minimum``, ``maximum``], else ``MorphevoError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise MorphevoError(f"{name} must be a whole number, not {value!r}")
    if value < minimum:
        raise MorphevoError(f"{name} must be >= {minimum}, not {value}")
    return check_at_most(name, value, maximum)


def check_at_most(name: str, value: int | float, maximum: int | float, unit: str = "") -> Any:
    """``value`` itself when it is at most ``maximum``; else a ``MorphevoError`` stating the limit
    (``name`` may be empty where the caller names the setting)."""
    if value > maximum:
        shown = f"{value:g}" if isinstance(value, float) else f"{value:,}"
        limit = f"{maximum:g}" if isinstance(maximum, float) else f"{maximum:,}"
        what = f"{name} {shown}" if name else shown
        raise MorphevoError(f"{what}{unit} is above the limit of {limit}{unit} ({_DOCS})")
    return value


def check_number(name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """``value`` as a float when it is a finite number in [``low``, ``high``], else a ``MorphevoError``
    naming ``name`` (may be empty where the caller names the setting) and the limit it passes."""
    if isinstance(value, str) and value in _NOT_FINITE_NAMES:
        raise MorphevoError(f"{name} must be finite, not {value!r}")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise MorphevoError(f"{name} must be a number, not {value!r}")
    if isinstance(value, numbers.Integral) and not low <= value <= high:  # maybe beyond any float
        whole = int(value)
        shown = f"{whole:,}" if abs(whole) < 10**20 else f"{decimal.Decimal(whole).normalize():.6g}"
    elif not math.isfinite(float(value)):
        raise MorphevoError(f"{name} must be finite, not {value!r}")
    elif low <= value <= high:
        return float(value)
    else:
        shown = f"{float(value):g}"
    side, limit = ("above", high) if value > high else ("below", low)
    what = f"{name} {shown}" if name else shown
    raise MorphevoError(f"{what}{unit} is {side} the limit of {limit:g}{unit} ({_DOCS})")


def check_magnitude(name: str, value: Any, maximum: float, unit: str = "") -> float:
    """``value`` as a float when it is a finite number in [-``maximum``, ``maximum``] (``check_number``)."""
    return check_number(name, value, -maximum, maximum, unit)


def check_duration(value: Any, name: str = "duration", maximum: float = MAX_DURATION) -> float:
    """``value`` as a finite number of seconds in (0, ``maximum``], else ``MorphevoError``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MorphevoError(f"{name} must be a finite number of seconds, not {value!r}")
    if value <= 0:
        raise MorphevoError(f"{name} must be > 0 s, not {value:g}")
    return float(check_at_most(name, float(value), maximum, " s"))
