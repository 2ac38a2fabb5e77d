"""Benchmark the video front end on footage: detection share, ms per frame, hand-size
consistency.

    python -m apps.bench_video                       # the shared real video, ../shared/media/
    python -m apps.bench_video rec.mp4 --camera-calibration set_up.yaml --depth depth/ --json b.json

Every frame goes through apps.extract's per-frame pipeline (decode, MediaPipe Hands,
landmarks 0-8 in metres, from --depth images where given, else MediaPipe's metric hand
model); no motion-capture track is needed. Reported: the share of frames with a hand; the
time per frame (ms: mean, median, 95th percentile; decoding, MediaPipe, conversion, and the
depth image where given) and MediaPipe's alone; the hand's size, the distance from the
wrist to the index knuckle (landmarks 0 and 5, m) over the frames with a hand: its median,
its spread (interquartile range over the median) and its median change from one frame to
the next. A real hand keeps its size: a large spread means landmarks in the wrong places.

The default VIDEO is the real 1280x720 webcam video of a hand in ../shared/media/ (MIT
licence, see the README there; it is read from there, never copied into the project);
the default calibration is models/calibration/kinect_table.yaml (1280x720, typical
intrinsics: that video's camera is not calibrated, which scales the hand's distance but
not its size, fixed by MediaPipe's hand model).

Needs the optional extra: pip install -e '.[video]'. Exit status: 0, 2 bad input.
"""

import argparse
import sys
from pathlib import Path

from apps.common import ArgumentParser, UsageError, input_file, positive_int, prepare_output, run_main, write_json
from apps.common import BadInput, bad_numbers, bad_outputs

#: the shared real footage (docs/video.md), next to the project's checkout
SHARED_VIDEO = Path(__file__).resolve().parents[2] / "shared" / "media" / "human_hand_video.mp4"


def build_parser():
    from frontend.video.calibration import EXAMPLE_CALIBRATION
    p = ArgumentParser(prog="python -m apps.bench_video", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("video", metavar="VIDEO", nargs="?", default=str(SHARED_VIDEO),
                   help=f"the video (default: {SHARED_VIDEO})")
    p.add_argument("--camera-calibration", metavar="FILE.yaml", default=str(EXAMPLE_CALIBRATION),
                   help="the camera's calibration (default: models/calibration/kinect_table.yaml)")
    p.add_argument("--depth", metavar="FOLDER", help="depth images aligned to the frames (16-bit, one per frame)")
    p.add_argument("--frames", type=positive_int, metavar="N", help="only the first N frames")
    p.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    return p


_BASE = ("{in}/clip.avi", "--camera-calibration", "{in}/cal.yaml")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("{in}/clip.avi", "--camera-calibration", "{in}/nothere.yaml"), "--camera-calibration",
        "--camera-calibration not there"),
    BadInput(("{in}/clip.avi", "--camera-calibration", "{in}/cal_fx.yaml"), "cal_fx",
        "--camera-calibration fx < 0"),
    BadInput((*_BASE, "--depth", "{in}/nothere"), "--depth", "--depth not there"),
    BadInput((*_BASE, "--depth", "{in}/afile"), "--depth", "--depth a file"),
    *bad_numbers(_BASE, "--frames", ("0", "x")),
    BadInput(("{in}/nothere.avi", "--camera-calibration", "{in}/cal.yaml"), "nothere.avi",
        "VIDEO not there"),
    *bad_outputs(_BASE, "--json", ".json"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    input_file(args.video, "VIDEO")
    input_file(args.camera_calibration, "--camera-calibration", suffixes=(".yaml", ".yml"))
    if args.depth is not None and not Path(args.depth).is_dir():
        raise UsageError(f"--depth {args.depth}: not a folder")
    from frontend.video import MissingExtra, require_extra
    from frontend.video.calibration import load_video_calibration
    try:
        calibration = load_video_calibration(args.camera_calibration)
    except ValueError as e:
        raise UsageError(f"--camera-calibration {e}") from None
    try:
        require_extra()
    except MissingExtra as e:
        raise UsageError(str(e)) from None
    from frontend.video.extract import benchmark, open_inputs
    try:
        inputs = open_inputs(args.video, calibration, depth=args.depth, max_frames=args.frames)
    except ValueError as e:
        raise UsageError(str(e)) from None
    s = benchmark(inputs, calibration)
    print(f"{args.video}: {s['frames']} frames {s['width']}x{s['height']}{' with depth' if s['depth'] else ''}, "
          f"hand in {s['frames_with_hand']} ({100 * s['detection_share']:.1f} %); {s['frame_ms_mean']:.1f} ms per "
          f"frame (median {s['frame_ms_median']:.1f}, p95 {s['frame_ms_p95']:.1f}; MediaPipe "
          f"{s['detect_ms_mean']:.1f}); wrist to index knuckle {100 * s['hand_size_m_median']:.2f} cm median, "
          f"spread {100 * s['hand_size_spread']:.1f} %, frame to frame {100 * s['hand_size_step_median']:.2f} %")
    if json_path:
        write_json(json_path, dict(video=str(args.video), calibration=str(args.camera_calibration), **s))
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
