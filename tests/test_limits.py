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
