"""Output files: check every path before work starts, then write all of them or none.

Every file the tool writes (metrics JSON, recordings, baselines, figures, study results) goes
through here, so that:

* a bad output path fails with one clear :class:`InputError` *before* any run
  (:func:`check_writable`);
* nothing that is not a regular file is ever replaced. **Policy:** a device, FIFO or socket
  (``/dev/null``, ``/dev/full``, a named pipe) is *refused* with a message naming it — writing
  through would block on a FIFO without a reader, fail late on ``/dev/full``, and the atomic
  rename this module relies on would otherwise swap the device node for a regular file (as
  root). A **symlink is followed**: its target is the file written (atomically, beside the
  target, so the rename stays on one file system) and the link itself is left as it is;
* a write is atomic: data go to a hidden temp file beside the destination, which is renamed
  over the destination only when complete. An :class:`OutputSet` does this for several files
  at once (``run``'s metrics and recording, ``figures``, ``check --update``): all are staged,
  and :meth:`OutputSet.commit` renames them together with SIGINT/SIGTERM blocked, so a failure
  or an interrupt before the commit leaves no file (and no temp file) behind;
* permissions are those of any Unix tool: a new file gets ``0666 & ~umask`` (a new folder
  ``0777 & ~umask``); a file that is rewritten keeps its mode (a 0444 baseline stays 0444).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import stat
import tempfile
import threading
import uuid
from pathlib import Path

from odyssey_sim import interrupts
from odyssey_sim.errors import InputError

__all__ = [
    "OutputFile",
    "OutputFolder",
    "OutputSet",
    "check_writable",
    "discard_all",
    "new_file_mode",
    "temp_path_beside",
    "write_json_atomic",
    "write_text_atomic",
]

_KINDS = (
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
    (stat.S_ISFIFO, "FIFO (named pipe)"),
    (stat.S_ISSOCK, "socket"),
)


def _umask() -> int:
    """The process umask, read without changing it (Linux), else by setting it back."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """Mode of a newly created file: ``0666 & ~umask``."""
    return 0o666 & ~_umask()


def _kind(mode: int) -> str | None:
    for test, name in _KINDS:
        if test(mode):
            return name
    return None


def _lstat(path: Path, what: str) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise InputError(f"cannot write {what} {path}: {exc.strerror}") from None


def _target(path: str | Path, what: str) -> Path:
    """``path`` itself, or the file a symlink at ``path`` points to (followed to the end)."""
    p = Path(path).expanduser()
    if p.name in ("", ".", ".."):
        raise InputError(f"{what} path {str(path)!r} does not name a file")
    st = _lstat(p, what)
    if st is not None and stat.S_ISLNK(st.st_mode):
        resolved = Path(os.path.realpath(p))
        if _lstat(resolved, what) is not None and stat.S_ISLNK(os.lstat(resolved).st_mode):
            raise InputError(f"cannot write {what} {p}: symlink loop")
        return resolved
    return p


def check_writable(path: str | Path, what: str = "output") -> Path:
    """Check that ``path`` can be (re)written as a regular file; return the file to write.

    The result is ``path`` (``~`` expanded), or the target of a symlink at ``path``. Raises
    :class:`InputError` (one line) when ``path`` is a folder, a device, FIFO or socket, when its
    folder does not exist or is not a folder, or when a file cannot be created in that folder.
    The check really creates (and removes) a probe file, so it is right for any user, root
    included (``os.access`` says yes to root even on a read-only mount).
    """
    p = _target(path, what)
    st = _lstat(p, what)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{what} path {p} is a folder, not a file")
        kind = _kind(st.st_mode)
        if kind is not None:
            raise InputError(
                f"{what} path {p} is a {kind}, not a regular file; refusing to replace it"
            )
    _probe(p, what)
    return p


def _probe(p: Path, what: str) -> None:
    """InputError unless a file can be created in ``p``'s folder (by creating one)."""
    parent = p.parent
    if not parent.exists():
        raise InputError(f"cannot write {what} {p}: folder {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {p}: {parent} is not a folder")
    probe = parent / f".{p.name}.{uuid.uuid4().hex[:12]}.probe"
    # an interrupt waits until the probe is gone again (odyssey_sim.interrupts)
    with interrupts.deferred():
        try:
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            raise InputError(
                f"cannot write {what} {p}: folder {parent} is not writable ({reason})"
            ) from None
        os.close(fd)
        os.unlink(probe)


def temp_path_beside(path: Path, suffix: str = ".tmp") -> Path:
    """A fresh hidden temp file in ``path``'s folder (same file system, so rename is atomic)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


class OutputFile:
    """One file of an :class:`OutputSet`: write to :attr:`staged`; :attr:`target` is where it
    lands at the commit; :attr:`shown` is the path as the user typed it."""

    def __init__(self, target: Path, shown: str, what: str, staging_dir: Path | None) -> None:
        self.target = target
        self.shown = shown
        self.what = what
        self._staging_dir = staging_dir
        self._staged: Path | None = None

    @property
    def staged(self) -> Path:
        """The temp file to write (created empty, mode 0600, on first use)."""
        if self._staged is None:
            if self._staging_dir is not None:  # the folder is discarded as a whole
                self._staged = self._staging_dir / self.target.name
                self._staged.touch(mode=0o600)
            else:
                with interrupts.deferred():  # created and recorded for discard, or neither
                    self._staged = temp_path_beside(self.target, ".partial")
        return self._staged

    def write_bytes(self, data: bytes) -> None:
        try:
            self.staged.write_bytes(data)
        except OSError as exc:
            raise InputError(f"cannot write {self.what} {self.target}: {exc.strerror}") from None

    def write_text(self, text: str) -> None:
        self.write_bytes(text.encode("utf-8"))

    def write_json(self, payload: object) -> None:
        """JSON, indent 2; NaN/inf refused (ValueError) — metrics must be strict JSON."""
        self.write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")

    def _discard(self) -> None:
        if self._staged is not None:
            self._staged.unlink(missing_ok=True)
            self._staged = None


class OutputFolder:
    """A folder of an :class:`OutputSet`. When it does not exist yet, its files are staged in a
    hidden sibling folder that is renamed into place at the commit (so an interrupted command
    does not even leave an empty folder)."""

    def __init__(self, owner: OutputSet, path: Path, shown: str, what: str) -> None:
        self.path = path
        self.shown = shown
        self.what = what
        self._owner = owner
        self._staging: Path | None = None
        self.created = not path.exists()

    def _staging_dir(self) -> Path | None:
        if not self.created:
            return None
        if self._staging is None:
            with interrupts.deferred():  # created and recorded for discard, or neither
                self._staging = Path(
                    tempfile.mkdtemp(
                        prefix=f".{self.path.name}.", suffix=".partial", dir=self.path.parent
                    )
                )
        return self._staging

    def file(self, name: str) -> OutputFile:
        """A file ``name`` in this folder (checked like any output)."""
        target = self.path / name
        if not self.created:
            target = check_writable(target, self.what)
        out = OutputFile(target, str(Path(self.shown) / name), self.what, self._staging_dir())
        self._owner._register(out)
        return out

    def _discard(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None


#: Output sets not yet committed or discarded (the interrupt watchdog discards them).
_ACTIVE: set[OutputSet] = set()
_LOCK = threading.Lock()


class OutputSet:
    """Several output files written all or nothing.

    ``with OutputSet() as out: f = out.file(path, "--metrics"); ...; f.write_json(x);
    out.commit()`` — every path is checked when added; leaving the block without
    :meth:`commit` (an error, an interrupt) removes everything staged.
    """

    def __init__(self) -> None:
        self._files: list[OutputFile] = []
        self._folders: list[OutputFolder] = []
        with _LOCK:
            _ACTIVE.add(self)

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()

    def _register(self, out: OutputFile) -> None:
        for other in self._files:
            if other.target.resolve() == out.target.resolve():
                raise InputError(f"{out.what} and {other.what} name the same file: {out.target}")
        self._files.append(out)

    def file(self, path: str | Path, what: str) -> OutputFile:
        """Check ``path`` (:func:`check_writable`) and add it to the set."""
        out = OutputFile(check_writable(path, what), str(path), what, None)
        self._register(out)
        return out

    def folder(self, path: str | Path, what: str) -> OutputFolder:
        """A folder for several files: it may exist (files are then checked one by one) or be
        created by the commit (its parent must exist and be writable)."""
        p = Path(path).expanduser()
        if str(path).strip() == "":
            raise InputError(f"{what} must name a folder, got {str(path)!r}")
        if p.is_symlink():
            p = Path(os.path.realpath(p))
        if p.exists() and not p.is_dir():
            raise InputError(f"{what} {p} exists and is not a folder")
        if not p.exists():
            parent = p.parent
            if not parent.is_dir():
                raise InputError(f"cannot create {what} {p}: {parent} is not a folder")
            _probe(p, what)
        folder = OutputFolder(self, p, str(path), what)
        self._folders.append(folder)
        return folder

    def commit(self) -> list[Path]:
        """Rename every staged file onto its target (modes: kept, or ``0666 & ~umask``);
        signals are held back meanwhile so the set lands whole. Returns the targets."""
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            mode_new = new_file_mode()
            for folder in self._folders:
                if folder._staging is not None:
                    os.chmod(folder._staging, 0o777 & ~_umask())
            for out in self._files:
                if out._staged is None:
                    raise RuntimeError(f"output {out.target} was never written")
                if out._staging_dir is not None:
                    os.chmod(out._staged, mode_new)
                    continue
                st = _lstat(out.target, out.what)
                if st is not None and not stat.S_ISREG(st.st_mode):
                    raise InputError(
                        f"{out.what} path {out.target} is no longer a regular file; not replaced"
                    )
                os.chmod(out._staged, stat.S_IMODE(st.st_mode) if st is not None else mode_new)
                os.replace(out._staged, out.target)
                out._staged = None
            for folder in self._folders:
                if folder._staging is not None:
                    try:
                        os.rename(folder._staging, folder.path)
                    except OSError:  # the folder appeared meanwhile: move the files in
                        folder.path.mkdir(exist_ok=True)
                        for f in folder._staging.iterdir():
                            os.replace(f, folder.path / f.name)
                        folder._staging.rmdir()
                    folder._staging = None
            for out in self._files:
                out._staged = None
        finally:
            self.discard()
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        return [out.target for out in self._files]

    def discard(self) -> None:
        """Remove everything staged and not committed (safe to call twice)."""
        for out in self._files:
            out._discard()
        for folder in self._folders:
            folder._discard()
        with _LOCK:
            _ACTIVE.discard(self)


def discard_all() -> None:
    """Discard every uncommitted output set (for the interrupt watchdog)."""
    with _LOCK:
        active = list(_ACTIVE)
    for outputs in active:
        try:
            outputs.discard()
        except OSError:
            pass


def write_text_atomic(path: str | Path, text: str, what: str = "output") -> Path:
    """Write ``text`` to ``path`` atomically (checks and modes as in :class:`OutputSet`)."""
    with OutputSet() as outputs:
        out = outputs.file(path, what)
        out.write_text(text)
        return outputs.commit()[0]


def write_json_atomic(path: str | Path, payload: object, what: str = "output") -> Path:
    """JSON (indent 2, no NaN allowed) written atomically to ``path``."""
    text = json.dumps(payload, indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text, what)
