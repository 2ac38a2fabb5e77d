"""Camera calibration (apps.calibrate, frontend/video/charuco.py), lens distortion in the
extraction, the estimated clock offset and --camera (issue 25).

Board views are rendered here from a seed with known intrinsics, distortion and poses
(tools/render_board_views.py: inverse mapping with cv2.remap); the expectations come from
that truth and from the distortion model written out below, not from the code under test.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from frontend.video import extra_available
from frontend.video.calibration import CameraIntrinsics, load_video_calibration
from frontend.video.landmarks import undistort_pixels

ROOT = Path(__file__).resolve().parents[1]
needs_extra = pytest.mark.skipif(not extra_available(), reason="the [video] extra (OpenCV, MediaPipe) cannot be "
                                                               "imported: pip install -e '.[video]'")
BOARD = ["--board", "9x6", "--square", "0.025", "--marker", "0.018", "--dictionary", "DICT_4X4_50"]


def distort(x, y, k1, k2, p1, p2, k3=0.0):
    """OpenCV's model (its documentation, 'Camera Calibration and 3D Reconstruction'), by hand."""
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    return (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y)


def test_undistortion_moves_a_distorted_point_back_to_its_pinhole_position():
    coeffs = [-0.28, 0.09, 0.0012, -0.0007, -0.01]
    K = CameraIntrinsics(width=1280, height=720, fx=900.0, fy=905.0, cx=641.0, cy=358.0, distortion=coeffs)
    # pinhole pixels across the image, the corners included
    uv = np.array([[641.0, 358.0], [1000.0, 500.0], [10.0, 15.0], [1270.0, 700.0], [300.0, 650.0]])
    x, y = (uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy
    xd, yd = distort(x, y, *coeffs)
    seen = np.stack([K.fx * xd + K.cx, K.fy * yd + K.cy], axis=1)
    assert np.abs(seen - uv).max() > 50                     # the lens moves the corners by tens of px
    np.testing.assert_allclose(undistort_pixels(seen, K), uv, atol=1e-6)
    # no distortion: unchanged
    plain = CameraIntrinsics(width=1280, height=720, fx=900.0, fy=905.0, cx=641.0, cy=358.0)
    np.testing.assert_array_equal(undistort_pixels(seen, plain), seen)


def test_the_hand_model_sees_through_the_lens():
    """Landmarks seen through a distorting lens are put where they are in space."""
    from test_video import P_C_ALL, Point, LandmarkList, Result  # noqa: F401  (the same hand)
    from frontend.video.landmarks import camera_points_from_hand_model, observation_from_result
    coeffs = [-0.2, 0.05, 0.001, 0.0005]
    K = CameraIntrinsics(width=640, height=480, fx=500.0, fy=500.0, cx=319.5, cy=239.5, distortion=coeffs)
    x, y = P_C_ALL[:, 0] / P_C_ALL[:, 2], P_C_ALL[:, 1] / P_C_ALL[:, 2]
    xd, yd = distort(x, y, *coeffs)
    image = np.stack([(K.fx * xd + K.cx + 0.5) / K.width, (K.fy * yd + K.cy + 0.5) / K.height,
                      np.zeros(len(x))], axis=1)
    world = P_C_ALL - P_C_ALL.mean(axis=0)
    result = Result([LandmarkList([Point(*r) for r in image])], [LandmarkList([Point(*r) for r in world])], None)
    p_C = camera_points_from_hand_model(observation_from_result(result), K)
    np.testing.assert_allclose(p_C, P_C_ALL[:9], atol=1e-9)


# ---------------------------------------------------------------------------------------
# calibration on rendered boards


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    from frontend.video.charuco import BoardSpec
    from tools.render_board_views import Camera, render_views
    folder = tmp_path_factory.mktemp("board")
    camera = Camera()      # 640 x 480, fx 520, fy 515, (322, 236), k1 -0.12, k2 0.05, p1 0.001, p2 -0.0008
    paths, poses = render_views(folder, BoardSpec(9, 6, 0.025, 0.018, "DICT_4X4_50"), seed=3, n_views=10,
                                camera=camera)
    return paths, poses, camera


def _calibrate(argv):
    return subprocess.run([sys.executable, "-m", "apps.calibrate"] + [str(a) for a in argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


@needs_extra
def test_calibration_round_trip_on_rendered_boards(views, tmp_path):
    import cv2
    paths, poses, camera = views
    out, plot, summary = tmp_path / "cal.yaml", tmp_path / "plot.png", tmp_path / "s.json"
    proc = _calibrate(paths + BOARD + ["--out", out, "--plot", plot, "--json", summary])
    assert proc.returncode == 0, proc.stderr
    cal = load_video_calibration(out)                  # the file apps.extract reads
    k = cal.intrinsics
    for got, want in ((k.fx, camera.fx), (k.fy, camera.fy), (k.cx, camera.cx), (k.cy, camera.cy)):
        assert abs(got - want) < 0.01 * want, (got, want)
    assert (k.width, k.height) == (640, 480) and len(k.distortion) == 5
    assert abs(k.distortion[0] - camera.distortion[0]) < 0.02
    assert cal.reprojection_error_px < 0.5
    # the table view (the first) shows the board, whose upright frame U (x_B, -y_B, -z_B) is T:
    # X_TC = X_UB X_BC with X_BC the inverse of the rendered X_CB
    X_UB = np.diag([1.0, -1.0, -1.0, 1.0])
    truth = X_UB @ np.linalg.inv(poses[0])
    got = cal.X_TC_matrix().GetAsMatrix4()
    assert np.linalg.norm(got[:3, 3] - truth[:3, 3]) < 0.003
    R = got[:3, :3].T @ truth[:3, :3]
    assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 0.5
    assert truth[2, 3] > 0.3 and got[2, 2] < -0.9          # above the table, looking down
    s = json.loads(summary.read_text())
    assert s["views"] == 10 and s["reprojection_error_px"] == pytest.approx(cal.reprojection_error_px)
    picture = cv2.imread(str(plot))
    assert picture is not None and picture.shape == (480, 640, 3)
    # the plot's green (detected) and red (reprojected) marks are drawn onto a grey rendering
    b, g, r = (picture[..., i].astype(int) for i in range(3))
    assert ((g > 150) & (r < 80) & (b < 80)).sum() > 200 and ((r > 200) & (g < 80)).sum() > 100
    # a board pose offset in the table frame: 0.1 m along x_T and turned 90 degrees about z_T
    moved = tmp_path / "moved.yaml"
    assert _calibrate(paths + BOARD + ["--out", moved, "--board-pose", "0.1", "0", "0", "0", "0", "90"]).returncode == 0
    X_TU = np.array([[0.0, -1, 0, 0.1], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(load_video_calibration(moved).X_TC_matrix().GetAsMatrix4(), X_TU @ got, atol=1e-9)


@needs_extra
def test_a_board_spec_that_does_not_match_is_refused_naming_the_image(views, tmp_path):
    paths, _, _ = views
    out = tmp_path / "out" / "cal.yaml"
    for spec, says in ((["--board", "7x5", "--square", "0.025", "--marker", "0.018"], "does not match"),
                       (BOARD[:6] + ["--dictionary", "DICT_5X5_50"], "no marker of DICT_5X5_50")):
        proc = _calibrate(paths + spec + ["--out", out])
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert lines[0].startswith(f"error: {paths[0]}:") and says in lines[0]
    assert not out.parent.exists()


@needs_extra
def test_a_blurred_view_and_too_few_corners_are_refused(views, tmp_path):
    import cv2
    paths, _, _ = views
    blurred = tmp_path / "blurred.png"
    kernel = np.zeros((5, 5), np.float32)
    kernel[2, :] = 1 / 5                                   # the camera moved 5 px sideways
    cv2.imwrite(str(blurred), cv2.filter2D(cv2.imread(str(paths[4]), 0), -1, kernel))
    out = tmp_path / "cal.yaml"
    proc = _calibrate(paths[:4] + [blurred] + paths[5:] + BOARD + ["--out", out])
    assert proc.returncode == 2 and proc.stderr.startswith(f"error: {blurred}: blurred"), proc.stderr
    cropped = tmp_path / "cropped.png"                     # the board mostly out of view
    image = cv2.imread(str(paths[1]), 0)
    image[:, 250:] = 110
    cv2.imwrite(str(cropped), image)
    proc = _calibrate([cropped] + paths[2:] + BOARD + ["--out", out])
    assert proc.returncode == 2 and proc.stderr.startswith(f"error: {cropped}:") and "at least 12" in proc.stderr
    assert not out.exists()


# ---------------------------------------------------------------------------------------
# the clock offset and --camera on rendered recordings


def _shifted_track(src, dst, shift):
    """The track with every time moved by ``shift`` s: t_track = t_video + shift."""
    lines = Path(src).read_text().splitlines()
    out = [lines[0]] + [",".join([repr(float(ln.split(",")[0]) + shift)] + ln.split(",")[1:]) for ln in lines[1:]]
    Path(dst).write_text("\n".join(out) + "\n")
    return dst


@needs_extra
def test_the_clock_offset_is_estimated_on_a_shifted_recording(tmp_path):
    """A rendered pick-and-place recording whose track is shifted by 0.37 s: the estimate is
    within one frame (1/30 s), in the summary, and the object channels are the track's latest
    sample at or before t_video + estimate. An unrelated object motion is refused."""
    from apps import extract
    from classification.io_csv_npz import read_csv
    from frontend.video.align import read_object_track
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0)
    track = _shifted_track(r["track"], tmp_path / "shifted.csv", 0.37)
    out, summary = tmp_path / "demo.csv", tmp_path / "s.json"
    assert extract.main([str(r["video"]), "--object-track", str(track), "--camera-calibration", str(r["calibration"]),
                         "--estimate-offset", "--out", str(out), "--json", str(summary), "--quiet"]) == 0
    s = json.loads(summary.read_text())
    est = s["clock_offset_estimate"]
    assert s["clock_offset_source"] == "estimated" and abs(est["offset_s"] - 0.37) < 1 / 30.0, est
    assert est["correlation"] >= 0.6 and est["margin"] >= 0.2
    demo, t = read_csv(out), read_object_track(track)
    k = np.floor((np.arange(demo.n_frames) / 30.0 + s["clock_offset_s"] - t.t[0]) * 120.0 + 1e-9).astype(int)
    np.testing.assert_allclose(demo.channel("obj_x"), t.values[k, 0], atol=1e-12)
    # against an object that moves on its own (a seeded random walk) the wrist does not correlate:
    # refused, one line, nothing written (the first 90 frames, 3 s)
    walk = np.cumsum(np.random.default_rng(1).normal(0, 0.002, (len(t.t), 3)), axis=0)
    bad = tmp_path / "walk.csv"
    rows = Path(track).read_text().splitlines()
    bad.write_text("\n".join([rows[0]] + [",".join([ln.split(",")[0]] + [repr(float(v)) for v in w] + ln.split(",")[4:])
                                         for ln, w in zip(rows[1:], walk)]) + "\n")
    proc = subprocess.run([sys.executable, "-m", "apps.extract", str(r["video"]), "--object-track", str(bad),
                           "--camera-calibration", str(r["calibration"]), "--estimate-offset", "--quiet", "--frames", "90",
                           "--out", str(tmp_path / "no" / "d.csv")], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2 and "do not correlate" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "no").exists()


@needs_extra
def test_camera_on_a_file_read_as_a_stream_gives_the_files_demonstration(tmp_path):
    """--camera with a video file: OpenCV opens it as a stream (the same path as a camera's
    index: no frame count, the capture kept open from its first frame); the demonstration is
    the one the file path gives, byte for byte. A live camera cannot be tested here."""
    from apps import extract
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0, max_frames=30)
    common = ["--object-track", str(r["track"]), "--camera-calibration", str(r["calibration"]), "--quiet"]
    a, b = tmp_path / "file.csv", tmp_path / "stream.csv"
    assert extract.main([str(r["video"])] + common + ["--out", str(a)]) == 0
    assert extract.main(["--camera", str(r["video"])] + common + ["--out", str(b), "--json", str(tmp_path / "s.json")]) == 0
    assert a.read_text() == b.read_text()
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["frames"] == 30 and s["timestamps"] == "container" and s["video"] == f"camera {r['video']}"
    c = tmp_path / "first.csv"
    assert extract.main(["--camera", str(r["video"]), "--frames", "12"] + common + ["--out", str(c)]) == 0
    assert len(c.read_text().splitlines()) == 13            # a header and the first 12 frames
    assert c.read_text().splitlines()[1:] == a.read_text().splitlines()[1:13]


@needs_extra
def test_views_from_a_video(views, tmp_path):
    """The rendered views as the frames of a video (MJPG): --video takes every --every-th
    frame, names the views by frame, and calibrates as from the images."""
    import cv2
    paths, _, camera = views
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (camera.width, camera.height))
    for p in paths:
        for _ in range(2):                                # every view twice: --every 2 takes each once
            writer.write(cv2.imread(str(p)))
    writer.release()
    out, summary = tmp_path / "cal.yaml", tmp_path / "s.json"
    proc = _calibrate(["--video", video, "--every", "2"] + BOARD + ["--out", out, "--json", summary])
    assert proc.returncode == 0, proc.stderr
    s = json.loads(summary.read_text())
    assert s["views"] == 10 and s["table_view"] == f"{video}, frame 0"
    assert f"{video}, frame 18" in s["view_reprojection_error_px"]
    k = load_video_calibration(out).intrinsics
    assert abs(k.fx - camera.fx) < 0.01 * camera.fx and abs(k.cy - camera.cy) < 0.01 * camera.cy
