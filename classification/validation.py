"""Validation and repair of one demonstration (see :mod:`.schema` for the format).

Every reader validates and raises :class:`~.schema.DemonstrationError` naming the file,
the row and the column of the first problem it finds. Short landmark dropouts (NaN runs
of at most ``max_gap`` frames, as MediaPipe produces when it loses the hand) are filled
by linear interpolation; longer gaps, any NaN in the motion-capture channels and any
infinity are errors. Non-unit quaternions are normalised with a
:class:`~.schema.DemonstrationWarning`; a zero quaternion is an error.
"""

from __future__ import annotations

import warnings

import numpy as np

from models import limits

from .schema import (CHANNELS, DEFAULT_MAX_GAP, HAND_CHANNELS, OBJECT_CHANNELS, QUATERNION_TOLERANCE,
                     TIME_COLUMN, Demonstration, DemonstrationError, DemonstrationWarning, _HAND_IDX, _QUAT_IDX)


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


_POSITION_IDX = np.array([i for i, c in enumerate(CHANNELS) if c.endswith(("_x", "_y", "_z"))])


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
    if np.iscomplexobj(t) or np.iscomplexobj(values):
        raise DemonstrationError("complex values; a demonstration holds real numbers", file=file)
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.shape[0] > limits.MAX_SAMPLES:
        raise DemonstrationError(f"{t.shape[0]} samples; at most {limits.MAX_SAMPLES} (an hour at "
                                 "120 Hz) per demonstration", file=file)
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
            f"time is not strictly increasing ({float(t[i])!r} after {float(t[i - 1])!r})",
            file=file, row=row_of(i), column=TIME_COLUMN, row_kind=row_kind)
    inf = np.argwhere(np.isinf(values))
    if inf.size:
        r, c = inf[0]
        raise DemonstrationError("infinite value", file=file, row=row_of(r), column=CHANNELS[c], row_kind=row_kind)
    far = np.argwhere(np.abs(np.nan_to_num(values[:, _POSITION_IDX])) > limits.MAX_ABS_POSITION.hi)
    if far.size:
        r, c = far[0]
        raise DemonstrationError(
            f"position {values[r, _POSITION_IDX[c]]:.4g} m: beyond {limits.MAX_ABS_POSITION.hi:g} m "
            f"({limits.MAX_ABS_POSITION.why})", file=file, row=row_of(r),
            column=CHANNELS[_POSITION_IDX[c]], row_kind=row_kind)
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
