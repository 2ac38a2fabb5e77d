"""Demonstration files: one CSV per demonstration, data set folders, one NPZ per data set.

On disk a demonstration is one CSV file whose header row is ``t`` followed by the 34
channel names (any column order; ``t`` first). A data set is a folder with one subfolder
per class, or a folder with a ``labels.csv`` (columns ``file,label``); or one NPZ file
(no pickled objects, read with ``allow_pickle=False``). Readers validate
(:func:`~.validation.validate`); writers are atomic (:mod:`d2a_io`).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from d2a_io import atomic_folder, save_npz, write_text

from d2a_io.inputs import InputFileError, check_npz, read_input_text
from models import limits

from .schema import (CHANNELS, DEFAULT_MAX_GAP, NPZ_FORMAT, NPZ_VERSION, TIME_COLUMN, Dataset, Demonstration,
                     DemonstrationError)
from .validation import validate

def parse_csv_text(text: str, *, file=None, label=None, max_gap=DEFAULT_MAX_GAP) -> Demonstration:
    if text.count("\n") > limits.MAX_SAMPLES + 2:      # counted before a row is parsed
        raise DemonstrationError(f"more than {limits.MAX_SAMPLES} samples (an hour at 120 Hz), the "
                                 "most a demonstration may have", file=file)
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


def read_text_file(path) -> str:
    """The text of ``path``; DemonstrationError naming the file when it
    cannot be read or is not text."""
    path = Path(path)
    try:
        return read_input_text(path, "demonstration")
    except InputFileError as e:
        raise DemonstrationError(e.reason, file=path) from None
    except OSError as e:
        raise DemonstrationError(f"cannot read: {e.strerror}", file=path) from None


def read_csv(path, *, label=None, max_gap=DEFAULT_MAX_GAP) -> Demonstration:
    """Read one demonstration CSV (header ``t,<34 channel names>``)."""
    return parse_csv_text(read_text_file(path), file=Path(path), label=label, max_gap=max_gap)


def demonstration_to_csv_text(demo: Demonstration) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow((TIME_COLUMN,) + tuple(demo.channels))
    for ti, row in zip(demo.t, demo.values):
        w.writerow([repr(float(ti))] + [repr(float(v)) for v in row])
    return buf.getvalue()


def write_csv(demo: Demonstration, path) -> Path:
    """Write one demonstration CSV atomically (full float precision)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, demonstration_to_csv_text(demo))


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
        rows = list(csv.reader(io.StringIO(read_text_file(labels_csv))))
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
    end (:func:`d2a_io.atomic_folder`), so a failure leaves nothing half-written.
    """
    path = Path(path)
    with atomic_folder(path) as tmp:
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
            write_text(tmp / "labels.csv", "\n".join(label_rows) + "\n")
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
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_npz(path, arrays)


def read_npz(path, *, max_gap=DEFAULT_MAX_GAP) -> Dataset:
    path = Path(path)
    try:
        check_npz(path, "dataset", max_values=limits.MAX_DATASET_VALUES)
    except InputFileError as e:
        raise DemonstrationError(e.reason, file=path) from None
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
