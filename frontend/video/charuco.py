"""Camera calibration from views of a ChArUco board (OpenCV's ``cv2.aruco``), for apps.calibrate.

A ChArUco board is a chessboard whose white squares hold ArUco markers: the markers say
which chessboard corner is which, so a partly hidden or tilted board still gives corners
with known board coordinates. From views of the board (:func:`detect_view`, one per image):

* the intrinsics K and the lens distortion (OpenCV's model, ``k1, k2, p1, p2[, k3]``) from
  ``cv2.calibrateCamera`` over all views (:func:`calibrate`);
* the camera's pose X_TC in the table frame T from one view of the board lying on the table
  (:func:`table_pose`), whose pose ``X_TU`` in T is given (default: the identity, the board
  *is* the table frame).

Frames (Drake's monogram notation, m):

* ``B``: OpenCV's board frame: origin at the board's outer corner next to marker 0, x along
  the first row of squares, y down the first column (as the board image is drawn), z = x × y
  into the table when the board lies face up;
* ``U``: the board's upright frame: B turned half a turn about its x axis (x_U = x_B,
  y_U = -y_B, z_U = -z_B: z up, out of the printed face), so that a board lying on the table
  with ``X_TU`` the identity makes T's z axis point up, as the motion-capture table frame;
* ``C``: the camera's optical frame (x right, y down, z along the optical axis).

Every view is checked before anything is computed, and an error names the image: too few
corners (``min_corners``), a blurred view (edges wider than ``max_edge_px``, measured as the
board's contrast over its steepest gradients), a board spec that does not match the board in
the image (markers the spec's board does not have, none of the spec's dictionary, or corners
that do not fit the board's geometry after calibration: more than ``max_view_error_px`` RMS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

#: R_BU: the board's upright frame U in OpenCV's board frame B (half a turn about x)
R_BU = np.diag([1.0, -1.0, -1.0])


class CalibrationError(ValueError):
    """A view or a board spec that cannot give a calibration; the message names the image."""


@dataclass(frozen=True)
class BoardSpec:
    """A printed ChArUco board: ``squares_x`` x ``squares_y`` chessboard squares (across, down),
    the side of a square and of a marker (m, as printed: measure them), the ArUco dictionary
    (the name of a ``cv2.aruco.DICT_*`` constant, e.g. ``DICT_5X5_100``)."""
    squares_x: int
    squares_y: int
    square_m: float
    marker_m: float
    dictionary: str = "DICT_4X4_50"

    def validate(self) -> "BoardSpec":
        """ValueError naming the first bad value; returns self."""
        if not (isinstance(self.squares_x, int) and isinstance(self.squares_y, int)
                and 3 <= self.squares_x <= 100 and 3 <= self.squares_y <= 100):
            raise ValueError(f"board {self.squares_x}x{self.squares_y}: squares across and down must be in [3, 100]")
        if not (math.isfinite(self.square_m) and 0.001 <= self.square_m <= 1.0):
            raise ValueError(f"square size {self.square_m} m: must be in [0.001, 1] m")
        if not (math.isfinite(self.marker_m) and 0 < self.marker_m < self.square_m):
            raise ValueError(f"marker size {self.marker_m} m: must be > 0 and smaller than the square "
                             f"({self.square_m} m)")
        return self

    @property
    def n_markers(self) -> int:
        """Markers on the board: one on every other square."""
        return (self.squares_x * self.squares_y) // 2

    @property
    def n_corners(self) -> int:
        """Inner chessboard corners."""
        return (self.squares_x - 1) * (self.squares_y - 1)

    def describe(self) -> str:
        return (f"{self.squares_x}x{self.squares_y} squares of {self.square_m * 1e3:g} mm, markers "
                f"{self.marker_m * 1e3:g} mm, {self.dictionary}")


def dictionary_names(cv2) -> list:
    """The names of OpenCV's predefined ArUco dictionaries."""
    return sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_") and isinstance(getattr(cv2.aruco, n), int))


def make_board(cv2, spec: BoardSpec):
    """``cv2.aruco.CharucoBoard`` of a spec; ValueError for an unknown dictionary or one too
    small for the board's markers."""
    spec.validate()
    if spec.dictionary not in dictionary_names(cv2):
        raise ValueError(f"dictionary {spec.dictionary!r}: not one of OpenCV's {len(dictionary_names(cv2))} "
                         "cv2.aruco.DICT_* names (e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250, "
                         "DICT_ARUCO_ORIGINAL, DICT_APRILTAG_36h11)")
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    size = dictionary.bytesList.shape[0]
    if spec.n_markers > size:
        raise ValueError(f"dictionary {spec.dictionary} has {size} markers, a {spec.squares_x}x{spec.squares_y} "
                         f"board needs {spec.n_markers}")
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_m, spec.marker_m, dictionary)


@dataclass
class BoardView:
    """The board found in one image: ``name`` (the file, or the video and frame), its size
    (width, height px), the chessboard corners found: ``corner_ids`` (n,), ``image_px`` (n, 2)
    (px, pixel centres at integers), ``board_m`` (n, 3) (m, frame B), the markers found and the
    width of its edges (px, :func:`edge_width_px`)."""
    name: str
    size: tuple
    corner_ids: np.ndarray
    image_px: np.ndarray
    board_m: np.ndarray
    marker_ids: np.ndarray
    edge_px: float


def edge_width_px(gray, box=None) -> float:
    """How wide the black-white edges in the region ``box`` (x0, y0, x1, y1 px; None: the
    whole image) of a grey image are (px): its contrast (2nd to 98th percentile) over its
    steepest gradient (99.5th percentile of the Sobel derivative per pixel), along x, y and
    the two diagonals, the widest of the four (a motion blur widens the edges across its
    direction only). A sharp, anti-aliased edge reads about 2; a Gaussian blur of sigma
    1.5 px about 4.3."""
    import cv2
    g = np.asarray(gray, dtype=np.float32)
    if box is not None:
        x0, y0, x1, y1 = (int(v) for v in box)
        g = g[max(0, y0):y1, max(0, x0):x1]
    if g.shape[0] < 5 or g.shape[1] < 5:
        return math.inf
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3)[1:-1, 1:-1] / 8.0
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3)[1:-1, 1:-1] / 8.0
    lo, hi = np.percentile(g, [2, 98])
    widths = []
    for d in (gx, gy, (gx + gy) / math.sqrt(2.0), (gx - gy) / math.sqrt(2.0)):
        steep = float(np.percentile(np.abs(d), 99.5))
        widths.append(math.inf if steep <= 0 else float(hi - lo) / steep)
    return max(widths)


def detect_view(cv2, board, spec: BoardSpec, image, name: str, *, min_corners: int = 12,
                max_edge_px: float = 4.0) -> BoardView:
    """Find the board in one image (BGR or grey uint8). CalibrationError naming ``name``
    when no marker of the spec's dictionary is seen, when markers the spec's board does not
    have are seen (another board), when fewer than ``min_corners`` corners are found, or
    when the view is blurred (edges wider than ``max_edge_px``)."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    parameters = cv2.aruco.CharucoParameters()
    detector = cv2.aruco.CharucoDetector(board, parameters)
    corners, ids, marker_corners, marker_ids = detector.detectBoard(gray)
    marker_ids = np.zeros(0, int) if marker_ids is None else np.asarray(marker_ids).ravel()
    h, w = gray.shape[:2]
    if marker_ids.size == 0:
        edge = edge_width_px(gray)
        blurred = f"; the image looks blurred (edges {edge:.1f} px wide)" if edge > max_edge_px else ""
        raise CalibrationError(f"{name}: no marker of {spec.dictionary} found{blurred}: is the board in view, "
                               "sharp, and is the dictionary the printed board's?")
    foreign = marker_ids[marker_ids >= spec.n_markers]
    if foreign.size:
        raise CalibrationError(f"{name}: markers {', '.join(str(int(i)) for i in sorted(foreign)[:5])} are seen, "
                               f"which a {spec.squares_x}x{spec.squares_y} board (markers 0-{spec.n_markers - 1}) "
                               "does not have: the board spec does not match the board in the image")
    n = 0 if ids is None else len(ids)
    image_px = np.zeros((0, 2)) if n == 0 else np.asarray(corners, dtype=float).reshape(-1, 2)
    pts = np.concatenate([np.asarray(m, dtype=float).reshape(-1, 2) for m in marker_corners] + [image_px])
    x0, y0 = np.floor(pts.min(axis=0)).astype(int)
    x1, y1 = np.ceil(pts.max(axis=0)).astype(int) + 1
    edge = edge_width_px(gray, (x0, y0, x1, y1))
    if edge > max_edge_px:
        raise CalibrationError(f"{name}: blurred: the board's edges are {edge:.1f} px wide (at most {max_edge_px:g}; "
                               f"{n} corners found): hold the camera and the board still, or focus")
    if n < min_corners:
        raise CalibrationError(f"{name}: {n} board corners found ({marker_ids.size} markers), at least {min_corners} "
                               "are needed: bring the board closer, into the light, or fully into view")
    corner_ids = np.asarray(ids).ravel().astype(int)
    board_m = np.asarray(board.getChessboardCorners(), dtype=float)[corner_ids]
    return BoardView(name=name, size=(w, h), corner_ids=corner_ids, image_px=image_px, board_m=board_m,
                     marker_ids=marker_ids, edge_px=edge)


@dataclass
class CameraCalibration:
    """The result of :func:`calibrate`: K (3, 3) px, the distortion coefficients (OpenCV's order
    k1, k2, p1, p2, k3), the RMS reprojection error over all corners (px) and per view, and
    each view's board pose in the camera: X_CB (list of 4x4)."""
    size: tuple
    K: np.ndarray
    distortion: np.ndarray
    rms_px: float
    view_rms_px: np.ndarray
    X_CB: list = field(default_factory=list)
    n_corners: int = 0


def _pose(rvec, tvec) -> np.ndarray:
    import cv2
    M = np.eye(4)
    M[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3))[0]
    M[:3, 3] = np.asarray(tvec, dtype=float).reshape(3)
    return M


def reprojection_rms(cv2, view: BoardView, K, distortion, X_CB) -> float:
    """RMS (px) of the view's corners against the board's corners projected through X_CB, K and
    the distortion."""
    rvec = cv2.Rodrigues(X_CB[:3, :3])[0]
    projected, _ = cv2.projectPoints(view.board_m, rvec, X_CB[:3, 3], K, distortion)
    return float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - view.image_px) ** 2, axis=1))))


def calibrate(cv2, views, *, fix_k3: bool = True, max_view_error_px: float = 1.0) -> CameraCalibration:
    """Intrinsics and distortion from ``cv2.calibrateCamera`` over the views (at least 3, all
    of one size; k3 held at 0 with ``fix_k3``, as for most lenses short of a fisheye).
    CalibrationError naming the image whose corners do not fit the board's geometry
    (RMS over ``max_view_error_px``: the board spec's squares or layout are not the
    printed board's), or the views that are too alike."""
    if len(views) < 3:
        raise CalibrationError(f"{len(views)} view(s) of the board: at least 3 are needed, tilted in different "
                               "directions (10-20 is usual)")
    sizes = {v.size for v in views}
    if len(sizes) > 1:
        first = views[0]
        other = next(v for v in views if v.size != first.size)
        raise CalibrationError(f"{other.name}: {other.size[0]}x{other.size[1]} px, {first.name} is "
                               f"{first.size[0]}x{first.size[1]}: all views must come from one camera mode")
    size = views[0].size
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            [v.board_m.astype(np.float32) for v in views], [v.image_px.astype(np.float32) for v in views],
            size, None, None, flags=flags, criteria=criteria)
    except cv2.error as e:
        raise CalibrationError(f"cv2.calibrateCamera failed over the {len(views)} views ({str(e).strip()[-120:]}): "
                               "are they views of one flat board?") from None
    dist = np.asarray(dist, dtype=float).ravel()[:5]
    X_CB = [_pose(r, t) for r, t in zip(rvecs, tvecs)]
    per_view = np.array([reprojection_rms(cv2, v, K, dist, X) for v, X in zip(views, X_CB)])
    bad = np.flatnonzero(per_view > max_view_error_px)
    if bad.size:
        i = int(bad[np.argmax(per_view[bad])])
        raise CalibrationError(f"{views[i].name}: the corners do not fit the board spec ({per_view[i]:.2f} px RMS "
                               f"after calibration, at most {max_view_error_px:g}): check the squares across and down "
                               "and that the board is flat")
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and K[0, 0] > 0 and K[1, 1] > 0):
        raise CalibrationError(f"cv2.calibrateCamera gave no finite intrinsics over the {len(views)} views")
    return CameraCalibration(size=size, K=np.asarray(K, dtype=float), distortion=dist, rms_px=float(rms),
                             view_rms_px=per_view, X_CB=X_CB, n_corners=int(sum(len(v.corner_ids) for v in views)))


def board_pose(cv2, view: BoardView, K, distortion) -> np.ndarray:
    """X_CB (4x4) of one view from ``cv2.solvePnP`` (iterative, Levenberg-Marquardt) with the
    calibrated intrinsics and distortion."""
    ok, rvec, tvec = cv2.solvePnP(view.board_m, view.image_px, K, distortion, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise CalibrationError(f"{view.name}: cv2.solvePnP found no pose of the board")
    return _pose(rvec, tvec)


def table_pose(X_CB, X_TU=None) -> RigidTransform:
    """X_TC = X_TU X_UB X_BC: the camera in the table frame, from the board's pose X_CB (4x4)
    in a view of the board on the table and the board's upright frame U in the table frame
    (``X_TU``, a RigidTransform; None: the identity)."""
    X_BU = np.eye(4)
    X_BU[:3, :3] = R_BU
    X_TB = (np.eye(4) if X_TU is None else X_TU.GetAsMatrix4()) @ np.linalg.inv(X_BU)
    M = X_TB @ np.linalg.inv(np.asarray(X_CB, dtype=float))
    return RigidTransform(RotationMatrix.ProjectToRotationMatrix(M[:3, :3]), M[:3, 3])


def pose_from_numbers(values) -> RigidTransform:
    """A RigidTransform from ``x y z roll pitch yaw`` (m, deg; R = Rz(yaw) Ry(pitch) Rx(roll))."""
    x, y, z, r, p, yaw = (float(v) for v in values)
    return RigidTransform(RollPitchYaw(np.radians([r, p, yaw])), [x, y, z])


def calibration_yaml(result: CameraCalibration, X_TC: RigidTransform, spec: BoardSpec, views, table_view: str,
                     table_rms_px: float, X_TU: RigidTransform | None = None) -> str:
    """The calibration file apps.extract reads (:class:`~.calibration.VideoCalibration`), with
    comments saying where each number came from."""
    w, h = result.size
    K, d = result.K, result.distortion
    rpy = np.degrees(RollPitchYaw(X_TC.rotation()).vector())
    p = X_TC.translation()
    U = "the identity (the board is the table frame)" if X_TU is None else (
        f"x y z {' '.join(f'{v:g}' for v in X_TU.translation())} m, roll pitch yaw "
        f"{' '.join(f'{v:g}' for v in np.degrees(RollPitchYaw(X_TU.rotation()).vector()))} deg")

    def num(v):
        return repr(float(v))
    lines = [
        "# Written by python -m apps.calibrate from views of a ChArUco board",
        f"# ({spec.describe()}; {len(views)} views, {result.n_corners} corners).",
        "# Units: px, m, s; angles in degrees. Frames: C the camera's optical frame, T the table frame.",
        "intrinsics:",
        f"  width: {int(w)}",
        f"  height: {int(h)}",
        f"  fx: {num(K[0, 0])}",
        f"  fy: {num(K[1, 1])}",
        f"  cx: {num(K[0, 2])}",
        f"  cy: {num(K[1, 2])}",
        "  # OpenCV's lens distortion model: k1, k2, p1, p2, k3",
        f"  distortion: [{', '.join(num(v) for v in d)}]",
        f"# X_TC from {table_view} (the board on the table; its upright frame in T: {U});",
        f"# that view's reprojection error {table_rms_px:.3f} px RMS.",
        "X_TC:",
        f"  translation: [{', '.join(num(v) for v in p)}]",
        f"  rotation: !Rpy {{ deg: [{', '.join(num(v) for v in rpy)}] }}",
        "# The RMS reprojection error of cv2.calibrateCamera over all views (px).",
        f"reprojection_error_px: {num(result.rms_px)}",
        "# t_track = t_video + clock_offset (s); python -m apps.extract --estimate-offset estimates it.",
        "clock_offset: 0.0",
    ]
    return "\n".join(lines) + "\n"


def plot_view(cv2, image, view: BoardView, result: CameraCalibration, X_CB, spec: BoardSpec, path=None):
    """The BGR image (and, with ``path``, a PNG of it) of ``image`` with the detected corners (green squares, their ids), the
    board's corners reprojected through the calibration (red crosses), the board's outline
    and its upright axes U (x red, y green, z blue, one square long)."""
    out = image.copy() if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    rvec = cv2.Rodrigues(X_CB[:3, :3])[0]
    tvec = X_CB[:3, 3]
    s = spec.square_m
    W, H = spec.squares_x * s, spec.squares_y * s
    outline = np.array([[0, 0, 0], [W, 0, 0], [W, H, 0], [0, H, 0]], dtype=float)
    # a densely sampled outline, so that the distortion bends it as it bends the board's edges
    edge = np.concatenate([outline[i] + np.linspace(0, 1, 40)[:, None] * (outline[(i + 1) % 4] - outline[i])
                           for i in range(4)])
    px, _ = cv2.projectPoints(edge, rvec, tvec, result.K, result.distortion)
    cv2.polylines(out, [np.round(px.reshape(-1, 2)).astype(np.int32)], True, (255, 200, 0), 1, cv2.LINE_AA)
    for (u, v), i in zip(view.image_px, view.corner_ids):
        c = (int(round(u)), int(round(v)))
        cv2.rectangle(out, (c[0] - 4, c[1] - 4), (c[0] + 4, c[1] + 4), (0, 200, 0), 1)
        cv2.putText(out, str(int(i)), (c[0] + 5, c[1] - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.3, (0, 200, 0), 1, cv2.LINE_AA)
    all_corners = result_board_corners(spec)
    px, _ = cv2.projectPoints(all_corners, rvec, tvec, result.K, result.distortion)
    for u, v in px.reshape(-1, 2):
        c = (int(round(u)), int(round(v)))
        cv2.drawMarker(out, c, (0, 0, 255), cv2.MARKER_CROSS, 7, 1, cv2.LINE_AA)
    axes = np.array([[0, 0, 0], [s, 0, 0], [0, -s, 0], [0, 0, -s]], dtype=float)   # U's axes in B
    px, _ = cv2.projectPoints(axes, rvec, tvec, result.K, result.distortion)
    o, x, y, z = (tuple(int(round(c)) for c in p) for p in px.reshape(-1, 2))
    for tip, colour in ((x, (0, 0, 255)), (y, (0, 200, 0)), (z, (255, 0, 0))):
        cv2.arrowedLine(out, o, tip, colour, 2, cv2.LINE_AA, tipLength=0.2)
    text = f"{view.name}: {len(view.corner_ids)} corners, {reprojection_rms(cv2, view, result.K, result.distortion, X_CB):.2f} px RMS"
    cv2.putText(out, text[-90:], (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    if path is not None and not cv2.imwrite(str(path), out):
        raise ValueError(f"{path}: OpenCV could not write the plot")
    return out


def result_board_corners(spec: BoardSpec) -> np.ndarray:
    """(n_corners, 3) the board's inner corners in B (m), in OpenCV's id order (row by row)."""
    s = spec.square_m
    return np.array([[(i + 1) * s, (j + 1) * s, 0.0] for j in range(spec.squares_y - 1)
                     for i in range(spec.squares_x - 1)])


def read_images(cv2, paths) -> list:
    """``[(name, grey image)]`` of image files; CalibrationError naming one OpenCV cannot read."""
    out = []
    for p in paths:
        image = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise CalibrationError(f"{p}: not an image OpenCV can read")
        out.append((str(p), image))
    return out


def read_video_frames(cv2, path, every: int = 10, max_views: int = 40) -> list:
    """``[(name, grey image)]`` of every ``every``-th frame of a video (at most ``max_views``),
    named ``VIDEO, frame N``; CalibrationError when the video cannot be read."""
    cap = cv2.VideoCapture(str(path))
    out = []
    try:
        if not cap.isOpened():
            raise CalibrationError(f"{path}: not a video OpenCV can read")
        i = 0
        while len(out) < max_views:
            ok, frame = cap.read()
            if not ok:
                break
            if i % every == 0:
                out.append((f"{path}, frame {i}", cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)))
            i += 1
    finally:
        cap.release()
    if not out:
        raise CalibrationError(f"{path}: no frame could be decoded")
    return out


@dataclass
class BoardCalibration:
    """What :func:`calibrate_board` found: the camera calibration, the views, the table view's
    index, its board pose X_CB (4x4) and reprojection error (px RMS), X_TC and the file's text."""
    camera: CameraCalibration
    views: list
    table_index: int
    X_CB_table: np.ndarray
    table_rms_px: float
    X_TC: RigidTransform
    yaml: str

    def summary(self) -> dict:
        K, d = self.camera.K, self.camera.distortion
        p = self.X_TC.translation()
        return dict(views=len(self.views), corners=self.camera.n_corners, width=int(self.camera.size[0]),
                    height=int(self.camera.size[1]), fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]),
                    cy=float(K[1, 2]), distortion=[float(v) for v in d],
                    reprojection_error_px=self.camera.rms_px,
                    view_reprojection_error_px={v.name: float(e) for v, e in zip(self.views, self.camera.view_rms_px)},
                    table_view=self.views[self.table_index].name, table_view_error_px=self.table_rms_px,
                    p_TC=[float(v) for v in p],
                    rpy_TC_deg=[float(v) for v in np.degrees(RollPitchYaw(self.X_TC.rotation()).vector())])


def calibrate_board(cv2, images, spec: BoardSpec, *, table: int = 0, X_TU: RigidTransform | None = None,
                    min_corners: int = 12, max_edge_px: float = 4.0, max_view_error_px: float = 1.0,
                    fix_k3: bool = True) -> BoardCalibration:
    """The whole calibration from ``images`` (``[(name, image)]``, as :func:`read_images`):
    every view checked (:func:`detect_view`), the intrinsics and distortion over all of them
    (:func:`calibrate`), X_TC from view ``table`` (the board on the table, its upright frame U
    at ``X_TU`` in T) by ``cv2.solvePnP``. CalibrationError naming the image of the first
    problem; nothing is written here."""
    board = make_board(cv2, spec)
    views = [detect_view(cv2, board, spec, image, name, min_corners=min_corners, max_edge_px=max_edge_px)
             for name, image in images]
    camera = calibrate(cv2, views, fix_k3=fix_k3, max_view_error_px=max_view_error_px)
    view = views[table]
    X_CB = board_pose(cv2, view, camera.K, camera.distortion)
    rms = reprojection_rms(cv2, view, camera.K, camera.distortion, X_CB)
    if rms > max_view_error_px:
        raise CalibrationError(f"{view.name}: the board's pose reprojects with {rms:.2f} px RMS (at most "
                               f"{max_view_error_px:g})")
    X_TC = table_pose(X_CB, X_TU)
    text = calibration_yaml(camera, X_TC, spec, views, view.name, rms, X_TU)
    return BoardCalibration(camera=camera, views=views, table_index=table, X_CB_table=X_CB, table_rms_px=rms,
                            X_TC=X_TC, yaml=text)
