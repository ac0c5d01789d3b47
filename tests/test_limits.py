"""The limits module: counts, sizes and durations beyond their limit are refused with the limit named."""

import pytest

from morphevo import limits
from morphevo.errors import MorphevoError


def test_count_in_range_is_returned():
    assert limits.check_count("population_size", 50, limits.MAX_POPULATION_SIZE) == 50


@pytest.mark.parametrize("value", [0, -1, True, 2.0, "3", None])
def test_count_that_is_not_a_positive_whole_number_is_refused(value):
    with pytest.raises(MorphevoError, match="population_size"):
        limits.check_count("population_size", value, limits.MAX_POPULATION_SIZE)


def test_count_above_the_limit_names_it_and_the_docs():
    with pytest.raises(MorphevoError, match=r"population_size 100,000,000 is above the limit of 10,000 "):
        limits.check_count("population_size", 100_000_000, limits.MAX_POPULATION_SIZE)
    with pytest.raises(MorphevoError, match=r"docs/limits\.md"):
        limits.check_count("population_size", 10_001, limits.MAX_POPULATION_SIZE)


def test_duration_limits():
    assert limits.check_duration(30) == 30.0
    assert limits.check_duration(limits.MAX_DURATION) == limits.MAX_DURATION
    with pytest.raises(MorphevoError, match=r"duration 1e\+09 s is above the limit of 3600 s"):
        limits.check_duration(1e9)
    for bad in (0, -1.0, float("nan"), float("inf"), "30", True):
        with pytest.raises(MorphevoError, match="duration"):
            limits.check_duration(bad)
    with pytest.raises(MorphevoError, match="video duration 601 s is above the limit of 600 s"):
        limits.check_duration(601, "video duration", limits.MAX_VIDEO_DURATION)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (1e308, r"omega 1e\+308 rad/s is above the limit of 1000 rad/s \(docs/limits.md\)"),
        (-1e308, r"omega -1e\+308 rad/s is below the limit of 0.001 rad/s"),
        (5e-324, r"omega 4.94066e-324 rad/s is below the limit of 0.001 rad/s"),
        (10**400, r"omega 1e\+400 rad/s is above the limit of 1000 rad/s"),
        (-(10**400), r"omega -1e\+400 rad/s is below the limit"),
        (5000, r"omega 5,000 rad/s is above the limit"),
        (float("nan"), "omega must be finite, not nan"),
        (float("inf"), "omega must be finite, not inf"),
        ("NaN", "omega must be finite, not 'NaN'"),  # JSON's NaN as the file readers keep it
        ("1", "omega must be a number, not '1'"),
        (True, "omega must be a number, not True"),
    ],
)
def test_a_number_outside_its_range_is_refused_with_the_limit_it_passes(value, message):
    with pytest.raises(MorphevoError, match=message):
        limits.check_number("omega", value, limits.MIN_OSCILLATOR_PARAMETER, 1e3, " rad/s")


def test_numbers_in_range_are_returned_as_floats():
    assert limits.check_number("omega", 3, 1e-3, 1e3) == 3.0
    assert limits.check_number("tolerance", 0, 0.0, float("inf")) == 0.0
    assert limits.check_magnitude("gain", -0.05, limits.MAX_GAIN) == -0.05
    with pytest.raises(MorphevoError, match=r"gain -2e\+06 is below the limit of -1e\+06"):
        limits.check_magnitude("gain", -2e6, limits.MAX_GAIN)
