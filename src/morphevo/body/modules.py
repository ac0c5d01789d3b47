"""The three RoboGen v2 module kinds (docs/paper-notes.md section 1): Core, Brick, ActiveHinge.

Modules are plain data: a kind, a rotation about the attachment axis (degrees, a multiple of 90)
and the children attached to its faces. All lengths in metres, masses in kilograms.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import ClassVar


class Face(enum.Enum):
    """An attachment face. The value is its direction, radians about the vertical, in the module's frame."""

    FRONT = 0.0
    BACK = math.pi
    RIGHT = math.pi / 2
    LEFT = 3 * math.pi / 2

    @property
    def key(self) -> str:
        """The face's name in body files: ``front``, ``back``, ``right``, ``left``."""
        return self.name.lower()


#: Depth-first order of faces (docs/paper-notes.md section 4): FRONT, BACK, RIGHT, LEFT.
FACE_ORDER: tuple[Face, ...] = (Face.FRONT, Face.BACK, Face.RIGHT, Face.LEFT)

# Core (docs/paper-notes.md section 1).
CORE_SIZE = 0.15
CORE_FRAME_MASS = 0.9783
BATTERY_MASS = 0.39201
CORE_MASS = CORE_FRAME_MASS + BATTERY_MASS

# Brick.
BRICK_SIZE = 0.075
BRICK_MASS = 0.05864

# Active hinge: frame, two servo boxes, offsets, joint limits and servo gains.
HINGE_FRAME_SIZE = (0.018, 0.052, 0.0165891)
HINGE_FRAME_MASS = 0.01144
HINGE_FRAME_OFFSET = 0.04495
HINGE_SERVO1_SIZE = (0.05125, 0.0512, 0.020)
HINGE_SERVO1_MASS = 0.058
HINGE_SERVO2_SIZE = (0.002, 0.052, 0.052)
HINGE_SERVO2_MASS = 0.025
HINGE_SERVO_OFFSET = 0.0239
HINGE_JOINT_OFFSET = 0.0119
HINGE_CHILD_OFFSET = 0.05125 / 2 + 0.002 + 0.01
HINGE_MASS = HINGE_FRAME_MASS + HINGE_SERVO1_MASS + HINGE_SERVO2_MASS
HINGE_RANGE = 1.047197551
HINGE_EFFORT = 0.948013269
HINGE_VELOCITY = 6.338968228
HINGE_ARMATURE = 0.002
#: The v2 static and dynamic friction: sliding friction of the robot's boxes in the MuJoCo model.
HINGE_FRICTION = 1.0
SERVO_KP = 5.0
SERVO_KV = 0.05


@dataclass(eq=True)
class Module:
    """A module with its children by face; ``rotation`` in degrees about its attachment axis."""

    rotation: int = 0
    children: dict[Face, Module] = field(default_factory=dict)

    #: Faces that may carry a child; subclasses set it.
    FACES: ClassVar[tuple[Face, ...]] = ()
    #: The kind's name in body files.
    KIND: ClassVar[str] = ""
    #: Total mass of the module.
    MASS: ClassVar[float] = 0.0
    #: Colour (r, g, b) in drawings and renders.
    COLOR: ClassVar[tuple[float, float, float]] = (0.5, 0.5, 0.5)


@dataclass(eq=True)
class Core(Module):
    """The core: a 0.15 m cube with the IMU; four faces; 3 x 3 grid cells."""

    FACES = (Face.FRONT, Face.BACK, Face.RIGHT, Face.LEFT)
    KIND = "core"
    MASS = CORE_MASS
    COLOR = (0.86, 0.24, 0.2)


@dataclass(eq=True)
class Brick(Module):
    """A passive 0.075 m cube; children on FRONT, RIGHT, LEFT (its parent is at BACK)."""

    FACES = (Face.FRONT, Face.RIGHT, Face.LEFT)
    KIND = "brick"
    MASS = BRICK_MASS
    COLOR = (0.22, 0.45, 0.8)


@dataclass(eq=True)
class ActiveHinge(Module):
    """A servo-driven revolute joint; one child on FRONT."""

    FACES = (Face.FRONT,)
    KIND = "hinge"
    MASS = HINGE_MASS
    COLOR = (0.95, 0.75, 0.2)


MODULE_KINDS: dict[str, type[Module]] = {cls.KIND: cls for cls in (Core, Brick, ActiveHinge)}
