"""Render a recording for the video front end's tests and timing: a hand drawn with OpenCV
primitives, moving as a synthetic demonstration's hand does, and that demonstration's
object as a 120 Hz motion-capture track.

This is *not* footage of a real hand (none ships with any package installed here, see
docs/video.md): a flat, skin-coloured open hand (palm ellipse, four fingers, a thumb) drawn
on a brown table, which MediaPipe Hands detects, so that the pipeline can be exercised end
to end. It shows where the synthetic hand's wrist and index knuckle are, seen by the
camera of the calibration it writes (0.60 m above the table origin looking straight down,
higher than classification.synthesize's 0.40 m camera so that the drawn hand stays in
view; the calibration's X_TD keeps the demonstration in the synthetic camera's frame); it
does not bend its fingers. ``--no-hand`` renders the same table
and object without the hand.

    python tools/render_hand_video.py out/rendered --task pick_and_place --seed 0
    # writes out/rendered/{video.avi, track.csv, calibration.yaml}
    python tools/render_hand_video.py out/rendered720 --size 1280x720 --depth
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

FPS = 30.0
#: the rendering camera's height above the table origin (m), looking straight down
CAMERA_HEIGHT_M = 0.60


@dataclass(frozen=True)
class RenderCamera:
    """A pinhole camera with a 90 degree horizontal field of view, as the Azure Kinect's
    colour camera: f = width / 2, the principal point at the image centre (px)."""
    width: int = 640
    height: int = 480

    @property
    def f(self) -> float:
        return self.width / 2.0

    @property
    def centre(self):
        return (self.width - 1) / 2.0, (self.height - 1) / 2.0

    def yaml(self) -> str:
        cx, cy = self.centre
        return (f"# The camera of tools/render_hand_video.py; D stays classification.synthesize's camera.\n"
                f"intrinsics: {{width: {self.width}, height: {self.height}, fx: {self.f}, fy: {self.f}, "
                f"cx: {cx}, cy: {cy}}}\n"
                f"X_TC:\n  translation: [0.0, 0.0, {CAMERA_HEIGHT_M}]\n"
                "  rotation: !Rpy { deg: [180.0, 0.0, 0.0] }\nclock_offset: 0.0\n")


MOCAP_RATE_HZ = 120.0
TABLE_BGR = (60, 90, 120)
SKIN_BGR = (120, 160, 215)
OBJECT_BGR = (170, 170, 170)


# the drawn hand in template units (about 1 px at scale 1), fingers along -y: the palm,
# then (base, tip) of the four fingers and the thumb, and the forearm
_PALM = (0.0, 0.0, 55.0, 70.0)   # centre x, y, half width, half length
_FINGERS = [((-40, -50), (-60, -143)), ((-14, -50), (-20, -165)), ((12, -50), (18, -160)),
            ((36, -50), (52, -139)), ((-50, 10), (-115, -45))]
_FINGER_WIDTH = 24.0
_FOREARM = ((-40, 50), (40, 50), (40, 260), (-40, 260))


def project(p_C, camera=RenderCamera()):
    """(n, 2) pixels (u, v) of camera-frame points (n, 3) m."""
    p_C = np.asarray(p_C, dtype=float)
    cx, cy = camera.centre
    return np.stack([camera.f * p_C[:, 0] / p_C[:, 2] + cx, camera.f * p_C[:, 1] / p_C[:, 2] + cy], axis=1)


#: wrist to index knuckle of the drawn hand (m), an adult's
HAND_LENGTH = 0.085


def draw_hand(image, wrist_uv, knuckle_uv, length_px):
    """Draw the open hand into ``image`` (BGR uint8, in place) with its wrist at
    ``wrist_uv``, its fingers pointing towards ``knuckle_uv`` and ``length_px`` from the
    wrist to the knuckles (px); returns its coverage (H, W) in [0, 1]."""
    import cv2
    w, k = np.asarray(wrist_uv, float), np.asarray(knuckle_uv, float)
    d = k - w
    if float(np.hypot(*d)) < 1e-6 or length_px < 1.0:
        return np.zeros(image.shape[:2])
    d /= float(np.hypot(*d))
    s = length_px / 100.0                      # template: wrist to knuckles 100 units
    ey = -d                                    # template -y (fingers) along d
    ex = np.array([ey[1], -ey[0]])             # a rotation, not a mirror
    centre = w + d * 50.0 * s                  # the palm's centre between wrist and knuckles

    def to_px(points):
        pts = np.asarray(points, dtype=float)
        return np.round(centre + s * (pts[:, :1] * ex + pts[:, 1:2] * ey)).astype(np.int32)

    mask = np.zeros(image.shape[:2], np.uint8)
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    cv2.fillConvexPoly(mask, to_px(np.stack([_PALM[2] * np.cos(a), _PALM[3] * np.sin(a)], axis=1)), 255)
    cv2.fillConvexPoly(mask, to_px(_FOREARM), 255)
    width = max(2, int(round(_FINGER_WIDTH * s)))
    for base, tip in _FINGERS:
        b, t = to_px([base, tip])
        cv2.line(mask, tuple(int(v) for v in b), tuple(int(v) for v in t), 255, width)
        cv2.circle(mask, tuple(int(v) for v in t), width // 2, 255, -1)
    mask = cv2.GaussianBlur(mask, (7, 7), 0).astype(float)[..., None] / 255.0
    image[:] = (image * (1 - mask) + np.array(SKIN_BGR, float) * mask).astype(np.uint8)
    return mask[..., 0]


def render_frame(p_wrist_C=None, p_knuckle_C=None, p_object_C=None, camera=RenderCamera()):
    """``(image, depth)``: one BGR frame (the table, the object as a 4 cm grey square, the
    hand where given) and its depth along the optical axis (H, W) in m: the table plane, the
    object's top, the flat hand at the mean depth of its wrist and knuckle."""
    import cv2
    image = np.zeros((camera.height, camera.width, 3), np.uint8)
    image[:] = TABLE_BGR
    depth = np.full((camera.height, camera.width), CAMERA_HEIGHT_M)
    if p_object_C is not None:
        c = project(np.asarray(p_object_C, float)[None], camera)[0]
        half = 0.02 * camera.f / float(p_object_C[2])
        a, b = (tuple(int(v) for v in np.round(c - half)), tuple(int(v) for v in np.round(c + half)))
        cv2.rectangle(image, a, b, OBJECT_BGR, -1)
        cv2.rectangle(depth, a, b, float(p_object_C[2]), -1)
    if p_wrist_C is not None:
        uv = project(np.stack([p_wrist_C, p_knuckle_C]), camera)
        z = 0.5 * (float(p_wrist_C[2]) + float(p_knuckle_C[2]))
        covered = draw_hand(image, uv[0], uv[1], HAND_LENGTH * camera.f / z)
        depth[covered > 0.5] = z
    return image, depth


def _interp(t_new, t, values):
    return np.stack([np.interp(t_new, t, values[:, j]) for j in range(values.shape[1])], axis=1)


def render_recording(out_dir, task="pick_and_place", seed=0, hand=True, max_frames=None, camera=RenderCamera(),
                     depth=False):
    """Write ``video.avi`` (MJPG, 30 Hz), ``track.csv`` (120 Hz, table frame) and
    ``calibration.yaml`` into ``out_dir``, with ``depth``: also ``depth/NNNNN.png`` (16-bit,
    millimetres, aligned to the colour frames); returns their paths and the synthetic
    demonstration they were made from."""
    import cv2

    from classification.io_csv_npz import TIME_COLUMN
    from classification.schema import OBJECT_CHANNELS
    from classification.synthesize import CAMERA_HEIGHT, synthesize_demonstration
    from frontend.pipeline import as_read

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    demo = as_read(synthesize_demonstration(task, seed))
    n = int(np.floor(demo.t[-1] * FPS)) + 1
    if max_frames is not None:
        n = min(n, int(max_frames))
    t_frames = np.arange(n) / FPS
    lm = _interp(t_frames, demo.t, demo.values[:, :27]).reshape(n, 9, 3)   # synthetic camera frame D
    lm[..., 2] += CAMERA_HEIGHT_M - CAMERA_HEIGHT       # D -> C: both look straight down
    obj = demo.values[:, 27:]
    # the object track at 120 Hz on the same clock, from before the first to after the last frame
    t_track = np.arange(-1.0 / MOCAP_RATE_HZ, t_frames[-1] + 2.0 / MOCAP_RATE_HZ, 1.0 / MOCAP_RATE_HZ)
    track = _interp(t_track, demo.t, obj)
    track[:, 3:] /= np.linalg.norm(track[:, 3:], axis=1, keepdims=True)
    p_obj_T = _interp(t_frames, demo.t, obj[:, :3])
    p_obj_C = np.stack([p_obj_T[:, 0], -p_obj_T[:, 1], CAMERA_HEIGHT_M - p_obj_T[:, 2]], axis=1)
    video = out / "video.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (camera.width, camera.height))
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV cannot write {video}")
    depth_dir = out / "depth" if depth else None
    if depth_dir is not None:
        depth_dir.mkdir(exist_ok=True)
    try:
        for i in range(n):
            image, depth_m = render_frame(lm[i, 0] if hand else None, lm[i, 5] if hand else None, p_obj_C[i], camera)
            writer.write(image)
            if depth_dir is not None:
                cv2.imwrite(str(depth_dir / f"{i:05d}.png"), np.round(depth_m * 1000.0).astype(np.uint16))
    finally:
        writer.release()
    lines = [",".join((TIME_COLUMN,) + OBJECT_CHANNELS)]
    lines += [",".join(repr(float(v)) for v in (ti, *row)) for ti, row in zip(t_track, track)]
    (out / "track.csv").write_text("\n".join(lines) + "\n")
    (out / "calibration.yaml").write_text(camera.yaml())
    return dict(video=video, track=out / "track.csv", calibration=out / "calibration.yaml", depth=depth_dir,
                demo=demo)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="folder to write video.avi, track.csv and calibration.yaml into")
    from classification.labels import LABELS
    p.add_argument("--task", default="pick_and_place", choices=LABELS)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-hand", action="store_true", help="render the table and the object only")
    p.add_argument("--depth", action="store_true", help="also write depth/NNNNN.png (16-bit, mm)")
    p.add_argument("--size", default="640x480", help="image size WIDTHxHEIGHT in px (default 640x480; "
                   "the Azure Kinect's 720p: 1280x720)")
    args = p.parse_args(argv)
    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        p.error(f"--size {args.size!r}: expected WIDTHxHEIGHT, e.g. 1280x720")
    paths = render_recording(args.out, args.task, args.seed, hand=not args.no_hand,
                             camera=RenderCamera(width, height), depth=args.depth)
    print(f"wrote {paths['video']}, {paths['track']}, {paths['calibration']}"
          + (f", {paths['depth']}/" if args.depth else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
