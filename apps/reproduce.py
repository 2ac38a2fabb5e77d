"""Reproduce a recorded demonstration: classify it, take the task's parameters
from it, build the diagram the label chooses and let the robot perform it.

    python -m apps.reproduce demo.csv --json out/reproduce.json --record out/replay.html
    python -m apps.reproduce demo.csv --task screw          # the classifier overridden
    python -m apps.reproduce --video rec.mp4 --object-track mocap.csv \
        --camera-calibration set_up.yaml                    # from the recording itself

The demonstration (CSV, NPZ or .ts, one recording) is validated first; the
default classifier is MiniRocket with calibrated probabilities (trained at
first use from the seeded synthetic set and cached). Below --min-confidence the
app refuses to act (exit status 3) unless --task is given. The object's
motion-capture channels give the task's parameters (pick and place poses, the
hole, the bolt axis and turns), mapped into the robot's world by the
calibration (--calibration YAML with xyz, rpy of the recording's table frame
in the world; default: the table frame 0.6 m in front of the robot, so
that every synthetic demonstration maps into reach).

Instead of a demonstration file, --video and --object-track give the recording
(a colour video and the object's motion-capture track, as apps.extract reads
them; --camera-calibration, --timestamps, --depth and --max-gap as its
--calibration, --timestamps, --depth and --max-gap): the demonstration is
extracted first (MediaPipe Hands on every frame; needs the [video] extra), so
the chain from the recording to the robot is one command.

--hardware performs it on the hardware station over Drake's Panda LCM
protocol; with the default --lcm-url memq:// against the simulated driver in
this process (a rehearsal). --dry-run publishes no command.

Exit status: 0 performed successfully (or planned, with --plan-only), 1 the
task was performed but failed, 2 bad input, 3 refused (low confidence),
4 stopped by the command side's safety (--hardware), 130 interrupted.
"""

import argparse
import sys
import time

from apps.common import (ArgumentParser, UsageError, checked, input_file, prepare_output,
                         probability, run_main, save_replay, seed, start_meshcat, write_json)

DEFAULT_CALIBRATION = dict(xyz=[0.6, 0.0, 0.0], rpy=[0.0, 0.0, 0.0])
EXIT_LOW_CONFIDENCE = 3


VIDEO_ONLY_FLAGS = ("object_track", "camera_calibration", "timestamps", "depth")


def build_parser():
    from apps.extract import add_video_arguments
    from classification.calibration import DEFAULT_MIN_CONFIDENCE
    from diagrams.tasks import TASKS
    p = ArgumentParser(prog="python -m apps.reproduce", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("demo", nargs="?", metavar="DEMO",
                   help="the demonstration: .csv, .npz or .ts (one recording); or give --video")
    add_video_arguments(p, video_positional=False, calibration_flag="--camera-calibration")
    p.add_argument("--model", metavar="FILE", help="a model file of apps.classify train "
                   "(default: the project's model, trained and cached at first use)")
    p.add_argument("--task", choices=sorted(TASKS), help="perform this task, whatever the label")
    p.add_argument("--min-confidence", type=probability, default=DEFAULT_MIN_CONFIDENCE,
                   help=f"refuse to act below this probability (default {DEFAULT_MIN_CONFIDENCE}, "
                        "from the reliability diagram, docs/classification.md)")
    p.add_argument("--calibration", metavar="FILE.yaml",
                   help="the recording's table frame in the robot's world (xyz m, rpy rad)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the episode (default 0)")
    p.add_argument("--json", metavar="PATH", help="write the outcome as JSON")
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay")
    p.add_argument("--graphviz", metavar="PATH.dot", help="write the chosen task's diagram")
    p.add_argument("--no-meshcat", action="store_true", help="run without Meshcat")
    p.add_argument("--plan-only", action="store_true",
                   help="classify, take the parameters and build the diagram, but do not "
                        "simulate (with --graphviz: see what would run)")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    from apps.hardware_common import add_hardware_arguments
    add_hardware_arguments(p)
    return p


def load_calibration(path):
    """The calibration YAML (``xyz``, ``rpy``, or a ``calibration:`` entry of a file)."""
    from classification.task_parameters import Calibration, load_calibration as load
    if not path:
        return Calibration(**DEFAULT_CALIBRATION).validate()
    import yaml
    input_file(path, "--calibration", suffixes=(".yaml", ".yml"))
    from d2a_io.yaml_check import checked_yaml_text
    try:
        text = checked_yaml_text(path, where=f"--calibration {path}")
        tree = yaml.safe_load(text)
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise UsageError(f"--calibration {path}: not YAML ({' '.join(str(e).split())})") from None
    child = "calibration" if isinstance(tree, dict) and "calibration" in tree else None

    try:
        return load(data=text, child_name=child)
    except (RuntimeError, ValueError, TypeError) as e:
        raise UsageError(f"--calibration {path}: {' '.join(str(e).split())}") from None


def frame_work_cell(meshcat):
    """Point Meshcat's camera at the work cell in front of the robot."""
    meshcat.SetCameraPose([1.45, -0.95, 0.85], [0.45, 0.0, 0.1])


def source_of(args) -> str:
    """The demonstration's file, or the recording's video."""
    return str(args.demo if args.demo is not None else getattr(args, "video", None))


def check_inputs(args):
    """Everything that can be refused before any work: the demonstration (or the
    recording, extracted here: its errors are bad input too), the calibration,
    the model file and the outputs. Returns (demo, calibration, extraction):
    the last is the extraction's summary (a dict) for a recording, else None."""
    from frontend import pipeline
    video = getattr(args, "video", None)
    if (args.demo is None) == (video is None):
        raise UsageError("give a demonstration file (DEMO) or a recording (--video with --object-track)"
                         + (", not both" if video is not None else ""))
    if video is None:
        given = [f for f in VIDEO_ONLY_FLAGS if getattr(args, f, None) is not None]
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')}: only with --video (a recording)")
    for flag, path, suffixes in (("--json", args.json, (".json",)),
                                 ("--record", args.record, (".html",)),
                                 ("--graphviz", args.graphviz, (".dot",))):
        prepare_output(path, flag, suffixes=suffixes)
    if args.model:
        input_file(args.model, "--model", kind="model")
    calibration = load_calibration(args.calibration)
    if video is None:
        return pipeline.read_demonstration(args.demo, max_gap=getattr(args, "max_gap", None)), calibration, None
    from apps.extract import check_video_inputs, describe, run_extraction
    inputs, track, camera = check_video_inputs(args, video, "--camera-calibration", "--video")
    try:
        extraction = run_extraction(inputs, track, camera, args.max_gap)
    except ValueError as e:   # no hand, long gaps, timestamps, frames outside the track
        raise UsageError(" ".join(str(e).split())) from None
    print(describe(extraction, video))
    return extraction.demonstration, calibration, extraction.summary()


def reproduce(args, classifier=None, meshcat=None, truth=None, demo=None,
              calibration=None, extraction=None) -> dict:
    """The pipeline for parsed ``args``; ``truth`` (task parameters in the
    world) lays the scene out when known (synthetic demonstrations);
    ``extraction``: the summary of a recording's extraction, reported."""
    from frontend import pipeline
    t0 = time.perf_counter()
    if demo is None:
        demo, calibration, extraction = check_inputs(args)
    classifier = classifier or pipeline.load_classifier(
        args.model, progress=lambda m: print(m, file=sys.stderr))
    result = pipeline.classify(classifier, demo)
    (label, p), _ = result.top_two()
    print(f"{source_of(args)}: {label} (p = {p:.3f})")
    if args.task is None:
        pipeline.check_confidence(result, args.min_confidence)
    task = args.task or label
    estimate = checked(source_of(args), pipeline.task_parameters, demo, task, calibration)
    config, options = checked(source_of(args), pipeline.prepare_task, task, estimate, truth)
    if getattr(args, "hardware", False) or getattr(args, "dry_run", False) or \
            getattr(args, "lcm_url", None) is not None:
        import dataclasses
        from apps.hardware_common import describe_connection, hardware_scenario
        config = dataclasses.replace(config, scenario=hardware_scenario(config.scenario, args))
        print(describe_connection(config.scenario))
    if args.graphviz:
        from d2a_io import write_text
        from diagrams.tasks import TASKS
        write_text(args.graphviz, TASKS[task].make(config).diagram.GetGraphvizString(max_depth=1))
    planned = dict(file=source_of(args), label=label, probabilities=result.probabilities,
                   task=task, overridden=args.task is not None,
                   parameters=pipeline.parameters_as_json(estimate))
    if extraction is not None:
        planned["extraction"] = extraction
    if args.plan_only:
        print(f"planned {task} (not simulated)")
        return dict(planned, success=None, steps=0, wall_s=time.perf_counter() - t0)
    record, episode = pipeline.perform(task, config, options, args.seed, meshcat, args.record)
    if args.record:
        save_replay(episode.task.visualizer, meshcat, args.record)
    print(f"performed {task}: {'success' if record['success'] else 'failure'} in "
          f"{record['steps']} steps, {record['wall_s']:.1f} s wall")
    return dict(planned, success=record["success"], steps=record["steps"],
                wall_s=time.perf_counter() - t0, episode=record)


def main_impl(argv=None):
    from frontend.pipeline import LowConfidence
    args = build_parser().parse_args(argv)
    demo, calibration, extraction = check_inputs(args)
    meshcat = None
    if (not args.no_meshcat or args.record) and not args.plan_only:
        meshcat = start_meshcat(args.host)
        frame_work_cell(meshcat)
    from diagrams.hardware_station import SafetyStop
    try:
        outcome = reproduce(args, meshcat=meshcat, demo=demo, calibration=calibration, extraction=extraction)
    except LowConfidence as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_LOW_CONFIDENCE
    except SafetyStop as stop:                # the hardware station's gate stopped the commands
        from apps.hardware_common import report_safety_stop
        return report_safety_stop(stop)
    if args.json:
        write_json(args.json, outcome)
    return 0 if outcome["success"] in (True, None) else 1


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
