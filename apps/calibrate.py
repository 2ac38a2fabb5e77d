"""Calibrate a camera from views of a printed ChArUco board and write the calibration file
that apps.extract reads (--camera-calibration): intrinsics and lens distortion, the camera's
pose X_TC in the table frame, the reprojection error.

    python -m apps.calibrate views/*.png --board 9x6 --square 0.025 --marker 0.018 \\
        --dictionary DICT_4X4_50 --out set_up.yaml --plot set_up.png
    python -m apps.calibrate --video board.mp4 --every 15 --board 9x6 --square 0.025 \\
        --marker 0.018 --out set_up.yaml

Take 10-20 views of the board, tilted in different directions and at different distances,
filling much of the image; the camera stays in the mode (size, focus) it records in. The
table view (--table-view, default the first view) shows the board lying flat on the table
with the camera where it records from: it gives X_TC. The board's upright frame (origin at
its outer corner next to marker 0, x along the first row of squares, z up out of the
printed face) is the table frame, or sits at --board-pose X Y Z ROLL PITCH YAW in it (m,
deg).

The intrinsics and distortion (OpenCV's k1, k2, p1, p2, k3; k3 held at 0 unless --k3) come
from cv2.calibrateCamera over all views, the table view's pose from cv2.solvePnP. Every view
is checked before anything is written: a view with too few corners (--min-corners), a
blurred one (--max-blur), markers the board spec does not have, or corners that do not fit
the spec after calibration (--max-view-error) are refused naming the image. The clock offset
is written as 0: the --estimate-offset option of apps.extract measures it.

--plot draws the detected corners (green) and the board reprojected through the result (red
crosses, outline, upright axes) on the table view.

Needs the optional extra: pip install -e '.[video]'. Exit status: 0 written, 2 bad input
(nothing written), 130 interrupted.
"""

import argparse
import sys

from apps.common import (ArgumentParser, UsageError, finite_float, input_file, positive_float, positive_int,
                         prepare_output, run_main, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def board_size(text):
    try:
        x, y = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected SQUARES_ACROSSxSQUARES_DOWN, e.g. 9x6") from None
    if not (3 <= x <= 100 and 3 <= y <= 100):
        raise argparse.ArgumentTypeError(f"{text!r}: squares across and down must be in [3, 100]")
    return x, y


def build_parser():
    p = ArgumentParser(prog="python -m apps.calibrate", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("images", nargs="*", metavar="IMAGE", help="views of the board (PNG, JPEG, BMP, TIFF)")
    p.add_argument("--video", metavar="VIDEO", help="take the views from a video instead (every --every frames)")
    p.add_argument("--every", type=positive_int, default=10, metavar="N",
                   help="with --video: one view every N frames (default 10, at most 40 views)")
    p.add_argument("--board", type=board_size, required=True, metavar="XxY",
                   help="the board's squares across and down, e.g. 9x6")
    p.add_argument("--square", type=positive_float, required=True, metavar="M", help="a square's side as printed (m)")
    p.add_argument("--marker", type=positive_float, required=True, metavar="M", help="a marker's side as printed (m)")
    p.add_argument("--dictionary", default="DICT_4X4_50",
                   help="the ArUco dictionary (a cv2.aruco.DICT_* name; default DICT_4X4_50)")
    p.add_argument("--table-view", type=int, default=0, metavar="I",
                   help="index of the view with the board on the table (default 0, the first)")
    p.add_argument("--board-pose", type=finite_float, nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                   help="the board's upright frame in the table frame (m, deg; default: the identity)")
    p.add_argument("--min-corners", type=positive_int, default=12, metavar="N",
                   help="fewest board corners a view must show (default 12)")
    p.add_argument("--max-blur", type=positive_float, default=4.0, metavar="PX",
                   help="widest edges (px) a view may have before it counts as blurred (default 4)")
    p.add_argument("--max-view-error", type=positive_float, default=1.0, metavar="PX",
                   help="largest RMS reprojection error of a view (px, default 1)")
    p.add_argument("--k3", action="store_true", help="estimate the sixth-order radial term k3 too (wide-angle lenses)")
    p.add_argument("--out", required=True, metavar="CAL.yaml", help="the calibration file to write")
    p.add_argument("--plot", metavar="PNG", help="draw the corners and the reprojected board on the table view")
    p.add_argument("--json", metavar="PATH", help="write a summary as JSON")
    return p


_BASE = ("--board", "5x4", "--square", "0.03", "--marker", "0.02", "--out", "{out}/c.yaml",
    "--video", "{in}/clip.avi")
_BASE2 = ("--board", "5x4", "--square", "0.03", "--marker", "0.02")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput((*_BASE2, "--out", "{out}/c.yaml"), "IMAGE", "no views"),
    BadInput((*_BASE2, "--out", "{out}/c.yaml", "--video", "{in}/nothere.avi"), "nothere.avi",
        "--video not there"),
    BadInput((*_BASE, "{in}/a.png"), "IMAGE", "IMAGE files and --video"),
    *bad_numbers(_BASE, "--every", ("0", "x")),
    *bad_numbers(("--square", "0.03", "--marker", "0.02", "--out", "{out}/c.yaml", "--video",
        "{in}/clip.avi"), "--board", ("9", "2x6", "axb")),
    *bad_numbers(("--board", "5x4", "--marker", "0.02", "--out", "{out}/c.yaml", "--video",
        "{in}/clip.avi"), "--square", ("0", "-0.03", "nan")),
    *bad_numbers(("--board", "5x4", "--square", "0.03", "--out", "{out}/c.yaml", "--video",
        "{in}/clip.avi"), "--marker", ("0", "x")),
    BadInput(("--board", "5x4", "--square", "0.03", "--marker", "0.04", "--out", "{out}/c.yaml",
        "--video", "{in}/clip.avi"), "--marker", "--marker larger than --square"),
    BadInput((*_BASE, "--dictionary", "DICT_NONE"), "--dictionary", "--dictionary unknown",
        needs_video=True),
    BadInput((*_BASE, "--table-view", "99"), "--table-view", "--table-view beyond the views",
        needs_video=True),
    *bad_numbers(_BASE, "--table-view", ("x",)),
    BadInput((*_BASE, "--board-pose", "0", "0", "0"), "--board-pose", "--board-pose of 3 numbers"),
    BadInput((*_BASE, "--board-pose", "0", "0", "0", "0", "0", "nan"), "--board-pose",
        "--board-pose with nan"),
    *bad_numbers(_BASE, "--min-corners", ("0", "x")),
    *bad_numbers(_BASE, "--max-blur", ("0", "inf")),
    *bad_numbers(_BASE, "--max-view-error", ("-1", "nan")),
    *bad_outputs((*_BASE2, "--video", "{in}/clip.avi"), "--out", ".yaml"),
    *bad_outputs(_BASE, "--plot", ".png"),
    *bad_outputs(_BASE, "--json", ".json"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    out = prepare_output(args.out, "--out", suffixes=(".yaml", ".yml"))
    plot = prepare_output(args.plot, "--plot", suffixes=(".png",))
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    if bool(args.images) == bool(args.video):
        raise UsageError("give the views as IMAGE files or as --video, one of the two")
    for path in args.images:
        input_file(path, "IMAGE", suffixes=IMAGE_SUFFIXES)
    if args.video:
        input_file(args.video, "--video")
    from frontend.video.charuco import BoardSpec, CalibrationError, calibrate_board, pose_from_numbers
    spec = BoardSpec(args.board[0], args.board[1], args.square, args.marker, args.dictionary)
    try:
        spec.validate()
    except ValueError as e:
        raise UsageError(f"--board/--square/--marker: {e}") from None
    from frontend.video import MissingExtra, require_extra
    try:
        cv2, _ = require_extra()
    except MissingExtra as e:
        raise UsageError(str(e)) from None
    from frontend.video.charuco import make_board, plot_view, read_images, read_video_frames
    try:
        make_board(cv2, spec)
    except ValueError as e:
        raise UsageError(f"--dictionary: {e}") from None
    try:
        images = read_images(cv2, args.images) if args.images else read_video_frames(cv2, args.video, args.every)
        if not -len(images) <= args.table_view < len(images):
            raise UsageError(f"--table-view {args.table_view}: there are {len(images)} views (0-{len(images) - 1})")
        X_TU = pose_from_numbers(args.board_pose) if args.board_pose else None
        result = calibrate_board(cv2, images, spec, table=args.table_view % len(images), X_TU=X_TU,
                                 min_corners=args.min_corners, max_edge_px=args.max_blur,
                                 max_view_error_px=args.max_view_error, fix_k3=not args.k3)
    except CalibrationError as e:
        raise UsageError(str(e)) from None
    picture = None
    if plot:
        i = result.table_index
        picture = plot_view(cv2, images[i][1], result.views[i], result.camera, result.X_CB_table, spec)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(result.yaml)
    s = result.summary()
    print(f"{s['views']} views, {s['corners']} corners: fx {s['fx']:.2f} fy {s['fy']:.2f} cx {s['cx']:.2f} "
          f"cy {s['cy']:.2f} px, distortion [{', '.join(f'{v:.4f}' for v in s['distortion'])}], "
          f"reprojection error {s['reprojection_error_px']:.3f} px RMS")
    print(f"X_TC from {s['table_view']}: p_TC [{', '.join(f'{v:.4f}' for v in s['p_TC'])}] m, "
          f"rpy [{', '.join(f'{v:.2f}' for v in s['rpy_TC_deg'])}] deg ({s['table_view_error_px']:.3f} px RMS)")
    print(f"calibration written to {out}")
    if plot:
        plot.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(plot), picture):
            raise UsageError(f"--plot {plot}: OpenCV could not write it")
        print(f"plot written to {plot}")
    if json_path:
        write_json(json_path, dict(out=str(out), board=spec.describe(), **s))
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
