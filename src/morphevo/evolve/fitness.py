"""What an evaluation scores (docs/evolution.md, "Fitness"): displacement (paper Eq. 4), steerability or
targeted locomotion, over one replicate or K perturbed ones.

- ``displacement``: the core's xy displacement of the zero-gain run, paper Eq. 4.
- ``steerable``: three runs of one body, at gains -g, 0 and +g (s of Eq. 3 into oscillator
  ``input_hinge``), scored ``d0 * steering_factor(separation, threshold)``: d0 the zero-gain
  displacement, the separation m = min(r(+g) - r(0), r(0) - r(-g)) of the course turning rates (deg/s,
  left positive, ``morphevo.sim.course``), the factor (1 + tanh((m - m0) / ``STEERING_SCALE``)) / 2 in
  (0, 1), 1/2 at the threshold m0. So 0 <= F <= d0, and F grows with m everywhere: +g turning left and
  -g right of the zero-gain run, both, by more.
- ``targeted``: N runs under the feedback law of ``morphevo.brain.feedback`` (left gain g), each toward
  one of N targets at distance D and bearings 2 pi / N apart, seeded per genome and replicate; the
  mean final progress toward them, each at most D (``morphevo.evolve.targeted``): at most 0 for an
  agent that ignores where it is sent.
- ``arrival``: the goto evaluation's geometry (docs/goto.md): per replicate a zero-gain run of the first
  half of the duration measures the agent's own distance D, then N feedback runs toward targets at D,
  scored by how much closer each comes to its own target than the runs sent elsewhere
  (``morphevo.evolve.targeted.arrival_score``): 0 for an agent that ignores where it is sent. With a
  walk W > 0 a replicate whose D is below W is not sent and scores D / W - 1 in [-1, 0): walking pays
  until the body walks W, then only arriving does (``unsent_score``).
- **Replicates**: with K > 1 every replicate r >= 1 runs the brain started off its start state by the
  noise model of ``morphevo.brain.perturb`` (the same draw at every gain: a paired design), drawn from
  ``noise_rng(seed, genome, r)``; replicate 0 is the unperturbed run. The score is the mean of the
  replicates' scores, or their q-quantile (``statistic`` q in [0, 1], NumPy's linear interpolation).
- **Re-scores**: the n-th re-score of an individual (``rescore`` n >= 1, ``fitness_evaluations`` in
  docs/evolution.md) runs its next K replicates, nK..nK + K - 1 (all perturbed, with their own bearings),
  so every score of one genome is a fresh draw and a function of the genome and n alone.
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
from morphevo.brain.cpg import CpgBrain, check_carrier, check_entry, check_sensory_limit
from morphevo.brain.feedback import FeedbackBrain
from morphevo.brain.perturb import perturbed
from morphevo.errors import MorphevoError
from morphevo.evolve.targeted import (
    DISTANCE_SHARE,
    MAX_OWN_DISTANCE,
    MIN_OWN_DISTANCE,
    arrival_score,
    target_bearings,
    target_points,
    targeted_score,
)
from morphevo.limits import (
    MAX_FITNESS_EVALUATIONS,
    MAX_GAIN,
    MAX_ORDERING_SCALE,
    MAX_REPLICATES,
    MAX_TARGET_DISTANCE,
    MAX_TARGETS,
    check_at_most,
    check_count,
)
from morphevo.sim.course import COURSE_WINDOW_S, course_turning_rate
from morphevo.sim.simulate import SAMPLE_RATE
from morphevo.sim.trajectory import Trajectory

#: The fitness functions an evolution can use.
FITNESSES = ("displacement", "steerable", "targeted", "arrival")
#: The fitnesses whose runs are sent toward targets by feedback.
SENT = ("targeted", "arrival")
#: The paper's steering gain (its runs use -0.05, 0, +0.05): the default g of ``steerable``.
DEFAULT_GAIN = 0.05
#: Separation of the turning rates (deg/s) at which the steering factor is (1 + tanh 1) / 2 = 0.88.
STEERING_SCALE = 5.0
#: Shortest run ``steerable`` can score: two windows of the course turning rate.
MIN_STEERABLE_DURATION = 2 * COURSE_WINDOW_S
#: Shortest run ``targeted`` can score: the feedback needs a course (1 s) and a few choices (1.5 s apart).
MIN_TARGETED_DURATION = COURSE_WINDOW_S
#: The targeted fitness's targets per replicate and their distance from the start (m) by default.
DEFAULT_TARGETS = 3
DEFAULT_TARGET_DISTANCE = 1.0
#: Spawn-key tags of the evolution's replicate noise and of the targeted fitness's bearings, apart from
#: every other stream of an experiment.
NOISE_STREAM = 7
TARGET_STREAM = 8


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
    """How one individual is scored: ``kind`` (one of ``FITNESSES``), the steering ``gain`` g > 0 (the
    feedback's left gain under ``targeted`` and ``arrival``), ``input_hinge`` (where s enters a brain
    with the paper's channel), ``threshold`` m0 >= 0 in deg/s (``steerable`` only), ``targets`` N >= 1
    (``arrival``: N >= 2) and their ``distance`` D > 0 in m (``targeted`` only; under ``arrival`` D is
    the agent's own; ``walk`` W, 0 or a distance in [``MIN_OWN_DISTANCE``, ``MAX_OWN_DISTANCE``] m, the
    own distance below which an ``arrival`` replicate is not sent, ``unsent_score``; ``ordering`` O_s, 0
    or the scale in deg/s of the ordering term of an ``arrival`` replicate, module docstring),
    ``replicates`` K >= 1 aggregated by ``statistic`` ("mean" or a quantile), ``seed`` the experiment's
    (it seeds the replicates' noise and the targets' bearings), ``sensory_limit`` the saturation S of s,
    ``carrier`` what carries the gain into s and ``sensory_entry`` where s enters in every run
    (``CpgBrain``: None, no saturation; "imu", Eq. 3; "state", Eq. 2); ``rescore`` n which score of an
    individual this is (0 at birth; n >= 1 runs replicates nK..nK + K - 1, module docstring)."""

    kind: str = "displacement"
    gain: float = DEFAULT_GAIN
    input_hinge: int = 0
    replicates: int = 1
    statistic: str | float = "mean"
    seed: int = 0
    threshold: float = 0.0
    targets: int = DEFAULT_TARGETS
    distance: float = DEFAULT_TARGET_DISTANCE
    sensory_limit: float | None = None
    carrier: str = "imu"
    rescore: int = 0
    sensory_entry: str = "state"
    walk: float = 0.0
    ordering: float = 0.0
    ordering_form: str = "ordered"

    def __post_init__(self) -> None:
        check_fitness_name(self.kind)
        check_carrier(self.carrier)
        check_entry(self.sensory_entry)
        gain = self.gain
        number = isinstance(gain, int | float) and not isinstance(gain, bool)
        if not (number and math.isfinite(gain) and gain > 0):
            raise MorphevoError(f"fitness_gain must be a finite number > 0, not {gain!r}")
        object.__setattr__(self, "gain", float(check_at_most("fitness_gain", gain, MAX_GAIN)))
        check_count("fitness_input_hinge", self.input_hinge, MAX_MODULES - 2, minimum=0)  # 29 hinges at most
        check_count("fitness_replicates", self.replicates, MAX_REPLICATES)
        check_count("rescore", self.rescore, MAX_FITNESS_EVALUATIONS - 1, minimum=0)
        object.__setattr__(self, "statistic", check_statistic(self.statistic))
        m0 = self.threshold
        if isinstance(m0, bool) or not isinstance(m0, int | float) or not (math.isfinite(m0) and m0 >= 0):
            raise MorphevoError(f"fitness_threshold must be a finite number of deg/s >= 0, not {m0!r}")
        object.__setattr__(self, "threshold", float(m0))
        check_count("fitness_targets", self.targets, MAX_TARGETS, minimum=2 if self.kind == "arrival" else 1)
        d = self.distance
        if isinstance(d, bool) or not isinstance(d, int | float) or not 0 < d <= MAX_TARGET_DISTANCE:
            raise MorphevoError(
                f"fitness_distance must be a number of m in (0, {MAX_TARGET_DISTANCE:g}], not {d!r}"
            )
        object.__setattr__(self, "distance", float(d))
        w = self.walk
        number = isinstance(w, int | float) and not isinstance(w, bool)
        if not (number and (w == 0 or MIN_OWN_DISTANCE <= w <= MAX_OWN_DISTANCE)):
            raise MorphevoError(
                f"fitness_walk must be 0 or a number of m in [{MIN_OWN_DISTANCE:g}, {MAX_OWN_DISTANCE:g}], "
                f"not {w!r}"
            )
        object.__setattr__(self, "walk", float(w))
        o = self.ordering
        number = isinstance(o, int | float) and not isinstance(o, bool)
        if not (number and math.isfinite(o) and 0 <= o <= MAX_ORDERING_SCALE):
            raise MorphevoError(
                f"fitness_ordering must be 0 or a number of deg/s in (0, {MAX_ORDERING_SCALE:g}], not {o!r}"
            )
        if o and self.kind != "arrival":
            raise MorphevoError(f'fitness_ordering = {o!r}: not a setting of fitness "{self.kind}"')
        object.__setattr__(self, "ordering", float(o))
        form = self.ordering_form
        if not isinstance(form, str) or form not in ORDERING_FORMS:
            raise MorphevoError(
                f"unknown fitness_ordering_form {form!r} (fitness_ordering_form: {', '.join(ORDERING_FORMS)})"
            )
        if form != "ordered" and not o:
            raise MorphevoError(
                f"fitness_ordering_form = {form!r} needs an ordering scale (fitness_ordering > 0)"
            )
        if self.sensory_limit is not None:
            object.__setattr__(self, "sensory_limit", check_sensory_limit(self.sensory_limit))

    @property
    def gains(self) -> tuple[float, ...]:
        """The fixed gains of one replicate's runs, in run order: (-g, 0, +g) or (0,); none under
        ``targeted`` and ``arrival``, whose runs choose their gains by feedback."""
        if self.kind in SENT:
            return ()
        return (-self.gain, 0.0, self.gain) if self.kind == "steerable" else (0.0,)

    @property
    def runs_per_replicate(self) -> int:
        """Simulations of the evaluation's duration per replicate: one per gain, or one per target
        (``arrival``: beside its shorter zero-gain run, ``distance_duration``)."""
        return self.targets if self.kind in SENT else len(self.gains)

    @property
    def runs(self) -> int:
        """Simulations of the evaluation's duration per evaluation: runs per replicate x replicates (at
        most, under ``arrival``: a replicate whose D is below ``least_distance`` runs no feedback)."""
        return self.runs_per_replicate * self.replicates

    @property
    def summary_run(self) -> int:
        """The run whose path the evaluation's behaviour summary describes: replicate 0's zero-gain run,
        or under ``targeted`` its run toward the first target (``arrival``: its zero-gain run, the first
        of ``distance_brains``)."""
        return 0 if self.kind in SENT else self.gains.index(0.0)

    @property
    def replicate_indices(self) -> range:
        """The replicates this score runs: 0..K-1 at birth, nK..nK + K - 1 for the n-th re-score."""
        return range(self.rescore * self.replicates, (self.rescore + 1) * self.replicates)

    def distance_duration(self, duration: float) -> float:
        """Under ``arrival``, the zero-gain run's duration (s): ``DISTANCE_SHARE`` of ``duration``, down
        to a whole sample period."""
        return math.floor(duration * DISTANCE_SHARE * SAMPLE_RATE + 1e-9) / SAMPLE_RATE

    def simulated_seconds(self, duration: float) -> float:
        """Simulated seconds of one evaluation of ``duration`` s per run (at most, under ``arrival``)."""
        short_runs = (1 + len(self.ordering_gains)) * self.replicates if self.kind == "arrival" else 0
        return duration * self.runs + short_runs * self.distance_duration(duration)

    def bearings(self, genome: dict[str, Any], replicate: int) -> np.ndarray:
        """The targets' bearings (rad) of one replicate of ``genome`` under ``targeted`` or ``arrival``
        (``morphevo.evolve.targeted.target_bearings``, drawn from ``genome_rng`` of ``TARGET_STREAM``)."""
        rng = genome_rng(self.seed, genome, TARGET_STREAM, replicate)
        return target_bearings(rng, self.targets)

    def sensing(self, brain: CpgBrain) -> CpgBrain:
        """``brain`` with this fitness's saturation, carrier and entry of s (the experiment's)."""
        return dataclasses.replace(
            brain, sensory_limit=self.sensory_limit, carrier=self.carrier, sensory_entry=self.sensory_entry
        )

    def distance_brains(self, brain: CpgBrain, genome: dict[str, Any]) -> list[CpgBrain]:
        """Each replicate's CPG at gain 0, its start perturbed for r >= 1: under ``arrival`` the runs of
        ``distance_duration`` that measure the agent's own distance D before its feedback runs."""
        steered = self.sensing(brain)
        if self.kind != "displacement":
            steered = dataclasses.replace(steered, input_hinge=self.input_hinge)
        return [
            steered if r == 0 else perturbed(steered, noise_rng(self.seed, genome, r))
            for r in self.replicate_indices
        ]

    @property
    def ordering_gains(self) -> tuple[float, ...]:
        """The fixed commands (-g, +g) of each replicate's ordering runs; none without an ordering scale."""
        return (-self.gain, self.gain) if self.ordering else ()

    def ordering_brains(self, starts: Sequence[CpgBrain]) -> list[CpgBrain]:
        """Each replicate's CPG at the commands of ``ordering_gains``, replicate by replicate, from
        ``starts``, its zero-gain brains (``distance_brains``: a paired design); none without an
        ordering scale."""
        return [dataclasses.replace(start, sensory_gain=g) for start in starts for g in self.ordering_gains]

    def ordering_scores(
        self, zero_gain: Sequence[Trajectory], ordering_runs: Sequence[Trajectory]
    ) -> list[float]:
        """The ordering score O (deg/s) of each replicate, from its zero-gain run and its runs at -g and
        +g (in the order of ``distance_brains`` and ``ordering_brains``): ``ordering`` of their course
        turning rates, or the measure of another ``ordering_form`` (``ORDERING_FORMS``)."""
        if (
            len(zero_gain) != self.replicates
            or len(ordering_runs) != 2 * self.replicates
            or not self.ordering
        ):
            raise ValueError(f"{len(zero_gain)} zero-gain and {len(ordering_runs)} ordering runs")
        rates = [course_turning_rate(run) for run in ordering_runs]
        form = ORDERING_FORMS[self.ordering_form]
        return [
            form(rates[2 * i + 1], course_turning_rate(zero), rates[2 * i])
            for i, zero in enumerate(zero_gain)
        ]

    def brains(
        self, brain: CpgBrain, genome: dict[str, Any], distances: Sequence[float] | None = None
    ) -> list[CpgBrain | FeedbackBrain]:
        """The brains of every run, replicate by replicate and, within one, gain by gain (``gains``) or
        target by target; under ``arrival`` toward targets at each replicate's own distance in
        ``distances`` (from its zero-gain run), none for a replicate whose D is below
        ``least_distance``."""
        starts = self.distance_brains(brain, genome)
        out: list[CpgBrain | FeedbackBrain] = []
        for i, r, distance in self._running(distances):
            start = starts[i]
            if self.kind in SENT:
                points = target_points(self.bearings(genome, r), distance)
                out += [FeedbackBrain(start, point, self.gain) for point in points]
            else:
                out += [dataclasses.replace(start, sensory_gain=g) if g else start for g in self.gains]
        return out

    def describe_run(self, index: int, distances: Sequence[float] | None = None) -> str:
        """Which run ``index`` of ``brains`` (with the same ``distances``) is, e.g. "gain +0.05,
        replicate 2" or "target 1, replicate 0"."""
        offset, run = divmod(index, self.runs_per_replicate)
        replicate = self._running(distances)[offset][1]
        what = f"target {run}" if self.kind in SENT else f"gain {self.gains[run]:+g}"
        return f"{what}, replicate {replicate}"

    def describe_short_run(self, index: int) -> str:
        """Which of an ``arrival`` evaluation's short runs (``distance_brains``, then
        ``ordering_brains``) run ``index`` is, e.g. "zero-gain run, replicate 1" or "ordering run at gain
        -1, replicate 0"."""
        replicates = self.replicate_indices
        if index < len(replicates):
            return f"zero-gain run, replicate {replicates[index]}"
        pair, side = divmod(index - len(replicates), 2)
        return f"ordering run at gain {self.ordering_gains[side]:+g}, replicate {replicates[pair]}"

    def score(
        self,
        runs: Sequence[Trajectory],
        genome: dict[str, Any],
        distances: Sequence[float] | None = None,
        orders: Sequence[float] | None = None,
    ) -> float:
        """The fitness of ``genome`` from its runs, in the order of ``brains`` (with the same
        ``distances`` under ``arrival``; a replicate below ``least_distance`` scores ``unsent_score``;
        with an ordering scale O_s, ``orders`` holds each replicate's ordering score O, from the method
        ``ordering_scores``, and a sent replicate scores min(F, tanh(O / O_s)))."""
        running, width = self._running(distances), self.runs_per_replicate
        if len(runs) != width * len(running):
            raise ValueError(f"{len(runs)} runs for a fitness of {width * len(running)}")
        if (orders is not None) != bool(self.ordering) or (
            orders is not None and len(orders) != self.replicates
        ):
            raise ValueError(f"{self.replicates} ordering scores with an ordering scale, else none")
        per_replicate = (
            [0.0] * self.replicates if distances is None else list(map(self.unsent_score, distances))
        )
        for k, (i, r, distance) in enumerate(running):
            per_replicate[i] = self._replicate_score(runs[k * width : (k + 1) * width], genome, r, distance)
            if orders is not None:
                per_replicate[i] = min(per_replicate[i], math.tanh(orders[i] / self.ordering))
        return aggregate(per_replicate, self.statistic)

    @property
    def least_distance(self) -> float:
        """The least own distance D (m) at which an ``arrival`` replicate is sent to its targets: the walk
        W, or without one ``MIN_OWN_DISTANCE`` (below it the agent does not walk)."""
        return max(self.walk, MIN_OWN_DISTANCE)

    def unsent_score(self, distance: float) -> float:
        """The score of an ``arrival`` replicate that walks less than ``least_distance``: 0, or with a
        walk W, D / W - 1 in [-1, 0) (D = ``distance``, m): below every agent that walks W and ignores
        where it is sent (0), and higher the further it walks."""
        return distance / self.walk - 1.0 if self.walk else 0.0

    def _running(self, distances: Sequence[float] | None) -> list[tuple[int, int, float]]:
        """(position, replicate, its targets' distance) of every replicate ``brains`` runs: all of them,
        but under ``arrival`` (one own distance per replicate in ``distances``, none under the other
        fitnesses) those that walk less than ``least_distance``."""
        if (distances is not None) != (self.kind == "arrival") or (
            distances is not None and len(distances) != self.replicates
        ):
            raise ValueError(f"{self.kind}: {self.replicates} own distances under arrival, else none")
        own = [self.distance] * self.replicates if distances is None else list(distances)
        return [
            (i, r, d)
            for i, (r, d) in enumerate(zip(self.replicate_indices, own, strict=True))
            if distances is None or d >= self.least_distance
        ]

    def _replicate_score(
        self, runs: Sequence[Trajectory], genome: dict[str, Any], replicate: int, distance: float
    ) -> float:
        if self.kind == "displacement":
            return runs[0].fitness
        if self.kind in SENT:
            bearings = self.bearings(genome, replicate)
            if self.kind == "arrival":
                return arrival_score(runs, target_points(bearings, distance), distance)
            return targeted_score(runs, list(bearings), distance)
        right, zero, left = runs
        rates = (course_turning_rate(left), course_turning_rate(zero), course_turning_rate(right))
        return steerable_score(zero.fitness, *rates, threshold=self.threshold)


def separation(rate_left: float, rate_zero: float, rate_right: float) -> float:
    """m = min(r(+g) - r(0), r(0) - r(-g)), deg/s: the smaller of the two opposite turning effects,
    positive only when the positive gain turns the course left of the zero-gain run and the negative
    gain right of it."""
    return min(rate_left - rate_zero, rate_zero - rate_right)


def ordering(rate_left: float, rate_zero: float, rate_right: float) -> float:
    """O = max(m, m'), deg/s: the separation m of the runs at +g (left), 0 and -g (right), or m' that of
    the commands swapped (``separation``): > 0 only when the two commands turn the course to opposite
    sides of the zero-gain run's, whichever turns it left; <= 0 when both turn it the same way."""
    return max(separation(rate_left, rate_zero, rate_right), separation(rate_right, rate_zero, rate_left))


def sides(rate_left: float, rate_zero: float, rate_right: float) -> float:
    """B = min(max r, -min r) over the rates r (deg/s) of the runs at +g (left), 0 and -g (right): > 0
    only when one of the three commands turns the course left and another right, whichever they are
    (the feedback learns which, ``morphevo.brain.feedback``), and then the smaller of the strongest left
    and the strongest right turn; <= 0 when every command turns it the same way."""
    rates = (rate_left, rate_zero, rate_right)
    return min(max(rates), -min(rates))


def ordered_sides(rate_left: float, rate_zero: float, rate_right: float) -> float:
    """min(O, B), deg/s (``ordering``, ``sides``): > 0 only when -g and +g turn the course to opposite
    sides of the zero-gain run's and one of them turns it left and the other right, the steering the
    paper asks of its channel (a command each way, around gain 0's course); then the smallest of the
    two separations and the two turns."""
    return min(ordering(rate_left, rate_zero, rate_right), sides(rate_left, rate_zero, rate_right))


#: What the ordering term of ``arrival`` measures of the three commands' course turning rates, by
#: ``fitness_ordering_form``: "ordered" (``ordering``: -g and +g turn the course to opposite sides of
#: gain 0's), "both-sides" (``sides``: one command turns it left and another right) or
#: "ordered-both-sides" (``ordered_sides``: both at once).
ORDERING_FORMS = {"ordered": ordering, "both-sides": sides, "ordered-both-sides": ordered_sides}
#: The paper's fitness: one unperturbed run at s = 0, its displacement (Eq. 4).
DISPLACEMENT = Fitness()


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


def genome_digest(genome: dict[str, Any]) -> str:
    """The sha256 (hex) of the genome's canonical JSON (sorted keys, no spaces): one genome, one digest."""
    return hashlib.sha256(json.dumps(genome, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def genome_rng(seed: int, genome: dict[str, Any], stream: int, replicate: int) -> np.random.Generator:
    """The Generator of ``stream`` for replicate ``replicate`` of ``genome`` in an evolution of ``seed``:
    ``SeedSequence(seed, spawn_key=(stream, sha256 of the genome's JSON, replicate))``.

    It depends on the genome itself, not on where or when it is evaluated: one genome gets one fitness
    whatever the workers, the batch or an interruption; a spawn key of three parts keeps it apart from
    the generations' streams and the steering study's replicates (two parts each).
    """
    digest = int(genome_digest(genome), 16)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream, digest, replicate)))


def noise_rng(seed: int, genome: dict[str, Any], replicate: int) -> np.random.Generator:
    """The Generator of the perturbation of replicate ``replicate`` of ``genome`` (``NOISE_STREAM``)."""
    return genome_rng(seed, genome, NOISE_STREAM, replicate)
