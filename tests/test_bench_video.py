"""apps.bench_video on the real footage in ../shared/media/ (issue 25): skipped, with the
reason, where the file is absent (it is never copied into the project)."""

import json

import pytest

from apps.bench_video import SHARED_VIDEO
from frontend.video import extra_available

pytestmark = [
    pytest.mark.skipif(not extra_available(), reason="the [video] extra (OpenCV, MediaPipe) cannot be imported: "
                                                     "pip install -e '.[video]'"),
    pytest.mark.skipif(not SHARED_VIDEO.is_file(), reason=f"the real footage {SHARED_VIDEO} is absent (it lives "
                                                          "outside the project, see docs/video.md)"),
]


def test_real_footage_a_hand_in_every_frame_and_of_one_size(tmp_path):
    """The first 90 frames (3 s) of a person's open hand at 1280 x 720: MediaPipe finds it in
    each, and the wrist-to-index-knuckle distance is an adult's (7-12 cm; 9.2 cm median over
    the whole video) and steady (interquartile range under 15 % of the median)."""
    from apps import bench_video
    out = tmp_path / "b.json"
    assert bench_video.main(["--frames", "90", "--json", str(out)]) == 0
    s = json.loads(out.read_text())
    assert s["frames"] == 90 and (s["width"], s["height"]) == (1280, 720)
    assert s["detection_share"] == 1.0
    assert 0.07 < s["hand_size_m_median"] < 0.12 and s["hand_size_spread"] < 0.15
    assert s["frame_ms_mean"] > 0 and s["detect_ms_mean"] <= s["frame_ms_mean"]
