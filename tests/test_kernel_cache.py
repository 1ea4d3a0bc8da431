"""The compiled loop's cache is optional: a corrupt, unwritable or full cache folder means a
recompile (or the NumPy reference), the same metrics bit for bit and at most one warning line.

Real processes (``python -m odyssey_sim.cli run``) with ``NUMBA_CACHE_DIR`` pointed at a
temporary folder, so the repository's own cache is never touched.
"""

from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from odyssey_sim.plant import compiled_step

pytestmark = pytest.mark.slow

RUN = ["run", "--controller", "direct-lqr", "--duration", "2", "--no-rrd"]


def _run(cache: Path, out: Path, *extra: str) -> tuple[dict, list[str]]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    proc = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", *RUN, "--metrics", str(out), *extra],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text()), [line for line in proc.stderr.splitlines() if line]


def _cache_files(cache: Path) -> list[Path]:
    return sorted((cache / "odyssey_sim").glob("step_kernel-*.bin"))


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """Metrics of the NumPy reference (no compiled loop at all)."""
    tmp = tmp_path_factory.mktemp("reference")
    metrics, _ = _run(tmp / "cache", tmp / "m.json", "--no-compiled")
    return metrics


def test_corrupt_cache_recompiles(tmp_path: Path, reference: dict) -> None:
    cache = tmp_path / "cache"
    first, err = _run(cache, tmp_path / "a.json", "--compiled")
    assert first == reference
    assert err == []
    (path,) = _cache_files(cache)
    blob = bytearray(path.read_bytes())
    blob[len(blob) // 2 :] = b"\x00garbage" * (len(blob) // 16)  # code damaged, header intact
    path.write_bytes(bytes(blob))
    again, err = _run(cache, tmp_path / "b.json", "--compiled")
    assert again == reference
    assert len(err) <= 1
    key = json.loads(path.read_bytes().split(b"\n")[1])["key"]
    assert compiled_step._read_cache(str(path), key) is not None  # rewritten, valid again
    path.write_bytes(b"not a cache file at all")  # header damaged too
    third, err = _run(cache, tmp_path / "c.json", "--compiled")
    assert third == reference
    assert len(err) <= 1


def test_unwritable_cache_folder(tmp_path: Path, reference: dict) -> None:
    """A read-only folder (and, as root ignores permissions, a file where the folder should
    be): the loop is compiled in the process, one warning line, the same metrics."""
    blocked = tmp_path / "blocked"
    blocked.write_text("a file, not a folder")
    metrics, err = _run(blocked, tmp_path / "a.json", "--compiled")
    assert metrics == reference
    assert len(err) == 1 and "cannot save the compiled step loop" in err[0]
    readonly = tmp_path / "readonly"
    (readonly / "odyssey_sim").mkdir(parents=True)
    (readonly / "odyssey_sim").chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        metrics, err = _run(readonly, tmp_path / "b.json", "--compiled")
    finally:
        (readonly / "odyssey_sim").chmod(stat.S_IRWXU)
    assert metrics == reference
    assert len(err) <= 1


def test_full_cache_folder_keeps_running(tmp_path: Path, monkeypatch) -> None:
    """No space left (ENOSPC while writing): the compiled loop is still used, one warning,
    no partial cache file left behind."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(compiled_step, "_KERNEL", None)
    monkeypatch.setattr(compiled_step, "_WARNED", False)
    real_fdopen = os.fdopen

    class _Full:
        def __init__(self, fh) -> None:
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc) -> None:
            self.fh.close()

        def write(self, data) -> int:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fdopen", lambda fd, mode: _Full(real_fdopen(fd, mode)))
    warnings: list[str] = []
    monkeypatch.setattr(compiled_step._LOG, "warning", lambda *a: warnings.append(a[0] % a[1:]))
    # an empty cache folder: the compile path, without touching the real cache
    monkeypatch.setattr(compiled_step, "_cache_dirs", lambda: [str(tmp_path / "odyssey_sim")])
    kernel = compiled_step.load_kernel()
    assert kernel is not None
    assert len(warnings) == 1 and "No space left" in warnings[0]
    assert list((tmp_path / "odyssey_sim").iterdir()) == []


def test_no_compiler_falls_back_to_reference(tmp_path: Path, monkeypatch) -> None:
    """When the loop can be neither loaded nor compiled, the simulator steps with the NumPy
    reference (one warning line) and the run is the same."""
    from odyssey_sim.plant import step_kernel
    from odyssey_sim.plant.simulator import Simulator

    monkeypatch.setattr(compiled_step, "_KERNEL", None)
    monkeypatch.setattr(compiled_step, "_WARNED", False)
    monkeypatch.setattr(compiled_step, "_cache_dirs", lambda: [str(tmp_path)])

    def no_compiler():
        raise RuntimeError("no compiler here")

    monkeypatch.setattr(step_kernel, "build", no_compiler)
    warnings: list[str] = []
    monkeypatch.setattr(compiled_step._LOG, "warning", lambda *a: warnings.append(a[0] % a[1:]))
    sim = Simulator()
    assert not sim.compiled
    sim2 = Simulator()
    assert not sim2.compiled
    assert len(warnings) == 1 and "NumPy reference" in warnings[0]
    ref = Simulator(compiled=False)
    for s in (sim, ref):
        s.reset([0.2, 0.1, 0.05, 0.0, 0.0, 0.0])
        s.step(200)
    assert (sim.data.qpos == ref.data.qpos).all()
