"""Actuator faults as scenario options (odyssey_sim.closed_loop.faults): a dead thruster
delivers nothing whatever is commanded, a stuck unit holds its angle; both step paths see the
same commands; a told dp-allocation / split-zoh stops relying on the failed actuator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.cli import app as cli
from odyssey_sim.closed_loop.build import RunOptions, build_run
from odyssey_sim.closed_loop.faults import (
    Fault,
    FaultSchedule,
    check_faults,
    parse_fault,
    vehicle_after,
)
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.plant import compiled_step
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle

TWIN = "odyssey4-twin"


# ---- syntax and checks ------------------------------------------------------------------------
def test_parse_fault_reads_name_kind_and_time():
    assert parse_fault("thruster3:dead@40") == Fault("thruster3", "dead", 40.0)
    assert parse_fault(" azimuth2 : stuck @ 1.5 ") == Fault("azimuth2", "stuck", 1.5)
    assert parse_fault("a:dead@4").label == "a:dead@4"


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("thruster3", "must be NAME:KIND@T"),
        ("thruster3:broken@4", "kind must be one of dead, stuck"),
        ("thruster3:dead@soon", "the fault time must be a number"),
        ("thruster3:dead@-1", "time must be a finite number >= 0"),
        ("thruster3:dead@inf", "time must be a finite number >= 0"),
    ],
)
def test_a_bad_fault_names_the_flag(text, words):
    with pytest.raises(InputError) as err:
        parse_fault(text, "--fault")
    assert str(err.value).startswith("--fault") and words in str(err.value)
    assert err.value.parameter == "--fault"


def test_check_faults_needs_an_actuator_of_the_vehicle_and_of_the_kind():
    twin = get_vehicle(TWIN)
    check_faults([Fault("thruster_port", "dead", 1), Fault("assembly_starboard", "stuck", 2)], twin)
    with pytest.raises(InputError, match="has no azimuth unit 'thruster_port'"):
        check_faults([Fault("thruster_port", "stuck", 1)], twin)
    with pytest.raises(InputError, match="has no thruster or unit 'nope'"):
        check_faults([Fault("nope", "dead", 1)], twin)
    with pytest.raises(InputError, match="more than one fault"):
        check_faults([Fault("assembly_port", "dead", 1), Fault("assembly_port", "stuck", 2)], twin)


def test_the_schedule_zeroes_dead_thrust_and_freezes_a_stuck_unit():
    twin = get_vehicle(TWIN)
    faults = [Fault("thruster_port", "dead", 0.01), Fault("assembly_starboard", "stuck", 0.02)]
    sched = FaultSchedule(faults, twin, 0.002)
    assert sched.steps == (5, 10) and sched.next_step == 5
    cmd = PlantCommand(
        units={
            "assembly_port": UnitCommand(thrust=(7.0,), rate=3.0, angle=1.0),
            "assembly_starboard": UnitCommand(thrust=(5.0,), rate=2.0, angle=0.5),
        },
        fixed={"cross_bow": 1.0},
    )
    assert sched.apply(cmd) is cmd  # nothing failed yet
    sched.activate(5, {"assembly_port": 0.1, "assembly_starboard": 0.2})
    out = sched.apply(cmd)
    assert out.units["assembly_port"].thrust == (0.0,) and out.units["assembly_port"].rate == 3.0
    assert out.units["assembly_starboard"] == cmd.units["assembly_starboard"]
    started = sched.activate(10, {"assembly_port": 0.1, "assembly_starboard": 0.25})
    assert started == [(faults[1], 0.25)] and sched.next_step is None
    out = sched.apply(cmd)
    assert out.units["assembly_starboard"] == UnitCommand(thrust=(5.0,), rate=0.0, angle=0.25)
    assert out.fixed == {"cross_bow": 1.0}
    # a unit the command leaves out is still held at its angle
    bare = sched.apply(PlantCommand())
    assert bare.units["assembly_starboard"] == UnitCommand(thrust=(0.0,), rate=0.0, angle=0.25)


def test_vehicle_after_drops_dead_and_fixes_stuck_units():
    csad = get_vehicle("csad")
    after = vehicle_after(csad, dead={"thruster2"}, stuck={"azimuth5": 0.3})
    assert [u.name for u in after.azimuth_units] == ["azimuth1", "azimuth3", "azimuth4", "azimuth6"]
    (fixed,) = after.fixed_thrusters
    unit = csad.unit("azimuth5")
    assert fixed.name == "thruster5"
    # the direction turned by the frozen angle about the unit's axis (z for a DP vessel)
    d0 = np.array(unit.thrusters[0].direction)
    assert np.allclose(fixed.direction, [math.cos(0.3) * d0[0], math.sin(0.3) * d0[0], 0.0])
    assert after.hull == csad.hull


# ---- the run ------------------------------------------------------------------------------------
def _dp(vehicle=TWIN, **kw):
    return make_controller("dp-allocation", vehicle=vehicle, **kw)


@pytest.mark.slow
def test_a_run_is_bitwise_the_same_until_the_fault_and_differs_after():
    base = run_closed_loop(_dp(), "default", duration=4.0)
    hit = run_closed_loop(_dp(), "default", duration=4.0, faults=["thruster_port:dead@2"])
    t = base.trajectory.t
    before = t < 2.0 - 1e-9
    assert np.array_equal(base.trajectory.state[before], hit.trajectory.state[before])
    assert not np.array_equal(base.trajectory.state[~before], hit.trajectory.state[~before])
    # a scenario carrying the fault is the same run
    sc = get_scenario("default").replace(faults=(Fault("thruster_port", "dead", 2.0),))
    same = run_closed_loop(_dp(), sc, duration=4.0)
    assert np.array_equal(same.trajectory.state, hit.trajectory.state)
    assert hit.trajectory.meta["faults"] == [
        {"actuator": "thruster_port", "kind": "dead", "time_s": 2.0}
    ]
    assert "faults" not in base.trajectory.meta


def test_a_dead_thruster_delivers_nothing_and_a_stuck_unit_holds_its_angle():
    faults = ["thruster_port:dead@1", "assembly_starboard:stuck@1"]
    r = run_closed_loop(_dp(), "default", duration=3.0, faults=faults, thrust_lag=False)
    tr = r.trajectory
    after = tr.t > 1.0 + 1e-9
    port = tr.thruster_names.index("thruster_port")
    assert np.all(tr.thrust_actual[after, port] == 0.0)
    assert np.any(tr.thrust_actual[~after, port] != 0.0)
    j = tr.unit_names.index("assembly_starboard")
    frozen = tr.unit_angle[np.searchsorted(tr.t, 1.0), j]
    assert np.allclose(tr.unit_angle_ref[after, j], frozen, atol=1e-12)
    # the servo settles it on the frozen angle (within its overrun while it stops)
    assert abs(tr.unit_angle[-1, j] - frozen) < 1e-3


def test_a_told_split_zoh_drives_the_live_thruster_of_a_half_dead_unit():
    # Odyssey IV's one unit carries two thrusters: told that one is dead, the redesign commands
    # the unit's live thruster only, and the plant delivers it there (the dead one stays at 0)
    ctrl = make_controller("split-zoh")
    r = run_closed_loop(
        ctrl, "default", duration=4.0, faults=["thruster_port:dead@1"], fault_aware=True
    )
    tr = r.trajectory
    after = tr.t > 2.5
    port = tr.thruster_names.index("thruster_port")
    starboard = tr.thruster_names.index("thruster_starboard")
    assert np.all(tr.thrust_cmd[tr.t > 1.0 + 1e-9, port] == 0.0)
    assert np.max(np.abs(tr.thrust_actual[after, starboard])) > 1.0
    assert not r.diverged


@pytest.mark.skipif(not compiled_step.AVAILABLE, reason="needs numba")
@pytest.mark.slow
def test_both_step_paths_see_the_same_faults():
    faults = ["thruster_port:dead@0.7", "assembly_starboard:stuck@1.3"]
    runs = [
        run_closed_loop(_dp(), "default", duration=2.0, faults=faults, compiled=c)
        for c in (True, False)
    ]
    assert np.array_equal(runs[0].trajectory.state, runs[1].trajectory.state)
    assert np.array_equal(runs[0].trajectory.thrust_actual, runs[1].trajectory.thrust_actual)


def test_a_fault_forbids_the_ideal_wrench_controller_and_the_untold_one():
    lqr = make_controller("direct-lqr")
    with pytest.raises(InputError, match="commands the ideal body wrench"):
        build_run(lqr, RunOptions(faults=["thruster_port:dead@1"]))
    nl = make_controller("nonlinear-thruster")
    with pytest.raises(InputError, match="cannot be told") as err:
        build_run(nl, RunOptions(faults=["assembly:stuck@1"], fault_aware=True))
    assert err.value.parameter == "fault_aware"
    built = build_run(nl, RunOptions(faults=["assembly:stuck@1"]))
    assert built.loop.faults is not None and built.loop.fast is None


def test_the_fast_path_stays_off_whenever_a_fault_is_scheduled(monkeypatch):
    """The linear-feedback fast path would skip the command filter: with a fault the loop
    steps in Python, even for a law the fast path could run."""
    from odyssey_sim.interfaces import LinearFeedback

    ctrl = _dp()
    k = np.zeros((1, 2 * len(ctrl.held_dofs)))
    monkeypatch.setattr(ctrl, "linear_feedback", lambda: LinearFeedback(k, None, (0,)))
    monkeypatch.setattr(ctrl, "update_period", 0.002)
    with_fault = build_run(ctrl, RunOptions(faults=["thruster_port:dead@1"], compiled=True))
    assert with_fault.loop.fast is None


# ---- told of the fault --------------------------------------------------------------------------
def test_a_told_dp_allocation_drops_the_dead_thruster_and_fixes_the_stuck_angle():
    ctrl = _dp("csad")
    run_closed_loop(
        ctrl,
        "surface-dp",
        duration=2.0,
        faults=["thruster2:dead@0.5", "azimuth4:stuck@1"],
        fault_aware=True,
    )
    p = ctrl.problem
    assert p.unit_limits[1] == 0.0 and not np.any(p.unit_cols[1])
    assert p.rate_limits[3] == 0.0
    assert np.all(np.delete(p.rate_limits, 3) == ctrl.nominal_problem.rate_limits[0])
    # a new run starts intact
    run_closed_loop(ctrl, "surface-dp", duration=0.1)
    assert ctrl.problem is ctrl.nominal_problem


@pytest.mark.slow
def test_a_told_split_zoh_redesigns_for_a_stuck_unit_and_rides_through():
    """odyssey4-twin, a unit stuck at 15 s of a 30 s run: not told, split-zoh loses Z by more
    than a metre; told, it switches to the design with the stuck unit as a fixed thruster
    and holds within millimetres (measured 2.4 m / 3 mm RMS)."""
    rms = {}
    for told in (False, True):
        ctrl = make_controller("split-zoh", vehicle=TWIN)
        r = run_closed_loop(
            ctrl, "default", duration=30.0, faults=["assembly_port:stuck@15"], fault_aware=told
        )
        rms[told] = r.metrics["holding_rms"]
        assert (ctrl.design is not ctrl.nominal_design) == told
    assert rms[False]["Z"] > 0.5
    assert max(rms[True].values()) < 0.01
    assert ctrl.design.vehicle.fixed_thrusters[0].name == "thruster_port"


def test_split_zoh_says_in_one_line_when_nothing_is_left_to_redesign_for():
    ctrl = make_controller("split-zoh")  # odyssey4: one assembly
    with pytest.warns(UserWarning, match="no design for the remaining actuators"):
        r = run_closed_loop(
            ctrl, "default", duration=2.0, faults=["assembly:dead@1"], fault_aware=True
        )
    assert len(ctrl.redesign_notes) == 1 and "\n" not in ctrl.redesign_notes[0]
    assert ctrl.design is ctrl.nominal_design and not r.diverged


# ---- command line --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["run", "--fault", "x"], "--fault"),
        (["run", "--vehicle", TWIN, "--fault", "assembly_port:stuck@99"], "--fault"),
        (["run", "--fault-aware"], "--fault-aware"),
        (["run", "--controller", "direct-lqr", "--fault", "thruster_port:dead@1"], "--fault"),
        (
            [
                "run",
                "--controller",
                "nonlinear-thruster",
                "--fault",
                "assembly:stuck@1",
                "--fault-aware",
            ],
            "--fault-aware",
        ),  # fmt: skip
        (["failures", "--vehicle", "nope"], "--vehicle"),
    ],
)
def test_bad_fault_flags_are_one_line_and_exit_2(argv, flag, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main([*argv, "--no-rrd"] if argv[0] == "run" else argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"odyssey-sim: error: {flag}") and err.count("\n") == 1, err
    assert list(tmp_path.iterdir()) == []


def test_the_study_lists_every_single_failure():
    from odyssey_sim.studies.failures import single_failures

    csad = single_failures(get_vehicle("csad"))
    assert len(csad) == 12 and csad[0] == "thruster1:dead" and csad[-1] == "azimuth6:stuck"
    twin = single_failures(get_vehicle(TWIN))
    assert "cross_bow:dead" in twin and "assembly_port:stuck" in twin
