"""Render views of a ChArUco board through a camera with known intrinsics, lens distortion
and pose, for apps.calibrate's tests and figures.

Inverse mapping (``cv2.remap``): for every output pixel, the distorted normalised coordinate
((u - cx) / fx, (v - cy) / fy) is undistorted (``cv2.undistortPoints`` iterated to
convergence), its ray from the camera is intersected with the board's plane, and the board's
image is sampled there (bilinear). Each view is rendered at twice the resolution and
averaged down 2 x 2, so that edges are anti-aliased as a real sensor's are. Outside the board
the table's grey.

    python tools/render_board_views.py out/board --seed 0
    # writes out/board/view_00.png ... and out/board/truth.json (K, distortion, X_CB of each view)
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: the table's grey around the board (8-bit)
TABLE_GREY = 110


@dataclass(frozen=True)
class Camera:
    """A camera: size (px), K (px) and OpenCV's distortion k1, k2, p1, p2, k3."""
    width: int = 640
    height: int = 480
    fx: float = 520.0
    fy: float = 515.0
    cx: float = 322.0
    cy: float = 236.0
    distortion: tuple = (-0.12, 0.05, 0.001, -0.0008, 0.0)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def board_image(cv2, board, spec, px_per_square: int = 60):
    """The board's image (grey uint8) at ``px_per_square``, no margin, and its scale (px per m)."""
    w, h = spec.squares_x * px_per_square, spec.squares_y * px_per_square
    return board.generateImage((w, h), marginSize=0, borderBits=1), px_per_square / spec.square_m


def camera_rays(cv2, camera: Camera, scale: int = 2) -> np.ndarray:
    """(H*scale, W*scale, 3) the undistorted rays (x, y, 1) of the sub-pixels of a ``scale``
    times finer grid (sub-pixel (i, j) is at output pixel ((j + 1/2) / scale - 1/2, ...))."""
    H, W = camera.height * scale, camera.width * scale
    u = (np.arange(W) + 0.5) / scale - 0.5
    v = (np.arange(H) + 0.5) / scale - 0.5
    uu, vv = np.meshgrid(u, v)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    xy = cv2.undistortPoints(pts, camera.K, np.asarray(camera.distortion, float), criteria=criteria).reshape(H, W, 2)
    return np.concatenate([xy, np.ones((H, W, 1))], axis=2)


def render_view(cv2, rays, board_img, px_per_m, X_CB, scale: int = 2):
    """One grey view (H, W uint8) of the board at pose X_CB (4x4: the board frame B in the
    camera, m) seen along ``rays`` (:func:`camera_rays`)."""
    R, t = X_CB[:3, :3], X_CB[:3, 3]
    n = R[:, 2]                                   # the board's normal in C
    s = (n @ t) / (rays @ n)                      # ray parameter of the plane
    p_C = rays * s[..., None]
    p_B = (p_C - t) @ R                           # R^T (p_C - t)
    map_x = (p_B[..., 0] * px_per_m - 0.5).astype(np.float32)
    map_y = (p_B[..., 1] * px_per_m - 0.5).astype(np.float32)
    behind = ~(s > 0)
    map_x[behind] = -1e6
    fine = cv2.remap(board_img, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=TABLE_GREY)
    h, w = fine.shape[0] // scale, fine.shape[1] // scale
    return cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA)


def view_poses(rng, spec, n_views: int):
    """``n_views`` board poses X_CB (4x4), the board 0.35-0.55 m away, tilted up to 35 degrees
    about random axes in its plane and turned about its normal, its centre near the optical
    axis. The first pose is the table view: the board nearly facing the camera (a camera
    looking down on the table, tilted 10 degrees)."""
    from pydrake.math import RollPitchYaw
    centre_B = np.array([spec.squares_x * spec.square_m / 2, spec.squares_y * spec.square_m / 2, 0.0])
    poses = []
    for k in range(n_views):
        if k == 0:
            rpy = np.radians([10.0, -4.0, 3.0])
            dist, off = 0.45, np.array([0.01, -0.01])
        else:
            a = rng.uniform(0, 2 * np.pi)
            tilt = np.radians(rng.uniform(15, 35))
            rpy = np.array([tilt * np.cos(a), tilt * np.sin(a), np.radians(rng.uniform(-30, 30))])
            dist, off = rng.uniform(0.35, 0.55), rng.uniform(-0.04, 0.04, 2)
        R = RollPitchYaw(rpy).ToRotationMatrix().matrix()
        t = np.array([off[0], off[1], dist]) - R @ centre_B     # the board's centre at (off, dist)
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = R, t
        poses.append(M)
    return poses


def render_views(out_dir, spec, *, seed: int = 0, n_views: int = 10, camera: Camera = Camera()):
    """Write ``view_NN.png`` into ``out_dir`` and ``truth.json`` (the camera and each X_CB);
    returns (paths, poses)."""
    import cv2

    from frontend.video.charuco import make_board
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    board = make_board(cv2, spec)
    img, ppm = board_image(cv2, board, spec)
    rays = camera_rays(cv2, camera)
    poses = view_poses(np.random.default_rng(seed), spec, n_views)
    paths = []
    for k, X_CB in enumerate(poses):
        p = out / f"view_{k:02d}.png"
        cv2.imwrite(str(p), render_view(cv2, rays, img, ppm, X_CB))
        paths.append(p)
    (out / "truth.json").write_text(json.dumps(dict(K=camera.K.tolist(), distortion=list(camera.distortion),
                                                    size=[camera.width, camera.height],
                                                    X_CB=[M.tolist() for M in poses]), indent=1))
    return paths, poses


def main(argv=None):
    from frontend.video.charuco import BoardSpec
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--views", type=int, default=10)
    args = p.parse_args(argv)
    paths, _ = render_views(args.out, BoardSpec(9, 6, 0.025, 0.018, "DICT_4X4_50"), seed=args.seed, n_views=args.views)
    print(f"wrote {len(paths)} views and truth.json into {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
