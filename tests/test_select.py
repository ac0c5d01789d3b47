"""Diverse-agent selection (docs/paper-notes.md section 8): hand-worked cases, scaling, bad input,
properties."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.errors import MorphevoError
from morphevo.steering.select import diversity, scale, select_diverse

#: One measure per agent. Mean distances to the others, by hand:
#: a 25.3/4 = 6.325, b 25.0/4 = 6.25, c 20.1/4 = 5.025, d 25.1/4 = 6.275, e 25.7/4 = 6.425.
LINE = {"a": [0.0], "b": [0.1], "c": [5.0], "d": [10.0], "e": [10.2]}


def test_diversity_by_hand():
    assert diversity(np.array(list(LINE.values()))) == pytest.approx([6.325, 6.25, 5.025, 6.275, 6.425])


def test_hand_worked_selection():
    ids, vectors = list(LINE), list(LINE.values())
    # ranked e, a, d, b, c; d is 0.2 from e and b is 0.1 from a: both dropped
    assert select_diverse(ids, vectors, min_distance=0.5) == ["e", "a", "c"]
    assert select_diverse(ids, vectors, n=2, min_distance=0.5) == ["e", "a"]
    assert select_diverse(ids, vectors, top=3, min_distance=0.5) == ["e", "a"]
    assert select_diverse(ids, vectors, min_distance=0.05) == ["e", "a", "d", "b", "c"]
    assert select_diverse(None, vectors, min_distance=0.5) == [4, 0, 2]


def test_ties_go_to_the_first_given_and_threshold_is_inclusive():
    assert select_diverse(["x", "y", "z"], [[0.0], [0.0], [1.0]]) == ["z", "x"]
    assert select_diverse(["y", "x", "z"], [[0.0], [0.0], [1.0]]) == ["z", "y"]
    assert select_diverse(None, [[0.0], [0.5]], min_distance=0.5) == [0, 1]
    assert select_diverse(None, [[0.0], [0.25]], min_distance=0.5) == [0]


def test_standardising_lets_a_small_scale_measure_count():
    # Measure 2 spans 0.1, measure 1 spans 0.4: raw, every pair is within 0.5 and one agent is kept.
    vectors = [[0.0, 0.0], [0.4, 0.0], [0.0, 0.1]]
    assert select_diverse(None, vectors, min_distance=0.5) == [1]
    # Standardised, the pairs are 3/sqrt(2) and 3 apart (z-scores +-sqrt(2)/2, sqrt(2)): all kept.
    z = scale(vectors, "standardised")
    assert z.std(axis=0) == pytest.approx([1, 1]) and z.mean(axis=0) == pytest.approx([0, 0])
    assert np.linalg.norm(z[1] - z[2]) == pytest.approx(3.0)
    assert sorted(select_diverse(None, vectors, min_distance=0.5, scaling="standardised")) == [0, 1, 2]


def test_constant_measure_is_zero_when_standardised():
    z = scale([[1.0, 7.0], [3.0, 7.0]], "standardised")
    assert z.tolist() == [[-1.0, 0.0], [1.0, 0.0]]


def test_small_inputs():
    assert select_diverse([], []) == []
    assert select_diverse(["only"], [[1.0, 2.0]]) == ["only"]


@pytest.mark.parametrize(
    ("ids", "vectors", "options", "message"),
    [
        (["a"], [[1.0], [2.0]], {}, "1 ids but 2 measure vectors"),
        (["a", "b"], [[1.0], [math.nan]], {}, "agents ['b'] are not finite"),
        (["a", "b"], [1.0, 2.0], {}, "table of agents x measures"),
        (["a"], [[1.0]], {"scaling": "minmax"}, "scaling 'minmax'"),
        (["a"], [[1.0]], {"n": 0}, "must be >= 1"),
        (["a"], [[1.0]], {"top": 0}, "must be >= 1"),
        (["a"], [[1.0]], {"min_distance": -1.0}, "min_distance"),
    ],
)
def test_bad_input_is_a_clear_error(ids, vectors, options, message):
    with pytest.raises(MorphevoError, match=re.escape(message)):
        select_diverse(ids, vectors, **options)


agents = st.integers(1, 25).flatmap(
    lambda count: st.lists(
        st.lists(st.floats(0, 4, allow_nan=False), min_size=3, max_size=3), min_size=count, max_size=count
    )
)


@settings(max_examples=80, deadline=None)
@given(
    agents,
    st.integers(1, 10),
    st.integers(1, 30),
    st.floats(0, 2),
    st.sampled_from(["raw", "standardised"]),
)
def test_selection_properties(vectors, n, top, min_distance, scaling):
    chosen = select_diverse(None, vectors, n=n, top=top, min_distance=min_distance, scaling=scaling)
    assert chosen == select_diverse(None, vectors, n=n, top=top, min_distance=min_distance, scaling=scaling)
    labels = [f"agent{i}" for i in range(len(vectors))]
    assert select_diverse(labels, vectors, n=n, top=top, min_distance=min_distance, scaling=scaling) == [
        labels[i] for i in chosen
    ]
    z = scale(vectors, scaling)
    mean_distance = [
        sum(np.linalg.norm(z[i] - z[j]) for j in range(len(z)) if j != i) / max(len(z) - 1, 1)
        for i in range(len(z))
    ]
    assert diversity(z) == pytest.approx(mean_distance)
    ranked = list(np.argsort(-diversity(z), kind="stable")[:top])
    assert 1 <= len(chosen) <= n and len(set(chosen)) == len(chosen)
    assert [ranked.index(c) for c in chosen] == sorted(ranked.index(c) for c in chosen)
    for i, a in enumerate(chosen):
        for b in chosen[i + 1 :]:
            assert np.linalg.norm(z[a] - z[b]) >= min_distance
    # Greedy and complete: every candidate ranked before the last one chosen (or every candidate, when
    # fewer than n were found) was skipped only for being too close to one chosen before it.
    last = ranked.index(chosen[-1]) if len(chosen) == n else len(ranked) - 1
    for candidate in ranked[: last + 1]:
        if candidate not in chosen:
            earlier = [c for c in chosen if ranked.index(c) < ranked.index(candidate)]
            assert any(np.linalg.norm(z[candidate] - z[c]) < min_distance for c in earlier)
