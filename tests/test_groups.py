"""Two groups compared (morphevo.analysis.groups): intervals against published and closed-form values, the
exact permutation test by hand and its Monte Carlo form against a full enumeration, the calls against a
minimum effect, properties of the difference of medians, bad input."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.analysis.groups import (
    PERMUTATIONS,
    Call,
    call,
    clopper_pearson,
    median_difference,
    median_interval,
    permutation_p,
    share_difference,
    wilson,
)
from morphevo.errors import MorphevoError


def test_intervals_of_shares_match_newcombe_1998_and_closed_forms():
    # Newcombe (1998), Stat. Med. 17: 873-890: Wilson 81/263 is 0.2553-0.3662; 56/70 - 48/80 by the
    # hybrid score (his method 10) is 0.0524-0.3339
    assert wilson(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    d = share_difference(48, 80, 56, 70, delta=0.3)
    assert (d.estimate, d.low, d.high) == pytest.approx((0.2, 0.0524, 0.3339), abs=1e-4)
    assert d.test == "Fisher exact" and d.p < 0.05 and d.call == Call.SMALL
    # Clopper-Pearson of 0 / n: [0, 1 - (alpha / 2)^(1 / n)]; of n / n its mirror
    assert clopper_pearson(0, 30) == pytest.approx((0.0, 1 - 0.025 ** (1 / 30)))
    assert clopper_pearson(30, 30) == pytest.approx((0.025 ** (1 / 30), 1.0))


def test_equal_shares_are_no_difference_only_when_the_interval_is_narrow_enough():
    none = share_difference(0, 30, 0, 30, delta=0.3)
    assert none.estimate == 0 and none.p == 1 and none.call == Call.NO_DIFFERENCE
    assert -0.3 < none.low < 0 < none.high < 0.3
    few = share_difference(0, 3, 0, 3, delta=0.3)  # 3 agents each cannot rule out 30 points
    assert few.call == Call.INCONCLUSIVE


def test_exact_permutation_test_by_hand():
    # 3 against 3 fully separated: only the observed split and its mirror reach it, 2 of C(6, 3) = 20
    assert permutation_p([1, 2, 3], [4, 5, 6]) == pytest.approx(0.1)
    assert permutation_p([1, 2, 3], [1, 2, 3]) == 1.0
    # 2 against 2: [0, 1] vs [2, 3]: splits {2,3} and {0,1} of the C(4, 2) = 6
    assert permutation_p([0, 1], [2, 3]) == pytest.approx(2 / 6)
    with pytest.raises(MorphevoError, match="at most 20 values; for 22 the Monte Carlo test needs"):
        permutation_p(range(11), range(11))


def test_monte_carlo_permutation_test_matches_the_full_enumeration():
    # 10 against 11 values (21: one more than the exact test takes), enumerated here in full
    a, b = np.arange(10.0), np.arange(4.0, 15.0)
    pooled = np.concatenate([a, b])
    observed = abs(b.mean() - a.mean())
    exact = np.mean(
        [
            abs(pooled[list(s)].mean() - np.delete(pooled, s).mean()) >= observed * (1 - 1e-12)
            for s in itertools.combinations(range(21), 11)
        ]
    )
    p = permutation_p(a, b, np.random.default_rng(3))
    assert 0.001 < exact < 0.1  # a p the Monte Carlo test must find, not its floor
    assert abs(p - exact) < 4 * math.sqrt(exact * (1 - exact) / PERMUTATIONS)
    assert permutation_p(a, b, np.random.default_rng(3)) == p  # seeded: the same p every time
    # fully separated 11 against 11: no random split reaches it, p is the floor 1 / (1 + draws), not 0
    assert permutation_p(range(11), range(11, 22), np.random.default_rng(0)) == 1 / (1 + PERMUTATIONS)
    assert permutation_p([2.0] * 12, [2.0] * 12, np.random.default_rng(0)) == 1.0


@settings(max_examples=20, deadline=None)
@given(
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=11, max_size=14),
    st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=10, max_size=14),
    st.integers(0, 2**32 - 1),
)
def test_monte_carlo_permutation_p_is_a_p_value(a, b, seed):
    p = permutation_p(a, b, np.random.default_rng(seed))
    assert 1 / (1 + PERMUTATIONS) <= p <= 1
    assert permutation_p(a, b, np.random.default_rng(seed)) == p


def test_calls_against_the_minimum_effect():
    assert call(0.5, 0.2, 0.8, 0.01, 0.3) == Call.DIFFERENT
    assert call(0.1, 0.05, 0.15, 0.01, 0.3) == Call.SMALL
    assert call(0.0, -0.1, 0.1, 0.9, 0.3) == Call.NO_DIFFERENCE
    assert call(0.0, -0.5, 0.5, 0.9, 0.3) == Call.INCONCLUSIVE
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(MorphevoError, match="minimum effect"):
            call(0.0, -0.1, 0.1, 0.9, bad)


def test_a_clear_shift_is_different_and_no_shift_is_no_difference():
    rng = np.random.default_rng(3)
    a = rng.normal(0.6, 0.1, 30)
    shifted = median_difference(a, a - 0.3, delta=0.1, rng=np.random.default_rng(0))
    assert shifted.estimate == pytest.approx(-0.3)
    assert shifted.low < -0.3 < shifted.high and shifted.high < 0
    assert shifted.test == "Mann-Whitney U" and shifted.p < 1e-6 and shifted.call == Call.DIFFERENT
    same = median_difference(a, a, delta=0.1, rng=np.random.default_rng(0))
    assert same.estimate == 0 and same.p == 1 and same.call == Call.NO_DIFFERENCE


values = st.lists(st.floats(-100, 100, allow_nan=False), min_size=2, max_size=15)


@settings(max_examples=40, deadline=None)
@given(values, values, st.floats(-50, 50, allow_nan=False))
def test_difference_of_medians_is_antisymmetric_and_shift_equivariant(a, b, c):
    forward = median_difference(a, b, 1.0, np.random.default_rng(1))
    backward = median_difference(b, a, 1.0, np.random.default_rng(1))
    assert backward.estimate == pytest.approx(-forward.estimate, abs=1e-9)
    assert backward.p == pytest.approx(forward.p)
    assert forward.low <= forward.high
    moved = median_difference(a, np.asarray(b) + c, 1.0, np.random.default_rng(1))
    assert moved.estimate == pytest.approx(forward.estimate + c, abs=1e-6)
    m, low, high = median_interval(a, np.random.default_rng(2))
    assert min(a) <= low <= high <= max(a) and m == pytest.approx(np.median(a))
    assert median_interval(a, np.random.default_rng(2)) == (m, low, high)  # seeded: the same interval


def test_bad_input_is_an_error():
    with pytest.raises(MorphevoError, match=">= 2 finite values"):
        median_difference([1.0], [1.0, 2.0], 1.0, np.random.default_rng(0))
    with pytest.raises(MorphevoError, match=">= 2 finite values"):
        median_interval([1.0, math.nan], np.random.default_rng(0))
    with pytest.raises(MorphevoError, match="0 <= k <= n"):
        share_difference(4, 3, 0, 3, 0.3)
    with pytest.raises(MorphevoError, match="0 <= k <= n"):
        clopper_pearson(0, 0)
