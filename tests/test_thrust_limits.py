"""Thrusters with different ahead and astern limits (``Thruster.max_thrust_astern``): the
description, the plant's saturation on both step paths, the allocation (QP on daqp and osqp,
pseudo-inverse), split-ZOH's clipping, faults and the Gymnasium action space; the Otter's
119.7 N ahead and 66.7 N astern."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.faults import vehicle_after
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Measurement, PlantCommand, UnitCommand
from odyssey_sim.linear.allocation import constrained
from odyssey_sim.plant.mjcf import build_mjcf
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.otter import DEFAULT_OTTER_PARAMS as OP
from odyssey_sim.vehicles.spec import Thruster

AHEAD, ASTERN = 119.682, 66.708  # the Otter's, k_pos n_max^2 and k_neg n_min^2 (N)
PROPELLERS = ("propeller_port", "propeller_starboard")


def _odyssey4_astern(astern: float = 40.0, fixed_astern: float = 20.0):
    """Odyssey IV with its assembly's thrusters (100 N ahead) limited to ``astern`` astern and
    its cross-body thrusters (50 N) to ``fixed_astern``."""
    v = get_vehicle("odyssey4")
    unit = v.azimuth_units[0]
    unit = dataclasses.replace(
        unit,
        thrusters=tuple(dataclasses.replace(t, max_thrust_astern=astern) for t in unit.thrusters),
    )
    fixed = tuple(dataclasses.replace(t, max_thrust_astern=fixed_astern) for t in v.fixed_thrusters)
    return dataclasses.replace(
        v, name="odyssey4-astern", azimuth_units=(unit,), fixed_thrusters=fixed
    )


# ---- the description ----------------------------------------------------------------------------
def test_the_otter_has_its_published_ahead_and_astern_limits() -> None:
    assert OP.max_thrust() == pytest.approx(0.5 * 24.4 * 9.81, rel=1e-12)
    assert OP.max_thrust_astern() == pytest.approx(0.5 * 13.6 * 9.81, rel=1e-12)
    assert OP.n_max() > 0 > OP.n_min()
    for t in get_vehicle("otter").fixed_thrusters:
        assert (t.max_thrust, t.astern_limit) == pytest.approx((AHEAD, ASTERN), rel=1e-12)
        assert t.thrust_scale == t.max_thrust


def test_a_symmetric_thruster_has_its_ahead_limit_astern() -> None:
    t = Thruster("p", (0, 0, 0), (1, 0, 0), 10.0)
    assert t.max_thrust_astern is None
    assert t.astern_limit == t.thrust_scale == 10.0
    assert (t.limit_towards(1.0), t.limit_towards(-1.0)) == (10.0, 10.0)
    a = Thruster("p", (0, 0, 0), (1, 0, 0), 10.0, max_thrust_astern=4)
    assert isinstance(a.max_thrust_astern, float)
    assert (a.limit_towards(1.0), a.limit_towards(-1.0), a.thrust_scale) == (10.0, 4.0, 10.0)
    assert Thruster("p", (0, 0, 0), (1, 0, 0), 3.0, max_thrust_astern=5.0).thrust_scale == 5.0


@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan, math.inf, "4", True])
def test_a_bad_astern_limit_is_refused_naming_the_field_and_the_numbers(bad) -> None:
    with pytest.raises(InputError) as info:
        Thruster("prop", (0, 0, 0), (1, 0, 0), 10.0, max_thrust_astern=bad)
    text = str(info.value)
    assert text.startswith("prop.max_thrust_astern must be a finite number in (0, inf)")
    assert f"got {bad!r}" in text
    assert "max_thrust 10 N ahead" in text
    assert info.value.parameter == "prop.max_thrust_astern"


def test_the_summaries_show_both_limits() -> None:
    otter = get_vehicle("otter").summary()
    for t in otter["fixed_thrusters"]:
        assert (t["max_thrust_N"], t["max_thrust_astern_N"]) == pytest.approx((AHEAD, ASTERN))
    for u in get_vehicle("odyssey4").summary()["azimuth_units"]:
        for t in u["thrusters"]:
            assert t["max_thrust_astern_N"] == t["max_thrust_N"] == 100.0
    c = make_controller("split-zoh", vehicle=_odyssey4_astern())
    assert (c.describe()["force_limit_N"], c.describe()["force_limit_astern_N"]) == (200.0, 80.0)


def test_the_vehicles_table_prints_both_limits(capsys) -> None:
    from odyssey_sim.cli import app

    assert app.main(["vehicles"]) == 0
    out = capsys.readouterr().out
    assert "propeller_port      max 119.682 N ahead, 66.708 N astern along (1, 0, 0)" in out
    assert "max 100/100 N ahead, 100/100 N astern" in out


# ---- the plant ----------------------------------------------------------------------------------
def test_the_mjcf_control_range_is_astern_to_ahead() -> None:
    xml = build_mjcf(get_vehicle("otter"))
    assert xml.count('ctrlrange="-66.708 119.682"') == 2
    # a symmetric thruster given its astern limit explicitly is the same model
    v = get_vehicle("odyssey4")
    same = dataclasses.replace(
        v,
        fixed_thrusters=tuple(
            dataclasses.replace(t, max_thrust_astern=t.max_thrust) for t in v.fixed_thrusters
        ),
    )
    assert build_mjcf(same) == build_mjcf(v)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
def test_the_plant_delivers_at_most_the_astern_limit_astern(compiled: bool) -> None:
    sim = Simulator("otter", compiled=compiled)
    assert sim.compiled == compiled
    sim.reset()
    sim.apply_command(PlantCommand(fixed={"propeller_port": -500.0, "propeller_starboard": 500.0}))
    port, stbd = [], []
    for _ in range(20):  # 2 s: 12 force lags of 0.16 s
        sim.step(50)
        f = sim.thruster_forces()
        port.append(f["propeller_port"])
        stbd.append(f["propeller_starboard"])
    assert min(port) >= -ASTERN * (1 + 1e-12)
    assert max(stbd) <= AHEAD * (1 + 1e-12)
    # saturated at the astern limit, not at the ahead one
    assert port[-1] == pytest.approx(-ASTERN, rel=1e-4)
    assert stbd[-1] == pytest.approx(AHEAD, rel=1e-4)


def test_both_step_paths_saturate_alike() -> None:
    def run(compiled: bool) -> np.ndarray:
        sim = Simulator("otter", compiled=compiled)
        sim.reset()
        sim.apply_command(
            PlantCommand(fixed={"propeller_port": -300.0, "propeller_starboard": -80.0})
        )
        sim.step(400)
        return np.concatenate((sim.data.qpos, sim.data.qvel, sim.data.act))

    np.testing.assert_array_equal(run(True), run(False))


# ---- the allocation -----------------------------------------------------------------------------
def _random_wrenches(problem, count: int, seed: int) -> np.ndarray:
    """Wrenches up to 1.5x the actuators' reach on each held DOF (many saturate)."""
    ext = problem.extended
    reach = np.abs(ext).max(axis=1) * (problem.unit_scale.sum() + problem.fixed_scale.sum())
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (count, ext.shape[0])) * reach


def _assert_within(levels: np.ndarray, problem, hit: list[bool]) -> None:
    k = problem.k
    low = np.concatenate([problem.unit_astern, problem.fixed_astern])
    high = np.concatenate([problem.unit_limits, problem.fixed_limits])
    tol = 1e-6 * np.maximum(high, low)
    assert np.all(levels >= -low - tol), (levels, low)
    assert np.all(levels <= high + tol), (levels, high)
    hit[0] |= bool(np.any(np.abs(levels + low) <= tol))  # saturated astern
    assert levels.shape == (k + problem.fixed_limits.size,)


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
@pytest.mark.parametrize("vehicle", ["otter", "odyssey4-astern"])
def test_the_qp_never_commands_beyond_either_limit(solver: str, vehicle: str) -> None:
    v = _odyssey4_astern() if vehicle == "odyssey4-astern" else get_vehicle(vehicle)
    c = make_controller("dp-allocation", vehicle=v, solver=solver)
    p = c.problem
    assert p.unit_astern_limits is not None or p.fixed_astern_limits is not None
    rng = np.random.default_rng(3)
    hit = [False]
    for tau in _random_wrenches(p, 60, seed=1):
        angles = rng.uniform(-math.pi, math.pi, p.k)
        thrusts = rng.uniform(-p.unit_astern, p.unit_limits)
        levels, _ = constrained(p, tau, angles, thrusts, 0.02, solver=solver, tau_scale=c.tau_scale)
        _assert_within(levels, p, hit)
    assert hit[0], "no wrench saturated a thruster astern: the test has no teeth"


def _measurement(pose) -> Measurement:
    return Measurement(
        t=0.0,
        state=np.zeros(6),
        unit_angles={},
        unit_rates={},
        pose=np.asarray(pose, dtype=float),
        pose_rate=np.zeros(6),
    )


@pytest.mark.parametrize("allocation", ["pinv", "qp"])
def test_the_otter_controller_commands_within_both_limits(allocation: str) -> None:
    c = make_controller("dp-allocation", vehicle="otter", allocation=allocation)
    assert c.problem.fixed_astern == pytest.approx([ASTERN, ASTERN])
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(40):
        c.reset(_measurement(np.zeros(6)))
        pose = np.zeros(6)
        pose[0], pose[5] = rng.uniform(-20.0, 20.0), rng.uniform(-1.0, 1.0)
        cmd = c.update(_measurement(pose))
        f = np.array([cmd.fixed[n] for n in PROPELLERS])
        assert np.all(f >= -ASTERN * (1 + 1e-9)) and np.all(f <= AHEAD * (1 + 1e-9)), f
        seen.append(f.min())
    assert min(seen) == pytest.approx(-ASTERN, rel=1e-6)  # far ahead: full astern


def test_the_anti_windup_reach_differs_ahead_and_astern() -> None:
    c = make_controller("dp-allocation", vehicle="otter")
    x = c.held_dofs.index("X")
    assert c.reach[x] == pytest.approx(2 * AHEAD, rel=1e-12)
    assert c.reach_negative[x] == pytest.approx(2 * ASTERN, rel=1e-12)
    psi = c.held_dofs.index("psi")
    assert c.reach[psi] == pytest.approx(c.reach_negative[psi])  # a couple: either way
    sym = make_controller("dp-allocation", vehicle="csad")
    assert sym.reach is sym.reach_negative


def test_a_dead_thruster_takes_its_astern_limit_with_it() -> None:
    from odyssey_sim.closed_loop.faults import Fault

    c = make_controller("dp-allocation", vehicle="otter")
    c.on_fault(Fault("propeller_port", "dead", 1.0), 1.0, None)
    assert list(c.problem.fixed_limits) == [0.0, pytest.approx(AHEAD)]
    assert list(c.problem.fixed_astern) == [0.0, pytest.approx(ASTERN)]


def _six_dof_measurement(rng) -> tuple[np.ndarray, Measurement]:
    pose = rng.uniform(-1.0, 1.0, 6) * np.array([2.0, 2.0, 2.0, 0.5, 0.5, 0.5])
    m = Measurement(
        t=0.0,
        state=np.zeros(6),
        unit_angles={"assembly": float(rng.uniform(-math.pi, math.pi))},
        unit_rates={"assembly": 0.0},
        pose=pose,
        pose_rate=np.zeros(6),
    )
    return pose, m


def test_dp_allocation_keeps_differential_thrust_within_each_thrusters_limits() -> None:
    """Odyssey IV holding all six DOFs pushes its assembly's two thrusters apart (a
    differential channel): each stays within [-40, 100] N, the cross-body ones [-20, 50] N."""
    dp = make_controller("dp-allocation", vehicle=_odyssey4_astern(), dofs="all")
    assert dp.model.differential
    rng = np.random.default_rng(5)
    low_seen = math.inf
    for _ in range(30):
        _, m = _six_dof_measurement(rng)
        dp.reset(m)
        cmd = dp.update(m)
        thrusts = np.array(cmd.units["assembly"].thrust)
        assert np.all(thrusts >= -40.0 * (1 + 1e-9)) and np.all(thrusts <= 100.0 * (1 + 1e-9))
        fixed = np.array(list(cmd.fixed.values()))
        assert np.all(fixed >= -20.0 * (1 + 1e-9)) and np.all(fixed <= 50.0 * (1 + 1e-9))
        low_seen = min(low_seen, thrusts.min())
    assert low_seen == pytest.approx(-40.0, rel=1e-6)


@pytest.mark.slow
def test_split_zoh_keeps_differential_thrust_within_each_thrusters_limits() -> None:
    """The same on split-ZOH's six-DOF design (3 s to design)."""
    d = make_controller("split-zoh", vehicle=_odyssey4_astern(), dofs="all").design
    assert d.model.differential
    assert d.fixed_names == ("cross_bow", "cross_stern")
    assert list(d.channel_astern_limits[-2:]) == [20.0, 20.0]
    assert list(d.channel_limits[-2:]) == [50.0, 50.0]
    rng = np.random.default_rng(5)
    low_seen = math.inf
    for _ in range(30):
        pose, _ = _six_dof_measurement(rng)
        x = np.concatenate((pose, rng.uniform(-1.0, 1.0, 6)))
        u = d.levels(x, rng.uniform(-80.0, 200.0, d.blocks))
        for j in range(d.n):
            shares = np.array(d.thrusts(u, 0, j))
            assert np.all(shares >= -40.0 * (1 + 1e-9)) and np.all(shares <= 100.0 * (1 + 1e-9))
            low_seen = min(low_seen, shares.min())
    assert low_seen == pytest.approx(-40.0, rel=1e-6)


def test_split_zoh_clips_unit_levels_to_the_astern_total() -> None:
    c = make_controller("split-zoh", vehicle=_odyssey4_astern())
    d = c.design
    n = d.n
    assert list(d.channel_limits[:n]) == [200.0] * n
    assert list(d.channel_astern_limits) == [80.0] * n  # X, Z, theta: no cross-body thruster
    rng = np.random.default_rng(2)
    lowest = np.inf
    for _ in range(50):
        u = d.levels(rng.uniform(-3.0, 3.0, d.state_size), rng.uniform(-80.0, 200.0, d.blocks))
        assert np.all(u >= -d.channel_astern_limits) and np.all(u <= d.channel_limits)
        lowest = min(lowest, u[:n].min())
    assert lowest == -80.0
    # the user's force_limit clips both ways
    forced = make_controller("split-zoh", vehicle=_odyssey4_astern(), force_limit=150.0)
    assert list(forced.design.channel_astern_limits[:n]) == [150.0] * n


def test_a_symmetric_allocation_is_unchanged_by_explicit_astern_limits() -> None:
    c = make_controller("dp-allocation", vehicle="csad")
    p = c.problem
    assert p.unit_astern_limits is None and p.fixed_astern_limits is None
    explicit = dataclasses.replace(
        p, unit_astern_limits=p.unit_limits.copy(), fixed_astern_limits=p.fixed_limits.copy()
    )
    rng = np.random.default_rng(7)
    for tau in _random_wrenches(p, 10, seed=4):
        angles = rng.uniform(-math.pi, math.pi, p.k)
        thrusts = rng.uniform(-p.unit_limits, p.unit_limits)
        a = constrained(p, tau, angles, thrusts, 0.02, tau_scale=c.tau_scale)
        b = constrained(explicit, tau, angles, thrusts, 0.02, tau_scale=c.tau_scale)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


# ---- faults and the env -------------------------------------------------------------------------
def test_a_stuck_unit_fixed_on_the_hull_keeps_its_astern_limit() -> None:
    after = vehicle_after(_odyssey4_astern(), stuck={"assembly": 0.3})
    stuck = [t for t in after.fixed_thrusters if t.name.startswith("thruster_")]
    assert len(stuck) == 2
    assert all((t.max_thrust, t.astern_limit) == (100.0, 40.0) for t in stuck)


def test_the_env_action_space_runs_from_astern_to_ahead() -> None:
    gym = pytest.importorskip("gymnasium")
    import odyssey_sim.envs  # noqa: F401  (registers the ids)

    env = gym.make("OdysseyHover-otter-v0", duration=0.5, control_period=0.1)
    np.testing.assert_allclose(env.action_space.low, [-ASTERN, -ASTERN], rtol=1e-12)
    np.testing.assert_allclose(env.action_space.high, [AHEAD, AHEAD], rtol=1e-12)
    u = env.unwrapped
    np.testing.assert_allclose(u.physical_action([-1e3, 1e3]), [-ASTERN, AHEAD], rtol=1e-12)
    env.close()
    norm = gym.make(
        "OdysseyHover-otter-v0", duration=0.5, control_period=0.1, normalize_actions=True
    )
    n = norm.unwrapped
    np.testing.assert_allclose(n.physical_action([-1.0, 0.5]), [-ASTERN, 0.5 * AHEAD])
    assert n.physical_action([0.0, 0.0]).tolist() == [0.0, 0.0]
    norm.reset(seed=0)
    cmd = PlantCommand(fixed={"propeller_port": -33.354, "propeller_starboard": 500.0})
    a = n.action_from_command(cmd, n.measurement)
    np.testing.assert_allclose(a, [-0.5, 1.0], rtol=1e-6)
    norm.close()


def test_a_unit_command_below_the_astern_limit_is_clipped_by_the_plant() -> None:
    v = _odyssey4_astern()
    sim = Simulator(v, thrust_lag=False)
    sim.reset()
    sim.apply_command(PlantCommand(units={"assembly": UnitCommand(thrust=(-90.0, 70.0), rate=0.0)}))
    sim.step(5)
    f = sim.thruster_forces()
    assert f["thruster_port"] == pytest.approx(-40.0)
    assert f["thruster_starboard"] == pytest.approx(70.0)
