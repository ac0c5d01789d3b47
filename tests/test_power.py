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
    DEFAULT_DESIGN,
    DEFAULT_HELD_OUT_REPLICATES,
    DEFAULT_KEPT_CANDIDATES,
    DEFAULT_MAGNITUDES,
    DEFAULT_SCREEN_REPLICATES,
    Design,
)
from morphevo.steering.power import (
    SCREENS,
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


#: The screens nearest the sized one's in cost (``benchmarks/calibration_power.py`` searches all of
#: ``SCREENS``): no screen, and S, T around it.
NEAREST_SCREENS = ((0, 0), (2, 3), (2, 4), (3, 2), (3, 3))


def test_the_paper_job_and_the_calibrate_defaults_are_the_design_sized_by_power():
    paper = job_preset("paper")
    sized = sized_design(
        SIZED_HINGES,
        SIZED_EFFECT,
        SIZED_SD,
        lambda d: agent_runs(sized_study(paper, d), SIZED_HINGES),
        screens=NEAREST_SCREENS,
    )
    assert (
        sized
        == paper.calibration.design
        == DEFAULT_DESIGN
        == Design(
            DEFAULT_MAGNITUDES,
            DEFAULT_CALIBRATION_REPLICATES,
            DEFAULT_HELD_OUT_REPLICATES,
            DEFAULT_SCREEN_REPLICATES,
            DEFAULT_KEPT_CANDIDATES,
        )
    )
    assert set(NEAREST_SCREENS) <= set(SCREENS)
    assert sized_study(paper, sized) == paper  # its steering replicates are the design's in all
    for hinges in (1, 2, 8, 16, 28):  # and it holds for every smaller body
        assert calibration_power(sized, hinges, SIZED_EFFECT, SIZED_SD) >= 0.8
    unscreened = Design(DEFAULT_MAGNITUDES, 10, 15)  # the design sized without a screen
    assert calibration_power(unscreened, 28, SIZED_EFFECT, SIZED_SD) >= 0.8
    assert agent_runs(sized_study(paper, sized), 28) < 0.5 * agent_runs(sized_study(paper, unscreened), 28)


def test_a_screen_keeps_the_candidates_with_opposite_effects_the_calibration_would_rank_first():
    # Without noise the steering candidate is always kept and chosen; with a screen keeping none of
    # the candidates (all effects zero, so none opposite) nothing is chosen.
    picked, steers = selection(28, 12, 20.0, 1e-6, screen=3, keep=1)
    assert picked == steers == 1.0
    assert selection(28, 12, 0.0, 1.0, screen=3, keep=28)[1] <= selection(28, 12, 0.0, 1.0)[1]
    # A screen can only lose the steering candidate; keeping every candidate loses it only when its
    # mean effects on the screen's replicates are not opposite.
    full = selection(28, 12, 6.0, 3.8)[0]
    assert (
        selection(28, 12, 6.0, 3.8, screen=3, keep=2)[0] <= selection(28, 12, 6.0, 3.8, screen=3, keep=28)[0]
    )
    assert selection(28, 12, 6.0, 3.8, screen=3, keep=28)[0] <= full
