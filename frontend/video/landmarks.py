"""MediaPipe Hands' result -> hand landmarks 0-8 in metres (pure numpy, no MediaPipe here).

MediaPipe Hands (``mediapipe.solutions.hands``) returns per detected hand 21 *image*
landmarks (``multi_hand_landmarks``: x and y normalised by the image's width and height,
z a relative depth) and 21 *world* landmarks (``multi_hand_world_landmarks``: metres,
origin at the hand's approximate centre, axes those of the camera). The demonstration keeps
landmarks 0-8 (wrist, thumb CMC/MCP/IP/TIP, index MCP/PIP/DIP/TIP,
:data:`classification.schema.HAND_LANDMARKS`).

Positions in the camera frame C (x right, y down, z along the optical axis, m) come from
the pixel u = x_n * width - 1/2, v = y_n * height - 1/2 (MediaPipe normalises by the image's
edges, the intrinsics put pixel centres at integers) and a depth z along the optical axis,
p_C = z [(u - cx) / fx, (v - cy) / fy, 1]:

* **with a depth image** aligned to the colour image, z is the median of the valid depths
  in a small window around the pixel (:func:`camera_points_from_depth`); a landmark
  without a valid depth is NaN (a gap, filled like a lost frame);
* **without depth**, a single camera cannot tell a small hand near it from a large one far
  away, and intersecting each landmark's ray with the table plane would put the hand on
  the table (wrong by its height above it, 6-18 cm in the thesis's recordings). The world
  landmarks carry MediaPipe's metric hand model instead: the translation t_C of the hand
  centre that best reprojects them onto the image landmarks (linear least squares over the
  21 landmarks) gives each landmark's depth z_i = t_z + w_iz (:func:`camera_points_from_hand_model`).

The camera's pose in the table frame (X_TC, the known table plane of the set-up) then
maps them into T, and X_DT into the demonstration's camera frame D (:func:`hand_channels`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: MediaPipe Hands' landmark count, and the ones a demonstration keeps (0-8)
N_MEDIAPIPE_LANDMARKS = 21
KEPT_LANDMARKS = tuple(range(9))


@dataclass(frozen=True)
class HandObservation:
    """One detected hand in one image.

    image: (21, 3) MediaPipe's normalised image landmarks (x / width, y / height, relative
    depth, unitless). world: (21, 3) its world landmarks (m, hand-centred, camera axes),
    or None where the result has none.
    """
    image: np.ndarray
    world: np.ndarray | None = None


def _as_array(landmark_list) -> np.ndarray:
    """(n, 3) from a MediaPipe ``NormalizedLandmarkList``/``LandmarkList`` (``.landmark``
    of objects with ``x, y, z``) or anything of that shape."""
    points = getattr(landmark_list, "landmark", landmark_list)
    return np.array([[float(p.x), float(p.y), float(p.z)] for p in points], dtype=float).reshape(-1, 3)


def observation_from_result(result) -> HandObservation | None:
    """The first hand of a ``mediapipe.solutions.hands.Hands.process`` result (the structure
    it returns: ``multi_hand_landmarks``, ``multi_hand_world_landmarks``, each a list with one
    entry per hand or None); None when no hand was found. ValueError on a hand with other
    than 21 landmarks."""
    hands = getattr(result, "multi_hand_landmarks", None)
    if not hands:
        return None
    image = _as_array(hands[0])
    worlds = getattr(result, "multi_hand_world_landmarks", None)
    world = _as_array(worlds[0]) if worlds else None
    for name, a in (("image", image), ("world", world)):
        if a is not None and a.shape != (N_MEDIAPIPE_LANDMARKS, 3):
            raise ValueError(f"MediaPipe {name} landmarks: {a.shape[0]} points, expected {N_MEDIAPIPE_LANDMARKS}")
    return HandObservation(image=image, world=world)


def pixels(image_landmarks, intrinsics) -> np.ndarray:
    """(n, 2) pixel coordinates u = x_n * width - 1/2, v = y_n * height - 1/2 (px, pixel
    centres at integers, as K) of normalised landmarks (n, >= 2; x_n = 0 and 1 are the
    image's left and right edges)."""
    a = np.asarray(image_landmarks, dtype=float)
    return np.stack([a[:, 0] * intrinsics.width - 0.5, a[:, 1] * intrinsics.height - 0.5], axis=1)


def distortion_of(intrinsics) -> np.ndarray:
    """(5,) OpenCV's k1, k2, p1, p2, k3 of ``intrinsics.distortion`` (zeros where it has
    none, or fewer)."""
    d = np.zeros(5)
    given = np.asarray(getattr(intrinsics, "distortion", ()) or (), dtype=float)
    d[:len(given)] = given[:5]
    return d


def undistort_pixels(uv, intrinsics, iterations: int = 50, tol: float = 1e-12) -> np.ndarray:
    """(n, 2) the pinhole pixels (px) of pixels ``uv`` (n, 2) seen through the lens's distortion
    (:class:`~.calibration.CameraIntrinsics`: OpenCV's model; none: ``uv`` unchanged). The
    normalised point (x, y) whose distortion is the observed (x_d, y_d) is found by Newton's
    method from (x_d, y_d), the Jacobian of the model by hand, until a step is below ``tol``;
    NaN where it does not converge (a pixel beyond the lens model's reach)."""
    uv = np.asarray(uv, dtype=float)
    k1, k2, p1, p2, k3 = distortion_of(intrinsics)
    if not np.any([k1, k2, p1, p2, k3]):
        return uv.copy()
    xd = (uv[:, 0] - intrinsics.cx) / intrinsics.fx
    yd = (uv[:, 1] - intrinsics.cy) / intrinsics.fy
    x, y = xd.copy(), yd.copy()
    done = ~(np.isfinite(x) & np.isfinite(y))
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2)           # d radial / d r^2
        fx = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd
        fy = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd
        a = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x      # d x_d / d x
        b = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y               # d x_d / d y = d y_d / d x
        d = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x      # d y_d / d y
        det = a * d - b * b
        with np.errstate(divide="ignore", invalid="ignore"):
            sx = (d * fx - b * fy) / det
            sy = (a * fy - b * fx) / det
        sx[done], sy[done] = 0.0, 0.0
        x, y = x - sx, y - sy
        done |= np.hypot(sx, sy) < tol
        if done.all():
            break
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    residual = np.hypot(x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - xd,
                        y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - yd)
    bad = ~(residual < 1e-9)
    x[bad], y[bad] = np.nan, np.nan
    return np.stack([x * intrinsics.fx + intrinsics.cx, y * intrinsics.fy + intrinsics.cy], axis=1)


def back_project(uv, z, intrinsics) -> np.ndarray:
    """(n, 3) p_C (m) of pixels ``uv`` (n, 2) at depths ``z`` (n,) along the optical axis
    (m): p_C = z [(u - cx) / fx, (v - cy) / fy, 1]."""
    uv = np.asarray(uv, dtype=float)
    z = np.asarray(z, dtype=float)
    return np.stack([(uv[:, 0] - intrinsics.cx) / intrinsics.fx * z,
                     (uv[:, 1] - intrinsics.cy) / intrinsics.fy * z, z], axis=1)


def depth_at(depth, uv, window: int, unit: float = 1.0) -> np.ndarray:
    """(n,) depth (m) at pixels ``uv``: the median of the finite, positive values of ``depth``
    (H, W: metres along the optical axis, or integer counts of ``unit`` m, as a depth camera
    writes them: only the windows are converted) in the ``window`` x ``window`` square centred
    on the nearest pixel (cut by the image's edges); NaN where there is none (outside the
    image, no return). All windows at once: one gather, one sort. ``depth`` may also be a
    reader of rows (``shape`` and ``rows(indices)``: :class:`~.depth_png.PngDepthRows`), of
    which only the windows' rows are read."""
    if not hasattr(depth, "rows"):
        depth = np.asarray(depth)
    h, w = depth.shape
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    r = window // 2
    out = np.full(len(uv), np.nan)
    finite = np.isfinite(uv).all(axis=1)
    col = np.full(len(uv), -1)
    row = np.full(len(uv), -1)
    col[finite] = np.floor(uv[finite, 0] + 0.5).astype(int)     # the nearest pixel centre
    row[finite] = np.floor(uv[finite, 1] + 0.5).astype(int)
    inside = finite & (col >= 0) & (col < w) & (row >= 0) & (row < h)
    if not inside.any():
        return out
    offsets = np.arange(-r, r + 1)
    rows = row[inside, None, None] + offsets[None, :, None]     # (m, window, 1)
    cols = col[inside, None, None] + offsets[None, None, :]     # (m, 1, window)
    in_image = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    rows, cols = np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)
    if isinstance(depth, np.ndarray):
        patch = depth[rows, cols]
    else:
        needed = np.unique(rows)
        patch = depth.rows(needed)[np.searchsorted(needed, rows), cols]
    patch = patch.astype(float)                                  # (m, window, window)
    patch = patch.reshape(len(patch), -1)
    valid = np.broadcast_to(in_image, (len(patch), window, window)).reshape(len(patch), -1) & np.isfinite(patch) \
        & (patch > 0)
    n = valid.sum(axis=1)
    ordered = np.sort(np.where(valid, patch, np.inf), axis=1)
    idx = np.arange(len(patch))
    lo, hi = np.maximum(n - 1, 0) // 2, np.maximum(n, 1) // 2
    median = 0.5 * (ordered[idx, lo] + ordered[idx, np.minimum(hi, ordered.shape[1] - 1)])
    out[np.flatnonzero(inside)] = np.where(n > 0, median * unit, np.nan)
    return out


def camera_points_from_depth(observation: HandObservation, depth_m, intrinsics, window: int = 5,
                             kept=KEPT_LANDMARKS, unit: float = 1.0) -> np.ndarray:
    """(len(kept), 3) p_C (m) of the kept landmarks from an aligned depth image (H, W, m; or
    integer counts with ``unit``, see :func:`depth_at`): the depth is read where the landmark
    is seen, the ray is that of its undistorted pixel (:func:`undistort_pixels`); rows
    without a valid depth are NaN."""
    uv = pixels(observation.image[list(kept)], intrinsics)
    z = depth_at(depth_m, uv, window, unit)
    return back_project(undistort_pixels(uv, intrinsics), z, intrinsics)


def hand_centre_from_hand_model(observation: HandObservation, intrinsics) -> np.ndarray:
    """t_C (3,) (m): the hand centre whose world landmarks w_i reproject best onto the image
    landmarks (u_i, v_i). Each landmark gives two equations linear in t, from
    u_i - cx = fx (t_x + w_ix) / (t_z + w_iz) and the same in v:

        fx t_x - (u_i - cx) t_z = (u_i - cx) w_iz - fx w_ix
        fy t_y - (v_i - cy) t_z = (v_i - cy) w_iz - fy w_iy

    solved in the least-squares sense, (u_i, v_i) the undistorted pixels. ValueError without
    world landmarks."""
    if observation.world is None:
        raise ValueError("MediaPipe returned no world landmarks: a depth image is needed")
    uv = undistort_pixels(pixels(observation.image, intrinsics), intrinsics)
    w = np.asarray(observation.world, dtype=float)
    seen = np.isfinite(uv).all(axis=1)
    uv, w = uv[seen], w[seen]
    du, dv = uv[:, 0] - intrinsics.cx, uv[:, 1] - intrinsics.cy
    n = len(w)
    A = np.zeros((2 * n, 3))
    b = np.empty(2 * n)
    A[:n, 0], A[:n, 2], b[:n] = intrinsics.fx, -du, du * w[:, 2] - intrinsics.fx * w[:, 0]
    A[n:, 1], A[n:, 2], b[n:] = intrinsics.fy, -dv, dv * w[:, 2] - intrinsics.fy * w[:, 1]
    t, *_ = np.linalg.lstsq(A, b, rcond=None)
    return t


def camera_points_from_hand_model(observation: HandObservation, intrinsics, kept=KEPT_LANDMARKS) -> np.ndarray:
    """(len(kept), 3) p_C (m) without depth: each kept landmark on its pixel's ray at the
    depth z_i = t_z + w_iz of the fitted hand (:func:`hand_centre_from_hand_model`); all NaN
    if the fit puts a landmark at or behind the camera."""
    t = hand_centre_from_hand_model(observation, intrinsics)
    kept = list(kept)
    z = t[2] + observation.world[kept, 2]
    if not np.all(np.isfinite(z)) or np.any(z <= 0):
        return np.full((len(kept), 3), np.nan)
    return back_project(undistort_pixels(pixels(observation.image[kept], intrinsics), intrinsics), z, intrinsics)


def transform_points(X_AB, p_B) -> np.ndarray:
    """(n, 3) p_A = R_AB p_B + p_AB for a pose ``X_AB`` (4x4 matrix, or anything with
    ``GetAsMatrix4()``) and points p_B (n, 3); NaN rows stay NaN."""
    M = X_AB.GetAsMatrix4() if hasattr(X_AB, "GetAsMatrix4") else np.asarray(X_AB, dtype=float)
    p_B = np.asarray(p_B, dtype=float)
    return p_B @ M[:3, :3].T + M[:3, 3]


def hand_channels(p_C, X_TC, X_DT) -> np.ndarray:
    """(27,) hand channels (m) in the demonstration's camera frame D, landmark-major
    (``wrist_x, wrist_y, wrist_z, thumb_cmc_x, ...``): p_D = X_DT X_TC p_C, from points
    p_C (9, 3) in the camera frame."""
    p_T = transform_points(X_TC, p_C)
    return transform_points(X_DT, p_T).reshape(-1)
