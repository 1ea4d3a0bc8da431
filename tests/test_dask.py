"""Studies on a real Dask cluster: a scheduler and two workers on 127.0.0.1 as subprocesses
(``dask scheduler`` / ``dask worker``), results equal to the serial run."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from odyssey_sim.errors import InputError  # noqa: E402
from odyssey_sim.studies.montecarlo import run_monte_carlo  # noqa: E402
from odyssey_sim.studies.parallel import parallel_map  # noqa: E402
from odyssey_sim.studies.sweep import parallel_sweep, parse_cycle_range  # noqa: E402

DASK = shutil.which("dask") or str(Path(sys.executable).with_name("dask"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler():
    """``tcp://127.0.0.1:P`` of a running scheduler with two single-thread workers."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [
        subprocess.Popen(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            start_new_session=True,
            **quiet,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        DASK,
                        "worker",
                        address,
                        "--nworkers",
                        "1",
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                    ],
                    start_new_session=True,
                    **quiet,
                )
            )
        deadline = time.monotonic() + 60
        with Client(address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < 2:
                assert time.monotonic() < deadline, "the two Dask workers did not start"
                time.sleep(0.2)
        yield address
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)


# jobs must be importable on the workers: package functions, not this test module's
@pytest.mark.slow
def test_map_in_order(scheduler) -> None:
    texts = [f"{k / 10:g}" for k in range(1, 21)]
    assert parallel_map(parse_cycle_range, texts, scheduler=scheduler, progress=False) == [
        parse_cycle_range(t) for t in texts
    ]


@pytest.mark.slow
def test_job_error_is_the_same_error(scheduler) -> None:
    with pytest.raises(InputError, match="cycle must be"):
        parallel_map(parse_cycle_range, ["0.5", "oops"], scheduler=scheduler, progress=False)


@pytest.mark.slow
def test_sweep_equals_serial(scheduler) -> None:
    cycles = [0.8, 1.0, 1.2]
    serial = parallel_sweep("split-zoh", cycles, duration=2.0, workers=1, progress=False)
    remote = parallel_sweep("split-zoh", cycles, duration=2.0, scheduler=scheduler, progress=False)
    assert remote == serial


@pytest.mark.slow
def test_monte_carlo_equals_serial(scheduler) -> None:
    kwargs = {"duration": 2.0, "progress": False}
    serial = run_monte_carlo(["split-zoh", "direct-lqr"], 3, 5, workers=1, **kwargs)
    remote = run_monte_carlo(["split-zoh", "direct-lqr"], 3, 5, scheduler=scheduler, **kwargs)
    assert remote.to_json() == serial.to_json()


@pytest.mark.slow
def test_unreachable_scheduler_is_an_input_error() -> None:
    port = _free_port()  # nothing listens there
    with pytest.raises(InputError, match="scheduler"):
        parallel_map(abs, [1, 2], scheduler=f"tcp://127.0.0.1:{port}", progress=False)
