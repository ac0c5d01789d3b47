"""Replicates of a run under the stated noise model: a CPG started a tiny, seeded step off its start state.

Replicate 0 is the unperturbed run (the paper's protocol: a study with one replicate is the paper's).
Replicate r >= 1 starts every oscillator from its usual start state plus independent N(0, sigma^2) per
component of (x, y), sigma = ``PERTURBATION`` x the oscillator's amplitude, drawn from
``replicate_rng(seed, individual_id, r)``. The draw depends on nothing else, so one (individual,
replicate) gets the same perturbation at every gain and input hinge: a paired design.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from morphevo.brain.cpg import CpgBrain
from morphevo.errors import MorphevoError

#: sigma of the start-state perturbation, as a fraction of each oscillator's amplitude.
PERTURBATION = 1e-3


def replicate_rng(seed: int, individual_id: int, replicate: int) -> np.random.Generator:
    """The Generator of replicate ``replicate`` of individual ``individual_id`` in an experiment of ``seed``:
    ``default_rng(SeedSequence(seed, spawn_key=(individual_id, replicate)))``."""
    for name, value in (("seed", seed), ("individual id", individual_id), ("replicate", replicate)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise MorphevoError(f"{name} must be a whole number >= 0, not {value!r}")
    return np.random.default_rng(
        np.random.SeedSequence(int(seed), spawn_key=(int(individual_id), int(replicate)))
    )


def perturbed(brain: CpgBrain, rng: np.random.Generator, scale: float = PERTURBATION) -> CpgBrain:
    """``brain`` started from its start state plus N(0, (scale * A_i)^2) on x_i and on y_i (one draw of
    shape (2, n) from ``rng``); everything else as it was."""
    x, y = brain.start_state()
    noise = rng.standard_normal((2, brain.num_hinges)) * (scale * brain.oscillator_amplitude)
    return dataclasses.replace(brain, initial_state=np.stack([x, y]) + noise)


def replicate_brain(brain: CpgBrain, seed: int, individual_id: int, replicate: int) -> CpgBrain:
    """The brain of one replicate: ``brain`` itself for replicate 0, else ``perturbed`` with
    ``replicate_rng(seed, individual_id, replicate)``."""
    rng = replicate_rng(seed, individual_id, replicate)
    return brain if replicate == 0 else perturbed(brain, rng)
