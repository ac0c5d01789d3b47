"""Settings of a study job: its experiments, the choice of agents and the steering runs, from TOML.

A job file (presets in ``morphevo/job/presets/<name>.toml``)::

    name = "quick"                  # its experiments are named <name>-<label>
    seed = 1                        # every experiment's seed is drawn from it
    timing_sample = 0               # evaluations timed for an estimate before starting (0: none)

    [[experiments]]                 # one table per population configuration
    label = "pop10"
    evolution = "quick"             # an evolution preset (``morphevo presets``)
    overrides = { physics = "default" }   # any of its fields but its name

    [selection]                     # ``study.choose.choose_agents`` (paper-notes section 8)
    n = 5
    top = 30
    min_distance = 0.5
    scaling = "raw"

    [steering]                      # ``study.steer.run_steering`` (paper-notes section 9)
    gains = [-0.05, 0.0, 0.05]
    input_hinge = 0
    duration = 10.0
    replicates = 1                  # runs per agent and gain (``steer --replicates``; 1: the paper's)
    # physics = "paper"             # omitted: each experiment's own

Only ``name``, ``seed`` and ``experiments`` are required; selection and steering default to the paper's
values, ``timing_sample`` to 0.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.evolve.persistence import MAX_SEED
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.limits import MAX_REPLICATES, check_count
from morphevo.study.select import SCALINGS
from morphevo.study.steer import DEFAULT_DURATION, DEFAULT_GAINS, SteeringSetup, check_gains
from morphevo.tomlfile import read_toml

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,49}$")
_PRESETS = resources.files("morphevo.job") / "presets"

#: Names of the shipped job presets, sorted.
JOB_PRESET_NAMES: tuple[str, ...] = tuple(
    sorted(p.name.removesuffix(".toml") for p in _PRESETS.iterdir() if p.name.endswith(".toml"))
)


def _whole(key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MorphevoError(f"{key} must be a whole number, not {value!r}")
    if value < minimum:
        raise MorphevoError(f"{key} must be >= {minimum}, not {value}")
    return value


def _name(key: str, value: Any) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise MorphevoError(
            f"{key} {value!r} must be 1-50 letters, digits or '_.+-', starting with a letter or digit"
        )
    return value


@dataclass(frozen=True)
class SelectionSettings:
    """How the agents of the steering tests are chosen (paper-notes section 8): up to ``n`` of the
    ``top`` most diverse final individuals, none within ``min_distance`` of one kept, by the paper's
    nine measures, ``scaling`` raw or standardised."""

    n: int = 10
    top: int = 30
    min_distance: float = 0.5
    scaling: str = "raw"

    def __post_init__(self) -> None:
        _whole("selection n", self.n, 1)
        _whole("selection top", self.top, 1)
        distance = self.min_distance
        if isinstance(distance, bool) or not isinstance(distance, int | float) or not math.isfinite(distance):
            raise MorphevoError(f"selection min_distance must be a finite number, not {distance!r}")
        if distance < 0:
            raise MorphevoError(f"selection min_distance must be >= 0, not {distance}")
        object.__setattr__(self, "min_distance", float(distance))
        if self.scaling not in SCALINGS:
            raise MorphevoError(f"selection scaling {self.scaling!r} is not one of {list(SCALINGS)}")


@dataclass(frozen=True)
class SteeringSettings:
    """The steering runs (paper-notes section 9): every chosen agent with every gain, s entering hinge
    ``input_hinge``, ``duration`` simulated seconds in ``physics`` (None: the experiment's own), in
    ``replicates`` replicates (docs/steering-study.md; 1: the paper's protocol).

    The gains must hold 0, a negative and a positive gain: the analysis compares the steered runs with
    the run without input, on both sides.
    """

    gains: tuple[float, ...] = DEFAULT_GAINS
    input_hinge: int = 0
    duration: float = DEFAULT_DURATION
    physics: str | None = None
    replicates: int = 1

    def __post_init__(self) -> None:
        if isinstance(self.gains, str) or not isinstance(self.gains, list | tuple):
            raise MorphevoError(f"steering gains must be a list of numbers, not {self.gains!r}")
        if any(isinstance(g, bool) or not isinstance(g, int | float) for g in self.gains):
            raise MorphevoError(f"steering gains must be numbers, not {list(self.gains)!r}")
        gains = check_gains(self.gains)
        if 0.0 not in gains or min(gains) >= 0 or max(gains) <= 0:
            raise MorphevoError(
                f"steering gains {list(gains)} need 0, a negative and a positive gain (the paper's: "
                f"{', '.join(f'{g:g}' for g in DEFAULT_GAINS)})"
            )
        object.__setattr__(self, "gains", gains)
        check_count("steering replicates", self.replicates, MAX_REPLICATES)
        if isinstance(self.duration, bool) or not isinstance(self.duration, int | float):
            raise MorphevoError(f"steering duration must be a number, not {self.duration!r}")
        if self.physics is not None and not isinstance(self.physics, str):
            raise MorphevoError(f"steering physics must be a preset name, not {self.physics!r}")
        setup = SteeringSetup(self.input_hinge, self.physics or "paper", self.duration)
        object.__setattr__(self, "duration", setup.duration)

    def setup(self, experiment_physics: str) -> SteeringSetup:
        """The steering setup of an experiment evolved in ``experiment_physics``."""
        return SteeringSetup(self.input_hinge, self.physics or experiment_physics, self.duration)


def experiment_seed(job_seed: int, index: int) -> int:
    """The seed of the job's experiment ``index``: independent streams, so that two experiments never
    share their first genomes (a plain shared seed would give pop 10 the first 10 of pop 50's)."""
    state = np.random.SeedSequence(job_seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(state) >> 1


@dataclass(frozen=True)
class JobExperiment:
    """One experiment of a job: ``settings`` are the evolution preset ``evolution`` with ``overrides``
    and the name ``<job>-<label>``; ``seed`` comes from the job's seed."""

    label: str
    evolution: str
    overrides: Mapping[str, Any]
    settings: EvolutionSettings
    seed: int

    @classmethod
    def build(cls, data: Any, job_name: str, job_seed: int, index: int) -> JobExperiment:
        """The experiment of table ``data`` (label, evolution, overrides), validated."""
        where = f"experiments[{index}]"
        if not isinstance(data, dict):
            raise MorphevoError(f"{where} must be a table, not {data!r}")
        _keys(where, data, required={"label", "evolution"}, optional={"overrides"})
        label = _name(f"{where} label", data["label"])
        evolution, overrides = data["evolution"], data.get("overrides", {})
        if not isinstance(evolution, str):
            raise MorphevoError(f"{where} evolution must be an evolution preset name, not {evolution!r}")
        if not isinstance(overrides, dict):
            raise MorphevoError(f"{where} overrides must be a table of settings, not {overrides!r}")
        fields = {f.name for f in dataclasses.fields(EvolutionSettings)} - {"name"}
        unknown = sorted(set(overrides) - fields)
        if unknown:
            raise MorphevoError(f"{where} ({label}): cannot override {unknown} (settings: {sorted(fields)})")
        try:
            settings = preset(evolution).replace(name=f"{job_name}-{label}", **overrides)
        except MorphevoError as exc:
            raise MorphevoError(f"{where} ({label}): {exc}") from None
        return cls(label, evolution, dict(overrides), settings, experiment_seed(job_seed, index))

    def to_dict(self) -> dict[str, Any]:
        """The table this experiment was built from."""
        own = {"label": self.label, "evolution": self.evolution}
        return own | ({"overrides": dict(self.overrides)} if self.overrides else {})


def _keys(where: str, data: Mapping[str, Any], required: set[str], optional: set[str]) -> None:
    unknown = sorted(set(data) - required - optional)
    if unknown:
        raise MorphevoError(f"{where}: unknown key(s) {unknown} (known: {sorted(required | optional)})")
    missing = sorted(required - set(data))
    if missing:
        raise MorphevoError(f"{where}: missing key(s) {missing}")


def _table(cls: type, where: str, data: Any) -> Any:
    """A settings dataclass from a table of its fields (all optional)."""
    if not isinstance(data, dict):
        raise MorphevoError(f"{where} must be a table, not {data!r}")
    _keys(where, data, required=set(), optional={f.name for f in dataclasses.fields(cls)})
    return cls(**data)


@dataclass(frozen=True)
class JobSettings:
    """A whole study: ``experiments`` evolved, agents chosen by ``selection``, steered by ``steering``.

    ``timing_sample`` random genomes are evaluated and timed before the work starts, for an estimate
    of its time (0: none).
    """

    name: str
    seed: int
    experiments: tuple[JobExperiment, ...]
    selection: SelectionSettings = field(default_factory=SelectionSettings)
    steering: SteeringSettings = field(default_factory=SteeringSettings)
    timing_sample: int = 0

    def __post_init__(self) -> None:
        _name("job name", self.name)
        _whole("seed", self.seed, 0)
        if self.seed > MAX_SEED:
            raise MorphevoError(f"seed must be in [0, 2^63 - 1], not {self.seed}")
        _whole("timing_sample", self.timing_sample, 0)
        if not self.experiments:
            raise MorphevoError("a job needs at least one experiment ([[experiments]])")
        labels = [e.label for e in self.experiments]
        repeated = sorted({label for label in labels if labels.count(label) > 1})
        if repeated:
            raise MorphevoError(f"experiment label(s) {repeated} given more than once")

    @property
    def names(self) -> list[str]:
        """The names of its experiments, in order."""
        return [e.settings.name for e in self.experiments]

    def to_dict(self) -> dict[str, Any]:
        """The job as plain data (TOML / JSON form; ``from_dict`` reads it back)."""
        steering = dataclasses.asdict(self.steering) | {"gains": list(self.steering.gains)}
        return {
            "name": self.name,
            "seed": self.seed,
            "timing_sample": self.timing_sample,
            "experiments": [e.to_dict() for e in self.experiments],
            "selection": dataclasses.asdict(self.selection),
            "steering": {k: v for k, v in steering.items() if v is not None},
        }

    def with_seed(self, seed: int) -> JobSettings:
        """The same job with another seed (every experiment's seed changes with it)."""
        return JobSettings.from_dict(self.to_dict() | {"seed": seed}, f"job {self.name!r}")

    def with_physics(self, physics: str) -> JobSettings:
        """The same job with every evolution and the steering in the physics preset ``physics``."""
        data = self.to_dict()
        for experiment in data["experiments"]:
            experiment["overrides"] = experiment.get("overrides", {}) | {"physics": physics}
        data["steering"]["physics"] = physics
        return JobSettings.from_dict(data, f"job {self.name!r} with --physics {physics}")

    @classmethod
    def from_dict(cls, data: Any, source: str = "job") -> JobSettings:
        """Validated settings from plain data; a ``MorphevoError`` names ``source`` and the problem."""
        try:
            if not isinstance(data, dict):
                raise MorphevoError(f"a job must be a table of keys, not {type(data).__name__}")
            _keys(
                "job",
                data,
                required={"name", "seed", "experiments"},
                optional={"timing_sample", "selection", "steering"},
            )
            name = _name("job name", data["name"])
            seed = _whole("seed", data["seed"], 0)
            experiments = data["experiments"]
            if not isinstance(experiments, list):
                raise MorphevoError(
                    f"experiments must be a list of tables ([[experiments]]), not {experiments!r}"
                )
            return cls(
                name=name,
                seed=seed,
                experiments=tuple(
                    JobExperiment.build(table, name, seed, index) for index, table in enumerate(experiments)
                ),
                selection=_table(SelectionSettings, "selection", data.get("selection", {})),
                steering=_table(SteeringSettings, "steering", data.get("steering", {})),
                timing_sample=data.get("timing_sample", 0),
            )
        except MorphevoError as exc:
            raise MorphevoError(f"{source}: {exc}") from None


def load_job(path: str | Path) -> JobSettings:
    """A job from a TOML file; an unreadable, malformed or invalid file raises ``MorphevoError``."""
    data = read_toml(path, "job")
    return JobSettings.from_dict(data, str(path))


def job_preset(name: str) -> JobSettings:
    """The shipped job preset ``name`` (one of ``JOB_PRESET_NAMES``)."""
    if name not in JOB_PRESET_NAMES:
        raise MorphevoError(f"unknown job preset {name!r} (presets: {', '.join(JOB_PRESET_NAMES)})")
    text = (_PRESETS / f"{name}.toml").read_text(encoding="utf-8")
    return JobSettings.from_dict(tomllib.loads(text), f"job preset {name}")
