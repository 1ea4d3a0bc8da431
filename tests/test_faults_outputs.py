"""Fault injection on the commands that write files: real processes, real faults.

Each case runs ``python -m odyssey_sim.cli`` in its own folder and injects one fault of the
machine or of the file system while it runs — no mock:

* **all or nothing** — a target swapped for a FIFO during ``run`` and ``check --update``
  (the other targets keep their old content), a rename that fails half way (rolled back),
  hidden staged files of a process killed with SIGKILL (recognised and removed by the next
  command; foreign hidden files and a live process's are left alone);
* **non-regular reads** — a FIFO in the baseline folder (refused at once, named);
* **resources** — a file size limit (``RLIMIT_FSIZE`` in ``preexec_fn``; SIGXFSZ is ignored by
  the CLI, so writes fail with EFBIG as on a full disk) during ``run --rrd`` and ``figures``,
  a real full disk (a 1 MiB tmpfs in a private mount namespace, where ``unshare`` works),
  an address-space limit (``RLIMIT_AS``) during ``run --rrd``, few file descriptors
  (``RLIMIT_NOFILE``), stdout on ``/dev/full``, the output folder and the current folder
  removed during a run;
* **messages** — a baseline *file* is called a baseline, not a folder.

The contract checked everywhere: exit status 1 for the machine's failures (2 for a path that
became bad input), one line on stderr, no traceback, no hang (every process has a deadline),
nothing replaced that the failing command did not finish, no hidden file left.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.io import outputs

#: A run long enough to show its progress bar (the moment a fault is injected).
LONG_RUN = ["run", "--duration", "600"]
DEADLINE_S = 90


def _cli(argv, cwd, *, preexec=None, stdout=subprocess.PIPE, timeout=DEADLINE_S):
    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", *argv],
        cwd=cwd,
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
    )


def _cli_then(argv, cwd, ready, action) -> tuple[int, str]:
    """Run the command; as soon as ``ready(pid)`` (polled), call ``action()``; return
    (status, stderr)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", *argv],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + DEADLINE_S
    try:
        while not ready(proc.pid):
            assert proc.poll() is None, f"ended too early: {proc.communicate()[1][-800:]}"
            assert time.monotonic() < deadline, "never ready"
            time.sleep(0.002)
        action()
        _, err = proc.communicate(timeout=DEADLINE_S)
        return proc.returncode, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _staged_in(folder: Path, name: str):
    """Ready when ``name`` has a staged file in ``folder`` (the run is over; the commit is not)."""
    return lambda pid: any(p.name.startswith(f".{name}.") for p in folder.iterdir())


def _parents() -> dict[int, int]:
    out = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                out[int(entry)] = int(
                    Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1]
                )
            except (OSError, IndexError, ValueError):
                continue
    return out


def _has_workers(pid: int) -> bool:
    """Ready when ``pid``'s pool workers run (forked children with its command line): a study
    checks every output before it starts them."""
    try:
        own = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    for child, parent in _parents().items():
        if parent == pid:
            try:
                if Path(f"/proc/{child}/cmdline").read_bytes() == own:
                    return True
            except OSError:
                continue
    return False


def _lines(stderr: str) -> list[str]:
    """stderr without the progress bars."""
    return [
        line
        for line in re.split(r"[\r\n]", stderr)
        if line.strip() and not re.search(r"\d+%\||it/s\]|s/it\]", line)
    ]


def _one_line(stderr: str, *words: str) -> str:
    """The one error line; anything else on stderr may only be the tool's own one-line
    notices (``odyssey-sim: ...``, e.g. the plant's fallback to its NumPy step): no
    traceback, no library log or backtrace."""
    assert "Traceback" not in stderr, stderr
    lines = _lines(stderr)
    errors = [line for line in lines if line.startswith("odyssey-sim: error:")]
    assert len(errors) == 1, lines
    assert all(line.startswith("odyssey-sim: ") for line in lines), lines
    for word in words:
        assert word in errors[0], errors[0]
    return errors[0]


def _hidden(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*"))


def _fsize(limit: int):
    def pre() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return pre


# ---- all or nothing --------------------------------------------------------------------------
@pytest.mark.slow
def test_run_target_swapped_for_a_fifo_replaces_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "r.rrd").write_text("old recording")
    (out / "m.json").write_text("old metrics")

    def swap() -> None:
        (out / "m.json").unlink()
        os.mkfifo(out / "m.json")

    argv = [*LONG_RUN, "--rrd", "out/r.rrd", "--metrics", "out/m.json"]
    code, err = _cli_then(argv, tmp_path, _staged_in(out, "m.json"), swap)
    assert code == 2
    _one_line(err, "out/m.json", "no longer a regular file", "nothing replaced")
    assert (out / "r.rrd").read_text() == "old recording"  # the recording was complete
    assert _hidden(tmp_path) == []


@pytest.mark.slow
def test_check_update_baseline_swapped_for_a_fifo_replaces_nothing(tmp_path):
    base = tmp_path / "bl"
    base.mkdir()
    for case in ("direct-lqr", "split-zoh-dt1.0"):
        (base / f"{case}.json").write_text("old")

    def swap() -> None:
        (base / "split-zoh-dt1.0.json").unlink()
        os.mkfifo(base / "split-zoh-dt1.0.json")

    argv = ["check", "--update", "--baseline", "bl", "--case", "direct-lqr", "split-zoh-dt1.0"]
    code, err = _cli_then([*argv, "--workers", "2"], tmp_path, _has_workers, swap)
    assert code == 2
    line = _one_line(err, "split-zoh-dt1.0.json", "nothing replaced")
    assert "folder" not in line  # the file is a baseline, not a folder
    assert (base / "direct-lqr.json").read_text() == "old"
    assert _hidden(tmp_path) == []


def test_a_rename_that_fails_half_way_is_rolled_back(tmp_path, monkeypatch):
    (tmp_path / "a.json").write_text("old a")
    real = os.replace
    calls = []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    with outputs.OutputSet() as out:
        a = out.file(tmp_path / "a.json", "--a")
        b = out.file(tmp_path / "b.json", "--b")
        a.write_text("new a")
        b.write_text("new b")
        monkeypatch.setattr(outputs.os, "replace", second_fails)
        with pytest.raises(outputs.ResourceError, match="--b .*no space left"):
            out.commit()
    assert (tmp_path / "a.json").read_text() == "old a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


@pytest.mark.slow
def test_hidden_files_of_a_killed_run_are_removed_by_the_next(tmp_path):
    # a real leftover: SIGKILL while the recording is being written (after the run)
    proc = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", *LONG_RUN, "--rrd", "r.rrd"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + DEADLINE_S
    while not any(p.name.endswith(".partial") for p in tmp_path.iterdir()):
        assert proc.poll() is None and time.monotonic() < deadline, "no staged file seen"
        time.sleep(0.005)
    proc.kill()
    proc.wait()
    left = _hidden(tmp_path)
    assert left and all(
        re.match(r"\.r\.rrd\.odyssey-\w+-\d+-\d+-[0-9a-f]{8}\.partial$", n) for n in left
    )
    # not ours (no marker), and ours but of a live process (this one): both left alone
    foreign = tmp_path / ".r.rrd.x7f3k2.partial"
    foreign.write_text("someone else's")
    mine = Path(outputs.temp_path_beside(tmp_path / "r.rrd"))
    try:
        time.sleep(0.2)  # the killed writer's child follows its parent (PR_SET_PDEATHSIG)
        proc2 = _cli(["run", "--duration", "2", "--rrd", "r.rrd"], tmp_path)
        assert proc2.returncode == 0, proc2.stderr
        assert _hidden(tmp_path) == sorted([foreign.name, mine.name])
    finally:
        mine.unlink()


def test_stale_staging_folders_only_of_gone_processes_on_this_host_are_removed(tmp_path):
    gone = subprocess.Popen(["true"])
    gone.wait()
    host = outputs._host()
    me = os.getpid()
    names = {
        "dead": f".figs.odyssey-{host}-{gone.pid}-{outputs._start_time(me)}-0123abcd.partial",
        "reused pid": f".figs.odyssey-{host}-{me}-1-0123abcd.partial",  # another start time
        "alive": f".figs.odyssey-{host}-{me}-{outputs._start_time(me)}-0123abcd.partial",
        "other host": f".figs.odyssey-otherhost-{gone.pid}-1-0123abcd.partial",
        "not ours": ".figs.0123abcd.partial",
    }
    for name in names.values():
        (tmp_path / name).mkdir()
        (tmp_path / name / "fig2.png").write_text("x")
    outputs.check_writable(tmp_path / "m.json")
    left = {p.name for p in tmp_path.iterdir()}
    assert left == {names["alive"], names["other host"], names["not ours"]}


# ---- reads of non-regular files ------------------------------------------------------------------
@pytest.mark.slow
def test_a_fifo_in_the_baseline_folder_is_refused_not_waited_on(tmp_path):
    (tmp_path / "bl").mkdir()
    os.mkfifo(tmp_path / "bl" / "direct-lqr.json")
    t0 = time.monotonic()
    proc = _cli(["check", "--baseline", "bl", "--case", "direct-lqr"], tmp_path, timeout=30)
    assert proc.returncode == 2
    _one_line(proc.stderr, "baseline bl/direct-lqr.json", "FIFO")
    assert time.monotonic() - t0 < 30


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_read_text_refuses_what_is_not_a_regular_file(tmp_path, kind):
    path = {"fifo": tmp_path / "p", "device": Path("/dev/zero"), "folder": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    with pytest.raises(InputError, match=str(path)):
        outputs.read_text(path, "baseline")


# ---- resources ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_run_rrd_over_the_file_size_limit(tmp_path):
    (tmp_path / "m.json").write_text("old")
    argv = ["run", "--duration", "30", "--rrd", "r.rrd", "--metrics", "m.json"]
    proc = _cli(argv, tmp_path, preexec=_fsize(100_000))
    assert proc.returncode == 1
    _one_line(proc.stderr, "--rrd r.rrd", "file size limit")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]
    assert (tmp_path / "m.json").read_text() == "old"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (
            ["sweep", "--cycle", "0.8:1.0:0.1", "--duration", "5", "--metrics", "m.json"],
            "--metrics",
        ),
        (["noise", "--duration", "40", "--json", "m.json", "--figure", "n.png"], "--figure n.png"),
        (["check", "--update", "--baseline", ".", "--case", "direct-lqr"], "baseline"),
    ],
    ids=["sweep", "noise", "check-update"],
)
def test_study_outputs_over_the_file_size_limit(tmp_path, argv, named):
    """JSON and PNG outputs: a full disk is exit 1 (it was 2, the status of bad input)."""
    old = tmp_path / ("direct-lqr.json" if argv[0] == "check" else "m.json")
    old.write_text("old")
    proc = _cli(
        [*argv, "--workers", "2"] if argv[0] != "noise" else argv, tmp_path, preexec=_fsize(2_000)
    )
    assert proc.returncode == 1
    _one_line(proc.stderr, named, "file size limit")
    assert [p.name for p in tmp_path.iterdir()] == [old.name]
    assert old.read_text() == "old"


@pytest.mark.slow
def test_figures_over_the_file_size_limit(tmp_path):
    proc = _cli(["figures", "--out", "figs", "--workers", "2"], tmp_path, preexec=_fsize(30_000))
    assert proc.returncode == 1
    _one_line(proc.stderr, "--out figs", "file size limit")
    assert list(tmp_path.iterdir()) == []


def _unshare_works() -> bool:
    if shutil.which("unshare") is None or os.geteuid() != 0:
        return False
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
        timeout=10,
    )
    return probe.returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(not _unshare_works(), reason="needs root and mount namespaces (unshare -m)")
def test_run_rrd_on_a_full_disk(tmp_path):
    """A real ENOSPC: a 1 MiB tmpfs mounted in a mount namespace of the command's own."""
    disk = tmp_path / "disk"
    disk.mkdir()
    script = (
        f"mount -t tmpfs -o size=1m tmpfs {disk} && cd {disk} && echo old > m.json && "
        f"{sys.executable} -m odyssey_sim.cli run --duration 60 --rrd r.rrd --metrics m.json; "
        "echo status=$?; ls -A; cat m.json"
    )
    proc = subprocess.run(
        ["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=DEADLINE_S
    )
    assert "status=1" in proc.stdout, proc.stdout + proc.stderr
    _one_line(proc.stderr, "--rrd r.rrd", "no space left")
    after = proc.stdout.split("status=1", 1)[1].split()
    assert after == ["m.json", "old"]


@pytest.mark.slow
def test_run_rrd_under_an_address_space_limit(tmp_path):
    """Rerun aborted the whole process (status 134) at this limit in 4 of 5 tries, leaving its
    hidden files; it now writes in a child: the run succeeds or fails in one line."""

    def pre() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (1_100_000 * 1024, resource.RLIM_INFINITY))

    proc = _cli(["run", "--duration", "60", "--rrd", "r.rrd"], tmp_path, preexec=pre)
    assert proc.returncode in (0, 1), proc.stderr[-2000:]
    if proc.returncode == 1:
        _one_line(proc.stderr, "out of memory")
        assert list(tmp_path.iterdir()) == []
    else:
        assert (tmp_path / "r.rrd").stat().st_size > 0
        assert _hidden(tmp_path) == []


@pytest.mark.slow
def test_run_with_few_file_descriptors(tmp_path):
    def pre() -> None:
        # Rerun's import panicked here (SIGABRT, status 134): it needs about 6 free descriptors
        resource.setrlimit(resource.RLIMIT_NOFILE, (9, 9))

    proc = _cli(
        ["run", "--duration", "5", "--rrd", "r.rrd", "--metrics", "m.json"], tmp_path, preexec=pre
    )
    assert proc.returncode == 1
    _one_line(proc.stderr, "too many open files")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_many_workers_with_few_file_descriptors(tmp_path):
    def pre() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (32, 32))

    argv = ["sweep", "--cycle", "0.6:1.6:0.1", "--duration", "5", "--workers", "64"]
    proc = _cli([*argv, "--metrics", "m.json"], tmp_path, preexec=pre)
    assert proc.returncode == 1
    _one_line(proc.stderr, "ulimit -n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [["vehicles", "--json"], ["vehicles"], ["linearize", "--json"]])
@pytest.mark.slow
def test_stdout_on_a_full_device(tmp_path, argv):
    with open("/dev/full", "w") as full:
        proc = _cli(argv, tmp_path, stdout=full)
    assert proc.returncode == 1
    _one_line(proc.stderr, "standard output", "no space left")


@pytest.mark.slow
@pytest.mark.parametrize("removed", ["output folder", "current folder"])
def test_folder_removed_during_a_run(tmp_path, removed):
    out = tmp_path / "out"
    out.mkdir()
    cwd, prefix = (tmp_path, "out/") if removed == "output folder" else (out, "")
    argv = [*LONG_RUN, "--rrd", f"{prefix}r.rrd", "--metrics", f"{prefix}m.json"]

    def remove() -> None:  # the command may be creating a file in it meanwhile: again then
        for _ in range(100):
            shutil.rmtree(out, ignore_errors=True)
            if not out.exists():
                return
        raise AssertionError(f"cannot remove {out}")

    code, err = _cli_then(argv, cwd, _staged_in(out, "m.json"), remove)
    assert code == 1
    _one_line(err, "removed during the run", "nothing written")
    assert list(tmp_path.iterdir()) == []


def test_sigxfsz_is_ignored_only_while_a_command_runs():
    from odyssey_sim.cli import app

    before = signal.getsignal(signal.SIGXFSZ)
    seen = []
    real = app._handle
    try:
        app._handle = lambda args: seen.append(signal.getsignal(signal.SIGXFSZ)) or 0
        assert app.main(["vehicles"]) == 0
    finally:
        app._handle = real
    assert seen == [signal.SIG_IGN]
    assert signal.getsignal(signal.SIGXFSZ) == before


def test_recording_folder_gone_when_the_recording_is_saved(tmp_path, monkeypatch, capsys):
    """The race the timing test above can lose: the folder vanishes after the metrics are
    staged and before the recording's own folder check, which then calls it bad input. The
    folder passed that check before the run, so it was removed during it: exit 1, one line."""
    from odyssey_sim.cli import app
    from odyssey_sim.errors import InputError
    from odyssey_sim.io import recording

    out = tmp_path / "out"
    out.mkdir()

    def vanish(traj, path, **kw):
        shutil.rmtree(out)
        raise InputError(f"cannot write recording {path}: folder {out} does not exist")

    monkeypatch.setattr(recording, "save_recording", vanish)
    argv = [
        "run",
        "--duration",
        "0.2",
        "--rrd",
        str(out / "r.rrd"),
        "--metrics",
        str(out / "m.json"),
    ]
    assert app.main(argv) == 1
    err = capsys.readouterr().err
    _one_line(err, "removed during the run", "nothing written")
    assert list(tmp_path.iterdir()) == []
