"""The replicates' noise model: replicate 0 is the brain itself, r >= 1 a seeded N(0, (1e-3 A)^2) start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.io import standard_body
from morphevo.brain.cpg import random_cpg_brain
from morphevo.brain.perturb import PERTURBATION, perturbed, replicate_brain, replicate_rng
from morphevo.errors import MorphevoError
from morphevo.genome.genome import develop, random_genome

ids = st.integers(0, 2**63 - 1)


@settings(max_examples=30, deadline=None)
@given(genome_seed=st.integers(0, 2**32 - 1), seed=ids, individual=ids, replicate=st.integers(1, 10**6))
def test_a_replicate_starts_a_seeded_tiny_step_off_and_nothing_else_changes(
    genome_seed, seed, individual, replicate
):
    _, brain = develop(random_genome(np.random.default_rng(genome_seed)))
    assert replicate_brain(brain, seed, individual, 0) is brain  # replicate 0: the paper's run
    moved = replicate_brain(brain, seed, individual, replicate)
    x, y = brain.start_state()
    expected = np.stack([x, y]) + replicate_rng(seed, individual, replicate).standard_normal(
        (2, brain.num_hinges)
    ) * (PERTURBATION * brain.oscillator_amplitude)
    assert np.array_equal(moved.initial_state, expected)
    assert dataclasses.replace(moved, initial_state=None) == brain
    # Pure: the brain given is untouched, and the same call gives the same brain.
    assert brain.initial_state is None and replicate_brain(brain, seed, individual, replicate) == moved
    # Paired: the perturbation does not depend on the gain or the input hinge.
    steered = dataclasses.replace(brain, sensory_gain=0.05)
    assert np.array_equal(replicate_brain(steered, seed, individual, replicate).initial_state, expected)


def test_the_stream_is_the_stated_one_and_replicates_are_independent():
    rng = replicate_rng(7, 20339, 3)
    stated = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(20339, 3)))
    assert np.array_equal(rng.standard_normal(8), stated.standard_normal(8))
    draws = {
        key: replicate_rng(*key).standard_normal(4).tobytes()
        for key in [(7, 20339, 1), (7, 20339, 2), (7, 20338, 1), (8, 20339, 1)]
    }
    assert len(set(draws.values())) == 4


@pytest.mark.parametrize(("dynamics", "amplitude"), [("continuous", 2.0), ("paper-code", None)])
def test_the_step_has_the_stated_size_under_either_dynamics(dynamics, amplitude):
    body = standard_body("spider")
    brain = random_cpg_brain(body, np.random.default_rng(0), dynamics=dynamics)
    brain = dataclasses.replace(brain, amplitude=amplitude)
    steps = np.concatenate(
        [
            (perturbed(brain, np.random.default_rng(k)).initial_state - np.stack(brain.start_state())).ravel()
            for k in range(400)
        ]
    )
    sigma = PERTURBATION * (amplitude or 0.5)  # paper-code's own amplitude is 0.5 (docs/cpg.md)
    assert np.all(brain.oscillator_amplitude == (amplitude or 0.5))
    # 6400 normal draws: the sample sd is within 3 % of sigma with probability > 0.999.
    assert abs(steps.std() / sigma - 1) < 0.03 and abs(steps.mean()) < 4 * sigma / np.sqrt(steps.size)


@pytest.mark.parametrize("args", [(-1, 1, 1), (1, -1, 1), (1, 1, -1), (1.5, 1, 1), (True, 1, 1), (1, 1, "2")])
def test_bad_seeds_ids_and_replicates_are_refused(args):
    with pytest.raises(MorphevoError, match="must be a whole number >= 0"):
        replicate_rng(*args)
