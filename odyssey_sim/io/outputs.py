"""Output files: check a path before work starts, write atomically (temp file + rename).

Every file the tool writes (metrics JSON, recordings, baselines, figures, study results) goes
through here, so bad output paths fail with one clear :class:`InputError` *before* a run, and an
interrupted or failed write never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
import uuid
from pathlib import Path

from odyssey_sim.errors import InputError


def check_writable(path: str | Path, what: str = "output") -> Path:
    """Check that a file can be created at ``path``; return it as a :class:`Path`.

    Raises :class:`InputError` (one line) when ``path`` is a folder, when its folder does not
    exist or is not a folder, or when a file cannot be created in that folder. The check
    really creates (and removes) a probe file, so it is right for any user, root included
    (``os.access`` says yes to root even on a read-only mount).
    """
    p = Path(path).expanduser()
    if p.name in ("", ".", ".."):
        raise InputError(f"{what} path {str(path)!r} does not name a file")
    if p.is_dir():
        raise InputError(f"{what} path {p} is a folder, not a file")
    parent = p.parent
    if not parent.exists():
        raise InputError(f"cannot write {what} {p}: folder {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {p}: {parent} is not a folder")
    probe = parent / f".{p.name}.{uuid.uuid4().hex[:12]}.probe"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise InputError(
            f"cannot write {what} {p}: folder {parent} is not writable ({reason})"
        ) from exc
    os.close(fd)
    os.unlink(probe)
    return p


def temp_path_beside(path: Path, suffix: str = ".tmp") -> Path:
    """A fresh hidden temp file in ``path``'s folder (same file system, so rename is atomic)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` via a temp file and ``os.replace``; no partial file ever."""
    target = Path(path)
    tmp = temp_path_beside(target)
    try:
        tmp.write_text(text)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def write_json_atomic(path: str | Path, payload: object) -> Path:
    """JSON (indent 2, no NaN allowed) written atomically to ``path``."""
    return write_text_atomic(path, json.dumps(payload, indent=2, allow_nan=False) + "\n")
