"""The brain CPPN: querying (vectorised, in [-1, 1]), its mutations, and its validation."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.errors import MorphevoError
from morphevo.genome.cppn import (
    BIAS,
    INPUTS,
    MAX_WEIGHT,
    OUTPUT,
    Cppn,
    Link,
    Node,
    mutate_brain,
    query_weights,
    random_brain_genotype,
)
from morphevo.limits import MAX_BRAIN_HIDDEN, MAX_BRAIN_LINKS

seeds = st.integers(0, 2**32 - 1)
cells = st.lists(st.tuples(st.integers(-40, 40), st.integers(-40, 40)), min_size=1, max_size=30)


def _evolved(seed: int, steps: int) -> Cppn:
    rng = np.random.default_rng(seed)
    cppn = random_brain_genotype(rng)
    for _ in range(steps):
        cppn = mutate_brain(cppn, rng)
    return cppn


def test_output_is_the_signed_sine_of_the_weighted_inputs():
    cppn = Cppn((), (Link(6, 0, OUTPUT, 0.5), Link(7, 3, OUTPUT, -0.25), Link(8, BIAS, OUTPUT, 2.0)), 9)
    a, b = np.array([[2, 0], [-3, 1]]), np.array([[0, 4], [5, -6]])
    expected = np.sin(0.5 * a[:, 0] - 0.25 * b[:, 1] + 2.0)
    np.testing.assert_allclose(query_weights(cppn, a, b), expected)


def test_hidden_nodes_apply_their_activation_in_topological_order():
    # x1 -> h6 (tanh, w 2) -> h7 (gaussian, w 1.5) -> output (w -1); y2 -> output directly (w 0.5).
    links = (Link(10, 6, 7, 1.5), Link(8, 7, OUTPUT, -1.0), Link(9, 0, 6, 2.0), Link(11, 3, OUTPUT, 0.5))
    cppn = Cppn((Node(7, "gaussian"), Node(6, "tanh")), links, 12)
    a, b = np.array([[1, 2], [-1, 0]]), np.array([[3, 4], [0, -2]])
    h6 = np.tanh(2.0 * a[:, 0])
    expected = np.sin(-np.exp(-((1.5 * h6) ** 2)) + 0.5 * b[:, 1])
    np.testing.assert_allclose(query_weights(cppn, a, b), expected)
    assert cppn.order == (6, 7)


def test_an_unlinked_output_gives_zero():
    assert np.array_equal(query_weights(Cppn((), (), 6), [[1, 2]], [[3, 4]]), [0.0])


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(0, 60), cells, cells)
def test_vectorised_query_matches_one_pair_at_a_time_and_lies_in_unit_interval(seed, steps, a, b):
    cppn = _evolved(seed, steps)
    n = min(len(a), len(b))
    a, b = np.array(a[:n]), np.array(b[:n])
    out = query_weights(cppn, a, b)
    assert out.shape == (n,) and np.all(np.abs(out) <= 1.0)
    singles = [query_weights(cppn, a[k : k + 1], b[k : k + 1])[0] for k in range(n)]
    np.testing.assert_allclose(out, singles, rtol=0, atol=1e-12)


def test_query_refuses_mismatched_pairs():
    with pytest.raises(ValueError, match="same shape"):
        query_weights(random_brain_genotype(np.random.default_rng(0)), [[0, 0], [1, 1]], [[0, 0]])


def test_random_brain_starts_from_all_inputs_linked_and_is_deterministic():
    zero = random_brain_genotype(np.random.default_rng(5), mutations=0)
    assert sorted((k.source, k.target) for k in zero.links) == [(i, OUTPUT) for i in INPUTS]
    assert all(-1.0 <= k.weight <= 1.0 for k in zero.links) and zero.hidden == ()
    assert random_brain_genotype(np.random.default_rng(5)) == random_brain_genotype(np.random.default_rng(5))
    assert random_brain_genotype(np.random.default_rng(5)) != zero


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(1, 120))
def test_any_sequence_of_mutations_keeps_a_valid_feed_forward_cppn(seed, steps):
    cppn = _evolved(seed, steps)
    Cppn(cppn.hidden, cppn.links, cppn.next_innovation)  # validates again: acyclic, unique, known
    assert all(abs(k.weight) <= MAX_WEIGHT for k in cppn.links)
    assert len(cppn.order) == len(cppn.hidden)
    assert cppn == _evolved(seed, steps)


def test_mutations_change_structure_and_innovation_numbers_grow():
    rng = np.random.default_rng(11)
    cppn = random_brain_genotype(rng, mutations=0)
    seen_hidden, seen_links, activations = set(), set(), set()
    for _ in range(300):
        child = mutate_brain(cppn, rng)
        assert child != cppn
        assert child.next_innovation >= cppn.next_innovation
        new = {k.innovation for k in child.links} - {k.innovation for k in cppn.links}
        assert all(i >= cppn.next_innovation for i in new)
        seen_hidden.add(len(child.hidden))
        seen_links.add(len(child.links))
        activations.update(node.activation for node in child.hidden)
        cppn = child
    assert len(seen_hidden) > 2 and len(seen_links) > 3 and len(activations) > 1


def test_a_cppn_without_links_can_only_gain_one():
    child = mutate_brain(Cppn((), (), 6), np.random.default_rng(0))
    assert len(child.links) == 1 and child.links[0].innovation == 6 and child.next_innovation == 7


@pytest.mark.parametrize(
    ("hidden", "links", "message"),
    [
        ((), (Link(6, 0, OUTPUT, 8.5),), "not in"),
        ((), (Link(6, 0, OUTPUT, math.nan),), "not in"),
        ((), (Link(6, 0, OUTPUT, 1.0), Link(7, 0, OUTPUT, 1.0)), "same pair"),
        ((), (Link(6, OUTPUT, 0, 1.0),), "joins"),
        ((Node(6, "cubic"),), (), "unknown activation"),
        ((Node(6, "tanh"), Node(7, "tanh")), (Link(8, 6, 7, 1.0), Link(9, 7, 6, 1.0)), "cycle"),
        ((Node(3, "tanh"),), (), "distinct"),
        ((), (Link(20, 0, OUTPUT, 1.0),), "innovation"),
    ],
)
def test_invalid_cppns_are_refused(hidden, links, message):
    with pytest.raises(MorphevoError, match=message):
        Cppn(hidden, links, 12)


def test_a_cppn_beyond_the_bounds_is_refused():
    hidden = tuple(Node(OUTPUT + 1 + i, "tanh") for i in range(MAX_BRAIN_HIDDEN + 1))
    with pytest.raises(MorphevoError, match=f"{MAX_BRAIN_HIDDEN + 1} hidden nodes .* more than the limits"):
        Cppn(hidden, (), OUTPUT + 2 + MAX_BRAIN_HIDDEN)


def test_mutation_at_the_bounds_adds_neither_node_nor_link():
    """A chain of MAX_BRAIN_HIDDEN hidden nodes (one link into each, one out of the last): no mutation
    may add a node; with the links at their limit too, none may add a link."""
    ids = [OUTPUT + 1 + i for i in range(MAX_BRAIN_HIDDEN)]
    hidden = tuple(Node(i, "tanh") for i in ids)
    chain = [(0, ids[0]), *itertools.pairwise(ids), (ids[-1], OUTPUT)]
    extra = [(s, t) for s in (*INPUTS, *ids) for t in ids if s < t and (s, t) not in chain]
    pairs = chain + extra[: MAX_BRAIN_LINKS - len(chain)]
    first = OUTPUT + 1 + MAX_BRAIN_HIDDEN
    links = tuple(Link(first + k, s, t, 0.5) for k, (s, t) in enumerate(pairs))
    full = Cppn(hidden, links, first + len(links))
    rng = np.random.default_rng(0)
    for _ in range(200):
        child = mutate_brain(full, rng)
        assert len(child.hidden) <= MAX_BRAIN_HIDDEN and len(child.links) <= MAX_BRAIN_LINKS
