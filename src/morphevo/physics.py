"""Physics settings of one evaluation (paper-notes section 5): integrator, timestep, control and sample rates.

``paper`` is the reference: MuJoCo's RK4 at 1 ms. ``default`` is what evaluations use unless told
otherwise; it equals ``paper`` for now.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from morphevo.errors import MorphevoError

#: The controller is called at 20 Hz (paper-notes section 5).
CONTROL_RATE = 20.0
#: The trajectory is sampled at 5 Hz, t = 0 and the end included.
SAMPLE_RATE = 5.0
#: Control ticks between two trajectory samples.
TICKS_PER_SAMPLE = round(CONTROL_RATE / SAMPLE_RATE)
#: Gravity along z, m/s^2.
GRAVITY = -9.81
#: MuJoCo integrators by their MJCF name.
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")


@dataclass(frozen=True)
class PhysicsSettings:
    """How MuJoCo integrates: ``integrator`` (an MJCF name) and ``timestep`` in seconds.

    The control period (1 / ``CONTROL_RATE``) must be a whole number of timesteps.
    """

    integrator: str = "RK4"
    timestep: float = 0.001

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise MorphevoError(f"unknown integrator {self.integrator!r} (one of {', '.join(INTEGRATORS)})")
        if not (math.isfinite(self.timestep) and self.timestep > 0):
            raise MorphevoError(f"timestep must be a finite number > 0, not {self.timestep!r}")
        steps = 1.0 / (CONTROL_RATE * self.timestep)
        if abs(steps - round(steps)) > 1e-9 * steps:
            raise MorphevoError(
                f"timestep {self.timestep} s does not divide the control period {1 / CONTROL_RATE} s"
            )

    @property
    def steps_per_tick(self) -> int:
        """Physics steps between two control ticks."""
        return round(1.0 / (CONTROL_RATE * self.timestep))


PHYSICS_PRESETS: dict[str, PhysicsSettings] = {
    "paper": PhysicsSettings("RK4", 0.001),
    "default": PhysicsSettings("RK4", 0.001),
}


def physics_settings(name_or_settings: str | PhysicsSettings) -> PhysicsSettings:
    """The settings themselves, or the preset of that name (``MorphevoError`` naming the presets)."""
    if isinstance(name_or_settings, PhysicsSettings):
        return name_or_settings
    try:
        return PHYSICS_PRESETS[name_or_settings]
    except (KeyError, TypeError):
        names = ", ".join(PHYSICS_PRESETS)
        raise MorphevoError(f"unknown physics preset {name_or_settings!r} (presets: {names})") from None
