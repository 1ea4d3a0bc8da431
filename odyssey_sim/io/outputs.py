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
* a write is atomic: data go to a hidden staged file beside the destination, which is renamed
  over the destination only when complete. An :class:`OutputSet` does this for several files
  at once (``run``'s metrics and recording, ``figures``, ``check --update``) **all or
  nothing**: :meth:`OutputSet.commit` first re-checks every target and every staged file (a
  target turned into a FIFO, a folder removed during the run, a late disk error found by
  ``fsync``) and replaces none of them unless all pass; it then renames them with
  SIGINT/SIGTERM blocked, keeping a hard link to each file it replaces so that a rename that
  still fails puts the earlier ones back. A failure or an interrupt before the commit leaves
  no file (and no staged file) behind;
* the hidden files are recognisable as ours: ``.<name>.odyssey-<host>-<pid>-<start>-<hex>.<kind>``
  (kind ``partial``, ``probe`` or ``backup``; ``<start>`` is the process's start time, so a
  reused pid is not taken for the writer). A process killed outright (SIGKILL, an abort inside
  a native library) cannot remove its own; the next command that writes into that folder
  removes those whose process is gone (:func:`remove_stale`), and never anything else;
* a failure of the machine rather than of the input — disk full, file size limit, out of
  memory, too many open files — is a :class:`~odyssey_sim.errors.ResourceError` (exit 1), and
  an output folder removed or made unwritable during the run an :class:`OutputError` (exit 1);
  bad input stays an :class:`InputError` (exit 2);
* permissions are those of any Unix tool: a new file gets ``0666 & ~umask`` (a new folder
  ``0777 & ~umask``); a file that is rewritten keeps its mode (a 0444 baseline stays 0444).

Reading: :func:`read_text` opens a file without blocking (``O_NONBLOCK``) and refuses anything
that is not a regular file (a FIFO in a baseline folder would otherwise block forever).
"""

from __future__ import annotations

import errno
import json
import os
import re
import secrets
import shutil
import signal
import socket
import stat
import threading
from pathlib import Path

from odyssey_sim import interrupts
from odyssey_sim.errors import InputError, ResourceError

__all__ = [
    "OutputError",
    "OutputFile",
    "OutputFolder",
    "OutputSet",
    "check_writable",
    "discard_all",
    "is_staged",
    "new_file_mode",
    "read_text",
    "remove_stale",
    "require_descriptors",
    "resource_error",
    "staged_file",
    "temp_path_beside",
    "track_child",
    "untrack_child",
    "write_json_atomic",
    "write_text_atomic",
]

_KINDS = (
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
    (stat.S_ISFIFO, "FIFO (named pipe)"),
    (stat.S_ISSOCK, "socket"),
)


class OutputError(RuntimeError):
    """An output could not be committed for a reason that is not the user's input and not an
    exhausted resource: its folder was removed or made unwritable during the run, a staged
    file vanished, the recording library failed (exit status 1, nothing replaced)."""


# ---- errors of the machine -----------------------------------------------------------------------
_RESOURCE_ERRNOS = {
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file size limit exceeded",
    errno.ENOMEM: "out of memory",
    errno.EMFILE: "too many open files (raise `ulimit -n`)",
    errno.ENFILE: "too many open files in the system",
}


#: Errors of the disk being written (those a write without a file name can mean).
_DISK_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO}


def resource_error(exc: BaseException, doing: str) -> ResourceError | None:
    """A one-line :class:`ResourceError` for an ``OSError`` that means an exhausted resource
    (disk, file size limit, memory, file descriptors), else ``None``. ``doing`` says what
    failed (``"cannot write --rrd out/r.rrd"``)."""
    if isinstance(exc, MemoryError):
        return ResourceError(f"{doing}: out of memory")
    if isinstance(exc, OSError) and exc.errno in _RESOURCE_ERRNOS:
        return ResourceError(f"{doing}: {_RESOURCE_ERRNOS[exc.errno]}")
    return None


def require_descriptors(needed: int, what: str) -> None:
    """:class:`ResourceError` unless ``needed`` more file descriptors can be opened (Linux:
    counted in ``/proc/self/fd`` against ``RLIMIT_NOFILE``) — for a native library that
    aborts the process instead of raising when it gets none (Rerun's import does)."""
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
        if soft == resource.RLIM_INFINITY:
            return
        used = len(os.listdir("/proc/self/fd")) - 1  # less the one listdir opened
    except (ImportError, OSError, ValueError):
        return
    if soft - used < needed:
        raise ResourceError(
            f"too many open files for {what}: it needs {needed} more file descriptors, "
            f"{max(soft - used, 0)} of {soft} are free (raise `ulimit -n`)"
        )


def _write_failure(exc: OSError, doing: str) -> Exception:
    """The error to raise for ``exc`` met while writing or committing an output."""
    res = resource_error(exc, doing)
    if res is not None:
        return res
    if exc.errno == errno.ENOENT:
        return OutputError(f"{doing}: its folder was removed during the run; nothing written")
    return OutputError(f"{doing}: {exc.strerror or type(exc).__name__}; nothing written")


# ---- our hidden files: names that say whose they are ---------------------------------------------
_MARK = "odyssey"
_HIDDEN = re.compile(
    r"^\..*\." + _MARK + r"-(?P<host>[A-Za-z0-9_]{1,32})-(?P<pid>\d+)-(?P<start>\d+)"
    r"-[0-9a-f]{8}\.(?:partial|probe|backup)$"
)


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", socket.gethostname() or "host")[:32] or "host"


def _start_time(pid: int) -> int:
    """The start time of process ``pid`` (clock ticks since boot, Linux), 0 if unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            data = f.read()
        return int(data[data.rindex(b")") + 2 :].split()[19])
    except (OSError, ValueError, IndexError):
        return 0


def _hidden_name(name: str, kind: str) -> str:
    """``.<name>.odyssey-<host>-<pid>-<start>-<hex>.<kind>``: hidden, and recognisably ours."""
    pid = os.getpid()
    # the target's name only helps a reader: shortened so the whole stays under NAME_MAX
    return f".{name[:120]}.{_MARK}-{_host()}-{pid}-{_start_time(pid)}-{secrets.token_hex(4)}.{kind}"


def _process_gone(pid: int, start: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # alive, another user's
    except OSError:
        return False
    return start != 0 and _start_time(pid) not in (0, start)


def remove_stale(folder: str | Path) -> list[Path]:
    """Remove the hidden staged, probe and backup files (and staging folders) that a process
    of this tool on this host left in ``folder`` when it was killed; only those whose process
    is gone (by pid and start time). Returns what was removed; errors are ignored."""
    removed: list[Path] = []
    host = _host()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _HIDDEN.match(entry.name)
        if m is None or m["host"] != host:
            continue
        if not _process_gone(int(m["pid"]), int(m["start"])):
            continue
        path = Path(entry.path)
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
        except OSError:
            pass
    return removed


# ---- modes ---------------------------------------------------------------------------------------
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


# ---- reading -------------------------------------------------------------------------------------
def read_text(path: str | Path, what: str = "file") -> str:
    """The UTF-8 text of the regular file ``path``, read without ever blocking.

    Raises :class:`FileNotFoundError` when there is no file (callers word that themselves),
    :class:`InputError` naming ``what`` and the path when it is a folder, FIFO, device or
    socket, unreadable or not UTF-8. The file is opened with ``O_NONBLOCK`` and checked with
    ``fstat`` (no race between the check and the read): a FIFO without a writer does not
    block the open.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise
    except OSError as exc:
        res = resource_error(exc, f"cannot read {what} {p}")
        if res is not None:
            raise res from None
        raise InputError(f"cannot read {what} {p}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"{what} {p} is a folder, not a file")
        kind = _kind(st.st_mode)
        if kind is not None:
            raise InputError(f"{what} {p} is a {kind}, not a regular file; not read")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read()
    except OSError as exc:
        res = resource_error(exc, f"cannot read {what} {p}")
        if res is not None:
            raise res from None
        raise InputError(f"cannot read {what} {p}: {exc.strerror}") from None
    finally:
        os.close(fd)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"cannot read {what} {p}: not UTF-8 text ({exc.reason})") from None


# ---- checking an output path ---------------------------------------------------------------------
def _lstat(path: Path, what: str) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        res = resource_error(exc, f"cannot write {what} {path}")
        if res is not None:
            raise res from None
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


def _refuse_non_regular(p: Path, st: os.stat_result | None, what: str) -> None:
    if st is None:
        return
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{what} path {p} is a folder, not a file")
    kind = _kind(st.st_mode)
    if kind is not None:
        raise InputError(f"{what} path {p} is a {kind}, not a regular file; refusing to replace it")


def check_writable(path: str | Path, what: str = "output") -> Path:
    """Check that ``path`` can be (re)written as a regular file; return the file to write.

    The result is ``path`` (``~`` expanded), or the target of a symlink at ``path``. Raises
    :class:`InputError` (one line) when ``path`` is a folder, a device, FIFO or socket, when its
    folder does not exist or is not a folder, or when a file cannot be created in that folder
    (:class:`ResourceError` when that is for want of disk space, inodes or file descriptors).
    The check really creates (and removes) a probe file, so it is right for any user, root
    included (``os.access`` says yes to root even on a read-only mount). Stale hidden files of
    killed runs in that folder are removed (:func:`remove_stale`).
    """
    p = _target(path, what)
    _refuse_non_regular(p, _lstat(p, what), what)
    _probe(p, what)
    return p


def _probe(p: Path, what: str) -> None:
    """InputError unless a file can be created in ``p``'s folder (by creating one)."""
    parent = p.parent
    if not parent.exists():
        raise InputError(f"cannot write {what} {p}: folder {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {p}: {parent} is not a folder")
    remove_stale(parent)
    probe = parent / _hidden_name(p.name, "probe")
    # an interrupt waits until the probe is gone again (odyssey_sim.interrupts)
    with interrupts.deferred():
        try:
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except OSError as exc:
            res = resource_error(exc, f"cannot write {what} {p}")
            if res is not None:
                raise res from None
            reason = exc.strerror or type(exc).__name__
            raise InputError(
                f"cannot write {what} {p}: folder {parent} is not writable ({reason})"
            ) from None
        os.close(fd)
        os.unlink(probe)


def temp_path_beside(path: Path, suffix: str = ".partial") -> Path:
    """A fresh hidden staged file in ``path``'s folder (same file system, so rename is atomic),
    named as ours (module docstring). ``suffix`` is kept for callers; the kind is ``partial``."""
    del suffix
    for _ in range(100):
        tmp = path.parent / _hidden_name(path.name, "partial")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(errno.EEXIST, "no unused staged file name", str(path))


#: Staged files of the output sets not yet committed or discarded (:func:`staged_file`).
_STAGED: dict[str, OutputFile] = {}


def _key(path: str | Path) -> str:
    """``path`` made absolute (as given, when the current folder is gone)."""
    try:
        return os.path.abspath(path)
    except OSError:
        return os.fspath(path)


def staged_file(path: str | Path) -> OutputFile | None:
    """The :class:`OutputFile` whose staged file ``path`` is, if a live :class:`OutputSet` has
    one there (a writer given it may write it directly: it is already hidden, and renamed or
    removed by its set; messages name its ``what`` and ``shown``)."""
    return _STAGED.get(_key(path))


def is_staged(path: str | Path) -> bool:
    """Whether ``path`` is a file staged by a live :class:`OutputSet` (:func:`staged_file`)."""
    return staged_file(path) is not None


def _folder_id(folder: Path) -> tuple[int, int] | None:
    try:
        st = os.stat(folder)
    except OSError:
        return None
    return (st.st_dev, st.st_ino)


class OutputFile:
    """One file of an :class:`OutputSet`: write to :attr:`staged`; :attr:`target` is where it
    lands at the commit; :attr:`shown` is the path as the user typed it."""

    def __init__(self, target: Path, shown: str, what: str, staging_dir: Path | None) -> None:
        self.target = target
        self.shown = shown
        self.what = what
        self._staging_dir = staging_dir
        self._staged: Path | None = None
        self._folder: tuple[int, int] | None = None

    def _doing(self) -> str:
        return f"cannot write {self.what} {self.target}"

    @property
    def staged(self) -> Path:
        """The staged file to write (created empty, mode 0600, on first use)."""
        if self._staged is None:
            try:
                with interrupts.deferred():  # created and recorded for discard, or neither
                    if self._staging_dir is not None:  # the folder is discarded as a whole
                        staged = self._staging_dir / self.target.name
                        staged.touch(mode=0o600)
                    else:  # absolute: a command whose current folder is removed still
                        # writes (and fails) where it staged
                        staged = temp_path_beside(Path(os.path.abspath(self.target)))
                    self._staged = staged
                    self._folder = _folder_id(staged.parent)
                    _STAGED[_key(staged)] = self
            except OSError as exc:
                raise _write_failure(exc, self._doing()) from None
        return self._staged

    def write_bytes(self, data: bytes) -> None:
        try:
            self.staged.write_bytes(data)
        except OSError as exc:
            raise _write_failure(exc, self._doing()) from None

    def write_text(self, text: str) -> None:
        self.write_bytes(text.encode("utf-8"))

    def write_json(self, payload: object) -> None:
        """JSON, indent 2; NaN/inf refused (ValueError) — metrics must be strict JSON."""
        self.write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")

    def _verify(self) -> os.stat_result | None:
        """Before any rename: the staged file is complete and on disk, its folder is the one
        it was staged in, the target is still a regular file or absent. Returns the target's
        lstat (``None``: absent)."""
        if self._staged is None:
            raise RuntimeError(f"output {self.target} was never written")
        if _folder_id(self._staged.parent) != self._folder:
            raise OutputError(
                f"{self._doing()}: its folder was removed during the run; not written"
            )
        try:
            fd = os.open(self._staged, os.O_RDONLY | os.O_NONBLOCK)
        except OSError as exc:
            raise _write_failure(exc, self._doing()) from None
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                raise OutputError(f"{self._doing()}: its staged file was replaced; not written")
            os.fsync(fd)  # a late write error (full disk on delayed allocation) shows here
        except OSError as exc:
            raise _write_failure(exc, self._doing()) from None
        finally:
            os.close(fd)
        if self._staging_dir is not None:
            return None
        st = _lstat(self.target, self.what)
        if st is not None and not stat.S_ISREG(st.st_mode):
            raise InputError(
                f"{self.what} path {self.target} is no longer a regular file; nothing replaced"
            )
        return st

    def _forget(self) -> None:
        if self._staged is not None:
            _STAGED.pop(_key(self._staged), None)
            self._staged = None

    def _discard(self) -> None:
        if self._staged is not None:
            self._staged.unlink(missing_ok=True)
            self._forget()


class OutputFolder:
    """A folder of an :class:`OutputSet`. When it does not exist yet, its files are staged in a
    hidden sibling folder that is renamed into place at the commit (so an interrupted command
    does not even leave an empty folder)."""

    def __init__(self, owner: OutputSet, path: Path, shown: str, what: str, file_what: str) -> None:
        self.path = path
        self.shown = shown
        self.what = what
        self.file_what = file_what
        self._owner = owner
        self._staging: Path | None = None
        self.created = not path.exists()

    def _staging_dir(self) -> Path | None:
        if not self.created:
            return None
        if self._staging is None:
            try:
                with interrupts.deferred():  # created and recorded for discard, or neither
                    staging = self.path.parent / _hidden_name(self.path.name, "partial")
                    staging.mkdir(mode=0o700)
                    self._staging = staging
            except OSError as exc:
                raise _write_failure(exc, f"cannot create {self.what} {self.path}") from None
        return self._staging

    def file(self, name: str, what: str | None = None) -> OutputFile:
        """A file ``name`` in this folder (checked like any output); ``what`` names it in
        messages (default: the folder's ``file_what``)."""
        what = self.file_what if what is None else what
        target = self.path / name
        if not self.created:
            target = check_writable(target, what)
        out = OutputFile(target, str(Path(self.shown) / name), what, self._staging_dir())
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

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        # an OSError writing one of our staged files names the hidden file: name the output
        # the user asked for instead, with the class of the failure (resource or not)
        owner = None
        if isinstance(exc, OSError) and exc.filename is not None:
            owner = _STAGED.get(_key(os.fsdecode(exc.filename)))
            if owner is not None and owner not in self._files:
                owner = None
        described = None
        if owner is None and isinstance(exc, OSError) and exc.errno in _DISK_ERRNOS:
            if self._files or self._folders:
                # a write error has no file name: while outputs are staged, they are what failed
                described = self._described()
        self.discard()
        if owner is not None:
            assert isinstance(exc, OSError)
            raise _write_failure(exc, owner._doing()) from None
        if described is not None:
            assert isinstance(exc, OSError)
            raise _write_failure(exc, f"cannot write {described}") from None

    def _described(self) -> str:
        """The output a write error without a file name was about: the file staged last
        written (by its staged file's mtime), else the folders or all files."""
        latest: tuple[int, OutputFile] | None = None
        for f in self._files:
            if f._staged is not None:
                try:
                    mtime = os.stat(f._staged).st_mtime_ns
                except OSError:
                    continue
                if latest is None or mtime >= latest[0]:
                    latest = (mtime, f)
        if latest is not None:
            return f"{latest[1].what} {latest[1].shown}"
        if self._folders:
            return ", ".join(f"{f.what} {f.shown}" for f in self._folders)
        return ", ".join(f"{f.what} {f.shown}" for f in self._files)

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

    def folder(self, path: str | Path, what: str, file_what: str | None = None) -> OutputFolder:
        """A folder for several files: it may exist (files are then checked one by one) or be
        created by the commit (its parent must exist and be writable). ``file_what`` names
        its files in messages (default ``what``)."""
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
        folder = OutputFolder(self, p, str(path), what, what if file_what is None else file_what)
        self._folders.append(folder)
        return folder

    def commit(self) -> list[Path]:
        """Land every staged file on its target, all or none (module docstring); modes kept
        or ``0666 & ~umask``; signals held back meanwhile. Returns the targets.

        Raises :class:`InputError` when a target is no longer a regular file,
        :class:`OutputError` / :class:`ResourceError` when a folder vanished or the disk
        failed; in every case nothing is replaced and everything staged is removed."""
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            mode_new = new_file_mode()
            # 1. verify everything before the first rename
            targets = [out._verify() for out in self._files]
            for folder in self._folders:
                if folder._staging is not None:
                    if folder.path.exists() and not folder.path.is_dir():
                        raise InputError(
                            f"{folder.what} {folder.path} is no longer a folder; nothing replaced"
                        )
                    if _folder_id(folder.path.parent) is None:
                        raise OutputError(
                            f"cannot create {folder.what} {folder.path}: its parent folder was "
                            "removed during the run; nothing written"
                        )
            # 2. rename, keeping what is replaced until all are in place
            self._land(targets, mode_new)
        finally:
            self.discard()
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        return [out.target for out in self._files]

    def _land(self, targets: list[os.stat_result | None], mode_new: int) -> None:
        done: list[tuple[OutputFile, Path | None]] = []  # (file, backup of what it replaced)
        current: OutputFile | OutputFolder | None = None
        try:
            for folder in self._folders:
                if folder._staging is not None:
                    current = folder
                    os.chmod(folder._staging, 0o777 & ~_umask())
            for out, st in zip(self._files, targets, strict=True):
                assert out._staged is not None
                current = out
                if out._staging_dir is not None:
                    os.chmod(out._staged, mode_new)
                    continue
                os.chmod(out._staged, stat.S_IMODE(st.st_mode) if st is not None else mode_new)
                backup = None
                if st is not None:
                    backup = out.target.parent / _hidden_name(out.target.name, "backup")
                    try:
                        os.link(out.target, backup)
                    except OSError:  # no hard links here: this one cannot be put back
                        backup = None
                try:
                    os.replace(out._staged, out.target)
                except BaseException:
                    if backup is not None:
                        backup.unlink(missing_ok=True)
                    raise
                done.append((out, backup))
                out._forget()
            for folder in self._folders:  # last: a folder moved in is not taken back
                if folder._staging is not None:
                    current = folder
                    _move_folder(folder._staging, folder.path)
                    folder._staging = None
        except BaseException as exc:
            for out, backup in reversed(done):  # put back what was replaced
                try:
                    if backup is not None:
                        os.replace(backup, out.target)
                    else:
                        out.target.unlink(missing_ok=True)
                except OSError:
                    pass
            if isinstance(current, OutputFolder):
                doing = f"cannot create {current.what} {current.path}"
            elif current is not None:
                doing = current._doing()
            else:
                doing = "cannot write the outputs"
            if not isinstance(exc, OSError):
                raise
            raise _write_failure(exc, doing) from None
        finally:
            for _, backup in done:
                if backup is not None:
                    try:
                        backup.unlink(missing_ok=True)
                    except OSError:
                        pass
        for out in self._files:
            out._forget()

    def discard(self) -> None:
        """Remove everything staged and not committed (safe to call twice)."""
        for out in self._files:
            out._discard()
        for folder in self._folders:
            folder._discard()
        with _LOCK:
            _ACTIVE.discard(self)


def _move_folder(staging: Path, path: Path) -> None:
    try:
        os.rename(staging, path)
    except OSError:  # the folder appeared meanwhile: move the files in
        path.mkdir(exist_ok=True)
        for f in staging.iterdir():
            os.replace(f, path / f.name)
        staging.rmdir()


#: Child processes writing into staged files (the recording writer's): killed before a discard.
_CHILDREN: set[int] = set()


def track_child(pid: int) -> None:
    """Record a child process that writes staged files (killed by :func:`discard_all`)."""
    _CHILDREN.add(pid)


def untrack_child(pid: int) -> None:
    _CHILDREN.discard(pid)


def discard_all() -> None:
    """Kill the writer children, then discard every uncommitted output set (for the interrupt
    watchdog)."""
    for pid in list(_CHILDREN):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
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
