"""The power of a calibration design and the design sized by it (seeded Monte Carlo of the calibration's
own decisions, checked against the t distribution where it has a closed form)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from morphevo.analysis.significance import ALPHA
from morphevo.job.estimate import agent_runs, sized_study
from morphevo.job.settings import job_preset
from morphevo.steering.calibrate import (
    DEFAULT_CALIBRATION_REPLICATES,
    DEFAULT_HELD_OUT_REPLICATES,
    DEFAULT_MAGNITUDES,
    Design,
)
from morphevo.steering.power import (
    SIZED_EFFECT,
    SIZED_HINGES,
    SIZED_SD,
    calibration_power,
    selection,
    shown,
    sized_design,
)


def test_a_held_out_test_without_an_effect_is_never_as_intended_and_a_large_one_always():
    assert shown(8, 0.0, 2.0) < ALPHA**2
    assert shown(8, 20.0, 2.0) == 1.0


def test_the_held_out_power_matches_the_noncentral_t_of_both_signs():
    # Equal groups and scatters: Welch's test is about Student's with 2K - 2 degrees of freedom (a little
    # weaker); the two signs share the zero group, whose error helps one sign where it hurts the other,
    # so both pass somewhat less often than the square of one.
    k, effect, sd = 8, 3.0, 2.0
    df, nc = 2 * k - 2, effect / (sd * np.sqrt(2 / k))
    critical = stats.t.ppf(1 - ALPHA / 2, df)
    one = stats.nct.sf(critical, df, nc)
    assert one**2 - 0.08 <= shown(k, effect, sd, draws=8000) <= one**2


def test_power_grows_with_the_effect_and_the_replicates():
    design = Design((0.05,), 4, 6)
    powers = [calibration_power(design, 10, effect, 2.0) for effect in (2.0, 4.0, 8.0)]
    assert powers == sorted(powers) and powers[-1] > 0.95 and powers[0] < 0.3
    by_replicates = [calibration_power(Design((0.05,), k, k), 10, 4.0, 2.0) for k in (3, 5, 8)]
    assert by_replicates == sorted(by_replicates)


def test_more_candidates_can_only_hide_the_steering_one():
    picked = [selection(n, 4, 4.0, 2.0)[0] for n in (1, 8, 56)]
    assert picked[0] >= picked[1] - 0.02 >= picked[2] - 0.04


def test_a_one_hinge_body_falls_back_to_its_only_candidate():
    design = Design((0.05,), 3, 6)
    picked, steers = selection(1, 3, 4.0, 2.0)
    assert calibration_power(design, 1, 4.0, 2.0) == pytest.approx((picked + 1 - steers) * shown(6, 4.0, 2.0))
    two = Design((0.05, 0.1), 3, 6)  # a candidate at 0.1 may steer where the fallback's 0.05 does not
    assert calibration_power(two, 1, 4.0, 2.0) == pytest.approx(
        selection(2, 3, 4.0, 2.0)[0] * shown(6, 4.0, 2.0)
    )


def test_the_sized_design_reaches_the_power_with_the_fewest_runs():
    hinges, effect, sd = 12, 5.0, 2.0
    design = sized_design(hinges, effect, sd)
    assert design is not None and calibration_power(design, hinges, effect, sd) >= 0.8
    runs = design.runs_per_agent(hinges)
    for kc in range(2, 13):
        for kh in range(2, 13):
            other = Design((0.05,), kc, kh)
            if other.runs_per_agent(hinges) < runs:
                assert calibration_power(other, hinges, effect, sd) < 0.8
    assert sized_design(hinges, 0.5, 2.0) is None  # below the minimum effect: nothing detects it


def test_the_paper_job_and_the_calibrate_defaults_are_the_design_sized_by_power():
    paper = job_preset("paper")
    sized = sized_design(
        SIZED_HINGES, SIZED_EFFECT, SIZED_SD, lambda d: agent_runs(sized_study(paper, d), SIZED_HINGES)
    )
    assert (
        sized
        == paper.calibration.design
        == Design(DEFAULT_MAGNITUDES, DEFAULT_CALIBRATION_REPLICATES, DEFAULT_HELD_OUT_REPLICATES)
    )
    assert sized_study(paper, sized) == paper  # its steering replicates are the design's in all
    for hinges in (8, 16, 29):  # and it holds for the evolved agents' sizes
        assert calibration_power(sized, hinges, SIZED_EFFECT, SIZED_SD) >= 0.8
