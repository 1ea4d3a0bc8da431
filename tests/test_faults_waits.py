"""Every wait is bounded and ends in one line naming its cause: real processes only.

A fake TCP server that accepts connections and never speaks, an HTTP server (other bytes), a
refused port, a real ``dask scheduler`` whose only worker or which itself is SIGKILLed
mid-study, a file-descriptor limit too small for ``--workers``, and a user controller stuck
in C code with the GIL held when Ctrl-C comes (:mod:`odyssey_sim.watchdog`).
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from odyssey_sim.errors import InputError, ResourceError
from odyssey_sim.studies import cluster, parallel
from odyssey_sim.studies.parallel import WorkerError, parallel_map

pytest.importorskip("distributed")

DASK = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))
CLI = [sys.executable, "-m", "odyssey_sim.cli"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cli(argv: list[str], cwd: Path, timeout: float = 60, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*CLI, *argv], cwd=cwd, capture_output=True, text=True, timeout=timeout, **kwargs
    )


def _one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if "warning" not in line]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---- services that are not a Dask scheduler ----------------------------------------------------
class _Silent:
    """A TCP server that accepts every connection and never sends a byte."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.port = self.sock.getsockname()[1]
        self.conns: list[socket.socket] = []
        self.thread = threading.Thread(target=self._accept, daemon=True)
        self.thread.start()

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)

    def close(self) -> None:
        self.sock.close()
        for c in self.conns:
            c.close()


@pytest.mark.slow
def test_silent_service_times_out_naming_the_cause() -> None:
    server = _Silent()
    try:
        start = time.monotonic()
        with pytest.raises(InputError, match=r"--scheduler tcp://.*no Dask scheduler answered "):
            cluster.probe(f"tcp://127.0.0.1:{server.port}", name="--scheduler", timeout=1.0)
        assert time.monotonic() - start < 5.0  # bounded: it waited for ever before
    finally:
        server.close()


@pytest.mark.slow
def test_http_server_is_not_reported_as_out_of_memory(tmp_path) -> None:
    port = _free_port()
    http = subprocess.Popen(
        [sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                assert time.monotonic() < deadline, "http.server did not start"
                time.sleep(0.05)
        with pytest.raises(InputError) as info:
            cluster.probe(f"tcp://127.0.0.1:{port}", name="--scheduler", timeout=2.0)
        text = str(info.value)
        assert text.startswith(f"--scheduler tcp://127.0.0.1:{port}: ")
        assert "memory" not in text and ("not a Dask scheduler" in text or "no Dask" in text)
    finally:
        http.terminate()
        http.wait(10)


@pytest.mark.slow
def test_cli_refused_scheduler_names_the_flag(tmp_path) -> None:
    port = _free_port()  # nothing listens there
    argv = ["sweep", "--cycle", "1.0", "--duration", "2", "--metrics", "m.json"]
    proc = _cli([*argv, "--scheduler", f"tcp://127.0.0.1:{port}"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = _one_line(proc.stderr)
    assert line.startswith(f"odyssey-sim: error: --scheduler tcp://127.0.0.1:{port}: cannot reach")
    assert list(tmp_path.iterdir()) == []


def test_bad_scheduler_scheme_is_an_input_error() -> None:
    with pytest.raises(InputError, match="scheduler must be tcp://host:port"):
        cluster.probe("foo://somewhere", timeout=1.0)


# ---- a real scheduler whose worker, or which itself, dies ----------------------------------------
def _start(argv: list[str]) -> subprocess.Popen:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen(
        [DASK, *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )


def _end(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(10)


def _cluster_with_one_worker() -> tuple[str, subprocess.Popen, subprocess.Popen]:
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = _start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"])
    worker = _start(["worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"])
    try:
        deadline = time.monotonic() + 60
        with Client(address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < 1:
                assert time.monotonic() < deadline, "the Dask worker did not start"
                time.sleep(0.1)
    except BaseException:
        _end([worker, sched])
        raise
    return address, sched, worker


def _kill_later(proc: subprocess.Popen, delay: float) -> threading.Timer:
    timer = threading.Timer(delay, lambda: os.killpg(proc.pid, signal.SIGKILL))
    timer.start()
    return timer


@pytest.mark.slow
def test_every_worker_dead_ends_the_study(monkeypatch) -> None:
    monkeypatch.setattr(cluster, "NO_WORKERS_S", 2.0)
    address, sched, worker = _cluster_with_one_worker()
    try:
        timer = _kill_later(worker, 1.0)
        start = time.monotonic()
        # time.sleep is picklable and importable on any worker: the jobs are still running
        with pytest.raises(WorkerError, match=r"scheduler tcp://.*no Dask worker .* for 2 s"):
            parallel_map(time.sleep, [30.0, 30.0], scheduler=address, progress=False)
        assert time.monotonic() - start < 15.0
        timer.join()
    finally:
        _end([worker, sched])


@pytest.mark.slow
def test_killed_scheduler_is_one_line_exit_1(tmp_path) -> None:
    address, sched, worker = _cluster_with_one_worker()
    try:
        argv = ["sweep", "--cycle", "0.6:1.6:0.1", "--duration", "30", "--metrics", "m.json"]
        run = subprocess.Popen(
            [*CLI, *argv, "--scheduler", address],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        from distributed import Client

        with Client(address, timeout=30) as client:  # wait until the study's jobs are there
            deadline = time.monotonic() + 60
            while not any(client.processing().values()):
                assert time.monotonic() < deadline and run.poll() is None, run.stderr
                time.sleep(0.1)
        os.killpg(sched.pid, signal.SIGKILL)
        out, err = run.communicate(timeout=60)
        assert run.returncode == 1, err
        line = _one_line(err)
        assert line.startswith(f"odyssey-sim: error: --scheduler {address}: lost the connection")
        assert list(tmp_path.iterdir()) == []
    finally:
        _end([worker, sched])


# ---- file descriptors ----------------------------------------------------------------------------
def _limit_files(n: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (n, n))

    return apply


def test_workers_beyond_the_descriptor_limit_is_one_line(tmp_path) -> None:
    argv = ["sweep", "--cycle", "0.6:1.6:0.01", "--duration", "2", "--workers", "64"]
    proc = _cli(argv, tmp_path, preexec_fn=_limit_files(96))
    assert proc.returncode == 1, proc.stderr
    line = _one_line(proc.stderr)
    assert "--workers 64 needs about" in line and "ulimit -n" in line


def test_check_descriptors_raises_the_soft_limit_when_the_hard_one_allows() -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    try:
        resource.setrlimit(resource.RLIMIT_NOFILE, (128, hard))
        parallel.check_descriptors(200)
        assert resource.getrlimit(resource.RLIMIT_NOFILE)[0] >= 200 * parallel.FDS_PER_WORKER
        resource.setrlimit(resource.RLIMIT_NOFILE, (128, hard))
        if hard != resource.RLIM_INFINITY:
            with pytest.raises(ResourceError, match="workers .* needs about"):
                parallel.check_descriptors(hard)
    finally:
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))


def test_parallel_map_types_are_checked() -> None:
    with pytest.raises(InputError, match="fn must be a callable"):
        parallel_map(None, [1])
    with pytest.raises(InputError, match="items must be an iterable"):
        parallel_map(abs, None)
    with pytest.raises(InputError, match=r"workers must be an integer in \[1, inf\)"):
        parallel_map(abs, [1], workers="2")
    with pytest.raises(InputError, match="--scheduler must be an address"):
        with parallel.studies_scheduler(5):  # type: ignore[arg-type]
            pass


# ---- Ctrl-C while a user controller holds the GIL in compiled code -------------------------------
STUCK = """
import sys

import numba

from odyssey_sim.controllers.direct_lqr import DirectLQR


@numba.njit  # nopython and nogil=False: the GIL stays held and no signal is ever checked
def spin(n):
    x = 0.0
    for i in range(n):
        x = x * 0.999999 + 1e-3 * (i & 7)
    return x


class Stuck(DirectLQR):
    def __init__(self, config):
        spin(10)  # compiled first
        sys.stderr.write("stuck\\n")
        sys.stderr.flush()
        spin(400_000_000_000)  # minutes
"""


@pytest.mark.slow
def test_sigint_ends_a_command_stuck_in_c_holding_the_gil(tmp_path) -> None:
    (tmp_path / "stuck_gil.py").write_text(STUCK)
    proc = subprocess.Popen(
        [*CLI, "run", "--controller", "stuck_gil:Stuck", "--duration", "1", "--rrd", "r.rrd"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    try:
        assert proc.stderr.readline().strip() == "stuck"
        time.sleep(0.3)
        sent = time.monotonic()
        os.kill(proc.pid, signal.SIGINT)  # the main process alone, as `timeout -s INT` does
        proc.wait(timeout=20)
        elapsed = time.monotonic() - sent
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert elapsed < 2.5, elapsed  # the thread watchdog alone cannot run: it took minutes
    assert proc.returncode == -signal.SIGKILL
    assert _one_line(err).startswith("odyssey-sim: interrupted; the process did not stop")
    assert list(tmp_path.iterdir()) == [tmp_path / "stuck_gil.py"]  # no output, no staged file


def test_normal_interrupt_is_unchanged_and_the_watchdog_leaves(tmp_path) -> None:
    proc = subprocess.Popen(
        [*CLI, "run", "--duration", "300", "--no-rrd"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 30
        while not _watchdog_children(proc.pid):
            assert time.monotonic() < deadline and proc.poll() is None, "no watchdog child"
            time.sleep(0.02)
        child = _watchdog_children(proc.pid)[0]
        os.kill(proc.pid, signal.SIGINT)
        proc.wait(timeout=10)
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and _one_line(err) == "odyssey-sim: interrupted"
    deadline = time.monotonic() + 2
    while Path(f"/proc/{child}").exists() and _state(child) != "Z":
        assert time.monotonic() < deadline, "the watchdog child outlived its command"
        time.sleep(0.02)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return "gone"


def _watchdog_children(parent: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            cmd = Path(f"/proc/{entry}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if int(stat[1]) == parent and b"-I" in cmd and b"-S" in cmd:
            out.append(int(entry))
    return out


def test_progress_bar_and_cluster_map_types_are_checked() -> None:
    with pytest.raises(InputError, match=r"total must be a finite number in \[0, inf\)"):
        parallel.ProgressBar(None, "x")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="label must be a string"):
        parallel.ProgressBar(3, None)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="jobs must be a sequence"):
        cluster.cluster_map(abs, None, scheduler="local")  # type: ignore[arg-type]
