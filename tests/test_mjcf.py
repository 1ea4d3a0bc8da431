"""The MJCF models: generated from the vehicle descriptions, load, have the parts and the mass
properties, for every registered vehicle."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from odyssey_sim.plant.mjcf import (
    IDEAL_ACTUATORS,
    MJCF_DIR,
    build_mjcf,
    committed_models,
    drive_name,
    hull_inertial,
)
from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names
from odyssey_sim.vehicles.odyssey4 import odyssey4
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


@pytest.mark.parametrize("name", list(committed_models()))
def test_committed_mjcf_is_generator_output(name):
    """mjcf/<vehicle>.xml must be regenerated (python -m odyssey_sim.plant.mjcf) after any
    description change: a single source of numbers."""
    assert committed_models()[name].read_text() == build_mjcf(get_vehicle(name))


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
    for geom in (
        "hull",
        "fin_port",
        "fin_starboard",
        "pod_thruster_port",
        "pod_thruster_starboard",
        "shaft_assembly",
    ):
        assert scene.geom(geom).id >= 0
    assert [scene.actuator(i).name for i in range(scene.nu)] == [
        "thruster_port",
        "thruster_starboard",
        "assembly_drive",
        "cross_bow",
        "cross_stern",
    ]
    for sensor in ("hull_pos", "hull_quat", "hull_vel", "hull_gyro", "assembly_angle"):
        assert scene.sensor(sensor).id >= 0
    hinge = scene.joint("assembly")
    assert hinge.type == mujoco.mjtJoint.mjJNT_HINGE
    assert not scene.jnt_limited[hinge.id]  # slip ring: no range
    assert scene.opt.density == 0 and scene.opt.viscosity == 0  # MuJoCo fluid model off
    assert np.all(scene.dof_armature == 0)  # added mass is ours, not armature
    assert np.all(scene.body_gravcomp == 0)


@pytest.mark.parametrize("name", vehicle_names())
def test_every_actuator_of_the_description_is_in_the_model(name):
    vehicle = get_vehicle(name)
    ideal = vehicle.ideal_wrench is not None  # REMUS 100 has none
    model = mujoco.MjModel.from_xml_string(build_mjcf(vehicle, ideal_wrench=ideal))
    expected = []
    for unit in vehicle.azimuth_units:
        expected += [t.name for t in unit.thrusters] + [drive_name(unit)]
    expected += [t.name for t in vehicle.fixed_thrusters] + [a.name for a in vehicle.controls]
    expected += list(IDEAL_ACTUATORS) if ideal else []
    assert [model.actuator(i).name for i in range(model.nu)] == expected
    assert model.njnt == 1 + len(vehicle.azimuth_units)
    without = mujoco.MjModel.from_xml_string(build_mjcf(vehicle))
    assert without.nu == model.nu - 6 * ideal  # the ideal wrench only when asked for
    for a in vehicle.controls:  # a fin's angle, a propeller's rpm: the actuator's activation
        i = model.actuator(a.name).id
        assert model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_FILTEREXACT
        assert model.actuator_dynprm[i][0] == a.time_constant
        assert not model.actuator_gainprm[i].any() and not model.actuator_gear[i].any()


@pytest.mark.parametrize("name", vehicle_names())
def test_composite_mass_properties(name):
    """The composite CG is the origin and the inertia the hull's I_g (principal moments or a
    full tensor, MuJoCo frame FLIP I_g FLIP) at every unit angle: the hull's inertia is chosen
    for that (hydrodynamics and linear model rely on it)."""
    vehicle = get_vehicle(name)
    model = mujoco.MjModel.from_xml_string(build_mjcf(vehicle))
    data = mujoco.MjData(model)
    hull = vehicle.hull
    k = len(vehicle.azimuth_units)
    for angles in ([0.0] * k, [0.9 * (i + 1) for i in range(k)], [2.5 - i for i in range(k)]):
        data.qpos[:] = [0, 0, 0, 1, 0, 0, 0, *angles]
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        np.testing.assert_allclose(np.diag(m)[:3], hull.mass)
        flip = np.diag([1.0, -1.0, -1.0])
        i_mj = flip @ hull.inertia_tensor() @ flip
        np.testing.assert_allclose(m[3:6, 3:6], i_mj, rtol=1e-9, atol=1e-9 * np.abs(i_mj).max())
        np.testing.assert_allclose(m[:3, :3] - np.diag(np.diag(m[:3, :3])), 0.0, atol=1e-9)
        np.testing.assert_allclose(m[:3, 3:6], 0.0, atol=1e-9)
        np.testing.assert_allclose(data.subtree_com[model.body("hull").id], 0.0, atol=1e-12)
    m_h, _, i_h = hull_inertial(vehicle)
    assert m_h + sum(u.mass for u in vehicle.azimuth_units) == pytest.approx(hull.mass)
    assert np.all(np.linalg.eigvalsh(i_h) > 0)


def test_hull_dimensions_from_params(scene):
    size = scene.geom("hull").size
    np.testing.assert_allclose(
        size, [1.0, DEFAULT_PARAMS.diameter / 2, DEFAULT_PARAMS.diameter / 2]
    )


def test_thrust_lag_switch():
    vehicle = odyssey4()
    with_lag = mujoco.MjModel.from_xml_string(build_mjcf(vehicle, ideal_wrench=True))
    without = mujoco.MjModel.from_xml_string(
        build_mjcf(vehicle, thrust_lag=False, ideal_wrench=True)
    )
    # vectored pair, cross-body pair and the ideal wrench all lag
    assert with_lag.na == 10 and without.na == 0
    for name in ("thruster_port", "ideal_X", "ideal_Z", "cross_bow"):
        i = with_lag.actuator(name).id
        assert with_lag.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_FILTEREXACT
        tau = DEFAULT_PARAMS.thrust_time_constant
        assert with_lag.actuator_dynprm[i, 0] == pytest.approx(tau)


def test_unit_thrust_direction_turns_with_the_unit():
    """At unit angle +pi/2 Odyssey's thrust points down (body +z, MuJoCo -z): the hinge axis
    is body -y, so the right-hand rule turns forward into down."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(odyssey4(), thrust_lag=False))
    data = mujoco.MjData(model)
    data.qpos[7] = np.pi / 2
    data.ctrl[model.actuator("thruster_port").id] = 10.0
    mujoco.mj_forward(model, data)
    site = model.site("thruster_port").id
    direction = data.site_xmat[site].reshape(3, 3)[:, 0]  # gear along the site's x axis
    np.testing.assert_allclose(direction, [0.0, 0.0, -1.0], atol=1e-12)
