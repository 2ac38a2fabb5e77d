"""The demonstration format: timestamps plus 34 named channels, variable length.

A *demonstration* is one recording of a human performing one task. Each frame holds

* ``t``: time in seconds since the start of the recording (strictly increasing);
* 27 hand channels: the MediaPipe hand landmarks 0-8 (wrist, thumb CMC/MCP/IP/TIP,
  index MCP/PIP/DIP/TIP), each with ``x, y, z`` in metres in the **camera frame**
  (x right, y down in the image, z the depth away from the camera);
* 7 object channels from motion capture: position ``obj_x, obj_y, obj_z`` in metres in
  the **table frame** (z up, origin on the table surface) and the orientation quaternion
  ``obj_qw, obj_qx, obj_qy, obj_qz`` (unit norm, scalar first).

That is the thesis's state vector (H_p, O_p, O_o) in R^34 (section 4.1.1).

On disk a demonstration is one CSV file whose header row is ``t`` followed by the 34
channel names (any column order; ``t`` first). A data set is a folder with one subfolder
per class, or a folder with a ``labels.csv`` (columns ``file,label``); or one NPZ file.
Archive data sets use the UEA/UCR ``.ts`` format (:func:`read_ts`, :func:`write_ts`).

Every reader validates and raises :class:`DemonstrationError` naming the file, the row
and the column of the first problem it finds. Short landmark dropouts (NaN runs of at most
``max_gap`` frames, as MediaPipe produces when it loses the hand) are filled by linear
interpolation; longer gaps, any NaN in the motion-capture channels and any infinity are
errors. Non-unit quaternions are normalised with a :class:`DemonstrationWarning`; a zero
quaternion is an error.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

HAND_LANDMARKS = (
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
)
HAND_CHANNELS = tuple(f"{name}_{axis}" for name in HAND_LANDMARKS for axis in "xyz")
OBJECT_POSITION_CHANNELS = ("obj_x", "obj_y", "obj_z")
OBJECT_QUATERNION_CHANNELS = ("obj_qw", "obj_qx", "obj_qy", "obj_qz")
OBJECT_CHANNELS = OBJECT_POSITION_CHANNELS + OBJECT_QUATERNION_CHANNELS
CHANNELS = HAND_CHANNELS + OBJECT_CHANNELS
N_CHANNELS = len(CHANNELS)  # 34
TIME_COLUMN = "t"
TASKS = ("pick_and_place", "peg_in_hole", "screw")

#: default longest landmark dropout (frames) that is filled by interpolation (0.17 s at 30 Hz)
DEFAULT_MAX_GAP = 5
#: relative deviation of a quaternion norm from 1 that is accepted silently
QUATERNION_TOLERANCE = 1e-3
NPZ_FORMAT = "demo2assembly-demonstrations"
NPZ_VERSION = 1

_QUAT_IDX = np.array([CHANNELS.index(c) for c in OBJECT_QUATERNION_CHANNELS])
_HAND_IDX = np.arange(len(HAND_CHANNELS))


class DemonstrationError(ValueError):
    """Invalid demonstration data; ``file``, ``row`` and ``column`` say where.

    ``row`` is the 1-based line number in a CSV or ``.ts`` file, and the 0-based frame
    index elsewhere (the message says which).
    """

    def __init__(self, message: str, *, file=None, row=None, column=None, row_kind="frame"):
        self.file = None if file is None else str(file)
        self.row = row
        self.column = column
        self.row_kind = row_kind
        self.reason = message
        parts = []
        if self.file is not None:
            parts.append(self.file)
        if row is not None:
            parts.append(f"{row_kind} {row}")
        if column is not None:
            parts.append(f"column {column!r}")
        where = ", ".join(parts)
        super().__init__(f"{where}: {message}" if where else message)


class DemonstrationWarning(UserWarning):
    """A demonstration was repaired (gap filled, quaternion normalised)."""


@dataclass
class Demonstration:
    """One recording: ``t`` (n,) in seconds and ``values`` (n, 34) in :data:`CHANNELS` order."""

    t: np.ndarray
    values: np.ndarray
    label: str | None = None
    source: str | None = None
    channels: tuple = field(default=CHANNELS)

    @property
    def n_frames(self) -> int:
        return int(self.values.shape[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def channel(self, name: str) -> np.ndarray:
        return self.values[:, self.channels.index(name)]


@dataclass
class Dataset:
    """A labelled list of demonstrations."""

    demonstrations: list

    @property
    def labels(self) -> np.ndarray:
        return np.array([d.label for d in self.demonstrations], dtype=object)

    @property
    def series(self) -> list:
        """List of (n_i, 34) float arrays."""
        return [d.values for d in self.demonstrations]

    def __len__(self):
        return len(self.demonstrations)

    def subset(self, idx) -> "Dataset":
        return Dataset([self.demonstrations[i] for i in idx])


# ---------------------------------------------------------------------------------------
# validation


def _fill_gaps(values, idx_cols, max_gap, *, file, row_of, names):
    """Linearly interpolate NaN runs of at most ``max_gap`` frames in columns ``idx_cols``."""
    n = values.shape[0]
    for c in idx_cols:
        col = values[:, c]
        bad = np.isnan(col)
        if not bad.any():
            continue
        if bad.all():
            raise DemonstrationError("no valid value in this column", file=file, column=names[c])
        # runs of NaN
        d = np.diff(np.concatenate(([0], bad.view(np.int8), [0])))
        starts = np.flatnonzero(d == 1)
        ends = np.flatnonzero(d == -1)  # exclusive
        for s, e in zip(starts, ends):
            if e - s > max_gap:
                raise DemonstrationError(
                    f"gap of {e - s} frames with NaN (longer than max_gap={max_gap})",
                    file=file, row=row_of(s), column=names[c], row_kind=row_of.kind)
        good = ~bad
        x = np.arange(n)
        values[bad, c] = np.interp(x[bad], x[good], col[good])
    return values


class _RowOf:
    def __init__(self, offset, kind):
        self.offset = offset
        self.kind = kind

    def __call__(self, i):
        return int(i) + self.offset


def validate(t, values, channels=CHANNELS, *, file=None, label=None, max_gap=DEFAULT_MAX_GAP,
             row_offset=0, row_kind="frame") -> Demonstration:
    """Check and repair one demonstration; return it with channels in canonical order.

    ``row_offset``/``row_kind`` translate frame indices into the caller's row numbering
    (for a CSV: ``row_offset=2, row_kind="line"``).
    """
    row_of = _RowOf(row_offset, row_kind)
    channels = tuple(str(c) for c in channels)
    seen = set()
    for c in channels:
        if c in seen:
            raise DemonstrationError("duplicate channel", file=file, column=c)
        seen.add(c)
    unknown = [c for c in channels if c not in CHANNELS]
    if unknown:
        raise DemonstrationError(
            f"unknown channel (expected the 34 channels {CHANNELS[0]!r} ... {CHANNELS[-1]!r})",
            file=file, column=unknown[0])
    missing = [c for c in CHANNELS if c not in seen]
    if missing:
        raise DemonstrationError(f"missing channel ({len(missing)} missing)", file=file, column=missing[0])
    t = np.asarray(t, dtype=float).reshape(-1)
    values = np.array(values, dtype=float, copy=True)
    if values.ndim != 2 or values.shape != (t.shape[0], len(channels)):
        raise DemonstrationError(
            f"values have shape {values.shape}, expected ({t.shape[0]}, {len(channels)})", file=file)
    order = [channels.index(c) for c in CHANNELS]
    values = values[:, order]
    n = t.shape[0]
    if n < 2:
        raise DemonstrationError(f"too short: {n} frame(s), at least 2 are needed", file=file)
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise DemonstrationError("time is not a finite number", file=file, row=row_of(bad_t[0]),
                                 column=TIME_COLUMN, row_kind=row_kind)
    nonmono = np.flatnonzero(np.diff(t) <= 0)
    if nonmono.size:
        i = nonmono[0] + 1
        raise DemonstrationError(
            f"time is not strictly increasing ({t[i]!r} after {t[i - 1]!r})",
            file=file, row=row_of(i), column=TIME_COLUMN, row_kind=row_kind)
    inf = np.argwhere(np.isinf(values))
    if inf.size:
        r, c = inf[0]
        raise DemonstrationError("infinite value", file=file, row=row_of(r), column=CHANNELS[c], row_kind=row_kind)
    obj_nan = np.argwhere(np.isnan(values[:, len(HAND_CHANNELS):]))
    if obj_nan.size:
        r, c = obj_nan[0]
        raise DemonstrationError("NaN in a motion-capture channel (only hand landmark gaps are filled)",
                                 file=file, row=row_of(r), column=OBJECT_CHANNELS[c], row_kind=row_kind)
    if np.isnan(values).any():
        n_nan = int(np.isnan(values).sum())
        values = _fill_gaps(values, _HAND_IDX, max_gap, file=file, row_of=row_of, names=CHANNELS)
        warnings.warn(f"{file or 'demonstration'}: filled {n_nan} NaN landmark values by interpolation",
                      DemonstrationWarning, stacklevel=2)
    q = values[:, _QUAT_IDX]
    norm = np.sqrt((q * q).sum(axis=1))
    zero = np.flatnonzero(norm < 1e-9)
    if zero.size:
        raise DemonstrationError("zero quaternion", file=file, row=row_of(zero[0]), column="obj_qw", row_kind=row_kind)
    off = np.flatnonzero(np.abs(norm - 1.0) > QUATERNION_TOLERANCE)
    if off.size:
        warnings.warn(
            f"{file or 'demonstration'}: {off.size} quaternion(s) not of unit norm (first at "
            f"{row_kind} {row_of(off[0])}, norm {norm[off[0]]:.4g}); normalised",
            DemonstrationWarning, stacklevel=2)
    fix = np.flatnonzero(np.abs(norm - 1.0) > 1e-9)  # leave unit quaternions bit-exact
    values[np.ix_(fix, _QUAT_IDX)] = q[fix] / norm[fix, None]
    return Demonstration(t=t, values=values, label=label, source=None if file is None else str(file))


# ---------------------------------------------------------------------------------------
# CSV


def _atomic_write_text(path: Path, text: str):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def parse_csv_text(text: str, *, file=None, label=None, max_gap=DEFAULT_MAX_GAP) -> Demonstration:
    rows = []
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        for r in reader:
            rows.append(r)
    except csv.Error as e:
        raise DemonstrationError(f"malformed CSV ({e})", file=file, row=reader.line_num, row_kind="line") from None
    if not rows:
        raise DemonstrationError("empty file", file=file)
    header = [h.strip() for h in rows[0]]
    if not header or header[0] != TIME_COLUMN:
        raise DemonstrationError(f"the first column must be {TIME_COLUMN!r} (time in seconds)",
                                 file=file, row=1, column=header[0] if header else None, row_kind="line")
    data = []
    for i, r in enumerate(rows[1:]):
        line = i + 2
        if not r or all(not s.strip() for s in r):
            continue
        if len(r) != len(header):
            raise DemonstrationError(f"{len(r)} fields, the header has {len(header)}", file=file,
                                     row=line, row_kind="line")
        vals = []
        for j, s in enumerate(r):
            s = s.strip()
            try:
                v = float(s) if s != "" else math.nan
            except ValueError:
                raise DemonstrationError(f"not a number: {s[:40]!r}", file=file, row=line,
                                         column=header[j], row_kind="line") from None
            vals.append(v)
        data.append(vals)
    # blank lines were skipped: line numbers of the kept rows
    lines = [i + 2 for i, r in enumerate(rows[1:]) if r and not all(not s.strip() for s in r)]
    arr = np.array(data, dtype=float).reshape(len(data), len(header))
    return _validate_with_lines(arr, header, lines, file, label, max_gap)


def _validate_with_lines(arr, header, lines, file, label, max_gap):
    try:
        return validate(arr[:, 0], arr[:, 1:], header[1:], file=file, label=label, max_gap=max_gap)
    except DemonstrationError as e:
        if e.row is not None and e.row_kind == "frame":
            raise DemonstrationError(e.reason, file=file, row=lines[e.row], column=e.column, row_kind="line") from None
        raise


def read_csv(path, *, label=None, max_gap=DEFAULT_MAX_GAP) -> Demonstration:
    """Read one demonstration CSV (header ``t,<34 channel names>``)."""
    path = Path(path)
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise DemonstrationError("not a text file", file=path) from None
    except OSError as e:
        raise DemonstrationError(f"cannot read: {e.strerror}", file=path) from None
    return parse_csv_text(text, file=path, label=label, max_gap=max_gap)


def demonstration_to_csv_text(demo: Demonstration) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow((TIME_COLUMN,) + tuple(demo.channels))
    for ti, row in zip(demo.t, demo.values):
        w.writerow([repr(float(ti))] + [repr(float(v)) for v in row])
    return buf.getvalue()


def write_csv(demo: Demonstration, path) -> Path:
    """Write one demonstration CSV atomically (full float precision)."""
    _atomic_write_text(Path(path), demonstration_to_csv_text(demo))
    return Path(path)


# ---------------------------------------------------------------------------------------
# data set folders


def read_dataset(path, *, max_gap=DEFAULT_MAX_GAP) -> Dataset:
    """Read a data set: a folder (``labels.csv`` or one subfolder per class) or an NPZ file."""
    path = Path(path)
    if path.is_file():
        if path.suffix == ".npz":
            return read_npz(path, max_gap=max_gap)
        raise DemonstrationError("a data set is a folder or an .npz file", file=path)
    if not path.is_dir():
        raise DemonstrationError("no such folder or file", file=path)
    labels_csv = path / "labels.csv"
    demos = []
    if labels_csv.exists():
        rows = list(csv.reader(io.StringIO(labels_csv.read_text())))
        if not rows or [h.strip() for h in rows[0][:2]] != ["file", "label"]:
            raise DemonstrationError("header must be 'file,label'", file=labels_csv, row=1, row_kind="line")
        for i, r in enumerate(rows[1:]):
            if not r or all(not s.strip() for s in r):
                continue
            if len(r) < 2 or not r[0].strip() or not r[1].strip():
                raise DemonstrationError("expected a file and a label", file=labels_csv, row=i + 2, row_kind="line")
            f = path / r[0].strip()
            if not f.is_file():
                raise DemonstrationError(f"no such file: {r[0].strip()!r}", file=labels_csv, row=i + 2,
                                         column="file", row_kind="line")
            demos.append(read_csv(f, label=r[1].strip(), max_gap=max_gap))
    else:
        classes = sorted(p for p in path.iterdir() if p.is_dir() and not p.name.startswith("."))
        for cdir in classes:
            for f in sorted(cdir.glob("*.csv")):
                demos.append(read_csv(f, label=cdir.name, max_gap=max_gap))
    if not demos:
        raise DemonstrationError("no demonstrations found (expected labels.csv or one subfolder of CSV files per class)", file=path)
    return Dataset(demos)


def write_dataset(dataset: Dataset, path, *, layout="folders") -> Path:
    """Write a data set folder: ``layout="folders"`` (one subfolder per class) or ``"labels"``.

    The folder is first written under a temporary name next to ``path`` and renamed at the
    end, so a failure leaves nothing half-written.
    """
    path = Path(path)
    if path.exists() and any(path.iterdir()):
        raise FileExistsError(f"{path} exists and is not empty")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}-tmp-"))
    try:
        counters = {}
        label_rows = ["file,label"]
        for d in dataset.demonstrations:
            lab = str(d.label)
            counters[lab] = counters.get(lab, 0) + 1
            name = f"{lab}_{counters[lab]:03d}.csv"
            if layout == "folders":
                write_csv(d, tmp / lab / name)
            else:
                write_csv(d, tmp / name)
                label_rows.append(f"{name},{lab}")
        if layout != "folders":
            (tmp / "labels.csv").write_text("\n".join(label_rows) + "\n")
        if path.exists():
            path.rmdir()
        os.replace(tmp, path)
    except BaseException:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return path


# ---------------------------------------------------------------------------------------
# NPZ


def write_npz(dataset: Dataset, path) -> Path:
    """One NPZ file for a whole data set (no pickled objects inside)."""
    path = Path(path)
    lengths = np.array([d.n_frames for d in dataset.demonstrations], dtype=np.int64)
    arrays = dict(
        format=np.array(NPZ_FORMAT),
        version=np.array(NPZ_VERSION),
        channels=np.array(CHANNELS),
        lengths=lengths,
        t=np.concatenate([d.t for d in dataset.demonstrations]),
        values=np.concatenate([d.values for d in dataset.demonstrations], axis=0),
        labels=np.array([str(d.label) for d in dataset.demonstrations]),
        sources=np.array([str(d.source or "") for d in dataset.demonstrations]),
    )
    return save_npz_atomic(path, arrays)


def save_npz_atomic(path, arrays) -> Path:
    """Write ``arrays`` to ``path`` as compressed NPZ via a temporary file and a
    rename, so that a failure never leaves a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".npz")
    os.close(fd)
    try:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_npz(path, *, max_gap=DEFAULT_MAX_GAP) -> Dataset:
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - any failure means "not our file"
        raise DemonstrationError(f"not a readable NPZ file ({type(e).__name__})", file=path) from None
    with z:
        need = ("format", "channels", "lengths", "t", "values", "labels")
        for k in need:
            if k not in z.files:
                raise DemonstrationError(f"not a demonstration NPZ (array {k!r} missing)", file=path)
        try:
            if str(z["format"]) != NPZ_FORMAT:
                raise DemonstrationError(f"not a demonstration NPZ (format {str(z['format'])!r})", file=path)
            channels = [str(c) for c in z["channels"]]
            lengths = np.asarray(z["lengths"], dtype=np.int64)
            t, values, labels = z["t"], z["values"], z["labels"]
        except ValueError as e:
            raise DemonstrationError(f"not a demonstration NPZ ({e})", file=path) from None
        if lengths.ndim != 1 or (lengths < 0).any() or lengths.sum() != t.shape[0] or \
                values.ndim != 2 or values.shape[0] != t.shape[0] or labels.shape[0] != lengths.shape[0]:
            raise DemonstrationError("inconsistent array sizes", file=path)
        sources = z["sources"] if "sources" in z.files else None
    demos = []
    start = 0
    for i, n in enumerate(lengths):
        name = f"{path}[{i}]"
        demos.append(validate(t[start:start + n], values[start:start + n], channels, file=name,
                              label=str(labels[i]), max_gap=max_gap))
        if sources is not None and str(sources[i]):
            demos[-1].source = str(sources[i])
        start += n
    return Dataset(demos)


# ---------------------------------------------------------------------------------------
# UEA/UCR .ts


def read_ts(path):
    """Read a UEA/UCR ``.ts`` file: returns ``(X, y, meta)``.

    ``X`` is a list of (n_timepoints_i, n_dims) float arrays (unequal lengths allowed,
    ``?`` becomes NaN), ``y`` an object array of class labels (strings).
    """
    path = Path(path)
    meta = {}
    X, y = [], []
    in_data = False
    try:
        fh = open(path, encoding="utf-8", errors="strict")
    except OSError as e:
        raise DemonstrationError(f"cannot read: {e.strerror}", file=path) from None
    with fh:
        try:
            lines = fh.readlines()
        except UnicodeDecodeError:
            raise DemonstrationError("not a text file", file=path) from None
    for ln, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if not in_data:
            if line.startswith("@"):
                key, _, rest = line[1:].partition(" ")
                key = key.lower()
                if key == "data":
                    in_data = True
                    continue
                meta[key] = rest.strip()
                if key == "timestamps" and rest.strip().lower() == "true":
                    raise DemonstrationError("time-stamped .ts files are not supported", file=path, row=ln, row_kind="line")
                continue
            raise DemonstrationError("expected a @tag before @data", file=path, row=ln, row_kind="line")
        has_label = meta.get("classlabel", "false").split(" ")[0].lower() == "true"
        dims = line.split(":")
        if has_label:
            label = dims.pop().strip()
            if not label:
                raise DemonstrationError("missing class label", file=path, row=ln, row_kind="line")
            y.append(label)
        series = []
        for di, d in enumerate(dims):
            try:
                v = [math.nan if s.strip() == "?" else float(s) for s in d.split(",")]
            except ValueError:
                raise DemonstrationError("not a number", file=path, row=ln, column=f"dimension {di}", row_kind="line") from None
            series.append(v)
        lens = {len(s) for s in series}
        if len(lens) != 1:
            raise DemonstrationError("dimensions of one case have different lengths", file=path, row=ln, row_kind="line")
        if "dimensions" in meta:
            try:
                nd = int(meta["dimensions"])
            except ValueError:
                nd = None
            if nd is not None and nd != len(series):
                raise DemonstrationError(f"{len(series)} dimensions, header says {nd}", file=path, row=ln, row_kind="line")
        if X and X[0].shape[1] != len(series):
            raise DemonstrationError("number of dimensions differs from the first case", file=path, row=ln, row_kind="line")
        X.append(np.array(series, dtype=float).T.copy())
    if not in_data:
        raise DemonstrationError("no @data section", file=path)
    if not X:
        raise DemonstrationError("no cases after @data", file=path)
    return X, np.array(y, dtype=object), meta


def write_ts(X: Sequence[np.ndarray], y, path, *, problem_name="demonstrations") -> Path:
    """Write a list of (n_i, d) arrays and labels as a UEA/UCR ``.ts`` file."""
    X = [np.asarray(x, dtype=float) for x in X]
    labels = [str(v) for v in y]
    classes = sorted(set(labels))
    equal = len({x.shape[0] for x in X}) == 1
    lines = [f"@problemName {problem_name}", "@timeStamps false", f"@missing {str(any(np.isnan(x).any() for x in X)).lower()}",
             f"@univariate {str(X[0].shape[1] == 1).lower()}", f"@dimensions {X[0].shape[1]}",
             f"@equalLength {str(equal).lower()}"]
    if equal:
        lines.append(f"@seriesLength {X[0].shape[0]}")
    lines.append("@classLabel true " + " ".join(classes))
    lines.append("@data")
    for x, lab in zip(X, labels):
        dims = [",".join("?" if np.isnan(v) else repr(float(v)) for v in x[:, j]) for j in range(x.shape[1])]
        lines.append(":".join(dims) + ":" + lab)
    _atomic_write_text(Path(path), "\n".join(lines) + "\n")
    return Path(path)


def sktime_data_dir() -> Path:
    import sktime.datasets

    return Path(sktime.datasets.__file__).parent / "data"


def load_archive(name_or_path):
    """Standard train/test split of a UEA/UCR data set shipped with sktime, or of ``.ts`` paths.

    ``name_or_path`` is a data set name (``GunPoint``) or a path to ``X_TRAIN.ts`` (the
    ``_TEST`` file beside it is used). Returns ``(X_train, y_train, X_test, y_test)``.
    """
    p = Path(str(name_or_path))
    if p.suffix == ".ts":
        train = p
        test = Path(str(p).replace("_TRAIN", "_TEST"))
        if test == train or not test.exists():
            raise DemonstrationError("expected NAME_TRAIN.ts with NAME_TEST.ts beside it", file=p)
    else:
        d = sktime_data_dir() / str(name_or_path)
        train, test = d / f"{name_or_path}_TRAIN.ts", d / f"{name_or_path}_TEST.ts"
        if not train.exists():
            avail = sorted(q.parent.name for q in sktime_data_dir().glob("*/*_TRAIN.ts"))
            raise DemonstrationError(f"unknown data set; sktime ships {', '.join(avail)}", file=name_or_path)
    Xtr, ytr, _ = read_ts(train)
    Xte, yte, _ = read_ts(test)
    return Xtr, ytr, Xte, yte


def archive_names() -> list:
    return sorted(q.parent.name for q in sktime_data_dir().glob("*/*_TRAIN.ts"))


def to_sktime_panel(X: Iterable[np.ndarray]):
    """numpy3D (n, d, m) when all lengths agree, else a df-list (time x channels)."""
    X = [np.asarray(x, dtype=float) for x in X]
    if len({x.shape for x in X}) == 1:
        return np.ascontiguousarray(np.stack([x.T for x in X]))
    import pandas as pd

    return [pd.DataFrame(x) for x in X]
