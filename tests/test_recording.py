"""Rerun recordings: read the ``.rrd`` back with ``rerun.chunk.RrdReader`` and check content.

Scalars are stored as float64 and compared with ``==`` to the trajectory; translations and
quaternions are stored by Rerun as float32 and compared with the trajectory cast to float32.
The timeline is a duration in integer nanoseconds (compared after rounding ``t * 1e9``).
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

import odyssey_sim
from odyssey_sim.closed_loop.metrics import azimuth_travel, thrust_effort
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError
from odyssey_sim.io import recording
from odyssey_sim.io.recording import (
    ARROW_SCALE,
    TIMELINE,
    change_indices,
    check_writable,
    sample_indices,
    save_recording,
)
from odyssey_sim.plant.mjcf import build_odyssey_mjcf

N = 2000
DT = 0.02  # 50 Hz: at the default max rate, so every sample is recorded


def synthetic_trajectory(n: int = N, dt: float = DT) -> Trajectory:
    """Analytic signals with a pitch, a turning assembly, held commands and a NaN reference."""
    t = np.arange(n) * dt
    theta = 0.2 * np.sin(0.7 * t)
    x = 1.5 * np.exp(-0.1 * t) * np.cos(0.3 * t)
    z = -0.5 * np.exp(-0.2 * t)
    state = np.column_stack([x, z, theta, np.gradient(x, t), np.gradient(z, t), 0.14 * t])
    alpha = 0.9 * t  # accumulates past 2 pi
    hold = np.floor(t / 0.8) * 0.8  # an 0.8 s control cycle
    thrust_cmd = np.column_stack([10 * np.cos(hold), 12 * np.sin(hold)])
    ideal_cmd = np.column_stack([5 * np.sin(hold), -3 * np.cos(hold)])
    ref = np.where(t < 0.5 * t[-1], np.nan, alpha + 0.01)
    return Trajectory(
        t=t,
        state=state,
        nu=np.column_stack([np.cos(t), 0 * t, np.sin(t), 0 * t, 0.1 * np.cos(t), 0 * t]),
        pos_mj=np.column_stack([x, 0.01 * t, -z]),
        quat_mj=np.column_stack(
            [np.cos(-theta / 2), 0 * t, np.sin(-theta / 2), 0 * t]
        ),  # nose-up theta
        assembly_angle=alpha,
        assembly_angle_ref=ref,
        assembly_rate=np.full(n, 0.9),
        thrust_cmd=thrust_cmd,
        thrust_actual=0.9 * thrust_cmd + 0.1 * np.sin(t)[:, None],
        ideal_force_cmd=ideal_cmd,
        ideal_force_actual=0.95 * ideal_cmd,
        applied_force=np.column_stack([np.sin(t), np.cos(2 * t)]) * 20,
        azimuth=alpha,
        subinterval=(np.floor(t / 0.4) % 2).astype(int),
        meta={"controller": "split-zoh", "scenario": "offset-all"},
    )


PROPS = {
    "seed": 7,
    "cycle_s": 0.8,
    "parameters": {
        "Q": np.diag([1.0, 2.0, 3.0, 0.1, 0.1, 0.1]),
        "R": np.eye(2) * 0.5,
        "a": 0.3,
        "b": 0.7,
        "dt": 0.8,
        "n": 2,
        "design": {"literal_eq8": True, "name": "split"},
    },
}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(build_odyssey_mjcf())


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    return synthetic_trajectory()


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory, traj: Trajectory, model) -> Path:
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    out = save_recording(traj, path, model=model, properties=PROPS)
    assert out == path
    return path


@pytest.fixture(scope="module")
def chunks(rrd: Path) -> dict[str, list]:
    """Entity path -> list of record batches (temporal and static chunks)."""
    by_entity: dict[str, list] = {}
    for ch in RrdReader(rrd).store().stream().to_chunks():
        by_entity.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    return by_entity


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


def static_value(chunks: dict[str, list], entity: str, component: str) -> list:
    for rb in chunks[entity]:
        if TIMELINE not in rb.schema.names and component in rb.schema.names:
            return rb.column(component).to_pylist()[-1]
    raise KeyError(f"{entity}:{component}")


def ns(t: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


# ---- content -----------------------------------------------------------------------------------
def test_entity_paths_exist(chunks):
    expected = {
        "/world",
        "/world/setpoint",
        "/world/trail",
        "/world/hull",
        "/world/hull/geom/hull",
        "/world/hull/geom/fin_port",
        "/world/hull/geom/fin_starboard",
        "/world/hull/ideal_force",
        "/world/hull/assembly",
        "/world/hull/assembly/geom/shaft",
        "/world/hull/assembly/geom/pod_port",
        "/world/hull/assembly/geom/pod_starboard",
        "/world/hull/assembly/thrust_port",
        "/world/hull/assembly/thrust_starboard",
        *(f"/plots/{entity}" for entity, *_ in recording.SERIES),
        "/plots/position/setpoint",
        "/plots/pitch/setpoint",
        "/plots/assembly/reference",
        "/__properties/run",
        "/__properties/parameters",
    }
    missing = expected - set(chunks)
    assert not missing, f"missing entities: {sorted(missing)}"


def test_view_coordinates_mujoco_world(chunks):
    import rerun as rr

    xyz = static_value(chunks, "/world", "ViewCoordinates:xyz")
    flu = rr.components.ViewCoordinatesBatch(rr.components.ViewCoordinates.FLU)
    # MuJoCo world: x Forward, y Left (port), z Up -- right-handed, z up
    assert xyz == flu.as_arrow_array().to_pylist() == [[5, 4, 1]]


def test_scalar_columns_equal_trajectory_exactly(chunks, traj):
    times, rows = temporal(chunks, "/plots/position", "Scalars:scalars")
    np.testing.assert_array_equal(times, ns(traj.t))  # every sample recorded at 50 Hz
    values = np.asarray(rows, dtype=np.float64)
    assert values.shape == (N, 2)
    np.testing.assert_array_equal(values[:, 0], traj.state_column("X"))  # float64, bit-exact
    np.testing.assert_array_equal(values[:, 1], traj.state_column("Z"))
    _, pitch = temporal(chunks, "/plots/pitch", "Scalars:scalars")
    np.testing.assert_array_equal(np.asarray(pitch)[:, 0], np.degrees(traj.state_column("theta")))
    _, vel = temporal(chunks, "/plots/velocity", "Scalars:scalars")
    np.testing.assert_array_equal(np.asarray(vel), traj.nu[:, :3])


def test_assembly_wrapped_accumulated_and_reference(chunks, traj):
    _, rows = temporal(chunks, "/plots/assembly", "Scalars:scalars")
    values = np.asarray(rows)
    np.testing.assert_array_equal(values[:, 1], traj.assembly_angle)
    assert values[:, 1].max() > 2 * np.pi  # accumulated past one turn
    assert np.all(values[:, 0] > -np.pi) and np.all(values[:, 0] <= np.pi)
    np.testing.assert_allclose(np.exp(1j * values[:, 0]), np.exp(1j * traj.assembly_angle))
    times, ref = temporal(chunks, "/plots/assembly/reference", "Scalars:scalars")
    finite = np.isfinite(traj.assembly_angle_ref)
    np.testing.assert_array_equal(times, ns(traj.t[finite]))  # NaN rows not sent
    np.testing.assert_array_equal(np.asarray(ref)[:, 0], traj.assembly_angle_ref[finite])


def test_held_signals_change_points_are_lossless(chunks, traj):
    times, rows = temporal(chunks, "/plots/thrust/cmd", "Scalars:scalars")
    assert len(times) < N / 10  # only the 0.8 s cycle changes
    # reconstruct by step-after (zero-order hold) and compare at every sample
    k = np.searchsorted(times, ns(traj.t), side="right") - 1
    np.testing.assert_array_equal(np.asarray(rows)[k], traj.thrust_cmd)
    times, rows = temporal(chunks, "/plots/split_zoh", "Scalars:scalars")
    k = np.searchsorted(times, ns(traj.t), side="right") - 1
    np.testing.assert_array_equal(np.asarray(rows)[k, 0], traj.subinterval)
    _, actual = temporal(chunks, "/plots/thrust/actual", "Scalars:scalars")
    np.testing.assert_array_equal(np.asarray(actual), traj.thrust_actual)


def test_running_metrics_end_at_metrics_values(chunks, traj):
    _, rows = temporal(chunks, "/plots/effort", "Scalars:scalars")
    effort = np.asarray(rows)
    assert effort[-1, 0] == pytest.approx(thrust_effort(traj.t, traj.applied_force), rel=1e-12)
    assert effort[-1, 1] == pytest.approx(azimuth_travel(traj.azimuth), rel=1e-12)
    assert np.all(np.diff(effort, axis=0) >= 0)
    _, rms = temporal(chunks, "/plots/metrics", "Scalars:scalars")
    x = traj.state_column("X")
    assert np.asarray(rms)[-1, 0] == pytest.approx(
        np.sqrt(np.trapezoid(x * x, traj.t) / traj.t[-1]), rel=1e-9
    )


def test_hull_transform_equals_pos_and_quat(chunks, traj):
    times, trans = temporal(chunks, "/world/hull", "Transform3D:translation")
    np.testing.assert_array_equal(times, ns(traj.t))
    trans = np.asarray(trans, np.float32).reshape(N, 3)  # one translation per row
    np.testing.assert_array_equal(trans, traj.pos_mj.astype(np.float32))
    _, quat = temporal(chunks, "/world/hull", "Transform3D:quaternion")
    xyzw = traj.quat_mj[:, [1, 2, 3, 0]].astype(np.float32)  # MuJoCo wxyz -> Rerun xyzw
    np.testing.assert_array_equal(np.asarray(quat, np.float32).reshape(N, 4), xyzw)


def test_assembly_rotates_about_hull_y_axis(chunks, traj, model):
    _, quat = temporal(chunks, "/world/hull/assembly", "Transform3D:quaternion")
    q = np.asarray(quat, dtype=float).reshape(N, 4)
    a = traj.assembly_angle
    expected = np.column_stack([0 * a, np.sin(a / 2), 0 * a, np.cos(a / 2)])  # about +y
    np.testing.assert_allclose(q, expected, atol=1e-6)
    _, trans = temporal(chunks, "/world/hull/assembly", "Transform3D:translation")
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "assembly")
    trans = np.asarray(trans).reshape(N, 3)
    np.testing.assert_allclose(trans, np.tile(model.body_pos[body], (N, 1)), atol=1e-7)


def test_thrust_arrows_scaled_along_assembly_x(chunks, traj, model):
    for i, side in enumerate(("port", "starboard")):
        entity = f"/world/hull/assembly/thrust_{side}"
        _, vec = temporal(chunks, entity, "Arrows3D:vectors")
        v = np.asarray(vec, dtype=np.float64)[:, 0, :]
        np.testing.assert_allclose(v[:, 0], ARROW_SCALE * traj.thrust_actual[:, i], rtol=1e-6)
        assert np.all(v[:, 1:] == 0)
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"thruster_{side}")
        origin = static_value(chunks, entity, "Arrows3D:origins")
        np.testing.assert_allclose(origin[0], model.site_pos[site], atol=1e-7)
    _, vec = temporal(chunks, "/world/hull/ideal_force", "Arrows3D:vectors")
    v = np.asarray(vec, dtype=np.float64)[:, 0, :]
    np.testing.assert_allclose(v[:, 0], ARROW_SCALE * traj.ideal_force_actual[:, 0], rtol=1e-6)
    np.testing.assert_allclose(v[:, 2], -ARROW_SCALE * traj.ideal_force_actual[:, 1], rtol=1e-6)


def test_geometry_has_model_dimensions(chunks, model):
    def size(name: str) -> np.ndarray:
        return model.geom_size[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)]

    hull = static_value(chunks, "/world/hull/geom/hull", "Ellipsoids3D:half_sizes")
    np.testing.assert_allclose(hull[0], size("hull"), rtol=1e-6)
    fin = static_value(chunks, "/world/hull/geom/fin_port", "Boxes3D:half_sizes")
    np.testing.assert_allclose(fin[0], size("fin_port"), rtol=1e-6)
    pod = size("pod_port")
    length = static_value(chunks, "/world/hull/assembly/geom/pod_port", "Cylinders3D:lengths")
    radius = static_value(chunks, "/world/hull/assembly/geom/pod_port", "Cylinders3D:radii")
    assert length[0] == pytest.approx(2 * pod[1]) and radius[0] == pytest.approx(pod[0])


def test_trail_and_setpoint_are_static(chunks, traj):
    (strip,) = static_value(chunks, "/world/trail", "LineStrips3D:strips")
    np.testing.assert_allclose(np.asarray(strip), traj.pos_mj, atol=1e-6)
    point = static_value(chunks, "/world/setpoint", "Points3D:positions")
    assert np.asarray(point).tolist() == [[0.0, 0.0, 0.0]]


def test_properties_present(chunks):
    run = {k: static_value(chunks, "/__properties/run", k) for k in ("controller", "seed")}
    assert run == {"controller": ["split-zoh"], "seed": [7]}
    assert static_value(chunks, "/__properties/run", "scenario") == ["offset-all"]
    assert static_value(chunks, "/__properties/run", "cycle_s") == [0.8]
    version = static_value(chunks, "/__properties/run", "odyssey_sim_version")
    assert version == [odyssey_sim.__version__]
    rev = recording.git_revision()
    if rev is not None:  # this test runs from a git checkout in CI, but need not
        assert static_value(chunks, "/__properties/run", "git_revision") == [rev]
    params = "/__properties/parameters"
    assert static_value(chunks, params, "Q") == PROPS["parameters"]["Q"].ravel().tolist()
    assert static_value(chunks, params, "Q.shape") == [6, 6]
    assert static_value(chunks, params, "R") == [0.5, 0.0, 0.0, 0.5]
    assert static_value(chunks, params, "a") == [0.3]
    assert static_value(chunks, params, "b") == [0.7]
    assert static_value(chunks, params, "dt") == [0.8]
    assert static_value(chunks, params, "n") == [2]
    assert static_value(chunks, params, "design.literal_eq8") == [True]
    assert static_value(chunks, params, "design.name") == ["split"]


def test_blueprint_stored(rrd):
    reader = RrdReader(rrd)
    (blueprint,) = reader.blueprints()
    assert blueprint.application_id == "odyssey-sim"
    views: dict[str, tuple[str, str]] = {}  # display name -> (view class, origin)
    containers: set[str] = set()
    for ch in reader.store(store=blueprint).stream().to_chunks():
        rb = ch.to_record_batch()
        cols = set(rb.schema.names)
        if "ViewBlueprint:class_identifier" in cols:
            name = rb.column("ViewBlueprint:display_name").to_pylist()[-1][0]
            kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
            origin = rb.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
            views[name] = (kind, origin)
        if "ContainerBlueprint:display_name" in cols:
            containers.add(rb.column("ContainerBlueprint:display_name").to_pylist()[-1][0])
    assert views["Odyssey IV"] == ("3D", "/world")
    assert views["Position X, Z (m)"] == ("TimeSeries", "/plots/position")
    assert views["Split-ZOH sub-interval"] == ("TimeSeries", "/plots/split_zoh")
    origins = {origin for _, origin in views.values()}
    assert {f"/plots/{entity.split('/')[0]}" for entity, *_ in recording.SERIES} <= origins
    assert {"States", "Velocities", "Assembly", "Thrust", "Split-ZOH & metrics"} <= containers


def test_property_types_may_change_between_recordings(tmp_path, model):
    """Rerun's AnyValues keeps a process-global "first type wins" registry; we bypass it."""
    traj = synthetic_trajectory(50)
    save_recording(traj, tmp_path / "a.rrd", model=model, properties={"seed": 1, "x": 1})
    save_recording(traj, tmp_path / "b.rrd", model=model, properties={"seed": "none", "x": 1.5})
    rbs = {
        ch.entity_path: ch.to_record_batch()
        for ch in RrdReader(tmp_path / "b.rrd").store().stream().to_chunks()
        if ch.entity_path == "/__properties/run"
    }
    rb = rbs["/__properties/run"]
    assert rb.column("seed").to_pylist() == [["none"]]
    assert rb.column("x").to_pylist() == [[1.5]]


def test_default_model_and_no_properties(tmp_path):
    out = save_recording(synthetic_trajectory(20), tmp_path / "d.rrd")
    assert out.is_file() and out.stat().st_size > 0


# ---- sampling ----------------------------------------------------------------------------------
def test_decimation_keeps_exact_values_at_recorded_samples(tmp_path, model):
    traj = synthetic_trajectory(1001, dt=0.002)  # 500 Hz physics-rate log
    path = save_recording(traj, tmp_path / "fast.rrd", model=model)
    idx = sample_indices(traj.t, recording.DEFAULT_MAX_RATE_HZ)
    assert idx[0] == 0 and idx[-1] == len(traj) - 1
    assert np.all(np.diff(traj.t[idx])[:-1] >= 1 / recording.DEFAULT_MAX_RATE_HZ - 1e-12)
    rows = [
        ch.to_record_batch()
        for ch in RrdReader(path).store().stream().to_chunks()
        if ch.entity_path == "/plots/position" and not ch.is_static
    ]
    x = np.concatenate([np.asarray(rb.column("Scalars:scalars").to_pylist())[:, 0] for rb in rows])
    np.testing.assert_array_equal(np.sort(x), np.sort(traj.state_column("X")[idx]))
    everything = save_recording(traj, tmp_path / "all.rrd", model=model, max_rate_hz=None)
    n = sum(
        ch.num_rows
        for ch in RrdReader(everything).store().stream().to_chunks()
        if ch.entity_path == "/plots/position" and not ch.is_static
    )
    assert n == len(traj)


def test_change_indices():
    v = np.array([[1.0, np.nan], [1.0, np.nan], [2.0, np.nan], [2.0, np.nan], [2.0, np.nan]])
    assert change_indices(v).tolist() == [0, 2, 4]
    assert change_indices(np.array([[0.0], [1.0], [2.0]])).tolist() == [0, 1, 2]


# ---- paths and atomicity -------------------------------------------------------------------------
def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_missing_folder_raises_input_error(tmp_path, traj):
    target = tmp_path / "nope" / "run.rrd"
    with pytest.raises(InputError, match="does not exist") as info:
        save_recording(traj, target)
    assert "\n" not in str(info.value)
    assert not target.exists() and _leftovers(tmp_path) == []


def test_parent_is_a_file_and_path_is_a_folder(tmp_path, traj):
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(InputError, match="not a folder"):
        check_writable(tmp_path / "file.txt" / "run.rrd")
    with pytest.raises(InputError, match="is a folder"):
        check_writable(tmp_path)
    assert _leftovers(tmp_path) == ["file.txt"]


def test_unwritable_folder_raises_input_error(tmp_path, traj, monkeypatch):
    if os.geteuid() != 0:  # a real read-only folder (root ignores permissions)
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            with pytest.raises(InputError, match="not writable"):
                save_recording(traj, ro / "run.rrd")
            assert _leftovers(ro) == []
        finally:
            ro.chmod(0o700)
    real_open = os.open

    def deny(path, *args, **kwargs):
        if str(path).startswith(str(tmp_path)):
            raise PermissionError(13, "Permission denied")
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(recording.os, "open", deny)
    with pytest.raises(InputError, match="not writable .*Permission denied"):
        save_recording(traj, tmp_path / "run.rrd")
    assert not (tmp_path / "run.rrd").exists()


def test_check_writable_leaves_nothing(tmp_path):
    assert check_writable(tmp_path / "x.rrd") == tmp_path / "x.rrd"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("stage", ["write", "replace"])
def test_failure_mid_write_leaves_no_file(tmp_path, traj, model, monkeypatch, stage):
    dest = tmp_path / "run.rrd"
    dest.write_bytes(b"previous recording")  # an earlier, complete file must survive

    def boom(*args, **kwargs):
        raise RuntimeError("interrupted")

    if stage == "write":
        real = recording.series_values
        calls = []

        def late_boom(*args, **kwargs):  # fail after the 3-D scene is already streamed
            calls.append(1)
            real(*args, **kwargs)
            raise RuntimeError("interrupted")

        monkeypatch.setattr(recording, "series_values", late_boom)
    else:
        monkeypatch.setattr(recording.os, "replace", boom)
    with pytest.raises(RuntimeError, match="interrupted"):
        save_recording(traj, dest, model=model)
    assert _leftovers(tmp_path) == ["run.rrd"]
    assert dest.read_bytes() == b"previous recording"


def test_bad_trajectory_raises_input_error(tmp_path, traj):
    import dataclasses

    bad = dataclasses.replace(traj, pos_mj=traj.pos_mj[:, :2])
    with pytest.raises(InputError, match="pos_mj"):
        save_recording(bad, tmp_path / "bad.rrd")
    assert _leftovers(tmp_path) == []
