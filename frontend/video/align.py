"""The object's motion-capture track and its sampling at the image timestamps.

A track is a CSV file: a header ``t,obj_x,obj_y,obj_z,obj_qw,obj_qx,obj_qy,obj_qz`` (``t``
first, the others in any order), then one row per motion-capture sample: ``t`` in seconds
on the track's own clock (strictly increasing), the object's position in metres in the
table frame T and its orientation quaternion (scalar first; normalised later by the
demonstration's validation). A sample whose seven object cells are all empty (or ``nan``)
is a sample where the tracker lost the object; it is dropped, so the image that would take
it takes the latest sample before it instead (a held pose, as the demonstration readers
accept). OptiTrack records at 120 Hz; any rate is read.

As in the thesis, the object pose of an image is the latest track sample at or before the
image's timestamp on the track's clock, t_track = t_video + clock_offset
(:func:`latest_sample_indices`). An image before the first sample, or more than one sample
period after the last one, lies outside the track.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from classification.io_csv_npz import read_text_file
from models import limits
from classification.schema import OBJECT_CHANNELS, TIME_COLUMN, DemonstrationError

TRACK_COLUMNS = (TIME_COLUMN,) + OBJECT_CHANNELS


@dataclass
class ObjectTrack:
    """t (n,) s on the track's clock, strictly increasing; values (n, 7) in
    :data:`classification.schema.OBJECT_CHANNELS` order (m, unit quaternion); n_lost: the
    samples without a pose that were dropped."""
    t: np.ndarray
    values: np.ndarray
    n_lost: int = 0
    source: str | None = None

    @property
    def period(self) -> float:
        """The median sample period (s)."""
        return float(np.median(np.diff(self.t)))


def parse_object_track(text: str, *, file=None) -> ObjectTrack:
    """An :class:`ObjectTrack` from CSV text; DemonstrationError naming the file, the line and
    the column of the first problem."""
    def error(message, line=None, column=None):
        return DemonstrationError(message, file=file, row=line, column=column, row_kind="line")

    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = list(reader)
    except csv.Error as e:
        raise error(f"malformed CSV ({e})", reader.line_num) from None
    if not rows or not any(s.strip() for s in rows[0]):
        raise error("empty file: expected the header " + ",".join(TRACK_COLUMNS))
    header = [h.strip() for h in rows[0]]
    if header[0] != TIME_COLUMN:
        raise error(f"the first column must be {TIME_COLUMN!r} (time in seconds)", 1, header[0])
    seen = set()
    for h in header:
        if h in seen:
            raise error("duplicate column", 1, h)
        if h not in TRACK_COLUMNS:
            raise error(f"unknown column (expected {','.join(TRACK_COLUMNS)})", 1, h)
        seen.add(h)
    missing = [c for c in TRACK_COLUMNS if c not in seen]
    if missing:
        raise error(f"missing column ({len(missing)} missing)", 1, missing[0])
    order = [header.index(c) for c in TRACK_COLUMNS]
    t, values, lines = [], [], []
    n_lost = 0
    for i, r in enumerate(rows[1:]):
        line = i + 2
        if not r or all(not s.strip() for s in r):
            continue
        if len(r) != len(header):
            raise error(f"{len(r)} fields, the header has {len(header)}", line)
        row = []
        for j in order:
            s = r[j].strip()
            try:
                v = float(s) if s != "" else math.nan
            except ValueError:
                raise error(f"not a number: {s[:40]!r}", line, header[j]) from None
            if math.isinf(v):
                raise error("infinite value", line, header[j])
            row.append(v)
        if math.isnan(row[0]):
            raise error("time is not a number", line, TIME_COLUMN)
        pose = row[1:]
        if all(math.isnan(v) for v in pose):
            n_lost += 1
            continue
        nan = [TRACK_COLUMNS[k + 1] for k, v in enumerate(pose) if math.isnan(v)]
        if nan:
            raise error("part of the pose is missing (a lost sample leaves all seven cells empty)", line, nan[0])
        if t and row[0] <= t[-1]:
            raise error(f"time is not strictly increasing ({row[0]!r} after {t[-1]!r})", line, TIME_COLUMN)
        t.append(row[0])
        values.append(pose)
        lines.append(line)
    if len(t) < 2:
        raise error(f"{len(t)} sample(s) with a pose: at least 2 are needed")
    far = np.flatnonzero(np.abs(np.asarray(values)[:, :3]).max(axis=1) > limits.MAX_ABS_POSITION.hi)
    if far.size:                 # mm read as m, or garbage (models/limits.py)
        k = int(np.argmax(np.abs(np.asarray(values)[far[0], :3])))
        raise error(f"position {values[far[0]][k]:.4g} m: beyond {limits.MAX_ABS_POSITION.hi:g} m "
                    f"({limits.MAX_ABS_POSITION.why})", lines[far[0]], TRACK_COLUMNS[k + 1])
    q = np.asarray(values)[:, 3:]
    zero = np.flatnonzero(np.linalg.norm(q, axis=1) < 1e-9)
    if zero.size:
        raise error("zero quaternion", lines[zero[0]], "obj_qw")
    return ObjectTrack(t=np.asarray(t), values=np.asarray(values), n_lost=n_lost,
                       source=None if file is None else str(file))


def read_object_track(path) -> ObjectTrack:
    """Read a track CSV (see the module's docstring)."""
    return parse_object_track(read_text_file(path), file=Path(path))


def latest_sample_indices(t_track, t_query) -> np.ndarray:
    """(m,) index of the latest sample of ``t_track`` (strictly increasing, s) at or before
    each of ``t_query`` (s, same clock); -1 before the first sample."""
    return np.searchsorted(np.asarray(t_track, dtype=float), np.asarray(t_query, dtype=float), side="right") - 1


def sample_track(track: ObjectTrack, t_video, clock_offset: float = 0.0):
    """``(values, inside)``: the object pose (m, 7) of each image at ``t_video`` (m,) s on the
    video's clock, the latest track sample at or before t_video + clock_offset, and the
    boolean mask of the images inside the track (rows outside are NaN)."""
    t_track = np.asarray(t_video, dtype=float) + clock_offset
    idx = latest_sample_indices(track.t, t_track)
    inside = (idx >= 0) & (t_track <= track.t[-1] + track.period)
    values = np.full((len(t_track), track.values.shape[1]), np.nan)
    values[inside] = track.values[idx[inside]]
    return values, inside
