"""The rotating disturbance: a world-frame force at the CG turning in the vehicle's plane, applied
by both step implementations bit for bit, with the sign, direction and rate it is given."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from odyssey_plant import odyssey_command as PlantCommand

from odyssey_sim.closed_loop.build import RunOptions, build_run
from odyssey_sim.closed_loop.scenarios import direction_offsets, get_scenario
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import InputError
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.hydrodynamics import Hydrodynamics, HydroSwitches, RotatingForce
from odyssey_sim.plant.simulator import Simulator, StepLog
from odyssey_sim.vehicles.catalog import get_vehicle


@pytest.mark.parametrize(("plane", "second"), [("XZ", (0, 0, 1)), ("XY", (0, 1, 0))])
def test_force_turns_from_x_towards_the_second_axis_at_the_rate(plane, second) -> None:
    f = RotatingForce(20.0, 0.75, 0.3, plane)
    second = np.array(second, dtype=float)
    for t in np.linspace(0.0, 20.0, 41):
        paper = FLIP @ f.world_force_mj(t)  # MuJoCo world -> paper frame
        assert np.linalg.norm(paper) == pytest.approx(20.0, rel=1e-12)
        angle = math.atan2(paper @ second, paper[0])
        expected = (0.75 * t + 0.3 + math.pi) % (2 * math.pi) - math.pi
        assert angle == pytest.approx(expected, abs=1e-9)
        assert abs(paper @ (np.ones(3) - second - np.array([1.0, 0, 0]))) < 1e-12  # in plane
    # a quarter period after phase 0 the force points along the second axis (Z down, Y stbd)
    q = RotatingForce(5.0, 2.0, 0.0, plane)
    np.testing.assert_allclose(FLIP @ q.world_force_mj(math.pi / 4), 5.0 * second, atol=1e-12)


@pytest.mark.parametrize(
    "bad",
    [dict(magnitude=-1.0), dict(rate=math.nan), dict(plane="XX"), dict(plane="XW")],
)
def test_bad_rotating_force_refused(bad) -> None:
    args = dict(magnitude=1.0, rate=0.5, phase=0.0, plane="XZ") | bad
    with pytest.raises(ValueError):
        RotatingForce(**args)


def test_reference_applies_the_world_force_at_any_attitude() -> None:
    # with added mass off the applied translational force is the world force itself
    sim = Simulator("odyssey4", compiled=False)
    m, d = sim.model, sim.data
    sim.reset(pose=np.array([0.1, 0.0, 0.2, 0.3, -0.4, 1.1]))
    d.time = 3.7
    mujoco.mj_forward(m, d)
    dist = RotatingForce(20.0, 0.75, 0.5, "XZ")
    sw = HydroSwitches(added_mass=False)
    plain = Hydrodynamics(m, sim.vehicle.hull, switches=sw)
    pushed = Hydrodynamics(m, sim.vehicle.hull, switches=sw, disturbance=dist)
    diff = pushed.solve(d)[1] - plain.solve(d)[1]
    np.testing.assert_allclose(diff[:3], dist.world_force_mj(3.7), atol=1e-12)
    np.testing.assert_allclose(diff[3:], 0.0, atol=1e-12)  # at the CG: no moment


@pytest.mark.parametrize("phase", [0.0, math.pi / 2])
def test_steady_force_pushes_the_vehicle_its_way(phase) -> None:
    # rate 0: a steady force along +X (phase 0) or +Z, down (phase pi/2); no thrust
    sim = Simulator("odyssey4", disturbance=RotatingForce(20.0, 0.0, phase, "XZ"))
    sim.reset()
    sim.step(500)
    x = sim.paper_state()
    moved = np.array([x[0], x[1]])
    want = np.array([math.cos(phase), math.sin(phase)])
    assert moved @ want > 0.01
    assert abs(moved @ np.array([-want[1], want[0]])) < 0.1 * (moved @ want)


def _drive(sim: Simulator, step) -> StepLog:
    sim.reset(np.array([0.3, 0.3, 0.1, 0.05, -0.02, 0.01]), assembly_angle=0.2)
    log = StepLog(sim.model, 3000, 2)
    sim.apply_command(PlantCommand(vectored_thrust=40.0, assembly_rate=2 * np.pi))
    step(700, log)
    sim.apply_command(PlantCommand(vectored_thrust=-25.0, assembly_angle=1.0, assembly_rate=0.5))
    step(1300, log)
    return log


@pytest.mark.parametrize(
    ("vehicle", "dist"),
    [
        ("odyssey4", RotatingForce(20.0, 0.75, 0.4, "XZ")),
        ("odyssey4", RotatingForce(35.0, -3.0, 2.0, "XY")),
    ],
)
@pytest.mark.slow
def test_compiled_equals_reference_bitwise(vehicle, dist) -> None:
    ref = Simulator(vehicle, current=(0.1, 0.0), disturbance=dist, compiled=False)
    log_ref = _drive(ref, ref.step)
    sim = Simulator(vehicle, current=(0.1, 0.0), disturbance=dist, compiled=False)
    log = _drive(sim, compiled_step.CompiledStepper(sim).step)
    for field in ("t", "qpos", "qvel", "force"):
        np.testing.assert_array_equal(
            getattr(log, field)[: log.rows], getattr(log_ref, field)[: log.rows]
        )
    # and the disturbance moved the vehicle (the test compares something)
    plain = Simulator(vehicle, current=(0.1, 0.0), compiled=False)
    log_plain = _drive(plain, plain.step)
    assert np.abs(log_plain.qpos[: log.rows, :3] - log.qpos[: log.rows, :3]).max() > 1e-3


@pytest.mark.slow
def test_csad_compiled_equals_reference_in_its_plane() -> None:
    dist = get_scenario("rotating-disturbance").rotating_force(get_vehicle("csad"))
    assert dist.plane == "XY" and dist.magnitude == pytest.approx(0.9)
    ref = Simulator("csad", disturbance=dist, compiled=False)
    sim = Simulator("csad", disturbance=dist, compiled=False)
    stepper = compiled_step.CompiledStepper(sim)
    for s in (ref, sim):
        s.reset(pose=np.array([0.2, 0.1, 0.0, 0.0, 0.0, 0.3]))
    ref.step(1500)
    stepper.step(1500)
    np.testing.assert_array_equal(sim.data.qpos, ref.data.qpos)
    np.testing.assert_array_equal(sim.data.qvel, ref.data.qvel)
    assert abs(ref.data.qpos[1]) > 1e-3  # pushed sideways (Y) as well as along X


@pytest.mark.parametrize(
    ("vehicle", "magnitude", "plane"),
    [("odyssey4", 20.0, "XZ"), ("odyssey4-twin", 20.0, "XZ"), ("csad", 0.9, "XY")],
)
def test_scenario_on_every_vehicle(vehicle, magnitude, plane) -> None:
    sc = get_scenario("rotating-disturbance")
    built = build_run(None, RunOptions(vehicle=vehicle, scenario=sc, duration=0.01))
    got = built.sim.hydro.disturbance
    assert got == RotatingForce(magnitude, 0.75, 0.0, plane)
    assert got.magnitude == pytest.approx(magnitude)
    shifted = sc.replace(disturbance_N=5.0, disturbance_phase_rad=1.0, disturbance_plane="XY")
    f = shifted.rotating_force(get_vehicle(vehicle))
    assert (f.magnitude, f.phase, f.plane) == (pytest.approx(magnitude + 5.0), 1.0, "XY")
    assert get_scenario("default").rotating_force(get_vehicle(vehicle)) is None
    assert build_run(None, RunOptions(vehicle=vehicle, duration=0.01)).sim.hydro.disturbance is None


@pytest.mark.parametrize(
    "bad",
    [
        dict(disturbance_N=-1.0),
        dict(disturbance_fraction=-0.1),
        dict(disturbance_rate_rad_s=math.inf),
        dict(disturbance_phase_rad="x"),
        dict(disturbance_plane="YZ"),
    ],
)
def test_bad_disturbance_fields_refused(bad) -> None:
    with pytest.raises(InputError):
        get_scenario("rotating-disturbance").replace(**bad)


def test_direction_offsets() -> None:
    xz = direction_offsets("XZ", 4, 0.3)
    assert [s.name for s in xz] == [f"offset-xz-{d:03d}" for d in (0, 90, 180, 270)]
    np.testing.assert_allclose(xz[1].x0, [0.0, 0.3, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(xz[2].x0, [-0.3, 0.0, 0, 0, 0, 0], atol=1e-15)
    xy = direction_offsets("XY", 8, 0.5)
    assert xy[2].initial_pose == pytest.approx((0.0, 0.5, 0, 0, 0, 0), abs=1e-15)
    assert all(s.duration_s == 120.0 and s.initial_pose is not None for s in xy)
    for bad in (("XW", 4, 0.3), ("XZ", 0, 0.3), ("XZ", 4, -1.0)):
        with pytest.raises(InputError):
            direction_offsets(*bad)
