"""Two groups of agents compared (docs/evolution.md, "The comparison"): a share by Fisher's exact test with
Newcombe's interval of the difference, a measure by the Mann-Whitney U test with a bootstrap interval of
the difference of medians, and the call of each against a stated minimum effect.

Group A is the reference, group B the treatment: every difference is B - A.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy import stats

from morphevo.errors import MorphevoError

ALPHA = 0.05
"""Level of every test here (two-sided), and 1 - confidence of every interval."""
BOOTSTRAP = 10_000
"""Percentile-bootstrap resamples of a median or a difference of medians."""
MAX_PERMUTATION_VALUES = 20
"""The exact permutation test enumerates every split: at most C(20, 10) = 184,756 of them."""
PERMUTATIONS = 100_000
"""Random splits of the Monte Carlo permutation test, for more values than the exact test takes."""


class Call(StrEnum):
    """What a difference says against its minimum effect delta: ``DIFFERENT`` when p < alpha and |estimate|
    >= delta; ``SMALL`` when p < alpha but |estimate| < delta; ``NO_DIFFERENCE`` when not significant and
    the interval lies inside (-delta, +delta) (an equivalence: both one-sided bounds within delta);
    otherwise ``INCONCLUSIVE``."""

    DIFFERENT = "different"
    SMALL = "different, below the minimum effect"
    NO_DIFFERENCE = "no difference (within the minimum effect)"
    INCONCLUSIVE = "inconclusive"


@dataclass(frozen=True)
class Difference:
    """B - A: the ``estimate``, its (1 - alpha) interval [low, high], the test's two-sided ``p``, the
    ``test``'s name, the minimum effect ``delta`` and the ``call``."""

    estimate: float
    low: float
    high: float
    p: float
    test: str
    delta: float
    call: Call


def call(estimate: float, low: float, high: float, p: float, delta: float, alpha: float = ALPHA) -> Call:
    """The call of a difference (``Call``) against the minimum effect ``delta`` > 0."""
    if not (math.isfinite(delta) and delta > 0):
        raise MorphevoError(f"the minimum effect must be a finite number > 0, not {delta!r}")
    if p < alpha:
        return Call.DIFFERENT if abs(estimate) >= delta else Call.SMALL
    if -delta < low and high < delta:
        return Call.NO_DIFFERENCE
    return Call.INCONCLUSIVE


def _values(name: str, values: np.ndarray | list[float]) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or len(x) < 2 or not np.isfinite(x).all():
        finite = int(np.isfinite(x).sum()) if x.ndim == 1 else 0
        raise MorphevoError(f"{name}: need >= 2 finite values and no other, got {x.size} ({finite} finite)")
    return x


def median_interval(
    values: np.ndarray | list[float], rng: np.random.Generator, alpha: float = ALPHA
) -> tuple[float, float, float]:
    """The median and its percentile-bootstrap (1 - alpha) interval (``BOOTSTRAP`` resamples)."""
    x = _values("median", values)
    medians = np.median(x[rng.integers(0, len(x), size=(BOOTSTRAP, len(x)))], axis=1)
    low, high = np.quantile(medians, [alpha / 2, 1 - alpha / 2])
    return float(np.median(x)), float(low), float(high)


def median_difference(
    a: np.ndarray | list[float],
    b: np.ndarray | list[float],
    delta: float,
    rng: np.random.Generator,
    alpha: float = ALPHA,
) -> Difference:
    """median(B) - median(A) with its percentile-bootstrap interval (the groups resampled apart) and the
    two-sided Mann-Whitney U test's p (exact without ties for small groups, else the normal
    approximation, SciPy's choice)."""
    x, y = _values("group A", a), _values("group B", b)
    draws_a = np.median(x[rng.integers(0, len(x), size=(BOOTSTRAP, len(x)))], axis=1)
    draws_b = np.median(y[rng.integers(0, len(y), size=(BOOTSTRAP, len(y)))], axis=1)
    low, high = np.quantile(draws_b - draws_a, [alpha / 2, 1 - alpha / 2])
    estimate = float(np.median(y) - np.median(x))
    p = float(stats.mannwhitneyu(y, x, alternative="two-sided").pvalue)
    return Difference(
        estimate,
        float(low),
        float(high),
        p,
        "Mann-Whitney U",
        delta,
        call(estimate, low, high, p, delta, alpha),
    )


def wilson(k: int, n: int, alpha: float = ALPHA) -> tuple[float, float]:
    """Wilson's score interval of the proportion k / n."""
    if not 0 <= k <= n or n < 1:
        raise MorphevoError(f"a share needs 0 <= k <= n, n >= 1, not {k} / {n}")
    z = float(stats.norm.ppf(1 - alpha / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def share_difference(
    k_a: int, n_a: int, k_b: int, n_b: int, delta: float, alpha: float = ALPHA
) -> Difference:
    """k_b / n_b - k_a / n_a with Newcombe's hybrid score interval (his method 10, from the two Wilson
    intervals) and the two-sided p of Fisher's exact test on the 2 x 2 table."""
    low_a, high_a = wilson(k_a, n_a, alpha)
    low_b, high_b = wilson(k_b, n_b, alpha)
    p_a, p_b = k_a / n_a, k_b / n_b
    estimate = p_b - p_a
    low = estimate - math.sqrt((p_b - low_b) ** 2 + (high_a - p_a) ** 2)
    high = estimate + math.sqrt((high_b - p_b) ** 2 + (p_a - low_a) ** 2)
    p = float(stats.fisher_exact([[k_b, n_b - k_b], [k_a, n_a - k_a]]).pvalue)
    return Difference(
        estimate, low, high, p, "Fisher exact", delta, call(estimate, low, high, p, delta, alpha)
    )


def clopper_pearson(k: int, n: int, alpha: float = ALPHA) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of the proportion k / n."""
    if not 0 <= k <= n or n < 1:
        raise MorphevoError(f"a share needs 0 <= k <= n, n >= 1, not {k} / {n}")
    low = float(stats.beta.ppf(alpha / 2, k, n - k + 1)) if k else 0.0
    high = float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k)) if k < n else 1.0
    return low, high


def permutation_p(
    a: np.ndarray | list[float], b: np.ndarray | list[float], rng: np.random.Generator | None = None
) -> float:
    """Two-sided p of the permutation test of mean(B) - mean(A): the share of the splits of the pooled
    values whose |difference of means| reaches the observed one (1e-12 relative tolerance). Exact, over
    all C(n_a + n_b, n_b) splits, for at most ``MAX_PERMUTATION_VALUES`` values (its smallest p is
    2 / C(n_a + n_b, n_b): 0.1 for 3 against 3); for more, ``PERMUTATIONS`` random splits drawn from
    ``rng`` and p = (1 + hits) / (1 + PERMUTATIONS), the observed split counted among them, so that p
    is never 0 (Phipson and Smyth 2010)."""
    x, y = _values("group A", a), _values("group B", b)
    pooled = np.concatenate([x, y])
    observed = abs(y.mean() - x.mean()) * (1 - 1e-12)
    if len(pooled) <= MAX_PERMUTATION_VALUES:
        splits = np.array(list(itertools.combinations(range(len(pooled)), len(y))))
        return float(np.mean(np.abs(_mean_differences(pooled, splits)) >= observed))
    if rng is None:
        raise MorphevoError(
            f"the exact permutation test takes at most {MAX_PERMUTATION_VALUES} values; "
            f"for {len(pooled)} the Monte Carlo test needs a random generator"
        )
    splits = rng.permuted(np.tile(np.arange(len(pooled)), (PERMUTATIONS, 1)), axis=1)[:, : len(y)]
    hits = int(np.sum(np.abs(_mean_differences(pooled, splits)) >= observed))
    return (1 + hits) / (1 + PERMUTATIONS)


def _mean_differences(pooled: np.ndarray, splits: np.ndarray) -> np.ndarray:
    """mean(B) - mean(A) for every row of ``splits`` (the indices of the pooled values that form B)."""
    inside = pooled[splits].sum(axis=1)
    size = splits.shape[1]
    return inside / size - (pooled.sum() - inside) / (len(pooled) - size)
