"""Settings of a study job: its experiments, the choice of agents and the steering runs, from TOML.

A job file (presets in ``morphevo/job/presets/<name>.toml``)::

    name = "quick"                  # its experiments are named <name>-<label>
    seed = 1                        # every experiment's seed is drawn from it
    physics = "default"             # the one physics preset of every evolution and steering run
    timing_sample = 0               # evaluations timed for an estimate before starting (0: none)

    [[experiments]]                 # one table per population configuration
    label = "pop10"
    evolution = "quick"             # an evolution preset (``morphevo presets``)
    overrides = { generations = 8 } # any of its fields but its name and physics

    [selection]                     # ``steering.choose.choose_agents`` (docs/steering-study.md)
    n = 5
    top = 30
    min_distance = 0.5
    scaling = "raw"

    [steering]                      # ``steering.steer.run_steering`` (docs/steering-study.md)
    gains = [-0.05, 0.0, 0.05]
    input_hinge = 0                 # left out: each experiment's own (its evolved channel, else 0)
    duration = 12.0
    replicates = 6                  # runs per agent and gain (``steer --replicates``; 1: the paper's)

    [calibration]                   # ``steering.calibrate.run_calibration``; no table: no calibration
    magnitudes = [0.05]             # gain magnitudes, each tried with both signs at every hinge
    calibration_replicates = 3      # replicates 0..Kc-1 choose
    held_out_replicates = 3         # replicates Kc..Kc+Kh-1 judge
    duration = 12.0
    screen_replicates = 0           # S >= 1: every candidate on 0..S-1 first, the best on the rest
    kept_candidates = 0             # T, the candidates the screen keeps (0 without a screen)

    [goto]                          # ``goto.evaluate.run_goto_eval`` (docs/goto.md); no table: none
    replicates = 2                  # K runs per target and controller
    duration = 60.0                 # simulated seconds of every run

Only ``name``, ``seed`` and ``experiments`` are required; ``physics`` defaults to ``paper``, selection
and steering to the paper's values (one replicate), ``timing_sample`` to 0; without ``[calibration]`` the
job calibrates nothing; without ``[goto]`` it runs no goto evaluation (with it, every experiment's agents
with an evolved channel or a qualified calibration are evaluated). A job runs in one physics: ``physics``
is ``JobSettings.physics``, what ``morphevo presets``, the job record and the report show. Job files of
earlier versions named it per experiment (``overrides = { physics = ... }``) and in ``[steering]``; they
are read as the one physics when they agree, and refused when they do not.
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
from morphevo.evolve.settings import EvolutionSettings, preset
from morphevo.goto.evaluate import GotoDesign
from morphevo.limits import (
    MAX_CHOSEN,
    MAX_GAINS,
    MAX_REPLICATES,
    MAX_SEED,
    MAX_STEERING_RUNS,
    MAX_TIMING_SAMPLE,
    check_at_most,
    check_count,
    check_duration,
)
from morphevo.physics import recorded_physics
from morphevo.steering.calibrate import (
    DEFAULT_CALIBRATION_REPLICATES,
    DEFAULT_HELD_OUT_REPLICATES,
    DEFAULT_MAGNITUDES,
    Design,
    check_measurable,
)
from morphevo.steering.select import SCALINGS
from morphevo.steering.steer import DEFAULT_DURATION, DEFAULT_GAINS, SteeringSetup, check_gains
from morphevo.tomlfile import read_toml

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,49}$")
_PRESETS = resources.files("morphevo.job") / "presets"

#: Names of the shipped job presets, sorted.
JOB_PRESET_NAMES: tuple[str, ...] = tuple(
    sorted(p.name.removesuffix(".toml") for p in _PRESETS.iterdir() if p.name.endswith(".toml"))
)


def _name(key: str, value: Any) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise MorphevoError(
            f"{key} {value!r} must be 1-50 letters, digits or '_.+-', starting with a letter or digit"
        )
    return value


@dataclass(frozen=True)
class SelectionSettings:
    """How the agents of the steering tests are chosen (docs/steering-study.md): up to ``n`` of the
    ``top`` most diverse final individuals, none within ``min_distance`` of one kept, by the paper's
    nine measures, ``scaling`` raw or standardised."""

    n: int = 10
    top: int = 30
    min_distance: float = 0.5
    scaling: str = "raw"

    def __post_init__(self) -> None:
        check_count("selection n", self.n, MAX_CHOSEN)
        check_count("selection top", self.top, MAX_CHOSEN)
        distance = self.min_distance
        if isinstance(distance, bool) or not isinstance(distance, int | float) or not math.isfinite(distance):
            raise MorphevoError(f"selection min_distance must be a finite number, not {distance!r}")
        if distance < 0:
            raise MorphevoError(f"selection min_distance must be >= 0, not {distance}")
        object.__setattr__(self, "min_distance", float(distance))
        if self.scaling not in SCALINGS:
            raise MorphevoError(f"selection scaling {self.scaling!r} is not one of {list(SCALINGS)}")


def _numbers(name: str, values: Any) -> tuple[float, ...]:
    """A list of numbers of a job table (``MorphevoError`` naming ``name`` otherwise)."""
    if isinstance(values, str) or not isinstance(values, list | tuple):
        raise MorphevoError(f"{name} must be a list of numbers, not {values!r}")
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in values):
        raise MorphevoError(f"{name} must be numbers, not {list(values)!r}")
    return check_gains(values)


@dataclass(frozen=True)
class SteeringSettings:
    """The steering runs (docs/steering-study.md): every chosen agent with every gain, s entering hinge
    ``input_hinge`` (None: each experiment's own, its evolved channel or else hinge 0), for ``duration``
    simulated seconds (in the job's physics), in ``replicates``
    replicates (replicate 0 the paper's unperturbed run; r >= 1 from a perturbed CPG start; 1: the
    paper's protocol).

    The gains must hold 0, a negative and a positive gain: the analysis compares the steered runs with
    the run without input, on both sides. With replicates the statistical verdict judges the runs, so
    they must be long enough for its measure, the course turning rate (``calibrate.MIN_DURATION``).
    """

    gains: tuple[float, ...] = DEFAULT_GAINS
    input_hinge: int | None = None
    duration: float = DEFAULT_DURATION
    replicates: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.gains, str) and isinstance(self.gains, list | tuple):
            check_at_most("steering gains: count", len(self.gains), MAX_GAINS)
        gains = _numbers("steering gains", self.gains)
        if 0.0 not in gains or min(gains) >= 0 or max(gains) <= 0:
            raise MorphevoError(
                f"steering gains {list(gains)} need 0, a negative and a positive gain (the paper's: "
                f"{', '.join(f'{g:g}' for g in DEFAULT_GAINS)})"
            )
        object.__setattr__(self, "gains", gains)
        check_count("steering replicates", self.replicates, MAX_REPLICATES)
        check_duration(self.duration, "steering duration")
        hinge = self.input_hinge
        if hinge is not None and (isinstance(hinge, bool) or not isinstance(hinge, int) or hinge < 0):
            raise MorphevoError(f"steering input hinge must be a hinge index >= 0, not {self.input_hinge!r}")
        setup = SteeringSetup(self.input_hinge or 0, "paper", self.duration)
        object.__setattr__(self, "duration", setup.duration)
        if self.replicates > 1:
            check_measurable(self.duration, f"for the statistical verdict of {self.replicates} replicates")

    def setup(self, physics: str, own_input: int = 0) -> SteeringSetup:
        """The steering setup in the physics preset ``physics`` (the job's) of an experiment whose own
        input is ``own_input`` (``steering.steer.default_input``)."""
        return SteeringSetup(
            own_input if self.input_hinge is None else self.input_hinge, physics, self.duration
        )


@dataclass(frozen=True)
class GotoSettings:
    """The goto evaluation of every experiment's agents (docs/goto.md): ``replicates`` K runs per target
    and controller, ``duration`` simulated seconds each (the evaluation's other settings its
    defaults)."""

    replicates: int = 2
    duration: float = 60.0

    def __post_init__(self) -> None:
        check_count("goto replicates", self.replicates, MAX_REPLICATES)
        object.__setattr__(self, "duration", self.design.duration)

    @property
    def design(self) -> GotoDesign:
        """The evaluation's design."""
        try:
            return GotoDesign(duration=self.duration)
        except MorphevoError as exc:
            raise MorphevoError(f"goto: {exc}") from None


@dataclass(frozen=True)
class CalibrationSettings:
    """The calibration stage (docs/steering-study.md, calibrate): per chosen agent every hinge as the
    input and both signs of every gain of ``magnitudes`` on replicates 0..``calibration_replicates``-1
    (screened, when ``screen_replicates`` is given: on the first ``screen_replicates``, then the
    ``kept_candidates`` best on the rest; the paper job's design, ``calibrate.DEFAULT_DESIGN``), the
    choice and the paper's protocol judged on the next ``held_out_replicates``; ``duration`` simulated
    seconds per run (in the job's physics, at least ``calibrate.MIN_DURATION``)."""

    magnitudes: tuple[float, ...] = DEFAULT_MAGNITUDES
    calibration_replicates: int = DEFAULT_CALIBRATION_REPLICATES
    held_out_replicates: int = DEFAULT_HELD_OUT_REPLICATES
    duration: float = DEFAULT_DURATION
    screen_replicates: int = 0
    kept_candidates: int = 0

    def __post_init__(self) -> None:
        try:
            magnitudes = _numbers("magnitudes", self.magnitudes)
            design = Design(
                magnitudes,
                self.calibration_replicates,
                self.held_out_replicates,
                self.screen_replicates,
                self.kept_candidates,
            )
            check_duration(self.duration)
            duration = SteeringSetup(0, "paper", self.duration).duration
            check_measurable(duration)
        except MorphevoError as exc:
            raise MorphevoError(f"calibration: {exc}") from None
        object.__setattr__(self, "magnitudes", design.magnitudes)
        object.__setattr__(self, "duration", duration)

    @property
    def design(self) -> Design:
        """What ``run_calibration`` tries and judges on."""
        return Design(
            self.magnitudes,
            self.calibration_replicates,
            self.held_out_replicates,
            self.screen_replicates,
            self.kept_candidates,
        )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self) | {"magnitudes": list(self.magnitudes)}


def experiment_seed(job_seed: int, index: int) -> int:
    """The seed of the job's experiment ``index``: independent streams, so that two experiments never
    share their first genomes (a plain shared seed would give pop 10 the first 10 of pop 50's)."""
    state = np.random.SeedSequence(job_seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(state) >> 1


@dataclass(frozen=True)
class JobExperiment:
    """One experiment of a job: ``settings`` are the evolution preset ``evolution`` with ``overrides``,
    the job's physics and the name ``<job>-<label>``; ``seed`` comes from the job's seed."""

    label: str
    evolution: str
    overrides: Mapping[str, Any]
    settings: EvolutionSettings
    seed: int

    @classmethod
    def build(cls, data: Any, job_name: str, job_seed: int, index: int, physics: str) -> JobExperiment:
        """The experiment of table ``data`` (label, evolution, overrides), validated, in ``physics``."""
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
        fields = {f.name for f in dataclasses.fields(EvolutionSettings)} - {"name", "physics"}
        unknown = sorted(set(overrides) - fields)
        if unknown:
            raise MorphevoError(
                f"{where} ({label}): cannot override {unknown} (settings: {sorted(fields)}; the physics "
                "is the job's: `physics = ...` at the top of the job file)"
            )
        try:
            settings = preset(evolution).replace(name=f"{job_name}-{label}", physics=physics, **overrides)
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
    """A whole study: ``experiments`` evolved, agents chosen by ``selection``, steered by ``steering``,
    calibrated by ``calibration`` (None: not calibrated), sent to targets by ``goto`` (None: not), all in
    the one physics preset ``physics``.

    ``timing_sample`` random genomes are evaluated and timed before the work starts, for an estimate
    of its time (0: none).
    """

    name: str
    seed: int
    experiments: tuple[JobExperiment, ...]
    physics: str = "paper"
    selection: SelectionSettings = field(default_factory=SelectionSettings)
    steering: SteeringSettings = field(default_factory=SteeringSettings)
    timing_sample: int = 0
    calibration: CalibrationSettings | None = None
    goto: GotoSettings | None = None

    def __post_init__(self) -> None:
        _name("job name", self.name)
        check_count("seed", self.seed, MAX_SEED, minimum=0)
        check_count("timing_sample", self.timing_sample, MAX_TIMING_SAMPLE, minimum=0)
        if not self.experiments:
            raise MorphevoError("a job needs at least one experiment ([[experiments]])")
        labels = [e.label for e in self.experiments]
        repeated = sorted({label for label in labels if labels.count(label) > 1})
        if repeated:
            raise MorphevoError(f"experiment label(s) {repeated} given more than once")
        object.__setattr__(self, "physics", recorded_physics(self.physics))  # never the moving 'default'
        runs = self.selection.n * len(self.steering.gains) * self.steering.replicates
        check_at_most("steering runs (selection n x gains x replicates)", runs, MAX_STEERING_RUNS)
        other = sorted({e.settings.physics for e in self.experiments} - {self.physics})
        if other:
            raise MorphevoError(f"experiments in physics {other}, not the job's {self.physics!r}")

    @property
    def names(self) -> list[str]:
        """The names of its experiments, in order."""
        return [e.settings.name for e in self.experiments]

    def to_dict(self) -> dict[str, Any]:
        """The job as plain data (TOML / JSON form; ``from_dict`` reads it back)."""
        return (
            {
                "name": self.name,
                "seed": self.seed,
                "physics": self.physics,
                "timing_sample": self.timing_sample,
                "experiments": [e.to_dict() for e in self.experiments],
                "selection": dataclasses.asdict(self.selection),
                "steering": dataclasses.asdict(self.steering) | {"gains": list(self.steering.gains)},
            }
            | ({"calibration": self.calibration.to_dict()} if self.calibration else {})
            | ({"goto": dataclasses.asdict(self.goto)} if self.goto else {})
        )

    @property
    def steering_setup(self) -> SteeringSetup:
        """Where s enters, the physics and the duration of every steering run of the job."""
        return self.steering.setup(self.physics)

    def with_seed(self, seed: int) -> JobSettings:
        """The same job with another seed (every experiment's seed changes with it)."""
        return JobSettings.from_dict(self.to_dict() | {"seed": seed}, f"job {self.name!r}")

    def with_physics(self, physics: str) -> JobSettings:
        """The same job with every evolution and the steering in the physics preset ``physics``."""
        data = self.to_dict() | {"physics": physics}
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
                optional={"physics", "timing_sample", "selection", "steering", "calibration", "goto"},
            )
            data, physics = _one_physics(data)
            name = _name("job name", data["name"])
            seed = check_count("seed", data["seed"], MAX_SEED, minimum=0)
            experiments = data["experiments"]
            if not isinstance(experiments, list):
                raise MorphevoError(
                    f"experiments must be a list of tables ([[experiments]]), not {experiments!r}"
                )
            return cls(
                name=name,
                seed=seed,
                experiments=tuple(
                    JobExperiment.build(table, name, seed, index, physics)
                    for index, table in enumerate(experiments)
                ),
                physics=physics,
                selection=_table(SelectionSettings, "selection", data.get("selection", {})),
                steering=_table(SteeringSettings, "steering", data.get("steering", {})),
                timing_sample=data.get("timing_sample", 0),
                calibration=(
                    _table(CalibrationSettings, "calibration", data["calibration"])
                    if "calibration" in data
                    else None
                ),
                goto=_table(GotoSettings, "goto", data["goto"]) if "goto" in data else None,
            )
        except MorphevoError as exc:
            raise MorphevoError(f"{source}: {exc}") from None


def _one_physics(data: dict[str, Any]) -> tuple[dict[str, Any], str]:
    """The job table without the physics of earlier versions' job files (per experiment, in
    ``[steering]``), and the job's one physics: ``physics``, or the one those name ("paper" if none)."""
    data = dict(data)
    named = [] if data.get("physics") is None else [data["physics"]]
    experiments = data.get("experiments")
    if isinstance(experiments, list):
        data["experiments"] = []
        for table in experiments:
            overrides = table.get("overrides") if isinstance(table, dict) else None
            if isinstance(overrides, dict) and "physics" in overrides:
                named.append(overrides["physics"])
                rest = {k: v for k, v in overrides.items() if k != "physics"}
                table = {k: v for k, v in table.items() if k != "overrides"} | (
                    {"overrides": rest} if rest else {}
                )
            data["experiments"].append(table)
    steering = data.get("steering")
    if isinstance(steering, dict) and "physics" in steering:
        named.append(steering["physics"])
        data["steering"] = {k: v for k, v in steering.items() if k != "physics"}
    if any(not isinstance(p, str) for p in named):
        raise MorphevoError(f"physics must be a physics preset name, not {named!r}")
    if len(set(named)) > 1:
        raise MorphevoError(
            f"a job runs in one physics, this one names {sorted(set(named))}: set `physics = ...` once, at "
            "the top of the job file"
        )
    return data, named[0] if named else "paper"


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
