"""The video front end (frontend/video, apps.extract, apps.reproduce --video).

The conversion and the alignment are checked against values derived by hand, without
MediaPipe; the tests that run the real model (MediaPipe Hands on frames rendered here with
OpenCV) skip with a reason when the [video] extra is not installed.
"""

import json
import subprocess
import sys
from collections import namedtuple
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from interruptible import take_ctrl_c

from classification.schema import CHANNELS, HAND_CHANNELS, DemonstrationError
from frontend.video import extra_available
from frontend.video.align import latest_sample_indices, parse_object_track, sample_track
from frontend.video.calibration import EXAMPLE_CALIBRATION, CameraIntrinsics, load_video_calibration
from frontend.video.landmarks import (back_project, camera_points_from_depth, camera_points_from_hand_model,
                                      depth_at, hand_centre_from_hand_model, hand_channels,
                                      observation_from_result)

ROOT = Path(__file__).resolve().parents[1]
needs_extra = pytest.mark.skipif(not extra_available(), reason="the [video] extra (OpenCV, MediaPipe) cannot be "
                                                               "imported: pip install -e '.[video]'")

# A 640 x 480 camera with f = 500 px and the principal point at the image centre.
K = CameraIntrinsics(width=640, height=480, fx=500.0, fy=500.0, cx=319.5, cy=239.5)
# The camera 0.4 m above (0.1, 0.2) on the table, looking down, turned 90 degrees about the
# vertical: R_TC = Rz(90) Rx(180) = [[0, 1, 0], [1, 0, 0], [0, 0, -1]], so by hand
# p_T = (y_C + 0.1, x_C + 0.2, 0.4 - z_C); the demonstration's default camera D (0.4 m
# above T's origin, looking down: x_D = x_T, y_D = -y_T, z_D = 0.4 - z_T) then gives
# p_D = (y_C + 0.1, -x_C - 0.2, z_C).
CALIBRATION_YAML = """
intrinsics: {width: 640, height: 480, fx: 500.0, fy: 500.0, cx: 319.5, cy: 239.5}
X_TC:
  translation: [0.1, 0.2, 0.4]
  rotation: !Rpy { deg: [180.0, 0.0, 90.0] }
"""


def p_D_by_hand(p_C):
    p_C = np.asarray(p_C, float)
    return np.stack([p_C[:, 1] + 0.1, -p_C[:, 0] - 0.2, p_C[:, 2]], axis=1)


# Nine landmarks in the camera frame (m), 2-4 cm apart; then 12 more for the other fingers.
P_C = np.array([[0.06, -0.03, 0.30], [0.04, -0.02, 0.29], [0.03, 0.00, 0.28], [0.02, 0.02, 0.28],
                [0.01, 0.04, 0.27], [0.08, 0.01, 0.29], [0.09, 0.03, 0.28], [0.10, 0.05, 0.27],
                [0.11, 0.07, 0.26]])
P_C_ALL = np.concatenate([P_C, P_C[5:] + [0.02, 0.0, 0.005], P_C[5:] + [0.04, -0.005, 0.01],
                          P_C[5:] + [0.06, -0.01, 0.015]])


def normalised(p_C):
    """MediaPipe's image landmarks of camera points: u = fx x / z + cx, x_n = (u + 1/2) / W."""
    u = K.fx * p_C[:, 0] / p_C[:, 2] + K.cx
    v = K.fy * p_C[:, 1] / p_C[:, 2] + K.cy
    return np.stack([(u + 0.5) / K.width, (v + 0.5) / K.height, np.zeros(len(p_C))], axis=1)


# Result types of our own, shaped like mediapipe.solutions.hands' result.
@dataclass
class Point:
    x: float
    y: float
    z: float


@dataclass
class LandmarkList:
    landmark: list


Result = namedtuple("Result", "multi_hand_landmarks multi_hand_world_landmarks multi_handedness")


def result_of(image, world):
    def as_list(a):
        return LandmarkList([Point(*row) for row in a])
    return Result([as_list(image)], [as_list(world)], None)


def test_the_wrist_by_hand():
    """One landmark through every step, each value worked out on paper."""
    # p_C = (0.06, -0.03, 0.30): u = 500 * 0.2 + 319.5 = 419.5 px, v = 500 * -0.1 + 239.5
    # = 189.5 px, i.e. x_n = 420 / 640 = 0.65625, y_n = 190 / 480.
    obs = observation_from_result(result_of([[0.65625, 190 / 480, 0.0]] * 21, np.zeros((21, 3))))
    depth = np.zeros((480, 640))
    depth[187:192, 417:422] = 0.30            # the 5 x 5 window around pixel (419, 189)
    p_C = camera_points_from_depth(obs, depth, K, window=5)[0]
    np.testing.assert_allclose(p_C, [0.06, -0.03, 0.30], atol=1e-12)
    cal = load_video_calibration(data=CALIBRATION_YAML)
    channels = hand_channels(np.tile(p_C, (9, 1)), cal.X_TC_matrix(), cal.X_DT_matrix())
    # p_T = (-0.03 + 0.1, 0.06 + 0.2, 0.4 - 0.3) = (0.07, 0.26, 0.10); p_D = (0.07, -0.26, 0.30)
    np.testing.assert_allclose(channels[:3], [0.07, -0.26, 0.30], atol=1e-12)


def test_depth_images_give_table_frame_metres():
    obs = observation_from_result(result_of(normalised(P_C_ALL), P_C_ALL - P_C_ALL.mean(axis=0)))
    depth = np.zeros((480, 640))
    for p, (x, y, _) in zip(P_C, normalised(P_C)):
        col, row = int(round(x * 640 - 0.5)), int(round(y * 480 - 0.5))
        depth[row - 1:row + 2, col - 1:col + 2] = p[2]   # 3 x 3: windows do not overlap
    p_C = camera_points_from_depth(obs, depth, K, window=3)
    np.testing.assert_allclose(p_C, P_C, atol=1e-12)
    cal = load_video_calibration(data=CALIBRATION_YAML)
    np.testing.assert_allclose(hand_channels(p_C, cal.X_TC_matrix(), cal.X_DT_matrix()).reshape(9, 3),
                               p_D_by_hand(P_C), atol=1e-12)


def test_without_depth_the_hand_model_fixes_the_distance():
    """World landmarks consistent with the image: the fitted centre is the one they were
    made around, and every landmark lands where it was."""
    centre = P_C_ALL.mean(axis=0)
    obs = observation_from_result(result_of(normalised(P_C_ALL), P_C_ALL - centre))
    np.testing.assert_allclose(hand_centre_from_hand_model(obs, K), centre, atol=1e-12)
    p_C = camera_points_from_hand_model(obs, K)
    np.testing.assert_allclose(p_C, P_C, atol=1e-12)
    cal = load_video_calibration(data=CALIBRATION_YAML)
    np.testing.assert_allclose(hand_channels(p_C, cal.X_TC_matrix(), cal.X_DT_matrix()).reshape(9, 3),
                               p_D_by_hand(P_C), atol=1e-12)
    # a hand model twice as large reads as a hand twice as far away
    big = observation_from_result(result_of(normalised(P_C_ALL), 2.0 * (P_C_ALL - centre)))
    np.testing.assert_allclose(hand_centre_from_hand_model(big, K), 2.0 * centre, atol=1e-12)


def test_depth_windows_take_the_median_of_valid_returns():
    depth = np.zeros((10, 10))
    depth[4:7, 4:7] = [[0.5, 0.0, 0.5], [0.5, 0.52, np.nan], [0.0, 0.5, 9.0]]
    got = depth_at(depth, np.array([[5.0, 5.0], [5.4, 4.6], [1.0, 1.0], [-3.0, 5.0], [np.nan, 1.0]]), 3)
    # valid: 0.5 x 5, 0.52, 9.0 -> median 0.5; (5.4, 4.6) rounds to the same pixel
    np.testing.assert_allclose(got[:2], [0.5, 0.5])
    assert np.isnan(got[2:]).all()   # no return there; outside the image; no pixel


def test_no_hand_and_malformed_results():
    assert observation_from_result(Result(None, None, None)) is None
    assert observation_from_result(Result([], [], [])) is None
    with pytest.raises(ValueError, match="20 points"):
        observation_from_result(result_of(np.zeros((20, 3)), np.zeros((20, 3))))
    obs = observation_from_result(Result([LandmarkList([Point(0.5, 0.5, 0)] * 21)], None, None))
    with pytest.raises(ValueError, match="depth image"):
        camera_points_from_hand_model(obs, K)


def test_back_projection_inverts_the_pinhole():
    p = back_project(np.array([[319.5, 239.5], [819.5, 239.5]]), np.array([2.0, 1.0]), K)
    np.testing.assert_allclose(p, [[0.0, 0.0, 2.0], [1.0, 0.0, 1.0]])   # (819.5 - 319.5) / 500 = 1


@needs_extra
def test_mediapipe_protobuf_results_convert_the_same():
    """MediaPipe's own landmark types (landmark_pb2), built by hand."""
    from mediapipe.framework.formats import landmark_pb2

    def proto(a, kind):
        out = kind()
        for x, y, z in a:
            p = out.landmark.add()
            p.x, p.y, p.z = x, y, z
        return out
    centre = P_C_ALL.mean(axis=0)
    result = Result([proto(normalised(P_C_ALL), landmark_pb2.NormalizedLandmarkList)],
                    [proto(P_C_ALL - centre, landmark_pb2.LandmarkList)], None)
    p_C = camera_points_from_hand_model(observation_from_result(result), K)
    np.testing.assert_allclose(p_C, P_C, atol=2e-6)   # protobuf stores float32


# ---------------------------------------------------------------------------------------
# calibration


def test_the_example_calibration_loads_and_bad_fields_are_named():
    cal = load_video_calibration(EXAMPLE_CALIBRATION)
    assert (cal.intrinsics.width, cal.intrinsics.height) == (1280, 720)
    M = cal.X_TC_matrix().GetAsMatrix4()
    np.testing.assert_allclose(M[:3, 3], [0, 0, 0.4])
    np.testing.assert_allclose(M[:3, 2], [0, 0, -1], atol=1e-12)   # looking down
    for text, field in (("intrinsics: {fx: 0.0}", "intrinsics.fx"), ("depth_window: 4", "depth_window"),
                        ("X_TC: {translation: [1, 2]}", "X_TC"), ("clock_offset: .nan", "clock_offset"),
                        ("detector: {model_complexity: 2}", "model_complexity"), ("fps: 30", "fps")):
        with pytest.raises(ValueError, match=field):
            load_video_calibration(data=text)


# ---------------------------------------------------------------------------------------
# alignment


def _track_text(t, rows):
    lines = ["t,obj_x,obj_y,obj_z,obj_qw,obj_qx,obj_qy,obj_qz"]
    lines += [",".join([repr(float(ti))] + [str(v) for v in r]) for ti, r in zip(t, rows)]
    return "\n".join(lines) + "\n"


def test_a_120_hz_track_is_sampled_at_jittered_30_hz_images():
    """The latest sample at or before each image: by hand, sample k is at 0.003 + k / 120 s, so
    image time t takes k = floor((t - 0.003) * 120)."""
    rng = np.random.default_rng(7)
    t_track = 0.003 + np.arange(600) / 120.0
    rows = [[0.01 * k, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0] for k in range(600)]   # obj_x = index (cm)
    track = parse_object_track(_track_text(t_track, rows))
    t_img = np.arange(140) / 30.0 + 0.01 + rng.uniform(-0.002, 0.002, 140)
    values, inside = sample_track(track, t_img)
    assert inside.all()
    np.testing.assert_array_equal(np.round(values[:, 0] * 100), np.floor((t_img - 0.003) * 120.0))
    # on a sample: that sample; a microsecond before: the one before it
    assert latest_sample_indices(t_track, [t_track[10], t_track[10] - 1e-6]).tolist() == [10, 9]
    # the clock offset moves the images along the track's clock: +0.5 s is 60 samples later
    shifted, _ = sample_track(track, t_img[:40], clock_offset=0.5)
    np.testing.assert_array_equal(np.round(shifted[:, 0] * 100), np.floor((t_img[:40] + 0.5 - 0.003) * 120.0))
    # before the first sample, or more than one period after the last: outside
    _, inside = sample_track(track, [0.0, t_track[-1] + 0.5 / 120, t_track[-1] + 2 / 120])
    assert inside.tolist() == [False, True, False]


def test_track_files_lost_samples_and_errors():
    t = np.arange(6) / 120.0
    rows = [[0.1 * k, 0.0, 0.05, 1.0, 0.0, 0.0, 0.0] for k in range(6)]
    text = _track_text(t, rows).splitlines()
    text[3] = f"{float(t[2])!r},,,,,,,"                      # the tracker lost the object
    track = parse_object_track("\n".join(text))
    assert track.n_lost == 1 and len(track.t) == 5
    values, _ = sample_track(track, [t[2] + 0.001])
    assert values[0, 0] == pytest.approx(0.1)       # the held pose of sample 1
    for change, where in ((lambda L: L.__setitem__(3, f"{float(t[2])!r},1,,0,1,0,0,0"), "line 4, column 'obj_y'"),
                          (lambda L: L.__setitem__(3, L[2]), "line 4, column 't'"),
                          (lambda L: L.__setitem__(0, L[0].replace("obj_qz", "obj_qq")), "column 'obj_qq'"),
                          (lambda L: L.__setitem__(0, L[0].replace(",obj_qz", "")), "line 1"),
                          (lambda L: L.__setitem__(2, L[2].replace("1.0", "inf")), "line 3"),
                          (lambda L: L.__setitem__(2, ",".join(L[2].split(",")[:4] + ["0"] * 4)), "line 3")):
        lines = _track_text(t, rows).splitlines()
        change(lines)
        with pytest.raises(DemonstrationError) as e:
            parse_object_track("\n".join(lines), file="m.csv")
        assert where in str(e.value)


# ---------------------------------------------------------------------------------------
# the real model


def _write_video(path, frames, fps=30.0):
    import cv2
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    return path


def _track_file(path, t_end):
    t = np.arange(-0.01, t_end + 0.02, 1 / 120.0)
    path.write_text(_track_text(t, [[0.0, 0.0, 0.02, 1.0, 0.0, 0.0, 0.0]] * len(t)))
    return path


@needs_extra
def test_a_video_without_a_hand_is_a_clear_error(tmp_path):
    """Frames rendered here (a table, a box, a moving disc): the real model runs on each and
    finds no hand; the app says so in one line, exit 2, and writes nothing."""
    import cv2

    frames = []
    for i in range(12):
        f = np.full((480, 640, 3), (60, 90, 120), np.uint8)
        cv2.rectangle(f, (200, 150), (260, 210), (170, 170, 170), -1)
        cv2.circle(f, (300 + 10 * i, 300), 30, (40, 40, 200), -1)
        frames.append(f)
    video = _write_video(tmp_path / "nohand.avi", frames)
    track = _track_file(tmp_path / "track.csv", 12 / 30)
    cal = tmp_path / "cal.yaml"
    cal.write_text(CALIBRATION_YAML)
    out = tmp_path / "out" / "demo.csv"
    proc = subprocess.run([sys.executable, "-m", "apps.extract", str(video), "--object-track", str(track),
                           "--camera-calibration", str(cal), "--out", str(out), "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    assert errors == [f"error: {video}: no hand detected in any of the 12 frames "
                      "(MediaPipe Hands found none; is the hand in view?)"], proc.stderr
    assert not out.parent.exists()
    # the library's own error type
    from frontend.video.align import read_object_track
    from frontend.video.extract import NoHandDetected, extract, open_inputs
    c = load_video_calibration(cal)
    with pytest.raises(NoHandDetected):
        extract(open_inputs(video, c), read_object_track(track), c)


def test_a_missing_extra_exits_2_with_the_install_command(tmp_path):
    """Imports of cv2 and mediapipe made to fail in a subprocess."""
    track = _track_file(tmp_path / "track.csv", 1.0)
    video = tmp_path / "v.avi"
    video.write_bytes(b"not checked: the extra is missing")
    code = ("import sys; sys.modules['cv2'] = None; sys.modules['mediapipe'] = None; "
            "from apps.extract import main; sys.exit(main(sys.argv[1:]))")
    for argv in ([str(video), "--object-track", str(track), "--out", str(tmp_path / "d.csv")],):
        proc = subprocess.run([sys.executable, "-c", code] + argv, cwd=ROOT, capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: the video front end needs OpenCV and MediaPipe, which cannot be imported")
        assert "pip install -e '.[video]'" in lines[0]
    assert not (tmp_path / "d.csv").exists()
    # apps.reproduce --video says the same
    code_r = code.replace("apps.extract", "apps.reproduce")
    proc = subprocess.run([sys.executable, "-c", code_r, "--video", str(video), "--object-track", str(track),
                           "--plan-only", "--no-meshcat"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "pip install -e '.[video]'" in proc.stderr


@needs_extra
def test_a_rendered_recording_goes_to_the_robot(tmp_path, capsys):
    """A drawn hand moving as a synthetic pick-and-place demonstration's hand, and that
    demonstration's object as a 120 Hz track: apps.extract writes a valid demonstration whose
    object channels are the track's, apps.classify predict and apps.reproduce accept it, and
    reproduce --video runs the same chain in one command."""
    from apps import classify, extract, reproduce
    from classification.io_csv_npz import read_csv
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0)
    out, summary = tmp_path / "demo.csv", tmp_path / "extract.json"
    assert extract.main([str(r["video"]), "--object-track", str(r["track"]), "--camera-calibration", str(r["calibration"]),
                         "--out", str(out), "--json", str(summary), "--quiet"]) == 0
    s = json.loads(summary.read_text())
    demo = read_csv(out)
    assert demo.n_frames == s["frames_in_demonstration"] == s["frames"]
    assert s["detection_share"] > 0.9 and s["frame_ms_mean"] > 0 and s["timestamps"] == "container"
    np.testing.assert_allclose(np.diff(demo.t), 1 / 30.0, atol=1e-6)   # the container's 30 Hz
    # the object channels are the track at the latest sample before each frame (within a sample
    # period of the synthetic demonstration's motion, 2 mm)
    truth = r["demo"]
    i_obj = len(HAND_CHANNELS)
    for j in range(3):
        np.testing.assert_allclose(demo.values[:, i_obj + j], np.interp(demo.t, truth.t, truth.values[:, i_obj + j]),
                                   atol=2e-3)
    # the drawn wrist is where the synthetic wrist is: within a centimetre across the image
    # (MediaPipe's wrist on a flat drawing), within 3 cm in depth (its hand model's size)
    wrist = [CHANNELS.index(c) for c in ("wrist_x", "wrist_y", "wrist_z")]
    err = demo.values[:, wrist] - np.stack([np.interp(demo.t, truth.t, truth.values[:, j]) for j in wrist], 1)
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    assert rms[0] < 0.01 and rms[1] < 0.01 and rms[2] < 0.03, rms
    assert classify.main(["predict", str(out)]) == 0
    plan = tmp_path / "plan.json"
    assert reproduce.main([str(out), "--plan-only", "--task", "pick_and_place", "--json", str(plan)]) == 0
    one = tmp_path / "one.json"
    assert reproduce.main(["--video", str(r["video"]), "--object-track", str(r["track"]), "--camera-calibration",
                           str(r["calibration"]), "--plan-only", "--task", "pick_and_place",
                           "--json", str(one)]) == 0
    a, b = json.loads(plan.read_text()), json.loads(one.read_text())
    assert a["parameters"] == b["parameters"] and b["extraction"]["frames"] == s["frames"]
    assert b["file"] == str(r["video"])


@needs_extra
def test_depth_images_of_a_rendered_recording_give_the_drawn_depth(tmp_path):
    """The depth path end to end: the renderer paints the flat drawn hand at the mean
    depth of the synthetic wrist and index knuckle (0.2 m further than in D: its camera is
    0.60 m up, D's 0.40 m); the extracted wrist lies on that plane within 5 mm."""
    from frontend.video.align import read_object_track
    from frontend.video.extract import extract, open_inputs
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0, max_frames=45, depth=True)
    cal = load_video_calibration(r["calibration"])
    got = extract(open_inputs(r["video"], cal, depth=r["depth"]), read_object_track(r["track"]), cal)
    assert got.depth and got.detected.mean() > 0.9
    demo, truth = got.demonstration, r["demo"]
    wrist_z, knuckle_z = (np.interp(demo.t, truth.t, truth.values[:, CHANNELS.index(c)])
                          for c in ("wrist_z", "index_mcp_z"))
    plane = 0.5 * (wrist_z + knuckle_z)
    np.testing.assert_allclose(demo.channel("wrist_z")[got.detected], plane[got.detected], atol=5e-3)


@needs_extra
def test_ctrl_c_during_extraction_exits_130_and_writes_nothing(tmp_path):
    """A real SIGINT while the frames are processed (the progress bar is showing)."""
    import os
    import signal
    import time

    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0)
    out = tmp_path / "out" / "demo.csv"
    p = subprocess.Popen([sys.executable, "-m", "apps.extract", str(r["video"]), "--object-track", str(r["track"]),
                          "--camera-calibration", str(r["calibration"]), "--out", str(out), "--json", str(tmp_path / "s.json")],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=take_ctrl_c)
    t0, seen = time.monotonic(), ""
    while "frames:" not in seen and time.monotonic() - t0 < 120:
        seen += os.read(p.stderr.fileno(), 4096).decode(errors="replace")
    assert "frames:" in seen, seen
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "interrupted" in err
    assert not out.parent.exists() and not (tmp_path / "s.json").exists()


@needs_extra
def test_sidecar_timestamps_and_the_clock_offset(tmp_path):
    """Timestamps from a sidecar file, 10.5 s plus 4 ms late on the video's clock, with
    clock_offset -10.5 s: frame k is at k/30 + 0.004 s on the track's clock, between the
    renderer's samples at k/30 (index 4k + 1: the track starts at -1/120 s) and k/30 + 1/120,
    so it takes sample 4k + 1. Without the offset the track has ended long before."""
    from frontend.video.align import read_object_track
    from frontend.video.extract import extract, open_inputs
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0, max_frames=30)
    track = read_object_track(r["track"])
    cal = load_video_calibration(r["calibration"])
    base = extract(open_inputs(r["video"], cal), track, cal)
    sidecar = tmp_path / "t.txt"
    sidecar.write_text("t\n" + "\n".join(repr(k / 30.0 + 10.504) for k in range(30)) + "\n")
    late = load_video_calibration(data=Path(r["calibration"]).read_text().replace("clock_offset: 0.0",
                                                                                  "clock_offset: -10.5"))
    got = extract(open_inputs(r["video"], late, timestamps=sidecar), track, late)
    assert got.timestamps == "sidecar" and base.timestamps == "container"
    np.testing.assert_allclose(got.demonstration.t, np.arange(30) / 30.0, atol=1e-9)
    n_hand = len(HAND_CHANNELS)
    np.testing.assert_array_equal(got.demonstration.values[:, :n_hand], base.demonstration.values[:, :n_hand])
    q = track.values[4 * np.arange(30) + 1]
    q[:, 3:] /= np.linalg.norm(q[:, 3:], axis=1, keepdims=True)
    np.testing.assert_allclose(got.demonstration.values[:, n_hand:], q, atol=1e-12)
    with pytest.raises(ValueError, match="no frame lies within the object track"):
        extract(open_inputs(r["video"], cal, timestamps=sidecar), track, cal)
