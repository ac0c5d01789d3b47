"""Settings of an evolutionary run: a frozen, validated dataclass, loaded from TOML, with named presets.

A settings file is flat TOML whose keys are the fields of ``EvolutionSettings``; only ``name``,
``population_size``, ``offspring_size``, ``generations`` and ``repetitions`` are required. The presets
live in ``morphevo/evolve/presets/<name>.toml`` (docs/evolution.md for the paper's values).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from morphevo.body.body import Body
from morphevo.body.io import body_from_dict, body_to_dict, standard_body_names
from morphevo.brain.cpg import CpgBrain, check_dynamics, check_entry
from morphevo.errors import MorphevoError
from morphevo.evolve.evaluation import develop_genome
from morphevo.evolve.fitness import (
    DEFAULT_GAIN,
    DEFAULT_TARGET_DISTANCE,
    DEFAULT_TARGETS,
    MIN_STEERABLE_DURATION,
    MIN_TARGETED_DURATION,
    Fitness,
)
from morphevo.genome.files import load_phenotype
from morphevo.limits import (
    MAX_EVALUATIONS,
    MAX_FITNESS_EVALUATIONS,
    MAX_GENERATIONS,
    MAX_INITIAL_BODIES,
    MAX_LIVING_INDIVIDUALS,
    MAX_OFFSPRING_SIZE,
    MAX_POPULATION_SIZE,
    MAX_REPETITIONS,
    MAX_TOURNAMENT_SIZE,
    check_at_most,
    check_count,
    check_duration,
)
from morphevo.physics import SAMPLE_RATE, recorded_physics
from morphevo.tomlfile import read_toml

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}$")
_PRESETS = resources.files("morphevo.evolve") / "presets"

#: Names of the shipped presets, sorted.
PRESET_NAMES: tuple[str, ...] = tuple(
    sorted(p.name.removesuffix(".toml") for p in _PRESETS.iterdir() if p.name.endswith(".toml"))
)


#: Where the sensory signal enters the CPG (docs/cpg.md, "Sensory channel"): the paper's input hinge, or
#: the channel the CPPN evolves.
CHANNELS = ("paper", "evolved")

#: The whole-number settings and their limits (docs/limits.md).
_MAXIMA = {
    "population_size": MAX_POPULATION_SIZE,
    "offspring_size": MAX_OFFSPRING_SIZE,
    "generations": MAX_GENERATIONS,
    "repetitions": MAX_REPETITIONS,
    "tournament_size": MAX_TOURNAMENT_SIZE,
    "fitness_evaluations": MAX_FITNESS_EVALUATIONS,
}


@dataclass(frozen=True)
class EvolutionSettings:
    """Everything that decides an evolutionary experiment, except its seed (docs/evolution.md).

    ``population_size`` is mu, ``offspring_size`` lambda of the steady-state (mu + lambda) algorithm.
    ``generations`` counts the offspring generations after the initial population (generation 0), so a
    repetition evaluates ``population_size + generations * offspring_size`` individuals (paper-pop50:
    3800; its 10 repetitions 38,000).
    ``tournament_size`` is the size of every tournament (parents and survivors). A mutated child's body
    is mutated with probability ``body_mutation_probability`` (its brain always; 1: both always, the
    paper's; not with a fixed ``body``). ``elitism`` keeps the
    fittest individual among the survivors whatever the tournaments say (the paper's presets turn it off:
    the paper's algorithm has none). ``physics`` names a ``morphevo.physics`` preset or spec (kept as
    its ``recorded_physics``: ``paper`` or the spec), ``duration`` is the simulated time of one
    evaluation in seconds (a multiple of the 0.2 s sample period).
    ``dynamics`` is the CPG's (one of ``morphevo.brain.cpg.DYNAMICS``, docs/cpg.md); the paper's presets
    run the authors' ``paper-code``.
    ``fitness`` is one of ``morphevo.evolve.fitness.FITNESSES`` (docs/evolution.md, "Fitness"):
    ``displacement`` (paper Eq. 4), ``steerable`` (runs at gains -g, 0, +g, g = ``fitness_gain``, s
    into hinge ``fitness_input_hinge``, the separation at which its factor is 1/2 ``fitness_threshold``
    in deg/s; evaluations of at least 10 s) or ``targeted`` (``fitness_targets`` runs under feedback
    with left gain g toward targets ``fitness_distance`` m away; evaluations of at least 5 s) or
    ``arrival`` (the goto evaluation's geometry: ``fitness_targets`` >= 2 feedback runs toward targets at
    the agent's own zero-gain distance, scored by arriving; evaluations of at least 10 s; with
    ``fitness_walk`` W > 0 m a replicate that walks less than W is not sent and scores D / W - 1; with
    ``fitness_ordering`` O_s > 0 deg/s a sent replicate scores at most tanh(O / O_s), O how far the
    fixed commands -g and +g turn the course to opposite sides of gain 0's, or with
    ``fitness_ordering_form`` "both-sides" how far one of the three commands turns it left and another
    right, with "ordered-both-sides" the lesser of the two); each
    individual is scored over ``fitness_replicates`` perturbed replicates, aggregated by
    ``fitness_statistic`` ("mean" or a quantile in [0, 1]); with ``fitness_evaluations`` M > 1 a
    survivor is scored again, on its next replicates, in each generation it survives until it has M
    scores, and its fitness is their running mean (1: scored once at birth, the paper's).
    ``channel`` is where s enters the CPG, one of ``CHANNELS``: the paper's input hinge, or the
    channel the CPPN evolves (the genomes get the channel output); ``sensory_limit`` saturates s to
    S tanh(s / S) in every run (None: no saturation, the paper's Eq. 2); ``carrier`` is "imu" (Eq. 3),
    "imu-magnitude" (its IMU term's size, signed by the gain) or "command" (s = the gain, a baseline
    without the IMU; docs/cpg.md); ``sensory_entry`` is where s enters, "state" (Eq. 2, the paper's) or
    "amplitude" (it scales the hinges' targets, one side of the channel per sign: docs/cpg.md).
    ``body`` is the fixed body every individual has instead of the one its GRN grows (brains evolved on
    a fixed body): a standard body's name (``morphevo bodies``) or a body's JSON form
    (``morphevo.body.io``, kept canonical; ``load_settings`` reads a body file named in the TOML), None
    for bodies and brains evolved together. ``initial_bodies`` (standard bodies' names or bodies' JSON
    forms, as ``body``) makes the body genotype a module tree (``morphevo.genome.tree``) that starts as
    one of them, drawn uniformly per random genome, and evolves by adding, removing and turning modules
    instead of being grown by the GRN; None: the GRN's bodies, the paper's.
    ``initial_population`` names an
    experiment in the same store whose final populations start this one's repetitions instead of random
    genomes (``morphevo.evolve.initial``; None: random genomes, the paper's).
    """

    name: str
    population_size: int
    offspring_size: int
    generations: int
    repetitions: int
    tournament_size: int = 4
    crossover_probability: float = 1.0
    mutation_probability: float = 0.9
    body_mutation_probability: float = 1.0
    elitism: bool = True
    physics: str = "paper"
    duration: float = 30.0
    dynamics: str = "continuous"
    fitness: str = "displacement"
    fitness_gain: float = DEFAULT_GAIN
    fitness_input_hinge: int = 0
    fitness_replicates: int = 1
    fitness_statistic: str | float = "mean"
    fitness_evaluations: int = 1
    fitness_threshold: float = 0.0
    fitness_targets: int = DEFAULT_TARGETS
    fitness_distance: float = DEFAULT_TARGET_DISTANCE
    fitness_walk: float = 0.0
    fitness_ordering: float = 0.0
    fitness_ordering_form: str = "ordered"
    channel: str = "paper"
    sensory_limit: float | None = None
    carrier: str = "imu"
    sensory_entry: str = "state"
    body: str | dict[str, Any] | None = None
    initial_bodies: tuple[str | dict[str, Any], ...] | None = None
    initial_population: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise MorphevoError(
                f"name {self.name!r} must be 1-100 letters, digits or '_.+-', starting with a letter or digit"
            )
        for key, maximum in _MAXIMA.items():
            check_count(key, getattr(self, key), maximum)
        if self.population_size < 2:
            raise MorphevoError("population_size must be >= 2 (each child has two distinct parents)")
        living = self.repetitions * (self.population_size + self.offspring_size)
        check_at_most("repetitions x (population_size + offspring_size)", living, MAX_LIVING_INDIVIDUALS)
        evaluations = self.repetitions * self.evaluations_until(self.generations)
        check_at_most("evaluations (repetitions x (mu + generations x lambda))", evaluations, MAX_EVALUATIONS)
        for key in ("crossover_probability", "mutation_probability", "body_mutation_probability"):
            value = _number(key, getattr(self, key))
            if not 0.0 <= value <= 1.0:
                raise MorphevoError(f"{key} must be in [0, 1], not {value}")
            object.__setattr__(self, key, value)
        if not isinstance(self.elitism, bool):
            raise MorphevoError(f"elitism must be true or false, not {self.elitism!r}")
        duration = check_duration(self.duration)
        periods = duration * SAMPLE_RATE
        if periods < 1 - 1e-9 or abs(periods - round(periods)) > 1e-6:
            period = 1 / SAMPLE_RATE
            raise MorphevoError(f"duration must be a positive multiple of {period:g} s, not {duration}")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "physics", recorded_physics(self.physics))
        check_dynamics(self.dynamics)
        if not isinstance(self.channel, str) or self.channel not in CHANNELS:
            raise MorphevoError(f"unknown channel {self.channel!r} (channel: {', '.join(CHANNELS)})")
        check_entry(self.sensory_entry)
        if self.body is not None:
            object.__setattr__(self, "body", fixed_body(self.body))
            if self.body_mutation_probability != 1.0:
                raise MorphevoError(
                    f"body_mutation_probability = {self.body_mutation_probability!r}: the body is fixed "
                    "(body), there is no body to mutate"
                )
        if self.initial_bodies is not None:
            object.__setattr__(self, "initial_bodies", self._check_initial_bodies())
        if self.initial_population is not None and (
            not isinstance(self.initial_population, str) or not _NAME.match(self.initial_population)
        ):
            raise MorphevoError(f"initial_population {self.initial_population!r} is not an experiment name")
        if self.initial_population == self.name:
            raise MorphevoError(f"initial_population: experiment {self.name!r} cannot start from itself")
        self._check_fitness()

    def _check_initial_bodies(self) -> tuple[str | dict[str, Any], ...]:
        bodies = self.initial_bodies
        if isinstance(bodies, str | dict) or not isinstance(bodies, list | tuple) or not bodies:
            raise MorphevoError("initial_bodies must be a non-empty list of bodies (names or files)")
        check_at_most("initial_bodies", len(bodies), MAX_INITIAL_BODIES)
        for other in ("body", "initial_population"):
            if getattr(self, other) is not None:
                raise MorphevoError(f"initial_bodies and {other} exclude each other: set one")
        try:
            return tuple(fixed_body(body) for body in bodies)
        except MorphevoError as exc:
            raise MorphevoError(f"initial_bodies: {exc}") from None

    def _check_fitness(self) -> None:
        fitness = self.fitness_function(seed=0)
        for key, value in (
            ("fitness_gain", fitness.gain),
            ("fitness_statistic", fitness.statistic),
            ("fitness_threshold", fitness.threshold),
            ("fitness_distance", fitness.distance),
            ("fitness_walk", fitness.walk),
            ("fitness_ordering", fitness.ordering),
            ("sensory_limit", fitness.sensory_limit),
        ):
            object.__setattr__(self, key, value)
        steering = (("fitness_gain", DEFAULT_GAIN), ("fitness_input_hinge", 0))
        walk = ("fitness_walk", 0)
        unused = {
            "displacement": (*steering, ("fitness_threshold", 0), *_TARGETED, walk),
            "steerable": (*_TARGETED, walk),
            "targeted": (("fitness_threshold", 0), walk),
            "arrival": (("fitness_threshold", 0), ("fitness_distance", DEFAULT_TARGET_DISTANCE)),
        }[fitness.kind]
        named = [
            f"{key} = {getattr(self, key)!r}" for key, default in unused if getattr(self, key) != default
        ]
        if named:
            raise MorphevoError(f'{", ".join(named)}: not a setting of fitness "{fitness.kind}"')
        shortest, why = _SHORTEST.get(fitness.kind, (0.0, ""))
        if fitness.ordering:
            shortest, why = (
                2 * MIN_STEERABLE_DURATION,
                "its ordering runs of half of it need two course windows",
            )
        if self.duration < shortest:
            raise MorphevoError(
                f'fitness "{fitness.kind}" needs a duration of at least {shortest:g} s ({why}), not '
                f"{self.duration:g}"
            )

    def fitness_function(self, seed: int) -> Fitness:
        """How each individual of an experiment of ``seed`` is scored (``morphevo.evolve.fitness``)."""
        return Fitness(
            self.fitness,
            self.fitness_gain,
            self.fitness_input_hinge,
            self.fitness_replicates,
            self.fitness_statistic,
            seed,
            self.fitness_threshold,
            self.fitness_targets,
            self.fitness_distance,
            self.sensory_limit,
            self.carrier,
            sensory_entry=self.sensory_entry,
            walk=self.fitness_walk,
            ordering=self.fitness_ordering,
            ordering_form=self.fitness_ordering_form,
        )

    def develop(self, genome: dict[str, Any], dynamics: str | None = None) -> tuple[Body, CpgBrain]:
        """An individual's phenotype in this experiment: its genome (``morphevo.genome.serialize`` form)
        developed on the experiment's body (the fixed ``body``, or the one its GRN grows), its CPG in
        ``dynamics`` (None: the experiment's) with the experiment's ``sensory_limit``, ``carrier`` and
        ``sensory_entry``."""
        body, brain = develop_genome(genome, dynamics or self.dynamics, self.body)
        return body, self.fitness_function(seed=0).sensing(brain)

    @property
    def simulated_seconds_per_evaluation(self) -> float:
        """Simulated seconds one individual costs: ``duration`` x the fitness's runs (gains x replicates;
        under ``arrival`` the zero-gain runs of half of it beside, ``Fitness.simulated_seconds``)."""
        return self.fitness_function(seed=0).simulated_seconds(self.duration)

    def evaluations_until(self, generation: int) -> int:
        """Individuals one repetition has evaluated once ``generation`` is committed (0: the first)."""
        return self.population_size + generation * self.offspring_size

    def rescores_at_most(self, generation: int) -> int:
        """The most re-scores (``fitness_evaluations``) one repetition has run once ``generation`` is
        committed: each generation g >= 1 re-scores at most the ``population_size`` survivors of g - 1,
        and each individual born before g at most M - 1 times."""
        if generation < 1:
            return 0
        extra = self.fitness_evaluations - 1
        return min(generation * self.population_size, self.evaluations_until(generation - 1) * extra)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain JSON-able data (what the store keeps)."""
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> EvolutionSettings:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, data: Any, source: str = "settings") -> EvolutionSettings:
        """Validated settings from a mapping; a ``MorphevoError`` names ``source`` and the bad key."""
        if not isinstance(data, dict):
            raise MorphevoError(f"{source}: settings must be a table of keys, not {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise MorphevoError(f"{source}: unknown setting(s) {unknown} (known: {sorted(fields)})")
        missing = [key for key, f in fields.items() if key not in data and f.default is dataclasses.MISSING]
        if missing:
            raise MorphevoError(f"{source}: missing setting(s) {missing}")
        try:
            return cls(**data)
        except MorphevoError as exc:
            raise MorphevoError(f"{source}: {exc}") from None


#: The targeted fitness's own settings and their defaults.
_TARGETED = (("fitness_targets", DEFAULT_TARGETS), ("fitness_distance", DEFAULT_TARGET_DISTANCE))
#: The shortest evaluation a steering fitness can score, and why.
_SHORTEST = {
    "steerable": (MIN_STEERABLE_DURATION, "two windows of the course turning rate"),
    "targeted": (MIN_TARGETED_DURATION, "a course to steer by"),
    "arrival": (2 * MIN_TARGETED_DURATION, "a zero-gain run of half of it, then a course to steer by"),
}


def fixed_body(body: Any) -> str | dict[str, Any]:
    """A fixed body setting checked: a standard body's name, or a body's JSON form (canonical, with at
    least one hinge: a body without one gives a brain nothing to move)."""
    if isinstance(body, str):
        if body not in standard_body_names():
            raise MorphevoError(
                f"body {body!r} is not a standard body ({', '.join(standard_body_names())}) nor a body file"
            )
        return body
    if not isinstance(body, dict):
        raise MorphevoError(f"body must be a standard body's name or a body, not {type(body).__name__}")
    try:
        checked = body_from_dict(body)
    except MorphevoError as exc:
        raise MorphevoError(f"body: {exc}") from None
    if not checked.hinges:
        raise MorphevoError("body: it has no active hinge, so a brain has nothing to move")
    return body_to_dict(checked)


def describe_body(body: str | dict[str, Any] | None) -> str:
    """The fixed body in a few words: its name (quoted), or the size of a body given whole."""
    if body is None or isinstance(body, str):
        return repr(body)
    developed = body_from_dict(body)
    return f"a body of {developed.num_modules} modules, {len(developed.hinges)} hinges"


def describe_bodies(bodies: tuple[str | dict[str, Any], ...] | None) -> str:
    """``initial_bodies`` in a few words (``describe_body`` of each)."""
    return "None" if bodies is None else f"[{', '.join(map(describe_body, bodies))}]"


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MorphevoError(f"{key} must be a finite number, not {value!r}")
    return float(value)


def load_settings(path: str | Path) -> EvolutionSettings:
    """Settings from a TOML file; an unreadable, malformed or invalid file raises ``MorphevoError``. A
    ``body`` or ``initial_bodies`` entry that is not a standard body's name is a file (body, genome or
    phenotype; relative to the settings file's folder) whose body is kept whole."""
    data = read_toml(path, "settings")
    folder = Path(path).parent
    if isinstance(data.get("body"), str):
        data["body"] = read_body(data["body"], folder, f"{path}: body")
    if isinstance(data.get("initial_bodies"), list):
        data["initial_bodies"] = [
            read_body(body, folder, f"{path}: initial_bodies") if isinstance(body, str) else body
            for body in data["initial_bodies"]
        ]
    return EvolutionSettings.from_dict(data, source=str(path))


def read_body(spec: str, folder: str | Path = ".", source: str = "body") -> str | dict[str, Any]:
    """A fixed body setting from ``spec``: a standard body's name as it is, else the body of the body,
    genome or phenotype file at ``spec`` (relative to ``folder``) in its JSON form."""
    path = Path(folder) / spec
    if spec in standard_body_names() and not path.exists():
        return spec
    try:
        body, _ = load_phenotype(str(path))
    except MorphevoError as exc:
        raise MorphevoError(f"{source}: {exc}") from None
    return body_to_dict(body)


def preset(name: str) -> EvolutionSettings:
    """The shipped preset ``name`` (one of ``PRESET_NAMES``)."""
    if name not in PRESET_NAMES:
        raise MorphevoError(f"unknown preset {name!r} (presets: {', '.join(PRESET_NAMES)})")
    resource = _PRESETS / f"{name}.toml"
    return EvolutionSettings.from_dict(tomllib.loads(resource.read_text(encoding="utf-8")), f"preset {name}")
