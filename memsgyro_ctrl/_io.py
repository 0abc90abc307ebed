"""Writing files so that nothing is ever half-written, and reading them back with checks.

Every file the toolbox writes goes through this module:

- :func:`atomic_file` (and :func:`atomic_write_text`, :func:`atomic_savefig`): the data go to a
  temporary file in the destination's own directory, are flushed and ``fsync``-ed, and the
  temporary file is renamed over the destination with :func:`os.replace`. A reader (or a
  run killed at any point) sees the old file or the new one, never a part of either.
- :func:`staging_directory` and :func:`publish_directory`: a command that writes a directory
  of files builds it next to its destination and moves it into place with one rename when
  the destination does not exist (or is empty). Into an existing directory (``--force``) the
  new directory is completed first, with the files it keeps from the old one linked in, and
  the two are swapped with two renames; if the second fails the first is undone, and a run
  killed between them is put right by the next run (:func:`recover_directory`).
- :func:`check_writable` tells, before any work, whether a path could be written.
- :func:`output_lock`: an exclusive lock (``filelock``) on an output, naming its holder.
- :func:`read_npz`: a ``.npz`` read without pickle, every way it can be broken reported as a
  :class:`~memsgyro_ctrl.errors.FileFormatError` naming the file and what is wrong.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import json
import os
import shutil
import socket
import sys
import tempfile
import zipfile
import zlib

from .errors import FileFormatError, OutputLockedError, ValidationError

__all__ = [
    "LOCK_NAME",
    "atomic_file",
    "atomic_savefig",
    "atomic_write_text",
    "check_writable",
    "listing",
    "output_lock",
    "publish_directory",
    "read_npz",
    "recover_directory",
    "saved_run_fields",
    "staging_directory",
]

#: The lock file a command keeps in the output directory it writes (see :func:`output_lock`).
LOCK_NAME = ".memsgyro.lock"

_STAGING = "staging"
_OLD = "old"


def _fsync_dir(path: str) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. platforms without directory descriptors
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------- files
def _mode_for(path: str) -> int:
    """The permissions of the file being replaced, or those of a new file under the umask."""
    try:
        return os.stat(path).st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_file(path, mode: str = "wb", encoding: str | None = None, newline: str | None = None):
    """Open a temporary file beside ``path``; on success it replaces ``path`` in one rename.

    Parameters
    ----------
    path : str or path
        The destination. Its directory must exist.
    mode : {"wb", "w"}
        Binary or text.
    encoding, newline
        As for :func:`open` (text mode; ``encoding`` defaults to UTF-8).

    Yields
    ------
    file object
        Write into it. When the block ends normally the file is flushed, ``fsync``-ed and
        renamed over ``path`` (:func:`os.replace`); when it raises, the temporary file is
        removed and ``path`` is left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValidationError("mode", mode, "'w' or 'wb'")
    path = os.fspath(path)
    d, base = os.path.split(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{base}.", suffix=".tmp", dir=d)
    try:
        os.chmod(tmp, _mode_for(path))  # mkstemp makes 0600; the file gets the mode open() would give it
        if mode == "wb":
            fh = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding or "utf-8", newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    _fsync_dir(d)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> str:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_file`); returns the path."""
    with atomic_file(path, "w", encoding=encoding, newline="") as fh:
        fh.write(text)
    return os.fspath(path)


def atomic_savefig(fig, path, **kwargs) -> str:
    """``fig.savefig`` into ``path`` atomically; the format is taken from the file's extension."""
    path = os.fspath(path)
    fmt = kwargs.pop("format", None) or os.path.splitext(path)[1].lstrip(".").lower() or "png"
    with atomic_file(path, "wb") as fh:
        fig.savefig(fh, format=fmt, **kwargs)
    return path


# ----------------------------------------------------------------------------- checks before work
def check_writable(path, option: str, kind: str = "dir") -> str:
    """Check, before any work is done, that ``path`` could be written; returns its absolute path.

    ``kind="dir"``: ``path`` is a directory that exists or could be made. ``kind="file"``: a
    file whose directory exists. The check makes (and removes) a temporary directory in the
    nearest existing directory, so it answers for read-only mounts, ``/proc`` and missing
    permissions alike, whoever runs it.

    Raises
    ------
    ValidationError
        Naming ``option``, the path and why it cannot be written.
    """
    if path is None or os.fspath(path) == "":
        raise ValidationError(option, path, "a path")
    path = os.path.abspath(os.fspath(path))
    if kind == "file":
        if os.path.isdir(path):
            raise ValidationError(option, path, "a file path (this is a directory)")
        parent = os.path.dirname(path)
        if not os.path.isdir(parent):
            raise ValidationError(option, path, "a path in an existing directory",
                                  hint=f"The directory {parent} does not exist; make it first.")
        probe_in = parent
    else:
        if os.path.exists(path) and not os.path.isdir(path):
            raise ValidationError(option, path, "a directory (this path is a file)", hint="Choose another path.")
        probe_in = path
        while not os.path.exists(probe_in):
            up = os.path.dirname(probe_in)
            if up == probe_in:
                break
            probe_in = up
        if not os.path.isdir(probe_in):
            raise ValidationError(option, path, "a directory path",
                                  hint=f"{probe_in} is a file, so nothing can be made under it.")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".memsgyro-probe-", dir=probe_in))
    except OSError as exc:
        why = os.strerror(exc.errno) if exc.errno else str(exc)
        raise ValidationError(option, path, "a path this process can write",
                              hint=f"Making a file in {probe_in} fails: {why}. Nothing was done.") from None
    return path


# ----------------------------------------------------------------------------- directories
def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process
        return True
    return True


def _side_name(out: str, what: str) -> str:
    return f".{os.path.basename(out)}.{what}-{os.getpid()}-"


def _side_entries(out: str, what: str):
    """``(path, pid)`` of the staging (or old) directories of ``out`` in its parent."""
    parent, base = os.path.split(out)
    prefix = f".{base}.{what}-"
    try:
        names = os.listdir(parent)
    except OSError:
        return []
    found = []
    for n in names:
        if n.startswith(prefix):
            pid = n[len(prefix):].split("-", 1)[0]
            found.append((os.path.join(parent, n), int(pid) if pid.isdigit() else -1))
    return found


def recover_directory(out) -> list[str]:
    """Put right what a killed run left beside ``out``; returns what it did, one line each.

    A staging directory whose process is gone is removed. A replaced directory left by a run
    killed between the two renames of :func:`publish_directory` is renamed back when ``out``
    is missing (the old state returns) and removed when ``out`` exists (the new state is
    complete).
    """
    out = os.path.abspath(os.fspath(out))
    done = []
    for p, pid in _side_entries(out, _STAGING):
        if not _pid_alive(pid):
            shutil.rmtree(p, ignore_errors=True)
            done.append(f"removed {p}, left by a run that was stopped")
    for p, pid in _side_entries(out, _OLD):
        if _pid_alive(pid) and pid != os.getpid():
            continue
        if not os.path.exists(out):
            os.replace(p, out)
            done.append(f"restored {out} from {p}, left by a run stopped while replacing it")
        else:
            shutil.rmtree(p, ignore_errors=True)
            done.append(f"removed {p}, the replaced copy of {out}")
    return done



@contextlib.contextmanager
def staging_directory(out):
    """A new empty directory beside ``out`` (``.NAME.staging-PID-XXXX``), removed when the block ends.

    Stale staging directories of ``out`` (their process is gone) are removed first. Fill it,
    then call :func:`publish_directory` inside the block.
    """
    out = os.path.abspath(os.fspath(out))
    recover_directory(out)
    parent = os.path.dirname(out)
    os.makedirs(parent, exist_ok=True)
    stage = tempfile.mkdtemp(prefix=_side_name(out, _STAGING), dir=parent)
    try:
        yield stage
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _files(root: str) -> list[str]:
    out = []
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            out.append(os.path.relpath(os.path.join(dirpath, f), root))
    return sorted(out)


def _ignored(rel: str) -> bool:
    return os.path.basename(rel).startswith(LOCK_NAME)


def publish_directory(stage, out, remove=()) -> dict:
    """Move the complete directory ``stage`` to ``out``.

    Parameters
    ----------
    stage : str
        A directory made by :func:`staging_directory` (same parent as ``out``).
    out : str
        The destination.
    remove : iterable of str
        Files of an existing ``out`` (relative paths) that the new state does not keep.

    Returns
    -------
    dict
        ``{"replaced", "removed", "kept"}``: relative paths of the files of an existing ``out``
        that the new state replaces, drops, and keeps (linked in unchanged).

    Notes
    -----
    When ``out`` does not exist, or is empty, ``stage`` becomes ``out`` in one rename. Else the
    files of ``out`` that are neither replaced nor removed are hard-linked (or copied) into
    ``stage``, ``out`` is renamed aside and ``stage`` renamed to ``out``; if that second
    rename fails the first is undone, so ``out`` holds either its old files or the new ones.
    """
    stage = os.fspath(stage)
    out = os.path.abspath(os.fspath(out))
    new = set(_files(stage))
    lock_files = []
    if os.path.isdir(out):
        existing = [f for f in _files(out)]
        lock_files = [f for f in existing if _ignored(f)]
        existing = [f for f in existing if not _ignored(f)]
    else:
        existing = []
    remove = set(remove)
    replaced = sorted(set(existing) & new)
    removed = sorted((set(existing) & remove) - new)
    kept = sorted(set(existing) - new - remove)
    if os.path.isdir(out) and not existing and not lock_files:
        os.rmdir(out)
    if not os.path.exists(out):
        os.replace(stage, out)
        _fsync_dir(os.path.dirname(out))
        return {"replaced": [], "removed": [], "kept": []}
    for f in kept + lock_files:
        src, dst = os.path.join(out, f), os.path.join(stage, f)
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)
    old = tempfile.mkdtemp(prefix=_side_name(out, _OLD), dir=os.path.dirname(out))
    os.rmdir(old)  # only the name is wanted: the rename below makes it
    os.replace(out, old)
    try:
        os.replace(stage, out)
    except BaseException:
        os.replace(old, out)
        raise
    _fsync_dir(os.path.dirname(out))
    shutil.rmtree(old, ignore_errors=True)
    return {"replaced": replaced, "removed": removed, "kept": kept}


def listing(out) -> list[str]:
    """The files of a directory (relative paths), without the toolbox's lock files."""
    out = os.fspath(out)
    return [f for f in _files(out) if not _ignored(f)] if os.path.isdir(out) else []


# ----------------------------------------------------------------------------- locks
def _holder_path(lock_path: str) -> str:
    return lock_path + ".holder"


@contextlib.contextmanager
def output_lock(lock_path, what: str):
    """Hold an exclusive ``filelock.FileLock`` on ``lock_path`` for the duration of the block.

    The holder writes who it is (process id, host, command line, start time) beside the lock,
    so that a second writer is refused with :class:`~memsgyro_ctrl.errors.OutputLockedError`
    naming it. The operating system releases the lock when its process ends, killed or not.

    Parameters
    ----------
    lock_path : str
        The lock file (kept; only its lock matters).
    what : str
        The output the lock protects, for the message.
    """
    from filelock import FileLock, Timeout

    lock_path = os.fspath(lock_path)
    lock = FileLock(lock_path, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        try:
            with open(_holder_path(lock_path), encoding="utf-8") as fh:
                h = json.load(fh)
            holder = (f"process {h.get('pid')} on {h.get('host')}, started {h.get('started')}: "
                      f"{h.get('command')}")
        except (OSError, ValueError, AttributeError):
            holder = "a process that has not recorded itself yet"
        raise OutputLockedError(what, holder) from None
    try:
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": _dt.datetime.now().isoformat(timespec="seconds"),
                "command": " ".join([os.path.basename(sys.argv[0] or "python"), *sys.argv[1:]])}
        atomic_write_text(_holder_path(lock_path), json.dumps(info))
        yield info
    finally:
        with contextlib.suppress(OSError):
            os.remove(_holder_path(lock_path))
        lock.release()


# ----------------------------------------------------------------------------- reading
def read_npz(path, expected: str = "a file written by SimulationResult.save") -> dict:
    """Every array of a ``.npz`` file, read without pickle, checked member by member.

    Returns
    -------
    dict of str to numpy.ndarray

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    FileFormatError
        Anything else: not a zip archive (empty, text, truncated), a corrupted member, an
        object array (which would need pickle).
    """
    import numpy as np

    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(errno.ENOENT, "no such file (nothing to load)", path)
    if os.path.isdir(path):
        raise FileFormatError(path, "is a directory", expected)
    size = os.path.getsize(path)
    if size == 0:
        raise FileFormatError(path, "is empty (0 bytes)", expected)
    if not zipfile.is_zipfile(path):
        raise FileFormatError(path, f"is not a .npz (zip) archive ({size} bytes; truncated, or another kind of file)",
                              expected)
    out = {}
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in z.files:
                out[name] = z[name]
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise FileFormatError(path, "holds an object array, which only pickle could read (and pickle is "
                                  "never used)", expected) from None
        raise FileFormatError(path, f"has an unreadable array ({exc})", expected) from None
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error, KeyError) as exc:
        raise FileFormatError(path, f"is corrupted ({type(exc).__name__}: {exc})", expected) from None
    return out


def saved_run_fields(path, z: dict, fmt: str) -> dict:
    """The fields of a saved :class:`~memsgyro_ctrl.SimulationResult`, every key, shape and field checked.

    ``z`` is what :func:`read_npz` returned and ``fmt`` the format tag the file must carry. Raises
    :class:`~memsgyro_ctrl.errors.FileFormatError` saying what is wrong.
    """
    import math

    import numpy as np

    from .params import Config

    err = FileFormatError
    names = ("t", "states", "outputs")
    missing = [k for k in ("meta", *names) if k not in z]
    if missing:
        raise err(path, f"has no array {', '.join(missing)}")
    extra = sorted(set(z) - {"meta", *names})
    if extra:
        raise err(path, f"has arrays a saved run does not have: {', '.join(extra)}")
    try:
        meta = json.loads(str(z["meta"][()]))
    except (ValueError, TypeError, IndexError):
        raise err(path, "has metadata that is not valid JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise err(path, f"has the format tag {got!r}, not {fmt!r}")
    opt_str = (str, type(None))
    types = {"config": (dict, type(None)), "controller": opt_str, "estimator": opt_str, "quantizer": opt_str,
             "engine": str, "mode": str, "dt": (int, float), "violation": (dict, type(None)), "info": dict,
             "system_name": str, "state_labels": list, "state_names": list, "output_labels": list}
    for k, typ in types.items():
        if k not in meta:
            raise err(path, f"has no metadata field {k!r}")
        if not isinstance(meta[k], typ) or isinstance(meta[k], bool):
            raise err(path, f"has the metadata field {k!r} = {meta[k]!r} of the wrong type")
    for k in ("state_labels", "state_names", "output_labels"):
        if not all(isinstance(v, str) for v in meta[k]):
            raise err(path, f"has the metadata field {k!r} with entries that are not names")
    try:
        config = None if meta["config"] is None else Config.from_dict(meta["config"])
    except ValidationError as exc:
        raise err(path, f"has invalid metadata ({exc})") from None
    if meta["engine"] not in ("fast", "control") or meta["mode"] not in ("continuous", "sampled"):
        raise err(path, f"has engine = {meta['engine']!r}, mode = {meta['mode']!r}: not a known engine and mode")
    if not (math.isfinite(meta["dt"]) and meta["dt"] > 0):
        raise err(path, f"has dt = {meta['dt']!r}, not a number > 0")
    arrays = {}
    for k in names:
        a = z[k]
        if a.dtype.kind not in "fiu":
            raise err(path, f"has the array {k} of type {a.dtype}, not of real numbers")
        arrays[k] = a.astype(float, copy=False)
    t = arrays["t"]
    n = t.shape[0] if t.ndim == 1 else 0
    if n < 1:
        raise err(path, f"has t of shape {t.shape}, not a non-empty vector")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise err(path, "has sample times t that are not finite and increasing")
    for k, labels in (("states", "state_labels"), ("outputs", "output_labels")):
        want = (n, len(meta[labels]))
        if arrays[k].shape != want:
            raise err(path, f"has {k} of shape {arrays[k].shape} where t has {n} samples and there are "
                            f"{want[1]} {labels}: expected {want}")
    if len(meta["state_names"]) != len(meta["state_labels"]):
        raise err(path, "has state_names and state_labels of different lengths")
    return dict(arrays, state_labels=meta["state_labels"], state_names=meta["state_names"],
                output_labels=meta["output_labels"], config=config, controller=meta["controller"],
                estimator=meta["estimator"], quantizer=meta["quantizer"], engine=meta["engine"], mode=meta["mode"],
                dt=float(meta["dt"]), violation=meta["violation"], info=meta["info"],
                system_name=meta["system_name"])
