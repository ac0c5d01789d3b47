"""The MuJoCo model of a body: geometry, masses, joints, servos, IMU, floor, resting on the ground."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from morphevo.body.body import Body
from morphevo.body.io import body_from_dict, standard_body, standard_body_names
from morphevo.body.mjcf import build_mjcf, build_model, layout
from morphevo.body.modules import (
    BRICK_SIZE,
    CORE_SIZE,
    HINGE_ARMATURE,
    HINGE_EFFORT,
    HINGE_RANGE,
    SERVO_KP,
    SERVO_KV,
    Core,
)
from morphevo.physics import PhysicsSettings


def _at_rest(body: Body) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = build_model(body)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _geom_bottoms(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The lowest z of every robot box in the world (geom 0 is the floor)."""
    out = []
    for g in range(1, model.ngeom):
        rotation = data.geom_xmat[g].reshape(3, 3)
        out.append(data.geom_xpos[g][2] - np.abs(rotation[2]) @ model.geom_size[g])
    return np.array(out)


@pytest.mark.parametrize("name", standard_body_names())
def test_every_standard_body_builds_with_one_body_joint_and_servo_per_hinge(name):
    body = standard_body(name)
    model, _data = _at_rest(body)
    n = len(body.hinges)
    assert model.nbody == 2 + n  # world, core, one servo side per hinge
    assert model.njnt == 1 + n and model.nu == n
    assert sum(model.body_mass) == pytest.approx(body.mass, rel=1e-12)
    assert [model.actuator(i).name for i in range(n)] == [h.path for h in body.hinges]


@pytest.mark.parametrize("name", standard_body_names())
def test_the_body_rests_on_the_ground_with_its_core_above_the_origin(name):
    model, data = _at_rest(standard_body(name))
    assert _geom_bottoms(model, data).min() == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(data.body("core").xpos, [0.0, 0.0, CORE_SIZE / 2], atol=1e-12)


def test_hinge_joints_servos_and_ranges_are_the_v2_values():
    model, _ = _at_rest(standard_body("spider"))
    for j in range(1, model.njnt):
        np.testing.assert_allclose(model.jnt_range[j], [-HINGE_RANGE, HINGE_RANGE])
        assert model.dof_armature[model.jnt_dofadr[j]] == pytest.approx(HINGE_ARMATURE)
    assert np.all(model.actuator_gainprm[:, 0] == SERVO_KP)
    np.testing.assert_allclose(
        model.actuator_biasprm[:, :3], np.tile([0.0, -SERVO_KP, -SERVO_KV], (model.nu, 1))
    )
    assert model.actuator_forcelimited.all() and model.actuator_ctrllimited.all()
    np.testing.assert_allclose(
        model.actuator_forcerange, np.tile([-HINGE_EFFORT, HINGE_EFFORT], (model.nu, 1))
    )
    np.testing.assert_allclose(model.actuator_ctrlrange, np.tile([-HINGE_RANGE, HINGE_RANGE], (model.nu, 1)))


@pytest.mark.parametrize("name", standard_body_names())
def test_lifting_hinges_have_horizontal_axes_and_in_plane_hinges_vertical_ones(name):
    body = standard_body(name)
    _model, data = _at_rest(body)
    for hinge in body.hinges:
        axis = data.joint(hinge.path).xaxis
        assert abs(axis[2]) == pytest.approx(1.0 if hinge.bends_in_plane else 0.0, abs=1e-12)
        # The axis is the hinge's local y, across the module's outward direction.
        assert axis[:2] @ hinge.orientation[:2, 0] == pytest.approx(0.0, abs=1e-12)


def test_module_spacing_follows_the_v2_offsets():
    body = body_from_dict(
        {"type": "core", "children": {"front": {"type": "hinge", "children": {"front": {"type": "brick"}}}}}
    )
    _model, data = _at_rest(body)
    brick_x = data.geom("core/front/front").xpos[0]
    # Core half size, then the hinge's attachment reach 0.04495 / 2 + 0.0239 + 0.05125 / 2 + 0.002 + 0.01.
    assert brick_x == pytest.approx(CORE_SIZE / 2 + 0.084 + BRICK_SIZE / 2, abs=1e-12)
    assert data.joint("core/front").xanchor[0] == pytest.approx(
        CORE_SIZE / 2 + 0.04495 / 2 + 0.0119, abs=1e-12
    )


def test_parts_of_every_module_carry_its_mass():
    body = standard_body("gecko")
    parts = layout(body).parts
    for placement in body.placements:
        mass = sum(p.mass for p in parts if p.placement == placement.index)
        assert mass == pytest.approx(placement.module.MASS)


def test_imu_floor_gravity_and_integrator():
    model, _data = _at_rest(Body(Core()))
    assert [model.sensor(i).name for i in range(model.nsensor)] == [
        "imu_accelerometer",
        "imu_gyro",
        "imu_orientation",
    ]
    assert model.sensor_objid[0] == model.site("imu").id and model.site_bodyid[model.site("imu").id] == 1
    np.testing.assert_allclose(model.geom("floor").size[:2], [10.0, 10.0])  # a 20 x 20 m plane
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -9.81])
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and model.opt.timestep == 0.001


def test_exported_xml_loads_from_a_file_in_mujoco(tmp_path):
    path = tmp_path / "gecko.xml"
    path.write_text(build_mjcf(standard_body("gecko"), PhysicsSettings("implicitfast", 0.002)))
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and model.opt.timestep == 0.002
