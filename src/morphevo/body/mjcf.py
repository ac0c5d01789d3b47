"""Body -> MuJoCo model (MJCF): the v2 box geometry, one position servo per hinge, the core's IMU, the floor.

Geometry (docs/paper-notes.md section 1), along a module's x axis from its attachment point on the parent's
face: the core is a 0.15 m cube (children attach 0.075 from its centre); a brick a 0.075 m cube centred at
0.0375 (children attach 0.0375 from its centre). A hinge's frame box is centred at 0.009 and belongs
to the parent's rigid body; its servo side is a rigid body of its own with origin at
``frame_offset / 2 + servo_offset`` = 0.046375, carrying servo box 1 (centred on that origin) and servo
box 2 (``0.05125 / 2 + 0.001`` beyond it); the joint sits at ``frame_offset / 2 + joint_offset`` =
0.034375 with its axis along the hinge's local y, and the child attaches ``child_offset`` beyond the
servo origin (0.084 from the hinge's attachment point). A hinge whose local y is horizontal lifts,
one whose local y is vertical swings in the plane (``Placement.bends_in_plane``).

The servo is MuJoCo's position actuator (kp 5.0, kv 0.05), its target and force clamped to the hinge's
range and effort; the servo's velocity limit has no MuJoCo counterpart and is not modelled. The hinge's
friction 1.0 is the sliding friction of the robot's boxes (the v2 static and dynamic friction): as a dry
joint friction of 1 N m it would exceed the servo's effort of 0.948 N m and the hinge could not move.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from morphevo.body.body import Body
from morphevo.body.modules import (
    BRICK_MASS,
    BRICK_SIZE,
    CORE_MASS,
    CORE_SIZE,
    HINGE_ARMATURE,
    HINGE_CHILD_OFFSET,
    HINGE_EFFORT,
    HINGE_FRAME_MASS,
    HINGE_FRAME_OFFSET,
    HINGE_FRAME_SIZE,
    HINGE_FRICTION,
    HINGE_JOINT_OFFSET,
    HINGE_RANGE,
    HINGE_SERVO1_MASS,
    HINGE_SERVO1_SIZE,
    HINGE_SERVO2_MASS,
    HINGE_SERVO2_SIZE,
    HINGE_SERVO_OFFSET,
    SERVO_KP,
    SERVO_KV,
    ActiveHinge,
    Brick,
    Core,
    Module,
)
from morphevo.errors import MorphevoError
from morphevo.limits import MAX_PICTURE_SIZE
from morphevo.physics import GRAVITY, PhysicsSettings, physics_settings

#: Along a hinge's x axis from its attachment point: the servo body's origin, the joint, the child.
HINGE_SERVO_POSITION = HINGE_FRAME_OFFSET / 2 + HINGE_SERVO_OFFSET
HINGE_JOINT_POSITION = HINGE_FRAME_OFFSET / 2 + HINGE_JOINT_OFFSET
HINGE_CHILD_POSITION = HINGE_SERVO_POSITION + HINGE_CHILD_OFFSET
#: Servo box 2's centre relative to the servo body's origin.
HINGE_SERVO2_POSITION = HINGE_SERVO1_SIZE[0] / 2 + HINGE_SERVO2_SIZE[0] / 2

#: The floor: a 20 x 20 m plane.
FLOOR_SIZE = 20.0
#: Names in the model of the core's IMU site and its three sensors (read in this order from sensordata).
IMU_SITE = "imu"
IMU_SENSORS = ("imu_accelerometer", "imu_gyro", "imu_orientation")


@dataclass(frozen=True)
class Part:
    """One box of a module at rest, in the core's frame (z up, the core's centre at the origin).

    ``box``: ``core``, ``brick``, or a hinge's ``frame``, ``servo1``, ``servo2``. ``rigid_body`` is the
    placement index of the rigid body that carries it: 0 for the core's, a hinge's index for that hinge's
    servo side. ``rotation`` (3, 3) integer, its columns the box's own axes; ``size`` the full edge
    lengths along them.
    """

    name: str
    box: str
    placement: int
    rigid_body: int
    center: np.ndarray
    rotation: np.ndarray
    size: tuple[float, float, float]
    mass: float

    @property
    def half_extent(self) -> np.ndarray:
        """(3,) half edge lengths along the core's axes."""
        return np.abs(self.rotation) @ np.asarray(self.size) / 2


@dataclass(frozen=True)
class RigidBody:
    """The core's rigid body (``placement`` 0) or a hinge's servo side, at rest in the core's frame.

    ``parent``: the placement index of the rigid body it hangs from (``None`` for the core);
    ``origin`` (3,), ``rotation`` (3, 3) integer; for a hinge, its joint's ``joint_position`` (3,) and
    ``joint_axis`` (3,) integer unit vector.
    """

    placement: int
    parent: int | None
    origin: np.ndarray
    rotation: np.ndarray
    joint_position: np.ndarray | None = None
    joint_axis: np.ndarray | None = None

    @property
    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(origin, rotation)."""
        return self.origin, self.rotation


@dataclass(frozen=True)
class Layout:
    """Every box and rigid body of a body at rest (all hinges at 0), in the core's frame.

    ``bodies`` in depth-first order, the core's first, then one per hinge in the body's hinge order.
    """

    parts: tuple[Part, ...]
    bodies: tuple[RigidBody, ...]

    @property
    def lowest(self) -> float:
        """The lowest z of any box."""
        return min(float(p.center[2] - p.half_extent[2]) for p in self.parts)


#: How far beyond a module's anchor (the core's or a brick's centre, a hinge's attachment point) its
#: children attach, along the child's x axis.
_REACH: dict[type[Module], float] = {
    Core: CORE_SIZE / 2,
    Brick: BRICK_SIZE / 2,
    ActiveHinge: HINGE_CHILD_POSITION,
}


def layout(body: Body) -> Layout:
    """Place every box of the v2 modules, walking the body's placements in depth-first order."""
    identity = np.eye(3, dtype=np.int64)
    anchor: dict[int, np.ndarray] = {0: np.zeros(3)}
    carrier: dict[int, int] = {0: 0}
    parts = [Part("core", "core", 0, 0, np.zeros(3), identity, (CORE_SIZE,) * 3, CORE_MASS)]
    bodies = [RigidBody(0, None, np.zeros(3), identity)]
    for p in body.placements[1:]:
        parent = body.placements[p.parent]
        x = p.orientation[:, 0]
        slot = anchor[p.parent] + _REACH[type(parent.module)] * x
        on_parent = carrier[p.parent]
        if isinstance(p.module, Brick):
            anchor[p.index] = slot + x * BRICK_SIZE / 2
            carrier[p.index] = on_parent
            center, size = anchor[p.index], (BRICK_SIZE,) * 3
            parts.append(Part(p.path, "brick", p.index, on_parent, center, p.orientation, size, BRICK_MASS))
            continue
        servo = slot + x * HINGE_SERVO_POSITION
        anchor[p.index] = slot
        carrier[p.index] = p.index
        joint = slot + x * HINGE_JOINT_POSITION
        bodies.append(RigidBody(p.index, on_parent, servo, p.orientation, joint, p.orientation[:, 1]))
        boxes = (
            ("frame", on_parent, slot + x * HINGE_FRAME_SIZE[0] / 2, HINGE_FRAME_SIZE, HINGE_FRAME_MASS),
            ("servo1", p.index, servo, HINGE_SERVO1_SIZE, HINGE_SERVO1_MASS),
            ("servo2", p.index, servo + x * HINGE_SERVO2_POSITION, HINGE_SERVO2_SIZE, HINGE_SERVO2_MASS),
        )
        parts.extend(
            Part(f"{p.path}:{box}", box, p.index, rigid, center, p.orientation, size, mass)
            for box, rigid, center, size, mass in boxes
        )
    return Layout(tuple(parts), tuple(bodies))


def _vec(values: np.ndarray | tuple[float, ...]) -> str:
    """Numbers for an MJCF attribute, 9 significant digits, no negative zero."""
    return " ".join(f"{float(v) + 0.0:.9g}" for v in values)


def _place(element: ET.Element, frame: tuple[np.ndarray, np.ndarray], position, rotation) -> None:
    """Set ``pos`` (and ``xyaxes`` unless aligned) of an element relative to its rigid body's frame."""
    origin, axes = frame
    element.set("pos", _vec(axes.T @ (position - origin)))
    local = axes.T @ rotation
    if not np.array_equal(local, np.eye(3)):
        element.set("xyaxes", _vec(np.concatenate([local[:, 0], local[:, 1]])))


def _rgba(module: Module) -> str:
    return _vec((*module.COLOR, 1.0))


def _scene(settings: PhysicsSettings) -> tuple[ET.Element, ET.Element]:
    """The MJCF root with options, lights, the offscreen buffer and the floor; returns (root, worldbody)."""
    root = ET.Element("mujoco", model="morphevo")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=f"{settings.timestep:.9g}",
        integrator=settings.integrator,
        gravity=f"0 0 {GRAVITY}",
        **settings.solver_options,
    )
    visual = ET.SubElement(root, "visual")
    width, height = MAX_PICTURE_SIZE  # the largest image the model can render offscreen
    ET.SubElement(visual, "global", offwidth=str(width), offheight=str(height))
    ET.SubElement(visual, "headlight", ambient="0.25 0.25 0.25", diffuse="0.35 0.35 0.35", specular="0 0 0")
    asset = ET.SubElement(root, "asset")
    checker = {
        "builtin": "checker",
        "rgb1": "0.63 0.66 0.7",
        "rgb2": "0.5 0.53 0.58",
        "width": "256",
        "height": "256",
    }
    ET.SubElement(asset, "texture", name="floor", type="2d", **checker)
    ET.SubElement(asset, "material", name="floor", texture="floor", texrepeat="2 2", texuniform="true")
    world = ET.SubElement(root, "worldbody")
    sun = {"pos": "1 -1 4", "dir": "-0.25 0.25 -1", "directional": "true", "diffuse": "0.55 0.55 0.55"}
    ET.SubElement(world, "light", name="sun", **sun)
    half = FLOOR_SIZE / 2
    ET.SubElement(world, "geom", name="floor", type="plane", size=f"{half:g} {half:g} 0.05", material="floor")
    return root, world


def _servos_and_imu(root: ET.Element, body: Body) -> None:
    """One position servo per hinge (in the body's hinge order) and the core's three IMU sensors."""
    actuator = ET.SubElement(root, "actuator")
    for h in body.hinges:
        ET.SubElement(
            actuator,
            "position",
            name=h.path,
            joint=h.path,
            kp=f"{SERVO_KP:g}",
            kv=f"{SERVO_KV:g}",
            ctrlrange=f"{-HINGE_RANGE:.10g} {HINGE_RANGE:.10g}",
            forcerange=f"{-HINGE_EFFORT:.10g} {HINGE_EFFORT:.10g}",
        )
    sensor = ET.SubElement(root, "sensor")
    accelerometer, gyro, orientation = IMU_SENSORS
    ET.SubElement(sensor, "accelerometer", name=accelerometer, site=IMU_SITE)
    ET.SubElement(sensor, "gyro", name=gyro, site=IMU_SITE)
    ET.SubElement(sensor, "framequat", name=orientation, objtype="site", objname=IMU_SITE)


def build_mjcf(body: Body, physics: str | PhysicsSettings = "paper") -> str:
    """MJCF text: the body on a flat 20 x 20 m floor, its core above the origin, its lowest point at z = 0."""
    lay = layout(body)
    root, world = _scene(physics_settings(physics))
    core = ET.SubElement(world, "body", name="core", pos=_vec((0.0, 0.0, -lay.lowest)))
    ET.SubElement(core, "freejoint", name="root")
    ET.SubElement(core, "site", name=IMU_SITE, size="0.01")
    elements = {0: core}
    frames = {b.placement: b.frame for b in lay.bodies}
    for b in lay.bodies[1:]:
        name = body.placements[b.placement].path
        element = ET.SubElement(elements[b.parent], "body", name=name)
        _place(element, frames[b.parent], *b.frame)
        ET.SubElement(
            element,
            "joint",
            name=name,
            type="hinge",
            pos=_vec(b.rotation.T @ (b.joint_position - b.origin)),
            axis="0 1 0",
            range=f"{-HINGE_RANGE:.10g} {HINGE_RANGE:.10g}",
            armature=f"{HINGE_ARMATURE:g}",
        )
        elements[b.placement] = element
    for part in lay.parts:
        geom = ET.SubElement(
            elements[part.rigid_body],
            "geom",
            name=part.name,
            type="box",
            size=_vec(np.asarray(part.size) / 2),
            mass=f"{part.mass:.10g}",
            friction=f"{HINGE_FRICTION:g} 0.005 0.0001",
            rgba=_rgba(body.placements[part.placement].module),
        )
        _place(geom, frames[part.rigid_body], part.center, part.rotation)
    _servos_and_imu(root, body)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def build_model(body: Body, physics: str | PhysicsSettings = "paper") -> mujoco.MjModel:
    """The compiled MuJoCo model of a body (see ``build_mjcf``)."""
    try:
        return mujoco.MjModel.from_xml_string(build_mjcf(body, physics))
    except ValueError as exc:
        raise MorphevoError(f"MuJoCo refused the model of {body!r}: {exc}") from None
