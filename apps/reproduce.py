"""Reproduce a recorded demonstration: classify it, take the task's parameters
from it, build the diagram the label chooses and let the robot perform it.

    python -m apps.reproduce demo.csv --json out/reproduce.json --record out/replay.html
    python -m apps.reproduce demo.csv --task screw          # the classifier overridden
    python -m apps.reproduce demo.csv --scenario models/scenarios/peg_in_hole_tight.yaml
    python -m apps.reproduce --video rec.mp4 --object-track mocap.csv \
        --camera-calibration set_up.yaml                    # from the recording itself
    python -m apps.reproduce --video rec.mp4 --object-track mocap.csv \
        --camera-calibration set_up.yaml --estimate-offset  # the clocks' offset estimated

The demonstration (CSV, NPZ or .ts, one recording) is validated first; the
default classifier is MiniRocket with calibrated probabilities (trained at
first use from the seeded synthetic set and cached). Below --min-confidence the
app refuses to act (exit status 3) unless --task is given. The object's
motion-capture channels give the task's parameters (pick and place poses, the
hole, the bolt axis and turns), mapped into the robot's world through the
recording's table frame (--table-frame YAML with xyz, rpy of the table frame
in the world; default: the table frame 0.6 m in front of the robot, so
that every synthetic demonstration maps into reach; --calibration is the
flag's deprecated old name).

The chosen task is configured from its shipped scenario (models/scenarios/
TASK.yaml), or from a --scenario file of that task (the file's top-level tag,
!PegInHole, names its task; give --scenario once per task). A scenario names
the policy that performs it: peg_in_hole.yaml the shipped residual actor
(policy: residual), peg_in_hole_tight.yaml the force-guided search (policy:
force_search).

Instead of a demonstration file, --video and --object-track give the recording
(a colour video and the object's motion-capture track, as apps.extract reads
them; --camera-calibration, --timestamps, --depth, --max-gap and
--estimate-offset with its options as there): the demonstration is extracted
first (MediaPipe Hands on every frame; needs the [video] extra), so the chain
from the recording to the robot is one command, with no number written by
hand once apps.calibrate has written the calibration and --estimate-offset
finds the offset between the camera's and the motion capture's clocks.

--hardware performs it on the hardware station over Drake's Panda LCM
protocol; with the default --lcm-url memq:// against the simulated driver in
this process (a rehearsal). --dry-run publishes no command.

From Python: frontend.runtime.Reproduce(ReproduceRequest(...)).

Exit status: 0 performed successfully (or planned, with --plan-only), 1 the
task was performed but failed, 2 bad input, 3 refused (low confidence),
4 a safety stop of the hardware station, 130 interrupted.
"""

import argparse
import sys

from apps.common import (ArgumentParser, UsageError, add_hardware_arguments, add_offset_arguments,
                         add_video_arguments, check_video_inputs, checked, describe, hardware_scenario,
                         input_file, offset_request,
                         report_safety_stop, prepare_output, probability, run_extraction,
                         run_main, save_replay, seed, start_meshcat, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs

EXIT_LOW_CONFIDENCE = 3
VIDEO_ONLY_FLAGS = ("object_track", "camera_calibration", "timestamps", "depth", "estimate_offset")  # flags of --video


def build_parser():
    from classification.probability_calibration import DEFAULT_MIN_CONFIDENCE
    from diagrams.tasks import ordered
    p = ArgumentParser(prog="python -m apps.reproduce", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("demo", nargs="?", metavar="DEMO",
                   help="the demonstration: .csv, .npz or .ts (one recording); or give --video")
    add_video_arguments(p, video_positional=False, calibration_flag="--camera-calibration")
    add_offset_arguments(p)
    p.add_argument("--model", metavar="FILE", help="a model file of apps.classify train "
                   "(default: the project's model, trained and cached at first use)")
    p.add_argument("--task", choices=ordered(), help="perform this task, whatever the label")
    p.add_argument("--scenario", action="append", metavar="FILE.yaml",
                   help="configure its task (named by the file's tag) from this scenario "
                        "instead of the shipped one; once per task")
    p.add_argument("--min-confidence", type=probability, default=DEFAULT_MIN_CONFIDENCE,
                   help=f"refuse to act below this probability (default {DEFAULT_MIN_CONFIDENCE}, "
                        "from the reliability diagram, docs/classification.md)")
    p.add_argument("--table-frame", "--calibration", dest="table_frame", metavar="FILE.yaml",
                   help="the recording's table frame in the robot's world (xyz m, rpy rad); "
                        "--calibration is its deprecated old name")
    p.add_argument("--seed", type=seed, default=0, help="seed of the episode (default 0)")
    p.add_argument("--json", metavar="PATH", help="write the outcome as JSON")
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay")
    p.add_argument("--graphviz", metavar="PATH.dot", help="write the chosen task's diagram")
    p.add_argument("--no-meshcat", action="store_true", help="run without Meshcat")
    p.add_argument("--plan-only", action="store_true",
                   help="classify, take the parameters and build the diagram, but do not "
                        "simulate (with --graphviz: see what would run)")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    add_hardware_arguments(p)
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("{in}/nonnumber.csv", "--no-meshcat"), "nonnumber.csv", "demo nonnumber.csv"),
    BadInput(("{in}/inf.csv", "--no-meshcat"), "inf.csv", "demo inf.csv"),
    BadInput(("{in}/badheader.csv", "--no-meshcat"), "badheader.csv", "demo badheader.csv"),
    BadInput(("{in}/onerow.csv", "--no-meshcat"), "onerow.csv", "demo onerow.csv"),
    BadInput(("{in}/backwards.csv", "--no-meshcat"), "backwards.csv", "demo backwards.csv"),
    BadInput(("{in}/nothere.csv", "--no-meshcat"), "nothere.csv", "demo nothere.csv"),
    BadInput(("{in}/notnpz.npz", "--no-meshcat"), "notnpz.npz", "demo notnpz.npz"),
    BadInput(("{in}/none.yaml", "--no-meshcat"), "none.yaml", "demo none.yaml"),
    *bad_numbers(("{in}/good.csv", "--no-meshcat"), "--min-confidence", ("1.5", "-0.1", "nan")),
    *bad_numbers(("{in}/good.csv", "--no-meshcat"), "--seed", ("-1", "x")),
    BadInput(("{in}/good.csv", "--no-meshcat", "--task", "juggle"), "--task", "--task unknown"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--model", "{in}/missing.npz"), "--model",
        "--model missing"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/calib_bad.yaml"), "calib_bad",
        "--table-frame 2 values"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/missing.yaml"),
        "--table-frame", "--table-frame missing"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--calibration", "{in}/missing.yaml"),
        "--table-frame", "--calibration (the old name of --table-frame) missing"),
    BadInput(("{in}/good.csv", "--host", "no.such.host.invalid"), "--host", "--host unresolvable"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/missing.yaml"), "--scenario",
        "--scenario missing"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/good.csv"), "--scenario",
        "--scenario a CSV"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_unknown.yaml"),
        "scn_unknown", "--scenario of no task (untagged)"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_tag.yaml"), "scn_tag",
        "--scenario of no task (untagged, bad scene tag)"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_broken.yaml"), "scn_broken",
        "--scenario not YAML"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_policy_tag.yaml"),
        "teleport", "--scenario policy unknown"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_policy_type.yaml"), "policy",
        "--scenario policy a list"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_fs_constant.yaml"),
        "region mixer", "--scenario force_search with the constant mixer"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--scenario", "{in}/scn_peg.yaml", "--scenario",
        "{in}/scn_peg.yaml"), "second", "--scenario twice for one task"),
    *bad_outputs(("{in}/good.csv", "--no-meshcat"), "--json", ".json"),
    *bad_outputs(("{in}/good.csv", "--no-meshcat"), "--graphviz", ".dot"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--dry-run"), "--dry-run",
        "--dry-run without --hardware"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--lcm-url", "memq://"), "--lcm-url",
        "--lcm-url without --hardware"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--hardware", "--lcm-url", "http://x"), "--lcm-url",
        "--lcm-url not an LCM URL"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--hardware", "--lcm-url",
        "udpm://239.255.76.67:7667?ttl=0"), "--lcm-url", "--lcm-url a driver in another process"),
    *bad_outputs(("{in}/good.csv", "--no-meshcat"), "--record", ".html"),
    BadInput(("--no-meshcat",), "DEMO", "neither DEMO nor --video"),
    BadInput(("{in}/good.csv", "--video", "{in}/clip.avi", "--object-track", "{in}/track.csv",
        "--camera-calibration", "{in}/cal.yaml", "--no-meshcat", "--plan-only"), "both",
        "DEMO and --video"),
    BadInput(("{in}/good.csv", "--depth", "{in}/adir", "--no-meshcat"), "--depth",
        "--depth without --video"),
    BadInput(("--video", "{in}/clip.avi", "--camera-calibration", "{in}/cal.yaml", "--no-meshcat",
        "--plan-only"), "--object-track", "--video without --object-track"),
    BadInput(("--video", "{in}/clip.avi", "--object-track", "{in}/track.csv",
        "--camera-calibration", "{in}/cal_fx.yaml", "--no-meshcat", "--plan-only"), "cal_fx",
        "--camera-calibration fx"),
    BadInput(("--video", "{in}/clip.avi", "--object-track", "{in}/track_backwards.csv",
        "--camera-calibration", "{in}/cal.yaml", "--no-meshcat", "--plan-only"), "track_backwards",
        "--object-track backwards"),
    *bad_numbers(("--video", "{in}/clip.avi", "--object-track", "{in}/track.csv",
        "--camera-calibration", "{in}/cal.yaml", "--no-meshcat", "--plan-only"), "--max-gap",
        ("-2",)),
    BadInput(("--video", "{in}/notavideo.avi", "--object-track", "{in}/track.csv",
        "--camera-calibration", "{in}/cal.yaml", "--no-meshcat", "--plan-only"), "notavideo.avi",
        "--video not a video", needs_video=True),
    BadInput(("{in}/r2_demo_far.csv", "--no-meshcat", "--task", "peg_in_hole", "--model",
        "{in}/model_dtw.npz"), "out of reach", "r2: demo hole 3 m away", subprocess=True),
    BadInput(("{in}/r2_demo_huge.csv", "--no-meshcat", "--task", "peg_in_hole", "--model",
        "{in}/model_dtw.npz"), "obj_x", "r2: demo hole at 1e300", subprocess=True),
    BadInput(("{in}/r2_demo_x1000.csv", "--no-meshcat", "--task", "peg_in_hole", "--model",
        "{in}/model_dtw.npz"), "obj_x", "r2: demo positions x1000", subprocess=True),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/r2_fifo.yaml"), "FIFO",
        "r2: --calibration a FIFO"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/r2_cal_big.yaml"), "larger",
        "r2: --calibration of 2.4 MB"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/r2_cal_deep.yaml"), "nested",
        "r2: --calibration nested 100000 deep"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--table-frame", "{in}/r2_cal_dup.yaml"),
        "duplicate key", "r2: --calibration duplicate key"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--model", "{in}/model_1ch.npz"), "channels",
        "r2: --model of 1 channel", subprocess=True),
    BadInput(("{in}/good.csv", "--no-meshcat", "--timestamps", "{in}/ts_good.txt"), "--timestamps",
        "--timestamps without --video"),
    BadInput(("{in}/good.csv", "--no-meshcat", "--estimate-offset"), "--estimate-offset",
        "--estimate-offset without --video"),
    BadInput(("--video", "{in}/clip.avi", "--object-track", "{in}/track.csv", "--camera-calibration",
        "{in}/cal.yaml", "--no-meshcat", "--plan-only", "--max-offset", "1"), "--estimate-offset",
        "--max-offset without --estimate-offset"),
    *bad_numbers(("--video", "{in}/clip.avi", "--object-track", "{in}/track.csv",
        "--camera-calibration", "{in}/cal.yaml", "--no-meshcat", "--plan-only", "--estimate-offset"),
        "--min-correlation", ("1.5", "-0.1")),
)


def load_table_frame(path):
    """The --table-frame YAML (UsageError naming the flag and file)."""
    from frontend.runtime import LoadTableFrame
    if path:
        input_file(path, "--table-frame", suffixes=(".yaml", ".yml"))
    try:
        return LoadTableFrame(path)
    except ValueError as e:
        raise UsageError(f"--table-frame {e}") from None


def scenario_files(paths):
    """The --scenario files as {task: path} (UsageError naming the flag and file)."""
    from frontend.runtime import ScenarioFiles
    for path in paths or ():
        input_file(path, "--scenario", suffixes=(".yaml", ".yml"))
    return checked("--scenario", ScenarioFiles, paths)


def hardware_of(args):
    """The HardwareConfig of --hardware/--lcm-url/--dry-run (None without them);
    UsageError on a bad combination, before any work."""
    if not (args.hardware or args.dry_run or args.lcm_url is not None):
        return None
    from diagrams.scenario import Scenario
    return hardware_scenario(Scenario(), args).hardware


def frame_work_cell(meshcat):
    """Point Meshcat's camera at the work cell in front of the robot."""
    meshcat.SetCameraPose([1.45, -0.95, 0.85], [0.45, 0.0, 0.1])


def check_inputs(args):
    """Everything that can be refused before any work: the demonstration (or the
    recording, extracted here: its errors are bad input too), the table frame,
    the model file and the outputs. Returns the ReproduceRequest."""
    from frontend import pipeline
    from frontend.runtime import ReproduceRequest
    video = getattr(args, "video", None)
    if (args.demo is None) == (video is None):
        raise UsageError("give a demonstration file (DEMO) or a recording (--video with --object-track)"
                         + (", not both" if video is not None else ""))
    estimate_offset, offset_options = offset_request(args)
    if video is None:
        given = [f for f in VIDEO_ONLY_FLAGS if getattr(args, f, None) not in (None, False)]
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')}: only with --video (a recording)")
    for flag, path, suffixes in (("--json", args.json, (".json",)),
                                 ("--record", args.record, (".html",)),
                                 ("--graphviz", args.graphviz, (".dot",))):
        prepare_output(path, flag, suffixes=suffixes)
    if args.model:
        input_file(args.model, "--model", kind="model")
    request = ReproduceRequest(scenarios=scenario_files(args.scenario),
        source=str(args.demo if video is None else video), model=args.model, task=args.task,
        min_confidence=args.min_confidence, table_frame=load_table_frame(args.table_frame),
        seed=args.seed, plan_only=args.plan_only, record=bool(args.record),
        graphviz=bool(args.graphviz), hardware=hardware_of(args))
    if video is None:
        request.demonstration = pipeline.read_demonstration(args.demo, max_gap=args.max_gap)
        return request
    inputs, track, camera = check_video_inputs(args, video, "--camera-calibration", "--video")
    try:
        extraction = run_extraction(inputs, track, camera, args.max_gap, estimate_offset=estimate_offset,
                                    offset_options=offset_options)
    except ValueError as e:   # no hand, long gaps, timestamps, frames outside the track
        raise UsageError(" ".join(str(e).split())) from None
    print(describe(extraction, video))
    request.demonstration, request.extraction = extraction.demonstration, extraction.summary()
    return request


def main_impl(argv=None):
    from frontend.runtime import Reproduce
    args = build_parser().parse_args(argv)
    request = check_inputs(args)
    meshcat = None
    if (not args.no_meshcat or args.record) and not args.plan_only:
        meshcat = start_meshcat(args.host)
        frame_work_cell(meshcat)
    from diagrams.hardware_station import SafetyStop
    try:
        result = Reproduce(request, meshcat=meshcat, log=print)
    except SafetyStop as stop:                # the hardware station's gate stopped the commands
        return report_safety_stop(stop)
    if result.refused:
        print(f"error: {result.refusal}", file=sys.stderr)
        return EXIT_LOW_CONFIDENCE
    if result.error is not None:
        raise UsageError(f"{result.source}: {' '.join(result.error.split())}")
    if args.graphviz:
        from d2a_io import write_text
        write_text(args.graphviz, result.graphviz)
    if args.record and result.performed:
        save_replay(result.visualizer, meshcat, args.record)
    if args.json:
        write_json(args.json, result.as_json())
    return 0 if result.success in (True, None) else 1


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
