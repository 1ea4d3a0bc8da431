"""SIGINT / SIGTERM at random moments of every long command: exit 130 / 143 within 2 s, no
partial output, no worker left, never a hang.

The hang this guards against was intermittent (``robustness`` hung in 6 of 16 tries after a
SIGINT to the main process alone), so each command is interrupted many times, at random
delays, with the signal sent either to the main process alone (``timeout -s INT``, ``kill``)
or to its whole process group (Ctrl-C in a terminal). Each command runs in its own session,
so "no worker left" is checked as "no process left in its process group".

Delays are measured from the moment the command has installed its signal handlers (seen in
``/proc/PID/status``, ``SigCgt``): before that the Python interpreter itself is starting up
(~40 ms) and none of our code has run — a SIGTERM there is the default kill (status 143 in the
shell, nothing written), a SIGINT Python's own ``KeyboardInterrupt``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

#: Tries per command, and how many run at the same time.
TRIES = {"sweep": 16, "robustness": 16, "check": 16, "figures": 16, "run": 6}
CONCURRENT = 2
#: Random delay range (s) after the handlers are installed.
DELAY_S = (0.0, 2.5)
#: The contract: the process has exited this long after the signal.
DEADLINE_S = 2.0

COMMANDS = {
    "sweep": [
        "sweep",
        "--cycle",
        "0.6:1.6:0.1",
        "--duration",
        "60",
        "--workers",
        "2",
        "--metrics",
        "m.json",
    ],
    "robustness": [
        "robustness",
        "--samples",
        "6",
        "--controllers",
        "direct-lqr,split-zoh",
        "--workers",
        "2",
        "--json",
        "r.json",
    ],
    "check": [
        "check",
        "--update",
        "--baseline",
        "baselines",
        "--case",
        "direct-lqr",
        "split-zoh-dt1.0",
        "--workers",
        "2",
    ],
    "figures": ["figures", "--out", "figs", "--workers", "2"],
    "run": ["run", "--duration", "200", "--metrics", "m.json", "--rrd", "r.rrd"],
}
EXPECTED_FILES = {
    "sweep": ["m.json"],
    "robustness": ["r.json"],
    "check": ["baselines"],
    "figures": ["figs"],
    "run": ["m.json", "r.rrd"],
}


def _caught(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    return int(line.split()[1], 16)
    except OSError:
        pass
    return 0


def _group(pgid: int) -> list[int]:
    """Live (non-zombie) processes of process group ``pgid``."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(entry))
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")[:160]
    except OSError:
        return "?"


def _try(command: str, folder: Path, rng_seed: str) -> dict:
    rng = random.Random(rng_seed)
    sig = rng.choice([signal.SIGINT, signal.SIGTERM])
    to_group = rng.random() < 0.5
    delay = rng.uniform(*DELAY_S)
    folder.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", *COMMANDS[command]],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    pgid = proc.pid
    deadline = time.monotonic() + 30
    while not (_caught(proc.pid) >> (signal.SIGTERM - 1)) & 1 and proc.poll() is None:
        assert time.monotonic() < deadline, "the command never installed its handlers"
        time.sleep(0.002)
    time.sleep(delay)
    sent = time.monotonic()
    try:
        if to_group:
            os.killpg(pgid, sig)
        else:
            os.kill(proc.pid, sig)
    except ProcessLookupError:
        pass
    try:
        out, err = proc.communicate(timeout=30)
        hung = False
    except subprocess.TimeoutExpired:
        hung = True
        # who kept the pipes open (for the assertion message)
        hung_group = [_cmdline(pid) for pid in _group(pgid)]
        os.killpg(pgid, signal.SIGKILL)
        out, err = proc.communicate()
    elapsed = time.monotonic() - sent
    # workers must be gone; allow the kernel a moment to reap them after the parent's exit
    left = _group(pgid)
    waited = time.monotonic()
    while left and time.monotonic() - waited < 1.0:
        time.sleep(0.05)
        left = _group(pgid)
    if left:
        os.killpg(pgid, signal.SIGKILL)
    return {
        "hung_group": hung_group if hung else [],
        "signal": sig,
        "group": to_group,
        "delay": delay,
        "rc": proc.returncode,
        "hung": hung,
        "elapsed": elapsed,
        "stderr": err,
        "left": left,
        "files": sorted(p.name for p in folder.iterdir()),
    }


class _Record(dict):
    """A try's result whose repr shows every field (for the assertion messages)."""

    def __repr__(self) -> str:
        head = ", ".join(f"{k}={v!r}" for k, v in self.items() if k != "stderr")
        return f"{head}, stderr={self.get('stderr', '')[-400:]!r}"


@pytest.mark.slow
@pytest.mark.parametrize("command", list(TRIES))
def test_interrupt_at_random_moments(command, tmp_path):
    seeds = [f"{command}-{i}" for i in range(TRIES[command])]  # reproducible delays
    with ThreadPoolExecutor(CONCURRENT) as pool:
        results = list(
            pool.map(lambda i: _try(command, tmp_path / f"try{i}", seeds[i]), range(len(seeds)))
        )
    interrupted = 0
    for r in results:
        # the whole record, stderr last (pytest would cut a plain repr of the dict short)
        r = _Record(r)
        assert not r["hung"], r
        assert "Traceback" not in r["stderr"], r
        assert not r["left"], f"processes left alive: {r}"
        if r["rc"] == 0:  # finished before the signal: then its output is complete
            assert r["files"] == EXPECTED_FILES[command], r
            continue
        interrupted += 1
        code, text = (
            (130, "odyssey-sim: interrupted")
            if r["signal"] == signal.SIGINT
            else (143, "odyssey-sim: terminated")
        )
        assert r["rc"] == code, r
        assert r["stderr"].strip().splitlines()[-1] == text, r
        assert r["elapsed"] < DEADLINE_S, r
        assert r["files"] == [], r
    assert interrupted >= len(results) // 2, results


@pytest.mark.slow
def test_a_signal_after_the_command_completed_does_not_kill_the_process():
    """The console script's process ignores SIGINT/SIGTERM once its command has completed (its
    output is complete: it must keep status 0, not die of the signal during teardown, which
    the random-moment test above caught as status -2 / -15 with every file written); a caller
    of ``main`` in its own process gets its handlers back."""
    code = (
        "import os, signal, sys\n"
        "sys.argv = ['odyssey-sim', 'vehicles']\n"
        "from odyssey_sim.cli import entry\n"
        "status = entry()\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "sys.exit(status)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "odyssey4" in proc.stdout and "Traceback" not in proc.stderr

    from odyssey_sim.cli import main

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["vehicles"]) == 0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_an_interrupt_that_a_library_turned_into_an_error_is_reported_as_the_interrupt():
    """A signal that lands inside an import or a library call can come out as that call's own
    error (an extension module's import fails with ImportError, which the registry reports as
    "cannot import"): CI saw ``run`` exit 2 after SIGTERM. The signal came first, so the
    process reports it: status 143, the one line "terminated", no error line."""
    code = (
        "import os, signal, sys\n"
        "import odyssey_sim.cli.vehicles as cmd\n"
        "from odyssey_sim.errors import InputError\n"
        "def handle(args):\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "    except BaseException as exc:\n"
        "        raise InputError('cannot import controller module: interrupted') from exc\n"
        "    return 0\n"
        "cmd.handle = handle\n"
        "sys.argv = ['odyssey-sim', 'vehicles']\n"
        "from odyssey_sim.cli import entry\n"
        "sys.exit(entry())\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 143, proc
    assert proc.stderr.strip().splitlines() == ["odyssey-sim: terminated"], proc.stderr
