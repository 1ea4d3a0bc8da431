"""Output-path checks and atomic writes: devices and FIFOs refused, symlinks followed, modes from
the umask (new) or kept (rewritten), several files all or nothing."""

from __future__ import annotations

import json
import os
import stat

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.io.outputs import (
    OutputError,
    OutputSet,
    check_writable,
    write_json_atomic,
    write_text_atomic,
)


def test_check_writable_accepts_and_leaves_nothing(tmp_path):
    assert check_writable(tmp_path / "a.json") == tmp_path / "a.json"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("case", ["missing", "folder", "file-parent", "no-name"])
def test_check_writable_rejects(tmp_path, case):
    (tmp_path / "f").write_text("x")
    path = {
        "missing": tmp_path / "nope" / "a.json",
        "folder": tmp_path,
        "file-parent": tmp_path / "f" / "a.json",
        "no-name": tmp_path / "..",
    }[case]
    with pytest.raises(InputError):
        check_writable(path)


def test_read_only_folder_rejected(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        probe_ok = os.access(ro, os.W_OK) and os.geteuid() == 0
        if probe_ok:  # root ignores permissions: nothing to check on this machine
            pytest.skip("running as root: permission bits do not stop writes")
        with pytest.raises(InputError, match="not writable"):
            check_writable(ro / "a.json")
    finally:
        os.chmod(ro, 0o700)


def test_atomic_json_roundtrip_and_no_nan(tmp_path):
    p = write_json_atomic(tmp_path / "m.json", {"a": 1.5})
    assert json.loads(p.read_text()) == {"a": 1.5}
    with pytest.raises(ValueError):
        write_json_atomic(tmp_path / "n.json", {"a": float("nan")})
    assert sorted(x.name for x in tmp_path.iterdir()) == ["m.json"]


def test_failed_write_keeps_old_file(tmp_path, monkeypatch):
    target = tmp_path / "t.txt"
    target.write_text("old")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OutputError):
        write_text_atomic(target, "new")
    assert target.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["t.txt"]


# ---- never replace what is not a regular file; symlinks followed; modes --------------------------
@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_device_is_refused_and_kept(device):
    before = os.stat(device)
    with pytest.raises(InputError, match="character device, not a regular file"):
        check_writable(device, "--metrics")
    with pytest.raises(InputError):
        write_text_atomic(device, "x")
    after = os.stat(device)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_fifo_is_refused_and_kept(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="FIFO"):
        write_json_atomic(fifo, {"a": 1})
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]


def test_symlink_is_followed_and_kept(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    os.chmod(real, 0o640)
    link = tmp_path / "link.json"
    link.symlink_to(real.name)
    assert check_writable(link) == real
    write_json_atomic(link, {"a": 1})
    assert link.is_symlink() and os.readlink(link) == real.name
    assert json.loads(real.read_text()) == {"a": 1}
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to("new.json")
    write_json_atomic(dangling, [1])
    assert dangling.is_symlink() and json.loads((tmp_path / "new.json").read_text()) == [1]


def test_symlink_to_a_device_is_refused(tmp_path):
    link = tmp_path / "null"
    link.symlink_to("/dev/null")
    with pytest.raises(InputError, match="/dev/null is a character device"):
        check_writable(link)
    assert link.is_symlink()


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_new_file_mode_follows_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o666 & ~umask


def test_rewritten_file_keeps_its_mode_even_read_only(tmp_path):
    target = tmp_path / "baseline.json"
    target.write_text("{}")
    os.chmod(target, 0o444)
    write_json_atomic(target, {"new": True})
    assert json.loads(target.read_text()) == {"new": True}
    assert stat.S_IMODE(target.stat().st_mode) == 0o444


def test_output_set_is_all_or_nothing(tmp_path):
    (tmp_path / "kept.json").write_text("old")
    with pytest.raises(RuntimeError, match="boom"):
        with OutputSet() as outputs:
            a = outputs.file(tmp_path / "kept.json", "--a")
            folder = outputs.folder(tmp_path / "figs", "--out")
            b = folder.file("fig.png")
            a.write_text("new")
            b.write_bytes(b"png")
            raise RuntimeError("boom")
    assert (tmp_path / "kept.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.json"]  # no folder, no temp
    with OutputSet() as outputs:
        a = outputs.file(tmp_path / "kept.json", "--a")
        b = outputs.folder(tmp_path / "figs", "--out").file("fig.png")
        a.write_text("new")
        b.write_bytes(b"png")
        outputs.commit()
    assert (tmp_path / "kept.json").read_text() == "new"
    assert (tmp_path / "figs" / "fig.png").read_bytes() == b"png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs", "kept.json"]


def test_output_set_refuses_the_same_file_twice(tmp_path):
    with OutputSet() as outputs:
        outputs.file(tmp_path / "x", "--metrics")
        with pytest.raises(InputError, match="--rrd and --metrics name the same file"):
            outputs.file(tmp_path / "x", "--rrd")


def test_commit_refuses_a_target_that_became_a_fifo(tmp_path):
    target = tmp_path / "m.json"
    with OutputSet() as outputs:
        f = outputs.file(target, "--metrics")
        f.write_text("{}")
        os.mkfifo(target)
        with pytest.raises(InputError, match="no longer a regular file"):
            outputs.commit()
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


def test_an_interrupt_during_the_writability_probe_leaves_no_probe_file(tmp_path, monkeypatch):
    """The probe file is created and removed as one step for an interrupt: one that fires in
    between (CI: robustness left ``.r.json.<hex>.probe`` after SIGINT) waits until it is gone."""
    import signal

    from odyssey_sim import interrupts
    from odyssey_sim.io import outputs

    def handler(signum, frame):  # what the CLI's handler does (odyssey_sim.cli.app)
        if interrupts.active():
            interrupts.postpone(KeyboardInterrupt())
            return
        raise KeyboardInterrupt

    real_close = os.close

    def close_then_signal(fd):
        real_close(fd)
        os.kill(os.getpid(), signal.SIGUSR1)  # lands between the probe's creation and removal

    old = signal.signal(signal.SIGUSR1, handler)
    monkeypatch.setattr(outputs.os, "close", close_then_signal)
    try:
        with pytest.raises(KeyboardInterrupt):
            check_writable(tmp_path / "r.json", "--json")
    finally:
        signal.signal(signal.SIGUSR1, old)
    assert list(tmp_path.iterdir()) == []
