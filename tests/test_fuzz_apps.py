"""The fuzz harness (tests/fuzz_apps.py) in the test suite: every bad input of every app
we own is refused with exit status 2, one line naming the culprit, and nothing written.

About 240 inputs in well under a minute: validation rejects them before any work (a
case still running after the harness's watchdog counts as accepted nonsense).
"""

import os
from pathlib import Path

import pytest

import fuzz_apps

CASES = fuzz_apps.cases()
NO_VIDEO = pytest.mark.skip(reason="opens a video: the [video] extra (OpenCV, MediaPipe) cannot be imported")
PARAMS = [pytest.param(c, marks=NO_VIDEO) if c.needs_video and not fuzz_apps.have_video_extra() else c
          for c in CASES]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return fuzz_apps.make_inputs(tmp_path_factory.mktemp("fuzz") / "in")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("D2A_CACHE_DIR", str(tmp_path / "cache"))  # no default model trained in the repo


def test_every_app_has_cases():
    apps = {c.app for c in CASES}
    assert apps >= {"classify", "bench_dtw", "train_residual", "experiments", "step_response",
                    "track_trajectory", "show_scene", "bench_sim", "extract"}
    assert len(CASES) >= 200 and len({c.id() for c in CASES}) >= 150


@pytest.mark.parametrize("case", PARAMS, ids=[f"{i:03d}-{c.id()}" for i, c in enumerate(CASES)])
def test_bad_input_is_refused(case, inputs, tmp_path):
    r = fuzz_apps.run_case(case, inputs, tmp_path / "out")
    assert r["outcome"] == "ok", r


def test_the_harness_can_fail(inputs, tmp_path):
    """A good command is *not* 'ok' for the harness (it is accepted), and a wrong culprit
    is a bad message: the classification has teeth."""
    good = fuzz_apps.Case("classify", ["predict", "{in}/good.csv", "--model", "{in}/model_dtw.npz", "--quiet"],
                          "x", "good input")
    assert fuzz_apps.run_case(good, inputs, tmp_path / "a")["outcome"] == "accepted"
    wrong = fuzz_apps.Case("bench_dtw", ["--repeats", "0"], "--seed", "wrong culprit")
    assert fuzz_apps.run_case(wrong, inputs, tmp_path / "b")["outcome"] == "bad_message"
    assert not (Path(inputs) / "MARKER").exists()
