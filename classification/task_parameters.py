"""Task parameters taken from a demonstration's motion-capture channels (issue 12, item 3).

A demonstration (:class:`classification.schema.Demonstration`) holds the object's
pose from motion capture: position ``obj_x, obj_y, obj_z`` (m) and orientation quaternion
``obj_qw .. obj_qz`` of the object frame O, both in the **table frame T** of the recording
set-up (origin on the table surface, z up). From it this module takes, per primitive:

* ``pick_and_place``: the pick pose (the object at rest at the start) and the place pose
  (at rest at the end);
* ``peg_in_hole``: the pick pose and the hole, i.e. the peg's resting pose at the end, at
  the bottom of its descent (the policy's hole estimate);
* ``screw``: the pick pose, the bolt axis (a vertical line through the object's resting
  position at the end; its xy in m) and the number of turns: the object's yaw about the
  table's vertical, unwrapped and accumulated from its arrival at the axis to the end, in
  turns (positive: counter-clockwise seen from above, i.e. right-handed about +z; a
  right-hand thread is screwed in with negative turns).

A pose here is the position p_TO (m) of O's origin and the yaw (rad, in (-pi, pi]) of O's x
axis about the frame's z axis: ``yaw = atan2(R[1, 0], R[0, 0])`` of R_TO.

Robustness (the recording's models, :mod:`classification.synthesize`):

* noise (0.3 mm, 0.1 degree): every pose is a median over a resting segment, never a sample;
* pauses and jams: a *resting segment* is a run of frames during which the object stays
  within ``rest_radius`` and ``rest_yaw`` of the median of a ``rest_window`` around each
  frame, for at least ``min_rest_duration``; the pick pose comes from the first such
  segment, the end pose from the last, so a pause mid-way is never taken for either;
* dropouts: motion-capture samples that are NaN, or exact repeats of the previous sample
  (a tracker that lost the object holds its last pose; real measurements never repeat to
  the last bit), are treated as missing. A dropout at the end therefore leaves the last
  valid resting segment as the end pose, never a held value; if the object was still
  moving when the tracker lost it, the end pose is unknown and
  :class:`TaskParameterError` says so (likewise for a recording that starts with the
  object already moving). A track without measurement noise (hand-made,
  simulated: more than half of its frames repeat some channel exactly) keeps its repeats
  as data (``ExtractionConfig.held_repeats``);
* yaw is unwrapped over the valid samples; across a gap the multiple of 2 pi is chosen
  next to the yaw extrapolated with the rate before the gap.

:class:`TableFrame` (formerly ``Calibration``) is the rigid transform X_WT (table frame T in the robot's world W) as
xyz (m) + roll-pitch-yaw (rad, Drake's convention R = Rz(yaw) Ry(pitch) Rx(roll)), loaded
from YAML with ``pydrake.common.yaml.yaml_load_typed``; :func:`to_world` maps extracted
parameters into W. Everything else is plain numpy.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar, Union

import numpy as np

from .schema import CHANNELS, OBJECT_POSITION_CHANNELS, OBJECT_QUATERNION_CHANNELS

__all__ = [
    "ObjectPose", "PickAndPlaceParameters", "PegInHoleParameters", "ScrewParameters", "TaskParameters",
    "ExtractionConfig", "ObjectTrack", "TaskParameterError", "TableFrame", "load_table_frame", "Calibration", "load_calibration",
    "object_track", "resting_segments", "extract_pick_and_place", "extract_peg_in_hole", "extract_screw",
    "extract_task_parameters", "to_world", "EXTRACTORS",
]

_POS_IDX = np.array([CHANNELS.index(c) for c in OBJECT_POSITION_CHANNELS])
_QUAT_IDX = np.array([CHANNELS.index(c) for c in OBJECT_QUATERNION_CHANNELS])


class TaskParameterError(ValueError):
    """The demonstration does not show what the extraction needs (e.g. no resting object)."""


# ---------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class ObjectPose:
    """The object frame O at rest: position p (3,) in m and yaw in rad, in ``frame``."""

    position: np.ndarray
    yaw: float
    frame: str = "table"

    def __post_init__(self):
        object.__setattr__(self, "position", np.asarray(self.position, dtype=float).reshape(3))
        object.__setattr__(self, "yaw", float(_wrap(self.yaw)))


@dataclass(frozen=True)
class PickAndPlaceParameters:
    """Pick pose (object at rest at the start) and place pose (at rest at the end)."""

    TASK: ClassVar[str] = "pick_and_place"
    pick: ObjectPose
    place: ObjectPose


@dataclass(frozen=True)
class PegInHoleParameters:
    """Pick pose and the hole: the peg's resting pose at the end of its descent."""

    TASK: ClassVar[str] = "peg_in_hole"
    pick: ObjectPose
    hole: ObjectPose


@dataclass(frozen=True)
class ScrewParameters:
    """Pick pose, the bolt axis and the turns about it.

    ``end`` is the object's resting pose at the end; the axis is the line through
    ``end.position`` along the frame's vertical (``axis_direction``, unit (3,)); ``turns``
    is the accumulated yaw about that axis divided by 2 pi (sign: right-handed about
    ``axis_direction``).
    """

    TASK: ClassVar[str] = "screw"
    pick: ObjectPose
    end: ObjectPose
    turns: float
    axis_direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    @property
    def axis_xy(self) -> np.ndarray:
        """Where the bolt axis meets the frame's horizontal plane through the end pose (m)."""
        return self.end.position[:2].copy()


TaskParameters = Union[PickAndPlaceParameters, PegInHoleParameters, ScrewParameters]


@dataclass(frozen=True)
class ExtractionConfig:
    """Thresholds of the extraction (SI units).

    rest_window: s, the window around each frame over which rest is judged.
    rest_radius: m, largest distance from the window's median position at rest.
    rest_yaw: rad, largest yaw difference from the window's median at rest.
    min_rest_duration: s, shortest resting segment that counts.
    min_rest_samples: valid samples a resting segment needs at least.
    max_gap: s, longer gaps between valid samples split a resting segment.
    axis_radius: m, the screw phase starts when the object last came this close to the axis.
    held_repeats: what an exact repeat of the previous pose sample (all 7 channels) is:
        "dropouts" (a tracker's held value: removed), "data" (kept), or "auto": dropouts,
        unless the track has no measurement noise, i.e. more than half of its frames repeat
        at least one channel of the previous frame exactly (a hand-made or simulated track,
        whose rests are all exact repeats).
    """

    rest_window: float = 0.5
    rest_radius: float = 0.002
    rest_yaw: float = math.radians(2.0)
    min_rest_duration: float = 0.3
    min_rest_samples: int = 5
    max_gap: float = 1.0
    axis_radius: float = 0.005
    held_repeats: str = "auto"


# ---------------------------------------------------------------------------------------
# the object's track


def _wrap(angle):
    """Angle(s) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


def _yaw_of_quaternions(q):
    """Yaw (rad) of the x axis of R(q) about z, for (n, 4) quaternions (w, x, y, z), any norm."""
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + w * z)
    return np.arctan2(r10, r00)


@dataclass(frozen=True)
class ObjectTrack:
    """Valid motion-capture samples of the object in T.

    t (n,) s; position (n, 3) m; yaw (n,) rad, unwrapped; index (n,) the frame each sample
    came from in the demonstration.
    """

    t: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    index: np.ndarray


def _valid_samples(values, config):
    """Mask of the frames whose 7 object channels are finite and not a held repeat."""
    obj = values[:, np.concatenate([_POS_IDX, _QUAT_IDX])]
    valid = np.isfinite(obj).all(axis=1)
    valid[valid] = np.linalg.norm(obj[valid, 3:], axis=1) > 1e-9
    if config.held_repeats not in ("auto", "dropouts", "data"):
        raise ValueError(f"held_repeats must be 'auto', 'dropouts' or 'data', not {config.held_repeats!r}")
    same = np.zeros(obj.shape, dtype=bool)
    same[1:] = obj[1:] == obj[:-1]
    noise_free = same.any(axis=1).mean() > 0.5
    if config.held_repeats == "dropouts" or (config.held_repeats == "auto" and not noise_free):
        valid &= ~same.all(axis=1)
    return valid


def _unwrap_with_gaps(t, yaw, typical_dt, rate_span=0.2):
    """Unwrap ``yaw``; after a gap, pick the 2 pi multiple nearest the extrapolated yaw."""
    out = np.array(yaw, dtype=float)
    for i in range(1, len(out)):
        dt = t[i] - t[i - 1]
        pred = out[i - 1]
        if dt > 1.5 * typical_dt and i >= 2:
            j = min(int(np.searchsorted(t, t[i - 1] - rate_span)), i - 2)
            pred += (out[i - 1] - out[j]) / (t[i - 1] - t[j]) * dt
        out[i] += 2 * np.pi * np.round((pred - out[i]) / (2 * np.pi))
    return out


def object_track(demo, config: ExtractionConfig = ExtractionConfig()) -> ObjectTrack:
    """The object's valid samples (dropouts removed), yaw unwrapped over the gaps."""
    values = np.asarray(demo.values, dtype=float)
    t = np.asarray(demo.t, dtype=float)
    valid = _valid_samples(values, config)
    idx = np.flatnonzero(valid)
    if len(idx) < 2:
        raise TaskParameterError(f"{demo.source or 'demonstration'}: fewer than 2 valid motion-capture samples")
    tv = t[idx]
    typical_dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    yaw = _unwrap_with_gaps(tv, _yaw_of_quaternions(values[idx][:, _QUAT_IDX]), typical_dt)
    return ObjectTrack(t=tv, position=values[idx][:, _POS_IDX], yaw=yaw, index=idx)


# ---------------------------------------------------------------------------------------
# resting segments


def _at_rest(track, config):
    """(n,) bool: every sample of the window around each sample stays near its median."""
    t, p, yaw = track.t, track.position, track.yaw
    lo = np.searchsorted(t, t - config.rest_window / 2, side="left")
    hi = np.searchsorted(t, t + config.rest_window / 2, side="right")
    rest = np.zeros(len(t), dtype=bool)
    for i, (a, b) in enumerate(zip(lo, hi)):
        if b - a < 3:
            continue
        dp = np.linalg.norm(p[a:b] - np.median(p[a:b], axis=0), axis=1).max()
        dy = np.abs(yaw[a:b] - np.median(yaw[a:b])).max()
        rest[i] = dp <= config.rest_radius and dy <= config.rest_yaw
    return rest


def resting_segments(track: ObjectTrack, config: ExtractionConfig = ExtractionConfig()) -> list:
    """(start, stop) sample ranges of ``track`` (stop exclusive) where the object rests, in time order."""
    rest = _at_rest(track, config)
    split = np.diff(track.t) > config.max_gap
    segments, start = [], None
    for i in range(len(rest) + 1):
        ends_here = i == len(rest) or not rest[i] or (start is not None and split[i - 1])
        if start is not None and ends_here:
            segments.append((start, i))
            start = None
        if i < len(rest) and rest[i] and start is None:
            start = i
    return [(a, b) for a, b in segments
            if b - a >= config.min_rest_samples and track.t[b - 1] - track.t[a] >= config.min_rest_duration]


def _segment_pose(track, segment, frame="table"):
    a, b = segment
    return ObjectPose(position=np.median(track.position[a:b], axis=0), yaw=float(np.median(track.yaw[a:b])),
                      frame=frame)


def _first_and_last_rest(demo, config):
    track = object_track(demo, config)
    segments = resting_segments(track, config)
    if not segments:
        raise TaskParameterError(f"{demo.source or 'demonstration'}: the object is never at rest for "
                                 f"{config.min_rest_duration} s (within {config.rest_radius * 1e3:.1f} mm)")
    first, last = segments[0], segments[-1]
    if track.t[first[0]] - track.t[0] > config.rest_window:
        raise TaskParameterError(
            f"{demo.source or 'demonstration'}: the object is first seen moving (first at rest from "
            f"t = {track.t[first[0]]:.2f} s); its pick pose was not observed")
    if track.t[-1] - track.t[last[1] - 1] > config.rest_window:
        raise TaskParameterError(
            f"{demo.source or 'demonstration'}: the object is last seen moving (at t = {track.t[-1]:.2f} s, "
            f"last at rest until {track.t[last[1] - 1]:.2f} s); its end pose was not observed")
    return track, first, last


# ---------------------------------------------------------------------------------------
# extractors


def extract_pick_and_place(demo, config: ExtractionConfig = ExtractionConfig()) -> PickAndPlaceParameters:
    """Pick pose: median pose of the first resting segment; place pose: of the last one (T)."""
    track, first, last = _first_and_last_rest(demo, config)
    return PickAndPlaceParameters(pick=_segment_pose(track, first), place=_segment_pose(track, last))


def extract_peg_in_hole(demo, config: ExtractionConfig = ExtractionConfig()) -> PegInHoleParameters:
    """Hole: the peg's median pose over its last resting segment, the bottom of its descent (T)."""
    track, first, last = _first_and_last_rest(demo, config)
    return PegInHoleParameters(pick=_segment_pose(track, first), hole=_segment_pose(track, last))


def _arrival_at_axis(track, axis_xy, end_segment, radius):
    """First sample of the final stay within ``radius`` (m) of the axis before the end rest."""
    far = np.linalg.norm(track.position[: end_segment[0] + 1, :2] - axis_xy, axis=1) > radius
    outside = np.flatnonzero(far)
    return int(outside[-1]) + 1 if outside.size else 0


def _yaw_at_arrival(track, arrival, stop, config):
    """Yaw (rad) when the object reached the axis: the median of the first samples from
    ``arrival`` (up to ``min_rest_samples``, without a gap). If a gap precedes ``arrival``
    and the yaw is already turning after it (a twist began unseen), the last sample before
    the gap instead."""
    t, yaw = track.t, track.yaw
    gap = 1.5 * float(np.median(np.diff(t)))
    k = arrival + 1
    while k < min(arrival + config.min_rest_samples, stop) and t[k] - t[k - 1] <= gap:
        k += 1
    turning = np.ptp(yaw[arrival:k]) > config.rest_yaw
    if arrival > 0 and t[arrival] - t[arrival - 1] > gap and turning:
        return float(yaw[arrival - 1])
    return float(np.median(yaw[arrival:k]))


def extract_screw(demo, config: ExtractionConfig = ExtractionConfig()) -> ScrewParameters:
    """Bolt axis through the final resting pose; turns: unwrapped yaw from arrival at the axis to the end."""
    track, first, last = _first_and_last_rest(demo, config)
    end = _segment_pose(track, last)
    arrival = _arrival_at_axis(track, end.position[:2], last, config.axis_radius)
    yaw_start = _yaw_at_arrival(track, arrival, last[0], config)
    yaw_end = float(np.median(track.yaw[last[0]:last[1]]))
    return ScrewParameters(pick=_segment_pose(track, first), end=end, turns=(yaw_end - yaw_start) / (2 * np.pi))


EXTRACTORS = {
    PickAndPlaceParameters.TASK: extract_pick_and_place,
    PegInHoleParameters.TASK: extract_peg_in_hole,
    ScrewParameters.TASK: extract_screw,
}


def extract_task_parameters(demo, task: str, config: ExtractionConfig = ExtractionConfig()) -> TaskParameters:
    """The parameters of ``task`` (a label of :data:`classification.labels.LABELS`), in T."""
    if task not in EXTRACTORS:
        raise ValueError(f"unknown task {task!r}; choose from {', '.join(EXTRACTORS)}")
    return EXTRACTORS[task](demo, config)


# ---------------------------------------------------------------------------------------
# calibration: table frame T -> robot world W


@dataclass
class TableFrame:
    """X_WT: the recording set-up's table frame T in the robot's world frame W.

    xyz: p_WT, position of T's origin in W (m). rpy: roll, pitch, yaw of R_WT (rad), Drake's
    RollPitchYaw convention R = Rz(yaw) Ry(pitch) Rx(roll). YAML::

        calibration:
          xyz: [0.5, 0.0, 0.0]
          rpy: [0.0, 0.0, 1.5707963]
    """

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def rotation(self) -> np.ndarray:
        """R_WT (3, 3)."""
        r, p, y = (float(v) for v in self.rpy)
        cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1.0]])
        Ry = np.array([[cp, 0, sp], [0, 1.0, 0], [-sp, 0, cp]])
        Rx = np.array([[1.0, 0, 0], [0, cr, -sr], [0, sr, cr]])
        return Rz @ Ry @ Rx

    def translation(self) -> np.ndarray:
        """p_WT (3,) in m."""
        return np.asarray(self.xyz, dtype=float).reshape(3)

    def validate(self) -> "TableFrame":
        if len(self.xyz) != 3 or len(self.rpy) != 3 or not np.isfinite(list(self.xyz) + list(self.rpy)).all():
            raise ValueError(f"calibration needs 3 finite xyz (m) and 3 finite rpy (rad), got {self.xyz}, {self.rpy}")
        return self


def load_table_frame(filename=None, *, data=None, child_name=None) -> TableFrame:
    """Read a :class:`TableFrame` from a YAML file (or ``data``, a YAML string) with
    ``yaml_load_typed``; ``child_name`` picks a key such as ``calibration`` of a scenario."""
    from pydrake.common.yaml import yaml_load_typed

    kw = {"filename": str(filename)} if filename is not None else {"data": data}
    return yaml_load_typed(schema=TableFrame, child_name=child_name, **kw).validate()


#: Deprecated names: the table frame was called the calibration.
Calibration = TableFrame
load_calibration = load_table_frame


def _pose_to_world(pose, R, p):
    if pose.frame != "table":
        raise ValueError(f"expected a pose in the table frame, got frame {pose.frame!r}")
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    R_WO = R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return ObjectPose(position=R @ pose.position + p, yaw=math.atan2(R_WO[1, 0], R_WO[0, 0]), frame="world")


def to_world(params: TaskParameters, calibration: TableFrame) -> TaskParameters:
    """The same parameters in the robot's world W: p_WO = R_WT p_TO + p_WT, yaw of R_WT R_z(yaw).

    The screw's axis direction becomes R_WT z_T; its turns keep their sign about that
    direction (they are a rotation about the axis, not about W's z).
    """
    R, p = calibration.rotation(), calibration.translation()
    changes = {f.name: _pose_to_world(getattr(params, f.name), R, p)
               for f in dataclasses.fields(params) if isinstance(getattr(params, f.name), ObjectPose)}
    if isinstance(params, ScrewParameters):
        changes["axis_direction"] = R @ params.axis_direction
    return dataclasses.replace(params, **changes)
