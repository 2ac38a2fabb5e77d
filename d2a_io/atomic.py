"""Atomic file and folder writes that honour the user's umask.

A file is written to a temporary file in the same folder (so that ``os.replace`` is an
atomic rename on one file system), flushed, given the mode an ordinary ``open`` would
have given it (``0o666 & ~umask``; ``tempfile`` alone creates 0600) and renamed onto the
target. On any failure, Ctrl-C included, the temporary file is removed and the target is
left as it was: a reader sees the old file or the new one, never a half-written one, and
no ``.tmp`` file is left behind. Folders: the same with a temporary folder (``0o777 &
~umask``), renamed at the end.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


def _umask() -> int:
    """The process's umask (read without leaving it changed)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def umask_mode(kind: str = "file") -> int:
    """Mode bits a plain ``open`` (``kind="file"``) or ``mkdir`` (``"dir"``) would use."""
    return (0o777 if kind == "dir" else 0o666) & ~_umask()


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", **kwargs):
    """``with atomic_open(path, "w") as f: ...``: ``path`` appears complete or not at all.

    ``mode`` is ``"w"`` (text; ``kwargs`` go to :func:`os.fdopen`, e.g. ``newline``) or
    ``"wb"``. The parent folder must exist (:func:`apps.common.prepare_output` checks
    or creates it before any work). ``path`` must not be a folder.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode {mode!r}: use 'w' or 'wb'")
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from e
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, umask_mode("file"))
        os.replace(tmp, path)
    except OSError as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if e.filename is None:    # a write or fsync error (full disk): name the target
            raise OSError(e.errno, e.strerror, str(path)) from e
        raise
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) atomically."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    return Path(path)


def write_bytes(path, data: bytes) -> Path:
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def save_npz(path, arrays: dict) -> Path:
    """``numpy.savez_compressed`` of ``arrays`` written atomically (no pickles: object
    arrays are refused by ``allow_pickle=False`` readers anyway, so none are written)."""
    import numpy as np

    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise ValueError(f"save_npz: array {k!r} has dtype object (would need a pickle)")
    with atomic_open(path, "wb") as f:
        np.savez_compressed(f, **arrays)
    return Path(path)


@contextlib.contextmanager
def atomic_folder(path):
    """``with atomic_folder(path) as tmp: write into tmp``; renamed onto ``path`` at the end.

    ``path`` must not exist or be an empty folder; on failure the temporary folder is
    removed and ``path`` is untouched.
    """
    path = Path(path)
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise FileExistsError(f"{path} exists and is not an empty folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        yield tmp
        mode = umask_mode("dir")
        for root, dirs, _ in os.walk(tmp):
            for d in dirs:
                os.chmod(os.path.join(root, d), mode)
        os.chmod(tmp, mode)
        if path.exists():
            path.rmdir()
        os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
