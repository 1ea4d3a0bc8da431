"""The split-ZOH design object and every held-DOF set of every catalog vehicle.

For ``split-zoh`` and ``dp-allocation`` each non-empty subset of the DOFs a vehicle's thrusters
reach either gets a design whose closed loop is stable (eigenvalues computed here from the
design's own matrices, not read from the solver) or one ``InputError`` naming ``dofs``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing
import warnings

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.controllers.split_zoh import SplitZOH, SplitZOHDesign, design_split_zoh
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import field_kind
from odyssey_sim.linear.lifted import held_model, unreached_dofs, unreached_mode
from odyssey_sim.linear.model import thruster_input_matrix
from odyssey_sim.registry import controller_config, make_controller
from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names
from odyssey_sim.vehicles.spec import DOF_NAMES


def reachable_dofs(vehicle: str) -> tuple[str, ...]:
    """DOFs some single thruster pushes at some unit angle (each thruster on its own, not the
    units' equal split): the candidates a user may ask to hold."""
    spec = get_vehicle(vehicle)
    T = np.hstack([thruster_input_matrix(spec, DOF_NAMES, a) for a in (0.0, 0.7, 1.9, 3.3)])
    if not T.size:  # no thruster (REMUS 100: fins and an rpm propeller)
        return ()
    return tuple(d for d, r in zip(DOF_NAMES, np.abs(T).max(axis=1), strict=True) if r > 1e-9)


SUBSETS = [
    (vehicle, ",".join(sub))
    for vehicle in vehicle_names()
    for r in range(1, len(reachable_dofs(vehicle)) + 1)
    for sub in itertools.combinations(reachable_dofs(vehicle), r)
]
#: The held sets the fast loop (``pytest -m "not slow"``) designs: one or two per vehicle, the
#: refusals and the vehicles' own held sets among them; every other set is marked slow.
FAST_SETS = {
    ("odyssey4", "X,Z,theta"),
    ("odyssey4", "phi"),
    ("odyssey4", "X,Y,Z,phi,theta,psi"),
    ("odyssey4-twin", "X,Z,theta"),
    ("csad", "X,Y,psi"),
    ("supply", "X,Y,psi"),
}


def _cases() -> list:
    return [
        pytest.param(v, d, marks=() if (v, d) in FAST_SETS else pytest.mark.slow)
        for v, d in SUBSETS
    ]


#: The sets refused, measured: Odyssey IV's roll alone (neither the vectored pair, whose equal
#: split cancels its roll moments, nor the centreline cross-body pair can roll the hull; the
#: twin's two units sit port and starboard, so their levels do roll it).
REFUSED = {("odyssey4", "phi")}


def test_the_catalog_vehicles_reach_the_dofs_the_table_assumes():
    assert reachable_dofs("odyssey4") == DOF_NAMES
    assert reachable_dofs("odyssey4-twin") == DOF_NAMES
    assert reachable_dofs("csad") == ("X", "Y", "phi", "theta", "psi")  # no heave thrust
    assert len(SUBSETS) == sum(2 ** len(reachable_dofs(v)) - 1 for v in vehicle_names())
    assert sum(1 for v, _ in SUBSETS if v in ("odyssey4", "odyssey4-twin", "csad")) == 63 + 63 + 31


def _unitless(vehicle: str) -> bool:
    """A vehicle with fixed thrusters only (Fossen's supply vessel, semi-submersible, Otter):
    split-ZOH's levels ride on a turning unit, so it refuses such a vehicle in one line."""
    return not get_vehicle(vehicle).azimuth_units


def _split_zoh_radius(c: SplitZOH) -> float:
    aug = c.design.augmented
    return float(np.max(np.abs(np.linalg.eigvals(aug.Phi - aug.Gamma @ c.design.K))))


@pytest.mark.parametrize("vehicle, dofs", _cases())
def test_split_zoh_designs_or_refuses_every_held_set(vehicle, dofs):
    if _unitless(vehicle):
        with pytest.raises(InputError, match="needs an azimuth unit") as info:
            make_controller("split-zoh", vehicle=vehicle, dofs=dofs)
        assert "\n" not in str(info.value)
        return
    if (vehicle, dofs) in REFUSED:
        with pytest.raises(InputError, match=f"^dofs {dofs}: no actuator") as info:
            make_controller("split-zoh", vehicle=vehicle, dofs=dofs)
        assert info.value.parameter == "dofs" and "\n" not in str(info.value)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # unstable on the exact rotating model would warn
        c = make_controller("split-zoh", vehicle=vehicle, dofs=dofs)
    p = 2 * len(c.held_dofs)
    assert c.held_dofs == tuple(dofs.split(","))
    assert c.Phi.shape == (p, p) and c.Q.shape == (p, p)
    assert _split_zoh_radius(c) < 1.0
    assert c.exact_model_radius < 1.0


@pytest.mark.parametrize("vehicle, dofs", _cases())
def test_dp_allocation_designs_or_refuses_every_held_set(vehicle, dofs):
    if (vehicle, dofs) in REFUSED:
        with pytest.raises(InputError, match=f"^dofs {dofs}: no actuator") as info:
            make_controller("dp-allocation", vehicle=vehicle, dofs=dofs)
        assert info.value.parameter == "dofs"
        return
    # the vessel LQR itself (a surface vessel's own default adds integral action, whose
    # refusal on a DOF its actuators barely reach is tested in tests/test_dp_scaling.py)
    c = make_controller("dp-allocation", vehicle=vehicle, dofs=dofs, integral=False)
    A_cl = c.model.A - c.model.force_input @ c.basis @ c.K
    assert np.max(np.linalg.eigvals(A_cl).real) < 0.0


def test_a_dof_no_thruster_reaches_is_refused_alone_and_held_passively_with_others():
    """CSAD's heave: no pod pushes vertically. Alone it is refused; with surge the design
    holds surge and leaves heave to its hydrostatic restoring, which the PBH test accepts."""
    for name in ("split-zoh", "dp-allocation"):
        with pytest.raises(InputError, match="^dofs Z: no actuator of vehicle 'csad'"):
            make_controller(name, vehicle="csad", dofs="Z")
    model = held_model("csad", ("X", "Z"))
    assert unreached_dofs(model) == ("Z",)
    assert np.all(np.linalg.eigvals(model.A[np.ix_([1, 3], [1, 3])]).real < 0)  # heave decays
    c = make_controller("split-zoh", vehicle="csad", dofs="X,Z")
    assert _split_zoh_radius(c) < 1.0


def test_an_unstable_dof_no_thruster_reaches_is_refused_by_the_pbh_test():
    """Without the cross-body pair nothing pushes Odyssey IV sideways, and sway drifts
    (an eigenvalue at 0 / |z| = 1): holding Y is refused, naming the DOF and the test."""
    spec = dataclasses.replace(
        get_vehicle("odyssey4"), name="no-cross", fixed_thrusters=(), held_dofs=("X", "Y", "Z")
    )
    model = held_model(spec)
    assert unreached_dofs(model) == ("Y",)
    with pytest.raises(InputError, match=r"mostly Y\) is unstable and no actuator acts on it"):
        make_controller("split-zoh", vehicle=spec)
    with pytest.raises(InputError, match=r"mostly Y\) is unstable and no actuator acts on it"):
        make_controller("dp-allocation", vehicle=spec)


def test_pbh_test_finds_exactly_the_unreached_unstable_mode():
    """``unreached_mode`` on hand-made models: a reached integrator, an unreached stable mode
    (stabilisable), an unreached integrator (not), in discrete and continuous time."""
    A = np.diag([0.0, -1.0])
    assert unreached_mode(A, [[1.0], [0.0]], discrete=False) is None
    lam, w = unreached_mode(A, [[0.0], [1.0]], discrete=False)
    assert lam == 0.0 and abs(w[0]) == pytest.approx(1.0)
    Phi = np.diag([1.0, 0.5])
    assert unreached_mode(Phi, [[1.0], [0.0]], discrete=True) is None
    lam, w = unreached_mode(Phi, [[0.0], [1.0]], discrete=True)
    assert lam == 1.0 and abs(w[0]) == pytest.approx(1.0)


@pytest.mark.parametrize("n", [1, 2])
def test_n_below_3_is_refused_naming_the_unreached_dof(n):
    """One level per turn averages out; two half-turn levels push along U only: heave (Z)
    is the DOF no level reaches (``centered`` phase puts the levels on +U and -U)."""
    with pytest.raises(InputError, match=r"with n=\d: the mode at \|z\| = 1 \(mostly Z\)") as e:
        SplitZOH(n=n)
    assert e.value.parameter == "n"


def test_vehicle_held_dofs_without_theta_gets_a_design():
    """``VehicleSpec(held_dofs=("X", "Z"))`` (the vehicle's own held set, no option)."""
    spec = dataclasses.replace(get_vehicle("odyssey4"), name="odyssey4-xz", held_dofs=("X", "Z"))
    c = SplitZOH(vehicle=spec)
    assert c.held_dofs == ("X", "Z") and c.K.shape == (4, 4 + 1)
    assert _split_zoh_radius(c) < 1.0


# ---- the design object ---------------------------------------------------------------------
def test_design_is_frozen_and_computed_once_from_the_config():
    c = SplitZOH()
    d = c.design
    assert isinstance(d, SplitZOHDesign)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.n = 5  # type: ignore[misc]
    for array in (d.Phi, d.Gamma, d.Q, d.channel_limits):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0
    # the same config gives the same design to the bit; the runtime reads it through
    again = design_split_zoh(c.config)
    np.testing.assert_array_equal(again.K, d.K)
    assert c.K is d.K and c.Phi is d.Phi and c.cycle == d.cycle == 1.0
    assert d.widths == (0.25,) * 4 and sum(d.widths) == d.cycle
    # running the controller changes no design array
    K0 = d.K.copy()
    c.reset(_meas(0.0))
    for j in range(8):
        c.update(_meas(0.25 * j, state=(0.3, 0.3, 0.087, 0.0, 0.0, 0.0)))
    np.testing.assert_array_equal(d.K, K0)


def test_design_predict_is_the_runtime_law_on_the_design_model():
    """The design's own prediction uses the same law as the runtime's :meth:`levels`."""
    c = SplitZOH()
    x0 = np.array([0.3, 0.3, 0.087, 0.0, 0.0, 0.0])
    pred = c.design.predict(x0, 3)
    x, delay = x0.copy(), 0.0
    for k in range(3):
        u = c.levels(x, delay)
        x, delay = c.Phi @ x + c.Gamma @ u, u[-1]
        np.testing.assert_allclose(pred[k + 1], x, rtol=0, atol=0)


def _meas(t, state=(0.0,) * 6):
    from odyssey_sim.interfaces import Measurement

    return Measurement(
        t=t,
        state=np.array(state, dtype=float),
        unit_angles={"assembly": -math.pi / 4},
        unit_rates={"assembly": 2 * math.pi},
    )


# ---- short closed-loop runs that settle ----------------------------------------------------
#: Each subset on a scenario that starts it off its set point in those DOFs (a subset that
#: leaves yaw free is not run in a current: the hull yaws away and the held surge/heave
#: design, linearised at zero yaw, loses its axes; measured, not a design flaw).
SETTLE_CASES = [
    ("split-zoh", "odyssey4", "X,Z", "default"),
    ("split-zoh", "odyssey4", "X,Y,Z,psi", "station-keeping"),
    ("split-zoh", "odyssey4-twin", "Z,theta", "default"),
    ("split-zoh", "csad", "X,Y", "surface-dp"),
    ("dp-allocation", "odyssey4", "X,Z", "default"),
    ("dp-allocation", "csad", "X,psi", "surface-dp"),
]


@pytest.mark.parametrize("controller, vehicle, dofs, scenario", SETTLE_CASES)
@pytest.mark.slow
def test_held_subsets_settle_on_the_plant(controller, vehicle, dofs, scenario):
    ctrl = make_controller(controller, vehicle=vehicle, dofs=dofs)
    m = run_closed_loop(ctrl, scenario).metrics
    assert not m["diverged"]
    ts = m["settling_time_s"]
    assert set(ts) == set(dofs.split(","))
    for dof in dofs.split(","):
        assert ts[dof] is not None, (dof, ts)


def test_every_config_field_bound_is_checked_by_the_config():
    """Every bounded float field of every registered config refuses a value just outside its
    bound, with the validation wording and ``parameter`` set, and accepts the bound itself
    when closed; ints refuse floats and bools, bools refuse ints."""
    from odyssey_sim.registry import list_controllers

    checked = 0
    for name in list_controllers():
        config = controller_config(name)
        hints = typing.get_type_hints(config)
        for f in dataclasses.fields(config):
            meta = f.metadata
            kind, _ = field_kind(hints[f.name])
            if "low" in meta and kind is float:
                low = meta["low"]
                bad = low if meta.get("low_open") else low - 1.0
                with pytest.raises(InputError, match=f"^{f.name} must be a finite number in") as e:
                    config(**{f.name: bad})
                assert e.value.parameter == f.name
                checked += 1
            if "high" in meta and kind is float:
                with pytest.raises(InputError, match=f"^{f.name} must be"):
                    config(**{f.name: meta["high"] * 2 + 1})
                assert getattr(config(**{f.name: meta["high"]}), f.name) == meta["high"]
                checked += 1
            if kind is int:
                for bad in (4.0, True):
                    with pytest.raises(InputError, match=f"^{f.name} must be an integer"):
                        config(**{f.name: bad})
                checked += 1
            if kind is bool:
                with pytest.raises(InputError, match=f"^{f.name} must be True or False"):
                    config(**{f.name: 1})
                checked += 1
            if meta.get("choices"):
                with pytest.raises(InputError, match=f"^{f.name} must be one of"):
                    config(**{f.name: "bogus"})
                checked += 1
    assert checked >= 20


def test_config_checks_nan_in_sequences_and_normalises_numbers():
    cfg = controller_config("split-zoh")
    with pytest.raises(InputError, match="^Q must be finite"):
        cfg(Q=(1.0, float("nan"), 1.0, 1.0, 1.0, 1.0))
    with pytest.raises(InputError, match=r"^sweep_amplitude must be a finite number in \(0, 3"):
        cfg(sweep_amplitude=4.0)
    assert type(cfg(cycle=2).cycle) is float and type(cfg(cycle=np.float64(2.0)).cycle) is float
    with pytest.raises(InputError, match="^vehicle must be one of"):
        cfg(vehicle="nowhere")
