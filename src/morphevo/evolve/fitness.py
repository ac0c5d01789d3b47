"""What an evaluation scores (docs/evolution.md, "Fitness"): displacement (paper Eq. 4) or steerability,
over one run or K perturbed replicates.

- ``displacement``: the core's xy displacement of the zero-gain run, paper Eq. 4.
- ``steerable``: three runs of one body, at gains -g, 0 and +g (s of Eq. 3 into oscillator
  ``input_hinge``), scored ``d0 * steering_factor(separation, threshold)``: d0 the zero-gain
  displacement, the separation m = min(r(+g) - r(0), r(0) - r(-g)) of the course turning rates (deg/s,
  left positive, ``morphevo.sim.course``), the factor (1 + tanh((m - m0) / ``STEERING_SCALE``)) / 2 in
  (0, 1), 1/2 at the threshold m0. So 0 <= F <= d0, and F grows with m everywhere: +g turning left and
  -g right of the zero-gain run, both, by more.
- **Replicates**: with K > 1 every replicate r >= 1 runs the brain started off its start state by the
  noise model of ``morphevo.brain.perturb`` (the same draw at every gain: a paired design), drawn from
  ``noise_rng(seed, genome, r)``; replicate 0 is the unperturbed run. The score is the mean of the
  replicates' scores, or their q-quantile (``statistic`` q in [0, 1], NumPy's linear interpolation).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphevo.body.body import MAX_MODULES
from morphevo.brain.cpg import CpgBrain
from morphevo.brain.perturb import perturbed
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_GAIN, MAX_REPLICATES, check_at_most, check_count
from morphevo.sim.course import COURSE_WINDOW_S, course_turning_rate
from morphevo.sim.trajectory import Trajectory

#: The fitness functions an evolution can use.
FITNESSES = ("displacement", "steerable")
#: The paper's steering gain (its runs use -0.05, 0, +0.05): the default g of ``steerable``.
DEFAULT_GAIN = 0.05
#: Separation of the turning rates (deg/s) at which the steering factor is (1 + tanh 1) / 2 = 0.88.
STEERING_SCALE = 5.0
#: Shortest run ``steerable`` can score: two windows of the course turning rate.
MIN_STEERABLE_DURATION = 2 * COURSE_WINDOW_S
#: Spawn-key tag of the evolution's replicate noise, apart from every other stream of an experiment.
NOISE_STREAM = 7


def check_fitness_name(name: Any) -> str:
    """``name`` when it is one of ``FITNESSES``, else a ``MorphevoError`` listing them."""
    if not isinstance(name, str) or name not in FITNESSES:
        raise MorphevoError(f"unknown fitness {name!r} (fitness: {', '.join(FITNESSES)})")
    return name


def check_statistic(value: Any) -> str | float:
    """``"mean"``, or a quantile in [0, 1] as a float; else a ``MorphevoError``."""
    if value == "mean" and isinstance(value, str):
        return value
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise MorphevoError(f'fitness_statistic must be "mean" or a quantile in [0, 1], not {value!r}')
    return float(value)


@dataclass(frozen=True)
class Fitness:
    """How one individual is scored: ``kind`` (one of ``FITNESSES``), the steering ``gain`` g > 0,
    ``input_hinge`` and ``threshold`` m0 >= 0 in deg/s (``steerable`` only), ``replicates`` K >= 1
    aggregated by ``statistic`` ("mean" or a quantile), ``seed`` the experiment's (it seeds the
    replicates' noise)."""

    kind: str = "displacement"
    gain: float = DEFAULT_GAIN
    input_hinge: int = 0
    replicates: int = 1
    statistic: str | float = "mean"
    seed: int = 0
    threshold: float = 0.0

    def __post_init__(self) -> None:
        check_fitness_name(self.kind)
        gain = self.gain
        number = isinstance(gain, int | float) and not isinstance(gain, bool)
        if not (number and math.isfinite(gain) and gain > 0):
            raise MorphevoError(f"fitness_gain must be a finite number > 0, not {gain!r}")
        object.__setattr__(self, "gain", float(check_at_most("fitness_gain", gain, MAX_GAIN)))
        check_count("fitness_input_hinge", self.input_hinge, MAX_MODULES - 2, minimum=0)  # 29 hinges at most
        check_count("fitness_replicates", self.replicates, MAX_REPLICATES)
        object.__setattr__(self, "statistic", check_statistic(self.statistic))
        m0 = self.threshold
        if isinstance(m0, bool) or not isinstance(m0, int | float) or not (math.isfinite(m0) and m0 >= 0):
            raise MorphevoError(f"fitness_threshold must be a finite number of deg/s >= 0, not {m0!r}")
        object.__setattr__(self, "threshold", float(m0))

    @property
    def gains(self) -> tuple[float, ...]:
        """The gains of one replicate's runs, in run order: (-g, 0, +g) or (0,)."""
        return (-self.gain, 0.0, self.gain) if self.kind == "steerable" else (0.0,)

    @property
    def runs(self) -> int:
        """Simulations per evaluation: gains x replicates."""
        return len(self.gains) * self.replicates

    def brains(self, brain: CpgBrain, genome: dict[str, Any]) -> list[CpgBrain]:
        """The brains of every run, replicate by replicate and gain by gain within one (``gains``)."""
        steerable = self.kind == "steerable"
        steered = dataclasses.replace(brain, input_hinge=self.input_hinge) if steerable else brain
        out = []
        for r in range(self.replicates):
            start = steered if r == 0 else perturbed(steered, noise_rng(self.seed, genome, r))
            out += [dataclasses.replace(start, sensory_gain=g) if g else start for g in self.gains]
        return out

    def describe_run(self, index: int) -> str:
        """Which run ``index`` of ``brains`` is, e.g. "gain +0.05, replicate 2"."""
        replicate, gain = divmod(index, len(self.gains))
        return f"gain {self.gains[gain]:+g}, replicate {replicate}"

    def score(self, runs: Sequence[Trajectory]) -> float:
        """The fitness of an individual from its runs, in the order of ``brains``."""
        if len(runs) != self.runs:
            raise ValueError(f"{len(runs)} runs for a fitness of {self.runs}")
        width = len(self.gains)
        per_replicate = [self._replicate_score(runs[i : i + width]) for i in range(0, len(runs), width)]
        return aggregate(per_replicate, self.statistic)

    def _replicate_score(self, runs: Sequence[Trajectory]) -> float:
        if self.kind == "displacement":
            return runs[0].fitness
        right, zero, left = runs
        rates = (course_turning_rate(left), course_turning_rate(zero), course_turning_rate(right))
        return steerable_score(zero.fitness, *rates, threshold=self.threshold)


#: The paper's fitness: one unperturbed run at s = 0, its displacement (Eq. 4).
DISPLACEMENT = Fitness()


def separation(rate_left: float, rate_zero: float, rate_right: float) -> float:
    """m = min(r(+g) - r(0), r(0) - r(-g)), deg/s: the smaller of the two opposite turning effects,
    positive only when the positive gain turns the course left of the zero-gain run and the negative
    gain right of it."""
    return min(rate_left - rate_zero, rate_zero - rate_right)


def steering_factor(m: float, threshold: float = 0.0) -> float:
    """(1 + tanh((m - m0) / ``STEERING_SCALE``)) / 2, m0 = ``threshold``: in (0, 1), 1/2 at m = m0,
    increasing."""
    return (1.0 + math.tanh((m - threshold) / STEERING_SCALE)) / 2.0


def steerable_score(
    displacement: float, rate_left: float, rate_zero: float, rate_right: float, threshold: float = 0.0
) -> float:
    """F = d0 * steering_factor(separation(...), threshold) of one replicate: ``displacement`` d0 the
    zero-gain run's (m, Eq. 4), the rates of the runs at +g (left), 0 and -g (right) in deg/s."""
    return displacement * steering_factor(separation(rate_left, rate_zero, rate_right), threshold)


def aggregate(scores: Sequence[float], statistic: str | float) -> float:
    """The mean of ``scores``, or their ``statistic``-quantile (NumPy's linear interpolation)."""
    values = np.asarray(scores, dtype=float)
    return float(values.mean() if statistic == "mean" else np.quantile(values, statistic))


def noise_rng(seed: int, genome: dict[str, Any], replicate: int) -> np.random.Generator:
    """The Generator of replicate ``replicate`` of ``genome`` in an evolution of ``seed``:
    ``SeedSequence(seed, spawn_key=(NOISE_STREAM, sha256 of the genome's JSON, replicate))``.

    It depends on the genome itself, not on where or when it is evaluated: one genome gets one fitness
    whatever the workers, the batch or an interruption; a spawn key of three parts keeps it apart from
    the generations' streams and the steering study's replicates (two parts each).
    """
    text = json.dumps(genome, sort_keys=True, separators=(",", ":"))
    digest = int(hashlib.sha256(text.encode()).hexdigest(), 16)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(NOISE_STREAM, digest, replicate)))
