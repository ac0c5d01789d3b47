"""The contract between a brain and the simulator.

A *brain* is pure data (weights, parameters); ``brain.controller()`` makes a fresh *controller*, the
brain's running state for one simulation. The simulator calls ``controller.control(sensors, dt)`` at
the control rate (20 Hz) and applies the returned hinge targets until the next tick. A controller may
also offer ``plan(ticks, dt)``: the targets of all ticks at once (``(targets, error or None)``) when
they do not depend on the sensors, else None; the simulator then runs open loop (``sim.simulate``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Sensors:
    """What the controller sees at one control tick.

    ``accelerometer``: (3,) specific force of the core IMU in the core frame, m/s^2, gravity included
    (at rest on the ground it reads about (0, 0, +9.81)). ``gyro``: (3,) angular velocity in the core
    frame, rad/s. ``orientation``: (4,) unit quaternion (w, x, y, z) of the core in the world.
    ``hinge_positions``: (n_hinges,) joint angles in rad, in the body's depth-first hinge order.
    ``position``: (3,) the core's position in the world at the tick, m.
    """

    t: float
    accelerometer: np.ndarray
    gyro: np.ndarray
    orientation: np.ndarray
    hinge_positions: np.ndarray
    position: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """A brain's running state in one simulation."""

    def control(self, sensors: Sensors, dt: float) -> np.ndarray:
        """Advance the state by ``dt`` seconds and return the hinge targets, (n_hinges,) rad.

        Raises ``morphevo.errors.EvaluationError`` when the state blows up.
        """
        ...

    @property
    def sensory_value(self) -> float:
        """The sensory value s used at the last tick (paper Eq. 3); NaN for a controller without one."""
        ...


@runtime_checkable
class Brain(Protocol):
    """Pure data that makes a fresh controller per simulation, so runs never share state."""

    @property
    def num_hinges(self) -> int:
        """How many hinges the brain drives."""
        ...

    def controller(self) -> Controller:
        """A new controller in the brain's initial state."""
        ...
