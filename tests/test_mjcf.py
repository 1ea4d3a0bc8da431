"""The MJCF model: generated from params, loads, has the parts and the mass properties."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from odyssey_sim.plant.mjcf import (
    ACTUATORS,
    DEFAULT_MJCF,
    MJCF_DIR,
    build_odyssey_mjcf,
    hull_inertial,
)
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


def test_committed_mjcf_is_generator_output():
    """mjcf/odyssey4.xml must be regenerated (python -m odyssey_sim.plant.mjcf) after any
    parameter change: a single source of numbers."""
    assert DEFAULT_MJCF.read_text() == build_odyssey_mjcf(DEFAULT_PARAMS)


@pytest.fixture(scope="module")
def scene():
    return mujoco.MjModel.from_xml_path(str(MJCF_DIR / "scene.xml"))


def test_scene_loads_and_steps(scene):
    data = mujoco.MjData(scene)
    mujoco.mj_resetDataKeyframe(scene, data, scene.key("hover").id)
    for _ in range(100):
        mujoco.mj_step(scene, data)
    assert np.all(np.isfinite(data.qpos))
    # MuJoCo alone (no hydrodynamics): the vehicle falls freely in vacuum
    assert data.qvel[2] == pytest.approx(-9.81 * data.time, rel=1e-6)


def test_named_parts(scene):
    for body in ("hull", "assembly"):
        assert scene.body(body).id >= 0
    for geom in ("hull", "fin_port", "fin_starboard", "pod_port", "pod_starboard", "shaft"):
        assert scene.geom(geom).id >= 0
    assert [scene.actuator(i).name for i in range(scene.nu)] == list(ACTUATORS)
    for sensor in ("hull_pos", "hull_quat", "hull_vel", "hull_gyro", "assembly_angle"):
        assert scene.sensor(sensor).id >= 0
    hinge = scene.joint("assembly")
    assert hinge.type == mujoco.mjtJoint.mjJNT_HINGE
    assert not scene.jnt_limited[hinge.id]  # slip ring: no range
    assert scene.opt.density == 0 and scene.opt.viscosity == 0  # MuJoCo fluid model off
    assert np.all(scene.dof_armature == 0)  # added mass is ours, not armature
    assert np.all(scene.body_gravcomp == 0)


def test_composite_mass_properties():
    model = mujoco.MjModel.from_xml_string(build_odyssey_mjcf())
    data = mujoco.MjData(model)
    p = DEFAULT_PARAMS
    for angle in (0.0, 0.9, 2.5):
        data.qpos[:] = [0, 0, 0, 1, 0, 0, 0, angle]
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        np.testing.assert_allclose(np.diag(m)[:3], p.mass)
        np.testing.assert_allclose(np.diag(m)[3:6], [p.ixx, p.iyy, p.izz], rtol=1e-9)
        np.testing.assert_allclose(m[:6, :6] - np.diag(np.diag(m[:6, :6])), 0.0, atol=1e-9)
        np.testing.assert_allclose(data.subtree_com[model.body("hull").id], 0.0, atol=1e-12)
    m_h, c_h, i_h = hull_inertial(p)
    assert m_h + p.assembly_mass == pytest.approx(p.mass)
    assert np.all(np.linalg.eigvalsh(i_h) > 0)


def test_hull_dimensions_from_params(scene):
    size = scene.geom("hull").size
    np.testing.assert_allclose(
        size, [1.0, DEFAULT_PARAMS.diameter / 2, DEFAULT_PARAMS.diameter / 2]
    )


def test_thrust_lag_switch():
    with_lag = mujoco.MjModel.from_xml_string(build_odyssey_mjcf(thrust_lag=True))
    without = mujoco.MjModel.from_xml_string(build_odyssey_mjcf(thrust_lag=False))
    # vectored pair, cross-body pair and the ideal pair all lag
    assert with_lag.na == 6 and without.na == 0
    for name in ("thruster_port", "ideal_u", "ideal_v", "cross_bow"):
        i = with_lag.actuator(name).id
        assert with_lag.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_FILTEREXACT
        tau = DEFAULT_PARAMS.thrust_time_constant
        assert with_lag.actuator_dynprm[i, 0] == pytest.approx(tau)
