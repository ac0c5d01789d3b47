"""The sensory signal of paper Eq. 3: s = atan2(Fy, Fx) * (Fx + Fy) * gain."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.brain.sensor import sensory_signal

force = st.floats(-50.0, 50.0, allow_nan=False)
gain = st.floats(-1.0, 1.0, allow_nan=False)


@pytest.mark.parametrize(
    "fx, fy, gain, expected",
    [
        # atan2(1, 1) = pi/4, (1 + 1) * 0.05 = 0.1
        (1.0, 1.0, 0.05, math.pi / 40),
        # Fx = 0: the paper's arctan(Fy / Fx) is undefined; atan2 gives pi/2, (0 + 2) * -0.05 = -0.1
        (0.0, 2.0, -0.05, -math.pi / 20),
        (0.0, -2.0, 0.05, math.pi / 20),  # -pi/2 * -2 * 0.05
        (0.0, 0.0, 0.05, 0.0),  # atan2(0, 0) = 0
        # Fx < 0: atan2(0, -1) = pi, (-1 + 0) * 0.05
        (-1.0, 0.0, 0.05, -math.pi / 20),
        # atan2(-4, 3) = -0.927295218..., (3 - 4) * 0.05 = -0.05
        (3.0, -4.0, 0.05, 0.927295218001612 * 0.05),
        (3.0, -4.0, 0.0, 0.0),
    ],
)
def test_eq_3_on_hand_worked_numbers(fx, fy, gain, expected):
    assert sensory_signal(fx, fy, gain) == pytest.approx(expected, rel=1e-12, abs=1e-15)


@settings(max_examples=50, deadline=None)
@given(force, force, gain)
def test_eq_3_is_linear_in_the_gain_and_bounded_by_pi_times_the_force(fx, fy, g):
    s = sensory_signal(fx, fy, g)
    assert sensory_signal(fx, fy, -g) == -s
    assert sensory_signal(fx, fy, 2 * g) == pytest.approx(2 * s, rel=1e-12, abs=1e-300)
    assert abs(s) <= math.pi * abs(fx + fy) * abs(g) + 1e-12


@settings(max_examples=50, deadline=None)
@given(st.floats(0.01, 50.0), force, gain)
def test_eq_3_agrees_with_the_papers_arctan_where_fx_is_positive(fx, fy, g):
    assert sensory_signal(fx, fy, g) == pytest.approx(math.atan(fy / fx) * (fx + fy) * g, rel=1e-9, abs=1e-12)


def test_a_non_finite_reading_gives_a_non_finite_signal():
    assert math.isnan(sensory_signal(math.nan, 1.0, 0.05))
    assert not math.isfinite(sensory_signal(math.inf, 1.0, 0.05))
