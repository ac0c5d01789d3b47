"""Evolution settings: the presets, TOML files, and clear errors for every bad value."""

import dataclasses
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.errors import MorphevoError
from morphevo.evolve.settings import PRESET_NAMES, EvolutionSettings, load_settings, preset


def to_toml(data: dict) -> str:
    """Flat TOML of str, bool, int and float values (what the settings files hold); a setting that is
    None (unset) is left out, as TOML has no null."""
    return "".join(f"{key} = {json.dumps(value)}\n" for key, value in data.items() if value is not None)


def test_the_paper_presets_hold_the_paper_settings():
    assert set(PRESET_NAMES) == {
        "arrival-amplitude-quick",
        "arrival-ordered-quick",
        "arrival-quick",
        "paper-pop10",
        "paper-pop50",
        "quick",
        "steerable-pop10",
        "steerable-quick",
        "targeted-amplitude-quick",
        "targeted-pop10",
        "targeted-quick",
        "tiny",
    }
    for name, mu, lam in (("paper-pop10", 10, 5), ("paper-pop50", 50, 25)):
        s = preset(name)
        assert (s.name, s.population_size, s.offspring_size) == (name, mu, lam)
        assert (s.generations, s.repetitions, s.tournament_size) == (150, 10, 4)
        assert (s.crossover_probability, s.mutation_probability) == (1.0, 0.9)
        assert (s.elitism, s.physics, s.duration) == (False, "paper", 30.0)
    assert preset("paper-pop50").evaluations_until(150) * 10 == 38_000


def test_quick_and_tiny_are_small_and_elitist():
    for name in ("quick", "tiny"):
        s = preset(name)
        assert s.elitism and s.repetitions * s.evaluations_until(s.generations) <= 50
    assert preset("tiny").duration <= 2.0


def test_settings_are_frozen_and_replace_validates():
    s = preset("tiny")
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.population_size = 5  # type: ignore[misc]
    assert s.replace(generations=7).generations == 7
    with pytest.raises(MorphevoError, match="generations must be >= 1"):
        s.replace(generations=0)


def test_a_settings_file_round_trips(tmp_path):
    path = tmp_path / "mine.toml"
    original = preset("paper-pop10").replace(name="mine", repetitions=3, duration=12)
    path.write_text(to_toml(original.to_dict()))
    assert load_settings(path) == original
    assert load_settings(path).duration == 12.0 and isinstance(load_settings(path).duration, float)


def test_only_the_required_keys_are_needed(tmp_path):
    path = tmp_path / "min.toml"
    path.write_text(
        to_toml({"name": "m", "population_size": 4, "offspring_size": 2, "generations": 3, "repetitions": 1})
    )
    s = load_settings(path)
    assert (s.tournament_size, s.elitism, s.physics, s.duration) == (4, True, "paper", 30.0)


BAD_VALUES = [
    ("population_size", 0, "population_size must be >= 1"),
    ("population_size", 1, "population_size must be >= 2"),
    ("population_size", -3, "population_size must be >= 1"),
    ("offspring_size", 0, "offspring_size must be >= 1"),
    ("generations", -1, "generations must be >= 1"),
    ("repetitions", 0, "repetitions must be >= 1"),
    ("tournament_size", 0, "tournament_size must be >= 1"),
    ("population_size", 2.5, "population_size must be a whole number"),
    ("repetitions", True, "repetitions must be a whole number"),
    ("crossover_probability", 1.5, r"crossover_probability must be in \[0, 1\]"),
    ("mutation_probability", -0.1, r"mutation_probability must be in \[0, 1\]"),
    ("mutation_probability", "high", "mutation_probability must be a finite number"),
    ("elitism", 1, "elitism must be true or false"),
    ("duration", 0.0, "duration must be > 0 s"),
    ("duration", 3600.2, r"duration 3600.2 s is above the limit of 3600 s \(docs/limits.md\)"),
    ("population_size", 100_000_000, "population_size 100,000,000 is above the limit of 10,000"),
    ("generations", 100_001, "generations 100,001 is above the limit of 100,000"),
    ("repetitions", 1_001, "repetitions 1,001 is above the limit of 1,000"),
    ("offspring_size", 10_001, "offspring_size 10,001 is above the limit"),
    ("tournament_size", 10_001, "tournament_size 10,001 is above the limit"),
    ("duration", 1.1, "duration must be a positive multiple of 0.2 s"),
    ("physics", "moon", "unknown physics preset 'moon'"),
    ("name", "", "name '' must be"),
    ("name", "a b", "name 'a b' must be"),
]


@pytest.mark.parametrize(("key", "value", "message"), BAD_VALUES)
def test_a_bad_value_is_refused_naming_the_file_and_key(tmp_path, key, value, message):
    data = preset("tiny").to_dict() | {key: value}
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data))
    with pytest.raises(MorphevoError, match=message) as info:
        load_settings(path)
    assert str(path) in str(info.value)


def test_unknown_and_missing_keys_are_refused(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text(to_toml(preset("tiny").to_dict() | {"populaton_size": 3}))
    with pytest.raises(MorphevoError, match=r"unknown setting\(s\) \['populaton_size'\]"):
        load_settings(path)
    data = preset("tiny").to_dict()
    del data["generations"]
    path.write_text(to_toml(data))
    with pytest.raises(MorphevoError, match=r"missing setting\(s\) \['generations'\]"):
        load_settings(path)


def test_unreadable_and_malformed_files_are_refused(tmp_path):
    with pytest.raises(MorphevoError, match="cannot read settings file"):
        load_settings(tmp_path / "missing.toml")
    with pytest.raises(MorphevoError, match="cannot read settings file"):
        load_settings(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed\n")
    with pytest.raises(MorphevoError, match="not valid TOML"):
        load_settings(bad)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00name")
    with pytest.raises(MorphevoError, match="cannot read settings file"):
        load_settings(binary)


def test_an_unknown_preset_names_the_presets():
    with pytest.raises(
        MorphevoError,
        match=r"unknown preset 'paper'.*paper-pop10, paper-pop50, quick, steerable-pop10, steerable-quick, "
        r"targeted-amplitude-quick, targeted-pop10, targeted-quick, tiny",
    ):
        preset("paper")


@settings(max_examples=40, deadline=None)
@given(
    data=st.dictionaries(
        st.sampled_from([f.name for f in dataclasses.fields(EvolutionSettings)] + ["extra"]),
        st.one_of(st.integers(-5, 60), st.floats(allow_nan=True), st.booleans(), st.text(max_size=5)),
    )
)
def test_any_table_either_gives_valid_settings_or_a_clear_error(data):
    try:
        s = EvolutionSettings.from_dict(data, "test")
    except MorphevoError as exc:
        assert str(exc).startswith("test: ")
        return
    assert s.population_size >= 2 and s.offspring_size >= 1 and s.duration > 0
    assert EvolutionSettings.from_dict(s.to_dict()) == s


def test_sizes_within_each_limit_but_too_many_together_are_refused():
    with pytest.raises(MorphevoError, match=r"repetitions x \(population_size \+ offspring_size\) 200,000"):
        preset("tiny").replace(repetitions=100, population_size=1000, offspring_size=1000)
    with pytest.raises(MorphevoError, match=r"evaluations \(repetitions x .*\) 100,010,000 is above"):
        preset("tiny").replace(repetitions=1000, population_size=10, offspring_size=10, generations=10_000)
