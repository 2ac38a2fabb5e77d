"""apps.reproduce --video --estimate-offset: a recording whose camera and motion-capture
clocks differ goes to the robot in one command, no offset written by hand."""

import json
from pathlib import Path

import pytest

from frontend.video import extra_available

needs_extra = pytest.mark.skipif(not extra_available(), reason="the [video] extra (OpenCV, MediaPipe) cannot be "
                                                               "imported: pip install -e '.[video]'")
SHIFT_S = 0.37      # t_track = t_video + SHIFT_S
FRAME_S = 1 / 30.0  # the rendered recording's frame period


def _shifted_track(src, dst, shift):
    """The track with every time moved by ``shift`` s."""
    lines = Path(src).read_text().splitlines()
    rows = [",".join([repr(float(ln.split(",")[0]) + shift)] + ln.split(",")[1:]) for ln in lines[1:]]
    Path(dst).write_text("\n".join([lines[0]] + rows) + "\n")
    return dst


@needs_extra
def test_reproduce_video_estimates_the_offset_as_extract_does(tmp_path):
    """The estimate is within a frame of the shift, and the task's parameters are those that
    apps.reproduce takes from apps.extract --estimate-offset's demonstration; without the flag
    the calibration's offset (0 s) is used."""
    from apps import extract, reproduce
    from tools.render_hand_video import render_recording
    r = render_recording(tmp_path / "rec", "pick_and_place", seed=0)
    track = _shifted_track(r["track"], tmp_path / "shifted.csv", SHIFT_S)
    recording = ["--object-track", str(track), "--camera-calibration", str(r["calibration"])]
    demo = tmp_path / "demo.csv"
    assert extract.main([str(r["video"]), *recording, "--estimate-offset", "--out", str(demo), "--quiet"]) == 0
    two, one = tmp_path / "two.json", tmp_path / "one.json"
    assert reproduce.main([str(demo), "--plan-only", "--task", "pick_and_place", "--json", str(two)]) == 0
    assert reproduce.main(["--video", str(r["video"]), *recording, "--estimate-offset", "--plan-only",
                           "--task", "pick_and_place", "--json", str(one)]) == 0
    a, b = json.loads(two.read_text()), json.loads(one.read_text())
    x = b["extraction"]
    assert x["clock_offset_source"] == "estimated"
    assert abs(x["clock_offset_s"] - SHIFT_S) < FRAME_S, x["clock_offset_estimate"]
    assert a["parameters"] == b["parameters"]
    plain = tmp_path / "plain.json"
    assert reproduce.main(["--video", str(r["video"]), *recording, "--plan-only", "--task", "pick_and_place",
                           "--json", str(plain)]) == 0
    c = json.loads(plain.read_text())["extraction"]
    assert c["clock_offset_source"] == "calibration" and c["clock_offset_s"] == 0.0
