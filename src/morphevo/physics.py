"""Physics settings of one evaluation (docs/paper-notes.md section 5): integrator, timestep, solver,
control and sample rates.

``paper`` is the reference: MuJoCo's RK4 at 1 ms with MuJoCo's default constraint solver. ``default`` is
what evaluations use unless told otherwise: RK4 at 6.25 ms (8 steps per control tick), the fastest
candidate that passed both population-level tests against ``paper`` (perturbation ensembles and
evolution outcomes, docs/physics.md), 5.1x cheaper per evaluation.
Besides a preset's name, every function that takes a physics accepts a spec, ``INTEGRATOR@MSms`` with
optional solver settings, e.g. ``implicitfast@2ms`` or ``implicitfast@2ms,iterations=3``
(``PhysicsSettings.spec`` writes it, ``physics_settings`` reads it). Experiments and steering runs
record ``recorded_physics`` of theirs: ``paper`` or a spec, never the moving name ``default``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from morphevo.errors import MorphevoError
from morphevo.limits import MAX_SOLVER_ITERATIONS, MIN_TIMESTEP, check_count, check_number

#: The controller is called at 20 Hz (docs/paper-notes.md section 5).
CONTROL_RATE = 20.0
#: The trajectory is sampled at 5 Hz, t = 0 and the end included.
SAMPLE_RATE = 5.0
#: Control ticks between two trajectory samples.
TICKS_PER_SAMPLE = round(CONTROL_RATE / SAMPLE_RATE)
#: Gravity along z, m/s^2.
GRAVITY = -9.81
#: MuJoCo integrators by their MJCF name.
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: MuJoCo's own defaults of the constraint solver's settings (the paper's model uses them).
SOLVER_ITERATIONS = 100
SOLVER_TOLERANCE = 1e-8


@dataclass(frozen=True)
class PhysicsSettings:
    """How MuJoCo integrates: ``integrator`` (an MJCF name), ``timestep`` in seconds, and the constraint
    solver's ``iterations`` (its most per step) and ``tolerance`` (MJCF ``option`` attributes of those
    names).

    The control period (1 / ``CONTROL_RATE``) must be a whole number of timesteps (the timestep is kept
    as exactly the period over that number).
    """

    integrator: str = "RK4"
    timestep: float = 0.001
    iterations: int = SOLVER_ITERATIONS
    tolerance: float = SOLVER_TOLERANCE

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise MorphevoError(f"unknown integrator {self.integrator!r} (one of {', '.join(INTEGRATORS)})")
        check_number("timestep", self.timestep, MIN_TIMESTEP, 1.0 / CONTROL_RATE, " s")
        steps = 1.0 / (CONTROL_RATE * self.timestep)
        if abs(steps - round(steps)) > 1e-9 * steps:
            raise MorphevoError(
                f"timestep {self.timestep} s does not divide the control period {1 / CONTROL_RATE} s"
            )
        object.__setattr__(self, "timestep", 1.0 / (CONTROL_RATE * round(steps)))  # exactly 1 / rate / steps
        check_count("solver iterations", self.iterations, MAX_SOLVER_ITERATIONS)
        check_number("solver tolerance", self.tolerance, 0.0, math.inf)

    @property
    def steps_per_tick(self) -> int:
        """Physics steps between two control ticks."""
        return round(1.0 / (CONTROL_RATE * self.timestep))

    @property
    def solver_options(self) -> dict[str, str]:
        """The solver's MJCF ``option`` attributes that differ from MuJoCo's defaults."""
        options = {}
        if self.iterations != SOLVER_ITERATIONS:
            options["iterations"] = str(self.iterations)
        if self.tolerance != SOLVER_TOLERANCE:
            options["tolerance"] = repr(float(self.tolerance))
        return options

    @property
    def spec(self) -> str:
        """The settings as text ``physics_settings`` reads back, e.g. ``implicitfast@2ms,iterations=3``."""
        text = f"{self.integrator}@{self.timestep * 1000:.9g}ms"
        return ",".join([text, *(f"{key}={value}" for key, value in self.solver_options.items())])


PHYSICS_PRESETS: dict[str, PhysicsSettings] = {
    "paper": PhysicsSettings("RK4", 0.001),
    "default": PhysicsSettings("RK4", 0.00625),
}


def parse_spec(text: str) -> PhysicsSettings:
    """``INTEGRATOR@MSms[,iterations=N][,tolerance=X]`` (``PhysicsSettings.spec``) as settings."""
    head, *options = text.split(",")
    integrator, at, ms = head.partition("@")
    if not at or not ms.endswith("ms"):
        raise MorphevoError(f"physics {text!r} is neither a preset nor INTEGRATOR@MSms (e.g. RK4@1ms)")
    values: dict[str, int | float] = {}
    for option in options:
        key, _, value = option.partition("=")
        try:
            values[key] = {"iterations": int, "tolerance": float}[key](value)
        except KeyError:
            raise MorphevoError(f"physics {text!r}: unknown option {key!r} (iterations, tolerance)") from None
        except ValueError:
            raise MorphevoError(f"physics {text!r}: {key} {value!r} is not a number") from None
    try:
        timestep = float(ms.removesuffix("ms")) / 1000
    except ValueError:
        raise MorphevoError(f"physics {text!r}: timestep {ms!r} is not a number of ms") from None
    return PhysicsSettings(integrator, timestep, **values)


def physics_settings(physics: str | PhysicsSettings) -> PhysicsSettings:
    """The settings themselves, the preset of that name, or a spec (``parse_spec``); else a
    ``MorphevoError`` naming the presets."""
    if isinstance(physics, PhysicsSettings):
        return physics
    if isinstance(physics, str) and physics in PHYSICS_PRESETS:
        return PHYSICS_PRESETS[physics]
    if isinstance(physics, str) and "@" in physics:
        return parse_spec(physics)
    names = ", ".join(PHYSICS_PRESETS)
    raise MorphevoError(f"unknown physics preset {physics!r} (presets: {names}; or INTEGRATOR@MSms)")


def recorded_physics(physics: str) -> str:
    """What a run records of the physics it ran: ``paper`` (fixed for good), else the spec, so that a
    record made under ``default`` still says what it was after ``default`` moves."""
    return "paper" if physics == "paper" else physics_settings(physics).spec
