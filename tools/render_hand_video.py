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
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

WIDTH, HEIGHT = 640, 480
#: a 640 x 480 pinhole camera with a 90 degree horizontal field of view, as the Azure Kinect's colour camera (px)
FX = FY = 320.0
CX, CY = (WIDTH - 1) / 2.0, (HEIGHT - 1) / 2.0
FPS = 30.0
#: the rendering camera's height above the table origin (m), looking straight down
CAMERA_HEIGHT_M = 0.60
MOCAP_RATE_HZ = 120.0
TABLE_BGR = (60, 90, 120)
SKIN_BGR = (120, 160, 215)
OBJECT_BGR = (170, 170, 170)

CALIBRATION_YAML = f"""# The camera of tools/render_hand_video.py; D stays classification.synthesize's camera.
intrinsics: {{width: {WIDTH}, height: {HEIGHT}, fx: {FX}, fy: {FY}, cx: {CX}, cy: {CY}}}
X_TC:
  translation: [0.0, 0.0, {CAMERA_HEIGHT_M}]
  rotation: !Rpy {{ deg: [180.0, 0.0, 0.0] }}
clock_offset: 0.0
"""

# the drawn hand in template units (about 1 px at scale 1), fingers along -y: the palm,
# then (base, tip) of the four fingers and the thumb, and the forearm
_PALM = (0.0, 0.0, 55.0, 70.0)   # centre x, y, half width, half length
_FINGERS = [((-40, -50), (-60, -143)), ((-14, -50), (-20, -165)), ((12, -50), (18, -160)),
            ((36, -50), (52, -139)), ((-50, 10), (-115, -45))]
_FINGER_WIDTH = 24.0
_FOREARM = ((-40, 50), (40, 50), (40, 260), (-40, 260))


def project(p_C):
    """(n, 2) pixels (u, v) of camera-frame points (n, 3) m."""
    p_C = np.asarray(p_C, dtype=float)
    return np.stack([FX * p_C[:, 0] / p_C[:, 2] + CX, FY * p_C[:, 1] / p_C[:, 2] + CY], axis=1)


#: wrist to index knuckle of the drawn hand (m), an adult's
HAND_LENGTH = 0.085


def draw_hand(image, wrist_uv, knuckle_uv, length_px):
    """Draw the open hand into ``image`` (BGR uint8, in place) with its wrist at
    ``wrist_uv``, its fingers pointing towards ``knuckle_uv`` and ``length_px`` from the
    wrist to the knuckles (px)."""
    import cv2
    w, k = np.asarray(wrist_uv, float), np.asarray(knuckle_uv, float)
    d = k - w
    if float(np.hypot(*d)) < 1e-6 or length_px < 1.0:
        return image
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
    return image


def render_frame(p_wrist_C=None, p_knuckle_C=None, p_object_C=None):
    """One BGR frame: the table, the object (a 4 cm grey square) and the hand where given."""
    import cv2
    image = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    image[:] = TABLE_BGR
    if p_object_C is not None:
        c = project(np.asarray(p_object_C, float)[None])[0]
        half = 0.02 * FX / float(p_object_C[2])
        cv2.rectangle(image, tuple(int(v) for v in np.round(c - half)), tuple(int(v) for v in np.round(c + half)),
                      OBJECT_BGR, -1)
    if p_wrist_C is not None:
        uv = project(np.stack([p_wrist_C, p_knuckle_C]))
        z = 0.5 * (float(p_wrist_C[2]) + float(p_knuckle_C[2]))
        draw_hand(image, uv[0], uv[1], HAND_LENGTH * FX / z)
    return image


def _interp(t_new, t, values):
    return np.stack([np.interp(t_new, t, values[:, j]) for j in range(values.shape[1])], axis=1)


def render_recording(out_dir, task="pick_and_place", seed=0, hand=True, max_frames=None):
    """Write ``video.avi`` (MJPG, 30 Hz), ``track.csv`` (120 Hz, table frame) and
    ``calibration.yaml`` into ``out_dir``; returns their paths and the synthetic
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
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (WIDTH, HEIGHT))
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV cannot write {video}")
    try:
        for i in range(n):
            writer.write(render_frame(lm[i, 0] if hand else None, lm[i, 5] if hand else None, p_obj_C[i]))
    finally:
        writer.release()
    lines = [",".join((TIME_COLUMN,) + OBJECT_CHANNELS)]
    lines += [",".join(repr(float(v)) for v in (ti, *row)) for ti, row in zip(t_track, track)]
    (out / "track.csv").write_text("\n".join(lines) + "\n")
    (out / "calibration.yaml").write_text(CALIBRATION_YAML)
    return dict(video=video, track=out / "track.csv", calibration=out / "calibration.yaml", demo=demo)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="folder to write video.avi, track.csv and calibration.yaml into")
    p.add_argument("--task", default="pick_and_place", choices=("pick_and_place", "peg_in_hole", "screw"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-hand", action="store_true", help="render the table and the object only")
    args = p.parse_args(argv)
    paths = render_recording(args.out, args.task, args.seed, hand=not args.no_hand)
    print(f"wrote {paths['video']}, {paths['track']}, {paths['calibration']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
