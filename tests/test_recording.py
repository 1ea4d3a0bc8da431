"""Rerun recordings of real runs, read back with ``rerun.chunk.RrdReader``, for two vehicles.

Runs: ``odyssey4`` with split-ZOH (with the model and properties) and direct LQR (model
rebuilt from ``traj.meta``: it has the ideal wrench), and ``odyssey4-twin`` open loop under a
controller written here that turns both units at different rates and fires every thruster. The
same assertions run on all three, written only in terms of ``traj.unit_names`` and
``traj.thruster_names``: a second vehicle is recorded with no vehicle-specific code.

Scalars are stored as float64 and compared with ``==``; translations, quaternions and arrow
vectors are stored as float32. Poses and arrows are checked against two independent
computations: MuJoCo's own forward kinematics of the logged ``qpos`` (``mj_kinematics``), and
the runner's ``applied_force`` (thruster directions turned by Rodrigues from the vehicle
description, not from the model).
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

import odyssey_sim
from odyssey_sim.closed_loop.runner import RunResult, run_closed_loop
from odyssey_sim.closed_loop.trajectory import POSE_NAMES
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand, UnitCommand
from odyssey_sim.io import outputs, recording
from odyssey_sim.io.recording import (
    ARROW_SCALE,
    DEFAULT_MAX_RATE_HZ,
    TIMELINE,
    change_indices,
    check_writable,
    sample_indices,
    save_recording,
)
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names


class TwinOpenLoop(Controller):
    """Open loop for any vehicle: unit ``i`` turns at ``(i + 1) (-1)^i`` rad/s and each thruster
    gets a thrust that changes every 0.2 s; fixed thrusters too."""

    name = "open-loop"

    def __init__(self, vehicle: str = "odyssey4-twin") -> None:
        super().__init__(vehicle=vehicle)
        self.update_period = 0.2

    def reset(self, measurement: Measurement) -> None:
        self.k = 0

    def update(self, measurement: Measurement) -> PlantCommand:
        self.k += 1
        level = 10.0 * np.sin(0.7 * self.k)
        units = {
            u.name: UnitCommand(
                thrust=tuple(level * (j + 1) for j in range(len(u.thrusters))),
                rate=(i + 1) * (-1.0) ** i,
            )
            for i, u in enumerate(self.vehicle.azimuth_units)
        }
        fixed = {f.name: 3.0 * (j + 1) * np.cos(0.5 * self.k) for j, f in
                 enumerate(self.vehicle.fixed_thrusters)}  # fmt: skip
        return PlantCommand(units=units, fixed=fixed)


PROPS = {
    "seed": 7,
    "cycle_s": 0.8,
    "parameters": {
        "Q": np.diag([1.0, 2.0, 3.0, 0.1, 0.1, 0.1]),
        "R": np.eye(2) * 0.5,
        "a": 0.3,
        "n": 2,
        "design": {"literal_eq8": True, "name": "split"},
    },
}


def _chunks(path: Path) -> dict[str, list]:
    """Entity path -> record batches (temporal and static chunks)."""
    out: dict[str, list] = {}
    for ch in RrdReader(path).store().stream().to_chunks():
        out.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    return out


@dataclasses.dataclass
class Recorded:
    name: str
    result: RunResult
    path: Path
    chunks: dict[str, list]

    @property
    def traj(self):  # noqa: ANN201
        return self.result.trajectory

    @property
    def idx(self) -> np.ndarray:
        return sample_indices(self.traj.t, DEFAULT_MAX_RATE_HZ)


@pytest.fixture(scope="module", params=["split-zoh", "direct-lqr", "twin-open-loop"])
def run(request, tmp_path_factory) -> Recorded:
    folder = tmp_path_factory.mktemp(request.param)
    if request.param == "twin-open-loop":
        result = run_closed_loop(TwinOpenLoop(), "default", duration=2.0)
        path = save_recording(result.trajectory, folder / "run.rrd", model=result.model)
    elif request.param == "direct-lqr":  # model rebuilt from traj.meta (ideal wrench included)
        result = run_closed_loop(make_controller("direct-lqr"), "default", duration=1.0)
        path = save_recording(result.trajectory, folder / "run.rrd")
    else:
        result = run_closed_loop(make_controller("split-zoh"), "default", duration=3.0)
        props = {**PROPS, "metrics": result.metrics}
        path = save_recording(result.trajectory, folder / "run.rrd", model=result.model,
                              properties=props)  # fmt: skip
    return Recorded(request.param, result, path, _chunks(path))


def temporal(chunks: dict[str, list], entity: str, component: str) -> tuple[np.ndarray, list]:
    """(time in ns, per-row values) of a temporal component, rows sorted by time."""
    times: list[int] = []
    values: list = []
    for rb in chunks[entity]:
        if TIMELINE not in rb.schema.names or component not in rb.schema.names:
            continue
        times += [int(v.value) for v in rb.column(TIMELINE)]
        values += rb.column(component).to_pylist()
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def scalars(chunks: dict[str, list], entity: str) -> tuple[np.ndarray, np.ndarray]:
    times, rows = temporal(chunks, f"/plots/{entity}", "Scalars:scalars")
    return times, np.asarray(rows, dtype=np.float64).reshape(len(times), -1)


def static_value(chunks: dict[str, list], entity: str, component: str) -> list:
    for rb in chunks[entity]:
        if TIMELINE not in rb.schema.names and component in rb.schema.names:
            return rb.column(component).to_pylist()[-1]
    raise KeyError(f"{entity}:{component}")


def ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def unit_entity(unit: str) -> str:
    return f"/world/hull/{unit}"


def arrow_entity(model: mujoco.MjModel, thruster: str, units: tuple[str, ...]) -> str:
    body = model.body(int(model.site(thruster).bodyid[0])).name
    return f"{unit_entity(body) if body in units else '/world/hull'}/thrust/{thruster}"


# ---- content -----------------------------------------------------------------------------------
@pytest.mark.slow
def test_every_unit_thruster_and_series_is_recorded(run):
    traj, model = run.traj, run.result.model
    expected = {"/world", "/world/setpoint", "/world/trail", "/world/hull"}
    expected |= {unit_entity(u) for u in traj.unit_names}
    expected |= {arrow_entity(model, t, traj.unit_names) for t in traj.thruster_names}
    expected |= {f"/plots/{s.entity}" for s in recording.series_specs(
        traj.unit_names, traj.thruster_names, traj.meta["held_dofs"])}  # fmt: skip
    expected |= {f"/plots/units/{u}/reference" for u in traj.unit_names} - {
        f"/plots/units/{u}/reference"
        for u in traj.unit_names
        if not np.isfinite(traj.unit_angle_ref[:, traj.unit_names.index(u)]).any()
    }
    expected |= {"/plots/position/setpoint", "/plots/attitude/setpoint", "/__properties/run"}
    missing = expected - set(run.chunks)
    assert not missing, f"missing entities: {sorted(missing)}"
    arrows = {e for e in run.chunks if "/thrust/" in e and e.startswith("/world")}
    assert len(arrows) == len(traj.thruster_names)  # one arrow per thruster, fixed ones too
    has_ideal = "/world/hull/ideal_wrench" in run.chunks
    assert has_ideal == (run.name == "direct-lqr")


def test_twin_has_two_units_and_fixed_thrusters(run):
    if run.name != "twin-open-loop":
        pytest.skip("the twin run")
    spec = get_vehicle("odyssey4-twin")
    assert len(run.traj.unit_names) == 2 and spec.fixed_thrusters
    for f in spec.fixed_thrusters:  # cross-body thrusters are drawn, and they push
        _, vec = temporal(run.chunks, f"/world/hull/thrust/{f.name}", "Arrows3D:vectors")
        assert np.abs(np.asarray(vec, dtype=float)).max() > 0.01
    for u in run.traj.unit_names:  # each unit's geoms under its own entity
        assert any(e.startswith(f"{unit_entity(u)}/geom/") for e in run.chunks)


def test_view_coordinates_mujoco_world_flu(run):
    import rerun as rr

    xyz = static_value(run.chunks, "/world", "ViewCoordinates:xyz")
    flu = rr.components.ViewCoordinatesBatch(rr.components.ViewCoordinates.FLU)
    # MuJoCo world: x Forward, y Left (port), z Up -- right-handed, z up
    assert xyz == flu.as_arrow_array().to_pylist() == [[5, 4, 1]]


def test_scalar_columns_equal_trajectory_exactly(run):
    traj, idx = run.traj, run.idx
    times, pos = scalars(run.chunks, "position")
    np.testing.assert_array_equal(times, ns(traj.t[idx]))
    np.testing.assert_array_equal(pos, traj.pose[idx, 0:3])  # float64, bit-exact
    _, att = scalars(run.chunks, "attitude")
    np.testing.assert_array_equal(att, np.degrees(traj.pose[idx, 3:6]))
    _, vel = scalars(run.chunks, "velocity")
    np.testing.assert_array_equal(vel, traj.nu[idx, :3])
    _, thrust = scalars(run.chunks, "thrust/actual")
    assert thrust.shape[1] == len(traj.thruster_names)  # one named column per thruster
    np.testing.assert_array_equal(thrust, traj.thrust_actual[idx])
    _, force = scalars(run.chunks, "applied_force")
    np.testing.assert_array_equal(force, traj.applied_force[idx])
    _, rate = scalars(run.chunks, "unit_rate")
    np.testing.assert_array_equal(rate, traj.unit_rate[idx])


def test_unit_angles_wrapped_accumulated_and_reference(run):
    traj, idx = run.traj, run.idx
    for k, u in enumerate(traj.unit_names):
        _, values = scalars(run.chunks, f"units/{u}")
        np.testing.assert_array_equal(values[:, 1], traj.unit_angle[idx, k])
        assert np.all(values[:, 0] > -np.pi) and np.all(values[:, 0] <= np.pi)
        np.testing.assert_allclose(np.exp(1j * values[:, 0]), np.exp(1j * values[:, 1]))
        ref = traj.unit_angle_ref[idx, k]
        finite = np.isfinite(ref)
        if finite.any():
            times, rec_ref = scalars(run.chunks, f"units/{u}/reference")
            np.testing.assert_array_equal(times, ns(traj.t[idx][finite]))  # NaN rows not sent
            np.testing.assert_array_equal(rec_ref[:, 0], ref[finite])


def test_held_signals_change_points_are_lossless(run):
    traj = run.traj
    for entity, full in (
        ("thrust/cmd", traj.thrust_cmd),
        ("split_zoh", traj.subinterval[:, None]),
        ("ideal_force/cmd", traj.ideal_wrench_cmd[:, :3]),
    ):
        times, rows = scalars(run.chunks, entity)
        assert len(times) == len(change_indices(full)) < len(traj)
        k = np.searchsorted(times, ns(traj.t), side="right") - 1  # step-after reconstruction
        np.testing.assert_array_equal(rows[k], full)


def test_running_metrics_end_at_the_metrics_values(run):
    traj, metrics = run.traj, run.result.metrics
    _, effort = scalars(run.chunks, "effort")
    assert effort[-1, 0] == pytest.approx(metrics["thrust_effort_Ns"], rel=1e-12)
    assert effort[-1, 1] == pytest.approx(metrics["azimuth_travel_rad"], rel=1e-12, abs=1e-15)
    assert np.all(np.diff(effort, axis=0) >= 0)
    _, rms = scalars(run.chunks, "metrics")
    held = traj.meta["held_dofs"]
    assert held == list(get_vehicle(traj.meta["vehicle"]).held_dofs)
    assert rms.shape[1] == len(held)
    for i, dof in enumerate(held):  # independent: one trapezoid over the whole run
        x = traj.pose[:, POSE_NAMES.index(dof)]
        x = np.degrees(x) if dof in ("phi", "theta", "psi") else x
        expected = np.sqrt(np.trapezoid(x * x, traj.t) / (traj.t[-1] - traj.t[0]))
        assert rms[-1, i] == pytest.approx(expected, rel=1e-9)


def _forward_kinematics(model: mujoco.MjModel, traj, rows: np.ndarray):
    """MuJoCo's world pose of every unit body for the logged qpos at ``rows``."""
    data = mujoco.MjData(model)
    out = {u: ([], []) for u in traj.unit_names}
    for r in rows:
        data.qpos[0:3], data.qpos[3:7] = traj.pos_mj[r], traj.quat_mj[r]
        for k, u in enumerate(traj.unit_names):
            data.qpos[model.joint(u).qposadr[0]] = traj.unit_angle[r, k]
        mujoco.mj_kinematics(model, data)
        for u in traj.unit_names:
            out[u][0].append(data.xpos[model.body(u).id].copy())
            out[u][1].append(data.xquat[model.body(u).id].copy())
    return {u: (np.array(p), np.array(q)) for u, (p, q) in out.items()}


def _rows(chunks, entity, n):
    _, trans = temporal(chunks, entity, "Transform3D:translation")
    _, quat = temporal(chunks, entity, "Transform3D:quaternion")
    t = np.asarray(trans, dtype=float).reshape(n, 3)
    q = np.asarray(quat, dtype=float).reshape(n, 4)[:, [3, 0, 1, 2]]  # xyzw -> wxyz
    return t, q


def _rotate(q, v):
    return recording.scene.quat_rotate(q, v)


def test_hull_and_unit_transforms_match_mujoco_kinematics(run):
    traj, idx, model = run.traj, run.idx, run.result.model
    times, trans = temporal(run.chunks, "/world/hull", "Transform3D:translation")
    np.testing.assert_array_equal(times, ns(traj.t[idx]))
    hull_p, hull_q = _rows(run.chunks, "/world/hull", len(idx))
    np.testing.assert_array_equal(hull_p.astype(np.float32), traj.pos_mj[idx].astype(np.float32))
    xyzw = traj.quat_mj[idx][:, [1, 2, 3, 0]].astype(np.float32)  # MuJoCo wxyz -> Rerun xyzw
    np.testing.assert_array_equal(hull_q[:, [1, 2, 3, 0]].astype(np.float32), xyzw)
    fk = _forward_kinematics(model, traj, idx)
    for u in traj.unit_names:
        p_rel, q_rel = _rows(run.chunks, unit_entity(u), len(idx))
        world_p = hull_p + _rotate(hull_q, p_rel)
        world_q = recording.scene.quat_mul(hull_q, q_rel)
        np.testing.assert_allclose(world_p, fk[u][0], atol=2e-6)
        same = np.abs(np.sum(world_q * fk[u][1], axis=1))  # q and -q are one rotation
        np.testing.assert_allclose(same, 1.0, atol=2e-6)


def test_arrows_add_up_to_the_applied_force(run):
    """Sum of every arrow, turned into the hull frame, = the runner's applied force (FLIP: the
    runner works in Fossen axes from the description, the arrows in MuJoCo axes from gears)."""
    traj, idx, model = run.traj, run.idx, run.result.model
    total = np.zeros((len(idx), 3))
    for name in (*traj.thruster_names, *(["ideal"] if run.name == "direct-lqr" else [])):
        entity = "/world/hull/ideal_wrench" if name == "ideal" else arrow_entity(
            model, name, traj.unit_names)  # fmt: skip
        _, vec = temporal(run.chunks, entity, "Arrows3D:vectors")
        v = np.asarray(vec, dtype=float).reshape(len(idx), 3)
        parent = entity.rsplit("/thrust/", 1)[0]
        if parent != "/world/hull" and "ideal" not in entity:
            _, q_rel = _rows(run.chunks, parent, len(idx))
            v = _rotate(q_rel, v)
        total += v / ARROW_SCALE
    expected = traj.applied_force[idx] @ FLIP.T
    np.testing.assert_allclose(total, expected, atol=1e-4 * max(1.0, np.abs(expected).max()))


def test_arrow_origins_are_the_sites(run):
    model, traj = run.result.model, run.traj
    for name in traj.thruster_names:
        origin = static_value(run.chunks, arrow_entity(model, name, traj.unit_names),
                              "Arrows3D:origins")  # fmt: skip
        np.testing.assert_allclose(origin[0], model.site(name).pos, atol=1e-7)


def test_geometry_has_model_dimensions(run):
    model = run.result.model
    hull = static_value(run.chunks, "/world/hull/geom/hull", "Ellipsoids3D:half_sizes")
    np.testing.assert_allclose(hull[0], model.geom("hull").size, rtol=1e-6)
    for u in run.traj.unit_names:
        for gid in np.flatnonzero(model.geom_bodyid == model.body(u).id):
            g = model.geom(int(gid))
            if int(g.type[0]) == mujoco.mjtGeom.mjGEOM_CYLINDER:
                entity = f"{unit_entity(u)}/geom/{g.name}"
                length = static_value(run.chunks, entity, "Cylinders3D:lengths")
                assert length[0] == pytest.approx(2 * g.size[1])


def test_trail_and_setpoint_are_static(run):
    (strip,) = static_value(run.chunks, "/world/trail", "LineStrips3D:strips")
    np.testing.assert_allclose(np.asarray(strip), run.traj.pos_mj, atol=1e-6)
    point = static_value(run.chunks, "/world/setpoint", "Points3D:positions")
    assert np.asarray(point).tolist() == [[0.0, 0.0, 0.0]]


def test_properties_present(run):
    prop = "/__properties/run"
    assert static_value(run.chunks, prop, "controller") == [run.traj.meta["controller"]]
    assert static_value(run.chunks, prop, "vehicle") == [run.traj.meta["vehicle"]]
    assert static_value(run.chunks, prop, "held_dofs") == run.traj.meta["held_dofs"]
    version = static_value(run.chunks, prop, "odyssey_sim_version")
    assert version == [odyssey_sim.__version__]
    rev = recording.git_revision()
    if rev is not None:  # this test runs from a git checkout in CI, but need not
        assert static_value(run.chunks, prop, "git_revision") == [rev]
    if run.name != "split-zoh":
        return
    assert static_value(run.chunks, prop, "seed") == [7]  # properties override traj.meta
    params = "/__properties/parameters"
    assert static_value(run.chunks, params, "Q") == PROPS["parameters"]["Q"].ravel().tolist()
    assert static_value(run.chunks, params, "Q.shape") == [6, 6]
    assert static_value(run.chunks, params, "design.literal_eq8") == [True]
    metrics = "/__properties/metrics"
    effort = static_value(run.chunks, metrics, "thrust_effort_Ns")
    assert effort == [run.result.metrics["thrust_effort_Ns"]]


def test_blueprint_names_the_vehicle_and_every_unit(run):
    reader = RrdReader(run.path)
    (blueprint,) = reader.blueprints()
    assert blueprint.application_id == "odyssey-sim"
    views: dict[str, tuple[str, str]] = {}
    for ch in reader.store(store=blueprint).stream().to_chunks():
        rb = ch.to_record_batch()
        if "ViewBlueprint:class_identifier" in rb.schema.names:
            name = rb.column("ViewBlueprint:display_name").to_pylist()[-1][0]
            kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
            origin = rb.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
            views[name] = (kind, origin)
    assert views[run.traj.meta["vehicle"]] == ("3D", "/world")
    origins = {origin for _, origin in views.values()}
    assert {f"/plots/units/{u}" for u in run.traj.unit_names} <= origins
    assert {"/plots/position", "/plots/thrust", "/plots/metrics", "/plots/effort"} <= origins


def test_recording_code_names_no_vehicle():
    """Generic by construction: no vehicle, unit or thruster name appears in the package."""
    names = set(vehicle_names())
    for v in map(get_vehicle, vehicle_names()):
        names |= {u.name for u in v.azimuth_units} | {t.name for t in v.all_thrusters}
    folder = Path(recording.__file__).parent
    for source in folder.glob("*.py"):
        text = source.read_text()
        for name in names:
            assert not re.search(rf"\b{re.escape(name)}\b", text), (source.name, name)


# ---- sampling and properties (a short synthetic-free run) ----------------------------------------
@pytest.fixture(scope="module")
def short_run() -> RunResult:
    return run_closed_loop(make_controller("split-zoh"), "default", duration=0.6)


def test_every_sample_when_max_rate_is_none(tmp_path, short_run):
    traj = short_run.trajectory
    path = save_recording(traj, tmp_path / "all.rrd", model=short_run.model, max_rate_hz=None)
    times, values = scalars(_chunks(path), "position")
    np.testing.assert_array_equal(times, ns(traj.t))
    np.testing.assert_array_equal(values, traj.pose[:, :3])
    idx = sample_indices(traj.t, DEFAULT_MAX_RATE_HZ)
    assert idx[0] == 0 and idx[-1] == len(traj) - 1
    assert np.all(np.diff(traj.t[idx])[:-1] >= 1 / DEFAULT_MAX_RATE_HZ - 1e-12)


def test_property_types_may_change_between_recordings(tmp_path, short_run):
    """Rerun keeps the first type logged for an AnyValues key process-wide unless arrays of an
    explicit type are sent: a later str/float value of an int key must still be stored."""
    traj, model = short_run.trajectory, short_run.model
    save_recording(traj, tmp_path / "a.rrd", model=model, properties={"seed": 1, "x": 1})
    save_recording(traj, tmp_path / "b.rrd", model=model, properties={"seed": "none", "x": 1.5})
    chunks = _chunks(tmp_path / "b.rrd")
    assert static_value(chunks, "/__properties/run", "seed") == ["none"]
    assert static_value(chunks, "/__properties/run", "x") == [1.5]


def test_change_indices():
    v = np.array([[1.0, np.nan], [1.0, np.nan], [2.0, np.nan], [2.0, np.nan], [2.0, np.nan]])
    assert change_indices(v).tolist() == [0, 2, 4]
    assert change_indices(np.array([[0.0], [1.0], [2.0]])).tolist() == [0, 1, 2]


# ---- paths and atomicity -------------------------------------------------------------------------
def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_missing_folder_raises_input_error(tmp_path, short_run):
    target = tmp_path / "nope" / "run.rrd"
    with pytest.raises(InputError, match="does not exist") as info:
        save_recording(short_run.trajectory, target)
    assert "\n" not in str(info.value)
    assert not target.exists() and _leftovers(tmp_path) == []


def test_parent_is_a_file_and_path_is_a_folder(tmp_path):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(InputError, match="not a folder|Not a directory"):
        check_writable(tmp_path / "file.txt" / "run.rrd")
    with pytest.raises(InputError, match="is a folder"):
        check_writable(tmp_path)
    assert _leftovers(tmp_path) == ["file.txt"]


def test_unwritable_folder_raises_input_error(tmp_path, short_run, monkeypatch):
    real_open = os.open

    def deny(path, *args, **kwargs):
        if str(path).startswith(str(tmp_path)):
            raise PermissionError(13, "Permission denied")
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(outputs.os, "open", deny)
    with pytest.raises(InputError, match="not writable .*Permission denied"):
        save_recording(short_run.trajectory, tmp_path / "run.rrd")
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("stage", ["write", "replace"])
def test_failure_mid_write_leaves_no_file(tmp_path, short_run, monkeypatch, stage):
    dest = tmp_path / "run.rrd"
    dest.write_bytes(b"previous recording")  # an earlier, complete file must survive

    if stage == "write":
        real = recording.series.series_values

        def late_boom(*args, **kwargs):  # fail after the 3-D scene is already streamed
            real(*args, **kwargs)
            raise RuntimeError("interrupted")

        monkeypatch.setattr(recording.series, "series_values", late_boom)
    else:

        def boom(*args, **kwargs):
            raise RuntimeError("interrupted")

        monkeypatch.setattr(outputs.os, "replace", boom)
    with pytest.raises(RuntimeError, match="interrupted"):
        save_recording(short_run.trajectory, dest, model=short_run.model)
    assert _leftovers(tmp_path) == ["run.rrd"]
    assert dest.read_bytes() == b"previous recording"


def test_bad_trajectory_and_model_raise_input_error(tmp_path, short_run):
    traj = short_run.trajectory
    bad = dataclasses.replace(traj, thrust_actual=traj.thrust_actual[:, :1])
    with pytest.raises(InputError, match="thrust_actual"):
        save_recording(bad, tmp_path / "bad.rrd")
    other = run_closed_loop(TwinOpenLoop(), "default", duration=0.2).model
    with pytest.raises(InputError, match="no body named 'assembly'"):
        save_recording(traj, tmp_path / "bad.rrd", model=other)  # not the model of this run
    assert _leftovers(tmp_path) == []
