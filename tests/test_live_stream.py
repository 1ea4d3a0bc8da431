"""Live Rerun streaming (``run --connect`` / ``--serve``) against a real Rerun server.

The receiving side is the ``rerun`` binary shipped in the rerun-sdk wheel, in a second process
on loopback ports only: ``rerun --port P --bind 127.0.0.1 --save FILE`` is a server that an SDK
connects to (``--connect``), and ``rerun URL --save FILE`` a client of our ``--serve`` server.
What they received is read back with ``RrdReader.stream()`` (a file still being written when
the process is stopped has no footer, so ``store()`` is not available there) and compared with
the trajectory and with the ``.rrd`` file of the same run.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import rerun_cli
from rerun.chunk import RrdReader

from odyssey_sim.cli import app as cli
from odyssey_sim.cli import run as run_cli
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.io.recording import (
    DEFAULT_MAX_RATE_HZ,
    TIMELINE,
    live,
    sample_indices,
    save_recording,
)
from odyssey_sim.registry import make_controller

RERUN = Path(rerun_cli.__file__).parent / "rerun"
#: The receiving viewer's environment: CI=1 keeps Rerun's usage analytics off (it sends none on CI).
ENV = {**os.environ, "CI": "1"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout_s: float = 20.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.1)
    raise AssertionError(f"nothing listens on 127.0.0.1:{port}")


def received(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with warnings.catch_warnings():  # "no footer": the receiver was stopped while writing
        warnings.simplefilter("ignore")
        chunks = RrdReader(path).stream().to_chunks()
    for ch in chunks:
        out.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    return out


def position_rows(chunks: dict[str, list]) -> tuple[np.ndarray, np.ndarray]:
    times, values = [], []
    for rb in chunks["/plots/position"]:
        if TIMELINE in rb.schema.names and "Scalars:scalars" in rb.schema.names:
            times += [int(v.value) for v in rb.column(TIMELINE)]
            values += rb.column("Scalars:scalars").to_pylist()
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], np.asarray(values, dtype=float)[order]


def stop(proc: subprocess.Popen) -> None:
    """End a receiver we started (SIGINT: it finishes its file), by its own pid."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# ---- the observer hook ---------------------------------------------------------------------------
def test_observer_sees_every_row_once_and_changes_nothing():
    ctrl = make_controller("split-zoh")
    plain = run_closed_loop(ctrl, "default", duration=2.0)
    blocks = []
    seen = run_closed_loop(make_controller("split-zoh"), "default", duration=2.0,
                           observer=blocks.append, observe_every=0.3)  # fmt: skip
    assert seen.metrics == plain.metrics
    full = seen.trajectory
    for name in ("t", "pose", "unit_angle", "thrust_cmd", "thrust_actual", "applied_force"):
        np.testing.assert_array_equal(getattr(full, name), getattr(plain.trajectory, name))
        joined = np.concatenate([getattr(b, name) for b in blocks])
        np.testing.assert_array_equal(joined, getattr(full, name))  # every row exactly once
    ref = np.concatenate([b.unit_angle_ref for b in blocks])
    np.testing.assert_array_equal(ref, full.unit_angle_ref)  # NaN where rate-commanded
    # 150 physics steps a block (row 0, the initial state, comes with the first): 7 blocks
    assert [len(b) for b in blocks] == [151, 150, 150, 150, 150, 150, 100]
    assert blocks[0].meta["held_dofs"] == list(full.meta["held_dofs"])


def test_cli_default_url_is_rerun_default():
    assert run_cli.LIVE_URL == live.DEFAULT_CONNECT_URL
    assert run_cli.LIVE_PORT == live.DEFAULT_SERVE_PORT


# ---- --connect: a real server receives the run ---------------------------------------------------
@pytest.mark.slow
def test_live_stream_to_a_running_server(tmp_path):
    port = free_port()
    got = tmp_path / "received.rrd"
    server = subprocess.Popen(
        [str(RERUN), "--port", str(port), "--bind", "127.0.0.1", "--save", str(got)],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_for_port(port)
        ctrl = make_controller("split-zoh")
        with live.LiveStream(ctrl.vehicle, connect=f"rerun+http://127.0.0.1:{port}/proxy") as s:
            result = run_closed_loop(ctrl, "default", duration=2.0, observer=s)
            s.finish(result.trajectory, {"metrics": result.metrics})
        assert s.blocks >= 8  # streamed as it ran, not at the end
    finally:
        time.sleep(1.0)  # let the server write what it got
        stop(server)
    chunks = received(got)
    file = save_recording(result.trajectory, tmp_path / "file.rrd", model=result.model)
    file_entities = {ch.entity_path for ch in RrdReader(file).store().stream().to_chunks()}
    assert file_entities <= set(chunks)  # same entities as the file
    times, values = position_rows(chunks)
    traj = result.trajectory
    # every block is sampled like the file (every k-th row plus its last): the union of those
    rows = np.unique(np.round(times / 2e6).astype(int))  # 2 ms steps
    assert len(rows) >= len(sample_indices(traj.t, DEFAULT_MAX_RATE_HZ))
    np.testing.assert_array_equal(values, traj.pose[rows, 0:3])  # bit-exact float64
    rb = chunks["/__properties/run"][-1]
    assert rb.column("vehicle").to_pylist()[-1] == ["odyssey4"]


# ---- --serve: a viewer connects to our server --------------------------------------------------
@pytest.mark.slow
def test_cli_serve_is_received_by_a_client(tmp_path):
    port, client_port = free_port(), free_port()
    got = tmp_path / "client.rrd"
    argv = ["run", "--duration", "1", "--no-rrd", "--serve", "--serve-port", str(port)]
    run = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", *argv, "--serve-seconds", "3"],
        cwd=tmp_path,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    client = None
    try:
        wait_for_port(port, timeout_s=60)
        client = subprocess.Popen(
            [
                str(RERUN),
                f"rerun+http://127.0.0.1:{port}/proxy",
                "--save",
                str(got),
                "--port",
                str(client_port),
                "--bind",
                "127.0.0.1",
            ],  # fmt: skip
            env=ENV,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        out, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        assert f"live: serving rerun+http://127.0.0.1:{port}/proxy" in out
        client.wait(timeout=20)  # it stops when our server goes away
    finally:
        for proc in (run, client):
            if proc is not None:
                stop(proc)
    chunks = received(got)
    assert {"/world/hull", "/world/hull/assembly", "/plots/thrust/actual"} <= set(chunks)
    times, values = position_rows(chunks)
    assert len(times) >= 50 and times[-1] == round(1.0 * 1e9)  # the whole 1 s run
    assert np.all(np.isfinite(values))


# ---- bad combinations: exit 2, one line, nothing written -----------------------------------------
@pytest.mark.parametrize(
    "argv, message",
    [
        (["--connect", "--serve"], "--connect and --serve exclude each other"),
        (["--serve-seconds", "2"], "--serve-seconds needs --serve"),
        (["--serve-port", "9000"], "--serve-port needs --serve"),
        (["--connect", "http://localhost:9876"], "--connect URL must look like"),
        (["--connect", "rerun+http://127.0.0.1:{closed}/proxy"], "--connect: no Rerun viewer"),
    ],
)
@pytest.mark.slow
def test_bad_live_flags_exit_2(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(closed=free_port()) for a in argv]
    assert cli.main(["run", "--duration", "0.2", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_serve_port_in_use_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert cli.main(["run", "--duration", "0.2", "--serve", "--serve-port", str(port)]) == 2
    assert "--serve-port" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# ---- the printed hint works as printed; a live run writes no .rrd unless --rrd asks ------------
@pytest.mark.slow
def test_serve_hint_works_as_printed_and_no_default_rrd(tmp_path):
    port = free_port()
    argv = ["run", "--duration", "1", "--serve", "--serve-port", str(port)]
    run = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", *argv, "--serve-seconds", "3"],
        cwd=tmp_path,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    client = None
    try:
        first = run.stdout.readline()  # "live: serving URL (watch with: rerun --connect URL)"
        hint = first.split("watch with: ", 1)[1].rstrip().rstrip(")")
        assert hint == f"rerun --connect rerun+http://127.0.0.1:{port}/proxy", first
        # the command exactly as printed (its own server on a free port, not 9876), saving
        client = subprocess.Popen(
            [str(RERUN), *hint.split()[1:], "--save", str(tmp_path / "got.rrd")],
            env=ENV,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        out, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        client.wait(timeout=20)  # it stops when our server goes away
    finally:
        for proc in (run, client):
            if proc is not None:
                stop(proc)
    assert "/world/hull" in received(tmp_path / "got.rrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["got.rrd"]  # no odyssey-run.rrd
    assert "recording written" not in out


def test_connect_writes_no_default_rrd(tmp_path, monkeypatch, capsys):
    port = free_port()
    saved = tmp_path / "server" / "got.rrd"
    saved.parent.mkdir()
    server = subprocess.Popen(
        [str(RERUN), "--port", str(port), "--bind", "127.0.0.1", "--save", str(saved)],
        env=ENV,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    try:
        wait_for_port(port)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        assert cli.main(["run", "--duration", "0.5", "--connect", url]) == 0
        assert list(work.iterdir()) == []  # streamed, not also written to odyssey-run.rrd
        assert cli.main(["run", "--duration", "0.5", "--connect", url, "--rrd", "r.rrd"]) == 0
        assert [p.name for p in work.iterdir()] == ["r.rrd"]  # unless --rrd asks
    finally:
        stop(server)
    assert f"live: streaming to {url}" in capsys.readouterr().out
