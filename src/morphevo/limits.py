"""The largest sizes a person may ask for, in one place: every entry point checks its input here.

A value beyond its limit is refused with a ``MorphevoError`` naming the setting, the value and the
limit, before anything is computed, allocated or stored. ``docs/limits.md`` lists every limit and why
it has its value; each lies well above the paper's study (docs/paper-job.md) and well below what would
exhaust a laptop's memory or run for years.
"""

from __future__ import annotations

import math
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
#: Individuals one experiment holds in memory at once: repetitions x (mu + lambda), about 10 kB each.
MAX_LIVING_INDIVIDUALS = 100_000
#: Evaluations of one experiment: repetitions x (mu + generations x lambda).
MAX_EVALUATIONS = 10_000_000
#: Random genomes a job times for its estimate.
MAX_TIMING_SAMPLE = 1_000
#: Local worker processes.
MAX_WORKERS = 1_024

#: Steering: gains of one study, replicates per gain.
MAX_GAINS = 100
MAX_REPLICATES = 1_000
#: Targeted fitness: targets per replicate, and their farthest distance from the start (m; no body
#: walks that far in an evaluation of ``MAX_DURATION``).
MAX_TARGETS = 360
MAX_TARGET_DISTANCE = 1000.0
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
#: Bytes of a body, genome or phenotype file (a genome at the bounds is about 60 kB).
MAX_FILE_BYTES = 10_000_000
#: Seeds are stored as signed 64-bit integers.
MAX_SEED = 2**63 - 1

_DOCS = "docs/limits.md"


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


def check_duration(value: Any, name: str = "duration", maximum: float = MAX_DURATION) -> float:
    """``value`` as a finite number of seconds in (0, ``maximum``], else ``MorphevoError``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MorphevoError(f"{name} must be a finite number of seconds, not {value!r}")
    if value <= 0:
        raise MorphevoError(f"{name} must be > 0 s, not {value:g}")
    return float(check_at_most(name, float(value), maximum, " s"))
