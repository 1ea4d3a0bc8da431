"""Output-path checks and atomic writes."""

from __future__ import annotations

import json
import os

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.io.outputs import check_writable, write_json_atomic, write_text_atomic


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
    with pytest.raises(OSError):
        write_text_atomic(target, "new")
    assert target.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["t.txt"]
