"""The UEA/UCR ``.ts`` format (the archive's time-series files), read and written."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from d2a_io import write_text

from .schema import DemonstrationError

def _value(s: str, allow_missing: bool) -> float:
    s = s.strip()
    if s == "?":
        if not allow_missing:
            raise _Missing()
        return math.nan
    v = float(s)
    if not math.isfinite(v):
        raise _NotFinite(s)
    return v


class _Missing(Exception):
    pass


class _NotFinite(Exception):
    pass


def read_ts(path, *, allow_missing=True):
    """Read a UEA/UCR ``.ts`` file: returns ``(X, y, meta)``.

    ``X`` is a list of (n_timepoints_i, n_dims) float arrays (unequal lengths allowed,
    ``?`` becomes NaN, or is an error with ``allow_missing=False``), ``y`` an object array
    of class labels (strings; for a regression file, ``@targetLabel true``, the targets as
    strings: ``meta["targetlabel"]`` says which). ``inf``, ``nan`` and empty values are errors naming the line
    and the dimension.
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
        if not line or line.startswith("#") or (not in_data and line.startswith("%")):
            continue  # comments: '#', and before @data also ARFF's '%' (sktime's UnitTest files)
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
        has_target = meta.get("targetlabel", "false").split(" ")[0].lower() == "true"
        dims = line.split(":")
        if has_target and not has_label:  # a regression file: the target is the last field
            target = dims.pop().strip()
            if not target:
                raise DemonstrationError("missing target value", file=path, row=ln, row_kind="line")
            y.append(target)
        if has_label:
            label = dims.pop().strip()
            if not label:
                raise DemonstrationError("missing class label", file=path, row=ln, row_kind="line")
            y.append(label)
        series = []
        for di, d in enumerate(dims):
            try:
                v = [_value(s, allow_missing) for s in d.split(",")]
            except ValueError:
                raise DemonstrationError("not a number", file=path, row=ln, column=f"dimension {di}", row_kind="line") from None
            except _Missing:
                raise DemonstrationError("missing value '?' (the classifiers need complete series)", file=path,
                                         row=ln, column=f"dimension {di}", row_kind="line") from None
            except _NotFinite as e:
                raise DemonstrationError(f"not a finite number: {str(e)[:20]!r} (use '?' for a missing value)",
                                         file=path, row=ln, column=f"dimension {di}", row_kind="line") from None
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
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, "\n".join(lines) + "\n")
