"""The recording set-up as a typed YAML file, loaded with ``pydrake.common.yaml``.

Frames (Drake's monogram notation, poses ``X_AB`` of frame B in frame A):

* ``C``: the colour camera's optical frame (x right, y down in the image, z along the
  optical axis away from the camera), metres;
* ``T``: the table frame of the motion-capture track (z up, origin on the table surface);
* ``D``: the camera frame the demonstration's hand channels are written in
  (:mod:`classification.schema`: x right, y down, z depth). By default it is the camera
  the classifier was trained with (:mod:`classification.synthesize`: 0.40 m above the
  table origin looking straight down, x_D = x_T, y_D = -y_T), so that a camera mounted
  elsewhere still yields the hand channels the classifier knows; set ``X_TD`` equal to
  ``X_TC`` to keep the real camera's frame.

A file (``models/calibration/kinect_table.yaml`` is the example)::

    intrinsics: {width: 1280, height: 720, fx: 605.0, fy: 605.0, cx: 639.5, cy: 359.5,
                 distortion: [-0.05, 0.01, 0.0, 0.0, 0.0]}   # optional: OpenCV's k1, k2, p1, p2, k3
    X_TC:
      translation: [0.0, 0.0, 0.40]
      rotation: !Rpy { deg: [180.0, 0.0, 0.0] }
    clock_offset: 0.0
    depth_unit: 0.001

python -m apps.calibrate writes such a file from views of a ChArUco board
(:mod:`.charuco`), with ``reprojection_error_px``. Poses are Drake's
``pydrake.common.schema.Transform`` (``translation`` in m, ``rotation``
``!Rpy { deg: [roll, pitch, yaw] }`` or ``!AngleAxis``), deterministic only.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.math import RigidTransform

from classification.synthesize import CAMERA_HEIGHT

#: The shipped example: an Azure Kinect colour camera 0.40 m above the table looking down.
EXAMPLE_CALIBRATION = Path(__file__).resolve().parents[2] / "models" / "calibration" / "kinect_table.yaml"


@dataclass
class CameraIntrinsics:
    """Pinhole intrinsics of the colour image: size (px) and K = [[fx, 0, cx], [0, fy, cy],
    [0, 0, 1]] (px, pixel centres at integer coordinates), and the lens distortion in
    OpenCV's model: ``distortion`` = [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] (unitless; empty:
    none, the images are pinhole images). A normalised point (x, y) = (X / Z, Y / Z) is seen
    at K (x_d, y_d, 1) with r^2 = x^2 + y^2,

        x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
        y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y

    (what ``cv2.calibrateCamera`` estimates and python -m apps.calibrate writes)."""
    width: int = 1280
    height: int = 720
    fx: float = 605.0
    fy: float = 605.0
    cx: float = 639.5
    cy: float = 359.5
    distortion: list[float] = field(default_factory=list)

    def matrix(self) -> np.ndarray:
        """K (3, 3) in px."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class DetectorConfig:
    """MediaPipe Hands' settings (``mediapipe.solutions.hands.Hands``): one hand, tracked
    across frames; ``model_complexity`` 0 (lite) or 1 (full); confidences in [0, 1]."""
    model_complexity: int = 1
    min_detection_confidence: float = 0.5
    min_tracking_confidence: float = 0.5


def _schema_camera() -> Transform:
    """X_TD of classification.synthesize's camera: CAMERA_HEIGHT above T's origin, looking
    down (R_TD = Rx(pi): x_D = x_T, y_D = -y_T, z_D = -z_T)."""
    return Transform(translation=[0.0, 0.0, CAMERA_HEIGHT], rotation=Rotation(value=Rotation.Rpy(deg=[180.0, 0.0, 0.0])))


@dataclass
class VideoCalibration:
    """Everything that relates the video to the object track.

    intrinsics: the colour camera (px). X_TC: the camera frame C in the table frame T.
    X_TD: the demonstration's camera frame D in T (default: the classifier's camera, see
    the module's docstring). clock_offset (s): the object track's clock minus the video's
    at the same instant, t_track = t_video + clock_offset. depth_unit (m per count): the
    depth images' scale (Azure Kinect: 0.001, millimetres). depth_window (px, odd): the
    depth at a landmark is the median of the valid (non-zero) depths in this square
    around it. detector: MediaPipe's settings. reprojection_error_px: the calibration's RMS
    reprojection error (px), where apps.calibrate measured it (a record, not used).
    """
    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)
    X_TC: Transform = field(default_factory=_schema_camera)
    X_TD: Transform = field(default_factory=_schema_camera)
    clock_offset: float = 0.0
    depth_unit: float = 0.001
    depth_window: int = 5
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    reprojection_error_px: float | None = None

    def validate(self) -> "VideoCalibration":
        """Raise ValueError naming the field of the first bad value; return self."""
        k = self.intrinsics
        if not (isinstance(k.width, int) and isinstance(k.height, int) and 1 <= k.width <= 16384
                and 1 <= k.height <= 16384):
            raise ValueError(f"intrinsics.width, height = {k.width}, {k.height}: must be image sizes "
                             "in [1, 16384] px")
        for name in ("fx", "fy"):
            v = getattr(k, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"intrinsics.{name} = {v}: must be a focal length > 0 px")
        for name in ("cx", "cy"):
            if not np.isfinite(getattr(k, name)):
                raise ValueError(f"intrinsics.{name} = {getattr(k, name)}: must be finite (px)")
        d = list(k.distortion)
        if len(d) not in (0, 4, 5) or not all(np.isfinite(v) for v in d):
            raise ValueError(f"intrinsics.distortion = {d}: must be empty (none) or OpenCV's finite "
                             "[k1, k2, p1, p2] or [k1, k2, p1, p2, k3]")
        if d and (abs(d[0]) > 10 or abs(d[1]) > 100 or abs(d[2]) > 1 or abs(d[3]) > 1):
            raise ValueError(f"intrinsics.distortion = {d}: not a lens's coefficients (|k1| <= 10, |k2| <= 100, "
                             "|p1|, |p2| <= 1)")
        e = self.reprojection_error_px
        if e is not None and not (np.isfinite(e) and e >= 0):
            raise ValueError(f"reprojection_error_px = {e}: must be a finite error >= 0 px")
        for name in ("X_TC", "X_TD"):
            X = getattr(self, name)
            if not X.IsDeterministic():
                raise ValueError(f"{name}: must be a fixed pose (no random distribution)")
            if X.base_frame not in (None, "", "table"):
                raise ValueError(f"{name}.base_frame = {X.base_frame!r}: poses are in the table frame")
            M = X.GetDeterministicValue().GetAsMatrix4()
            if not np.isfinite(M).all():
                raise ValueError(f"{name}: must be finite")
        if not np.isfinite(self.clock_offset) or abs(self.clock_offset) > 3600.0:
            raise ValueError(f"clock_offset = {self.clock_offset}: must be a finite offset within an hour (s)")
        if not (np.isfinite(self.depth_unit) and 0 < self.depth_unit <= 1.0):
            raise ValueError(f"depth_unit = {self.depth_unit}: must be in (0, 1] m per count")
        if not (isinstance(self.depth_window, int) and 1 <= self.depth_window <= 51 and self.depth_window % 2):
            raise ValueError(f"depth_window = {self.depth_window}: must be an odd number of px in [1, 51]")
        d = self.detector
        if d.model_complexity not in (0, 1):
            raise ValueError(f"detector.model_complexity = {d.model_complexity}: must be 0 or 1")
        for name in ("min_detection_confidence", "min_tracking_confidence"):
            v = getattr(d, name)
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"detector.{name} = {v}: must be in [0, 1]")
        return self

    def X_TC_matrix(self) -> RigidTransform:
        """X_TC as a RigidTransform."""
        return self.X_TC.GetDeterministicValue()

    def X_DT_matrix(self) -> RigidTransform:
        """X_DT = X_TD^-1 as a RigidTransform."""
        return self.X_TD.GetDeterministicValue().inverse()


def load_video_calibration(path=None, *, data=None) -> VideoCalibration:
    """Read and validate a :class:`VideoCalibration` from a YAML file (or ``data``, a YAML
    string); unknown keys are refused. ValueError naming the file and the field."""
    from diagrams.scenario import load_yaml
    where = str(path) if path is not None else "YAML"
    try:
        calibration = load_yaml(VideoCalibration, path=None if path is None else str(path), data=data)
    except ValueError as e:
        if "incompatible" in str(e):   # pybind11's message for a Transform of the wrong shape
            raise ValueError(f"{where}: a pose (X_TC, X_TD) needs a translation of 3 numbers (m) and a "
                             "rotation !Rpy {deg: [roll, pitch, yaw]} or !AngleAxis") from None
        raise
    try:
        return calibration.validate()
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
