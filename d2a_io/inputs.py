"""Input files and run folders, checked before anything is read or written.

:func:`check_input_file` is the one check every reader makes of a file it is given: a
regular file (a FIFO, a device or a folder is refused at once, never opened: a FIFO
would block the reader until a writer comes), readable, no larger than the limit of its
kind (``models.limits.MAX_FILE_BYTES``, the project's one table of limits). :func:`open_input` opens a checked file without blocking and
checks again what it opened (the file may have been swapped in between).
:func:`excerpt` is the only way a message shows what a file holds: a short, escaped
excerpt (a link to a system file never prints its first line).

:func:`check_run_folder` and :func:`inside` keep a run's writes inside its folder: the
folder is resolved, and a link in it that points out of it (or nowhere) is refused
before anything is written through it.

The size limits come from ``models.limits`` (numbers only, no Drake), the one place of
the project's limits. Errors are :class:`InputFileError` (a ``ValueError``, so the apps report them as one
line, exit 2) naming the file.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from models.limits import MAX_FILE_BYTES as MAX_BYTES  # noqa: E402 - the one table of limits

_MB = 1 << 20


class InputFileError(ValueError):
    """A file that cannot be used as input; the message names it (``reason``: without the
    name, for callers whose own error type names the file)."""

    def __init__(self, message: str, reason: str | None = None):
        super().__init__(message)
        self.reason = reason if reason is not None else message.split(": ", 1)[-1]


def excerpt(data, n: int = 40) -> str:
    """A short, escaped excerpt of ``data`` (bytes or str) for a message: at most ``n``
    characters or bytes, non-printable ones escaped (``\\x80``), ``...`` when cut."""
    cut = len(data) > n
    if isinstance(data, (bytes, bytearray)):
        shown = repr(bytes(data[:n]))[2:-1]
    else:
        shown = str(data)[:n].encode("unicode_escape").decode("ascii")
    return shown + ("..." if cut else "")


def _kind_limit(kind: str) -> int:
    if kind not in MAX_BYTES:
        raise ValueError(f"input kind {kind!r}: use one of {sorted(MAX_BYTES)}")
    return MAX_BYTES[kind]


def _describe(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def check_input_file(path, kind: str = "data", flag: str | None = None) -> Path:
    """``path`` as a Path if it is a readable regular file within the size limit of ``kind``
    (a link to one is fine); InputFileError naming it (and ``flag``) otherwise. Nothing is
    opened."""
    limit = _kind_limit(kind)
    p = Path(path)
    who = f"{flag} {path}" if flag else f"{path}"
    try:
        st = os.stat(p)
    except FileNotFoundError:
        broken = " (a broken link)" if os.path.islink(p) else ""
        raise InputFileError(f"{who}: no such file{broken}") from None
    except OSError as e:
        raise InputFileError(f"{who}: cannot be read ({e.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{who}: is a folder, expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{who}: is {_describe(st.st_mode)}, expected a regular file")
    if not os.access(p, os.R_OK):
        raise InputFileError(f"{who}: not readable")
    if st.st_size > limit:
        raise InputFileError(f"{who}: {st.st_size / _MB:.1f} MB is larger than the {limit / _MB:.0f} MB "
                             f"a {kind} file may have")
    return p


def open_input(path, kind: str = "data", mode: str = "rb", flag: str | None = None, **kwargs):
    """Open a checked input file without blocking (``O_NONBLOCK``: a FIFO swapped in after
    the check does not hang), check the opened file is still a regular one, and return a
    file object (``mode`` ``"rb"`` or ``"r"``; ``kwargs`` go to :func:`os.fdopen`)."""
    p = check_input_file(path, kind, flag)
    if mode not in ("r", "rb"):
        raise ValueError(f"open_input mode {mode!r}: use 'r' or 'rb'")
    who = f"{flag} {path}" if flag else f"{path}"
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as e:
        raise InputFileError(f"{who}: cannot be opened ({e.strerror})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError(f"{who}: is {_describe(st.st_mode)}, expected a regular file")
        if st.st_size > _kind_limit(kind):
            raise InputFileError(f"{who}: larger than a {kind} file may be")
        os.set_blocking(fd, True)
        return os.fdopen(fd, mode, **kwargs)
    except BaseException:
        os.close(fd)
        raise


def read_input_bytes(path, kind: str = "data", flag: str | None = None) -> bytes:
    """The bytes of a checked input file (at most its kind's limit)."""
    with open_input(path, kind, "rb", flag) as f:
        data = f.read(_kind_limit(kind) + 1)
    if len(data) > _kind_limit(kind):
        raise InputFileError(f"{flag + ' ' if flag else ''}{path}: larger than a {kind} file may be")
    return data


def read_input_text(path, kind: str = "data", flag: str | None = None) -> str:
    """The UTF-8 text of a checked input file; InputFileError (naming the file, with a short
    escaped excerpt of the bytes at fault) when it is not UTF-8."""
    data = read_input_bytes(path, kind, flag)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(f"{flag + ' ' if flag else ''}{path}: not a text file (not UTF-8 at byte "
                             f"{e.start}: {excerpt(data[e.start:e.start + 8], 8)})") from None


# ---------------------------------------------------------------------------------------
# run folders


def inside(root, path) -> Path:
    """``path`` (absolute, or relative to ``root``) resolved, if it lies inside the resolved
    ``root``; InputFileError otherwise (a link that points out, or nowhere, is refused)."""
    root_r = Path(root).resolve()
    p = Path(path)
    if not p.is_absolute():
        p = Path(root) / p
    if os.path.islink(p) and not p.exists():
        raise InputFileError(f"{p}: a broken link in the run folder {root}; remove it")
    resolved = p.resolve()
    if resolved != root_r and root_r not in resolved.parents:
        raise InputFileError(f"{p}: resolves to {resolved}, outside the run folder {root_r}; "
                             "a run writes only inside its folder")
    return resolved


def check_run_folder(root) -> Path:
    """Every link inside the run folder ``root`` (recursively, not following links) points
    inside it; a broken link is refused too. Returns the resolved folder."""
    root = Path(root)
    if not root.exists():
        if os.path.islink(root):
            raise InputFileError(f"{root}: the run folder is a broken link")
        return root.resolve()
    if not root.is_dir():
        raise InputFileError(f"{root}: the run folder is not a folder")
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            entry = Path(dirpath) / name
            if os.path.islink(entry):
                inside(root, entry)
    return root.resolve()


# ---------------------------------------------------------------------------------------
# NPZ archives: headers read before any array is allocated


def npz_headers(path) -> dict:
    """``{name: (shape, dtype)}`` of every array in an NPZ, read from the ``.npy`` headers
    inside the zip (no array is loaded). InputFileError when it is not an NPZ of arrays."""
    import zipfile

    import numpy as np
    from numpy.lib import format as npy

    out = {}
    try:
        with zipfile.ZipFile(path) as z:
            for info in z.infolist():
                if not info.filename.endswith(".npy"):
                    raise InputFileError(f"{path}: member {excerpt(info.filename, 30)} is not an array")
                with z.open(info) as f:
                    version = npy.read_magic(f)
                    if version == (1, 0):
                        shape, _, dtype = npy.read_array_header_1_0(f)
                    elif version in ((2, 0), (3, 0)):
                        shape, _, dtype = npy.read_array_header_2_0(f)
                    else:
                        raise InputFileError(f"{path}: array format {version} unknown")
                out[info.filename[:-4]] = (tuple(shape), np.dtype(dtype))
    except InputFileError:
        raise
    except Exception as e:  # noqa: BLE001 - a damaged or foreign archive
        raise InputFileError(f"{path}: not a readable NPZ file ({type(e).__name__})") from None
    return out


def check_npz(path, kind: str = "dataset", *, max_values: int) -> dict:
    """A checked input file (:func:`check_input_file`) whose arrays, by their headers, are
    real numbers, strings or booleans (no objects, no complex values) and hold at most
    ``max_values`` elements together; returns :func:`npz_headers`."""
    import math

    check_input_file(path, kind)
    headers = npz_headers(path)
    total = 0
    for name, (shape, dtype) in headers.items():
        if dtype.kind == "c":
            raise InputFileError(f"{path}: array {name!r} holds complex values; real numbers expected")
        if dtype.kind not in "fiubUS":
            raise InputFileError(f"{path}: array {name!r} has dtype {dtype}; numbers or text expected")
        total += math.prod(shape)
    if total > max_values:
        raise InputFileError(f"{path}: its arrays declare {total:.3g} values, more than the "
                             f"{max_values:.3g} a {kind} file may hold")
    return headers
