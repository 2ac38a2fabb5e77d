"""Run seeded episodes of any task of the registry and report its success.

    python -m apps.run_task pick_and_place --episodes 100 --seed 0 --json out/pp.json
    python -m apps.run_task pick_and_place --pose-error 0.005 --yaw-error 0.0873 --record pp.html
    python -m apps.run_task peg_in_hole --pose-error 0.008 --episodes 20
    python -m apps.run_task screw --episodes 100 --workers 2     # 2 Ray workers

The task's shipped scenario (models/scenarios/TASK.yaml) is the default
configuration; --scenario takes another file of the same task (a file tagged
for another task is refused). --pose-error (m) and --yaw-error (rad) set the
estimate errors that the task's policy sees (drawn at reset; success is judged
on the truth). The task runs with the policy its scenario names (peg-in-hole:
policy: residual, the shipped residual actor inside the diagram, in
peg_in_hole.yaml; policy: force_search, the force-guided search, in
peg_in_hole_tight.yaml), or with --policy NAME another of the task's. Episode
i uses seed S + i.

--hardware runs the task on the hardware station over Drake's Panda LCM
protocol (diagrams.hardware_station); with the default --lcm-url memq:// the
simulated driver (diagrams.sim_driver) runs in this process: a rehearsal of
what the robot would receive. --dry-run publishes no command. A safety stop
(status older than the limit, a refused message, a limit, the workspace box)
exits with status 4.
"""

import argparse
import sys
import time

from apps.common import (EXIT_INTERRUPTED, ArgumentParser, UsageError, add_hardware_arguments,
                         add_workers_argument, checked, check_workers, hardware_scenario, report_safety_stop, float_in, input_file, length_m, positive_int,
                         prepare_output, run_main, save_replay, seed, serve_until_interrupted,
                         start_meshcat, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs


def build_parser():
    from diagrams.tasks import ordered
    p = ArgumentParser(prog="python -m apps.run_task", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=ordered(), help="which primitive")
    p.add_argument("--scenario", metavar="FILE.yaml",
                   help="task config YAML (default: the task's shipped scenario)")
    p.add_argument("--episodes", type=positive_int, default=10,
                   help="number of episodes (default 10)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--pose-error", "--hole-xy-error", dest="pose_error",
                   type=length_m(0.0, 0.05), default=None,
                   help="radius (m) of the disk from which the position-estimate error is drawn "
                        "(--hole-xy-error: its old name for peg-in-hole)")
    p.add_argument("--yaw-error", "--hole-yaw-error", dest="yaw_error",
                   type=float_in(0.0, 3.1416, "rad"), default=None,
                   help="bound (rad) of the uniform yaw-estimate error")
    p.add_argument("--horizon", type=positive_int, default=None,
                   help="learning steps per episode")
    p.add_argument("--policy", choices=["shipped", *policy_names()], default="shipped",
                   help="shipped (default): the policy the scenario names (peg_in_hole's "
                        "policy: residual, the shipped residual actor, in peg_in_hole.yaml; "
                        "force_search, the force-guided search, in peg_in_hole_tight.yaml); "
                        "another name: that policy of the task instead")
    add_workers_argument(p)
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    p.add_argument("--graphviz", metavar="PATH.dot", help="write the task's diagram as Graphviz")
    p.add_argument("--meshcat", action="store_true", help="visualise in Meshcat (prints the URL)")
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay (implies --meshcat)")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    add_hardware_arguments(p)
    return p


_BASE = ("pick_and_place", "--episodes", "1")
_BASE2 = ("peg_in_hole", "--episodes", "1")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(("pick_and_place",), "--episodes", ("0", "-1", "x", "1.5")),
    *bad_numbers(_BASE, "--seed", ("-1", "x", "1099511627776")),
    *bad_numbers(_BASE, "--pose-error", ("-0.001", "0.5", "nan", "x")),
    *bad_numbers(_BASE, "--yaw-error", ("-1", "7", "inf")),
    *bad_numbers(_BASE, "--horizon", ("0", "-3")),
    BadInput(("stack_blocks",), "stack_blocks", "unknown task"),
    BadInput(("screw", "--pose-error", "0.03"), "pose_error", "screw --pose-error 3 cm"),
    BadInput((*_BASE, "--scenario", "{in}/missing.yaml"), "--scenario", "--scenario missing"),
    BadInput((*_BASE, "--scenario", "{in}/good.csv"), "--scenario", "--scenario a CSV"),
    BadInput((*_BASE, "--scenario", "{in}/scn_unknown.yaml"), "horizn", "--scenario scn_unknown"),
    BadInput((*_BASE, "--scenario", "{in}/scn_tag.yaml"), "Glue", "--scenario scn_tag"),
    BadInput((*_BASE, "--scenario", "{in}/scn_type.yaml"), "horizon", "--scenario scn_type"),
    BadInput((*_BASE, "--scenario", "{in}/scn_range.yaml"), "pose_error", "--scenario scn_range"),
    BadInput((*_BASE, "--scenario", "{in}/scn_scene.yaml"), "object_size", "--scenario scn_scene"),
    BadInput((*_BASE, "--scenario", "{in}/scn_broken.yaml"), "scn_broken", "--scenario scn_broken"),
    BadInput((*_BASE, "--scenario", "{in}/binary.yaml"), "binary", "--scenario binary"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_policy.yaml"), "teleport",
        "--scenario policy unknown"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_policy_type.yaml"), "policy",
        "--scenario policy a list"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_fs_constant.yaml"), "--scenario",
        "--scenario force_search with the constant mixer"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_fs_reading.yaml"), "reading_cap",
        "--scenario force_search reading_cap 0"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_fs_cone.yaml"), "cone",
        "--scenario force_search's removed cone"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_fs_shift.yaml"), "probe_shift",
        "--scenario force_search probe_shift negative"),
    BadInput(("screw", "--scenario", "{in}/scn_touch.yaml"), "touch_time",
        "--scenario a screw touch longer than the close"),
    BadInput((*_BASE2, "--policy", "teleport"), "--policy", "--policy unknown"),
    BadInput(("screw", "--scenario", "{in}/scn_old_squeeze.yaml"), "squeeze_force",
        "--scenario the old key grasp_force"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_squeeze.yaml"), "squeeze_force",
        "--scenario squeeze_force above the fingers' max_force"),
    BadInput((*_BASE, "--policy", "force_search"), "--policy", "--policy of another task"),
    BadInput(("pick_and_place", "--scenario", "{in}/scn_ramp.yaml"), "ramp_ticks",
        "--scenario ramp_ticks negative"),
    BadInput(("pick_and_place", "--scenario", "{in}/scn_ramp_jerk.yaml"), "ramp_ticks",
        "--scenario a ramp too short for the datasheet's acceleration"),
    BadInput(("pick_and_place", "--scenario", "{in}/scn_fast.yaml"), "substeps_per_mm",
        "--scenario a set-point above the datasheet's Cartesian speed"),
    BadInput(("screw", "--scenario", "{in}/scn_fast_turn.yaml"), "substeps_per_degree",
        "--scenario a turn above the datasheet's rotation speed"),
    BadInput((*_BASE2, "--scenario", "{in}/scn_free.yaml"), "free_space_translation",
        "--scenario a free-space step shorter than the contact step"),
    *bad_outputs(_BASE, "--json", ".json"),
    *bad_outputs(_BASE, "--record", ".html"),
    *bad_outputs(_BASE, "--graphviz", ".dot"),
    BadInput((*_BASE, "--host", "no.such.host.invalid", "--meshcat"), "--host",
        "--host unresolvable"),
    *bad_numbers(_BASE, "--workers", ("0", "-2", "x", "1.5")),
    BadInput((*_BASE, "--workers", "2", "--record", "{out}/r.html"), "--workers",
        "--workers 2 --record"),
    BadInput((*_BASE, "--dry-run"), "--dry-run", "--dry-run without --hardware"),
    BadInput((*_BASE, "--lcm-url", "memq://"), "--lcm-url", "--lcm-url without --hardware"),
    BadInput((*_BASE, "--hardware", "--lcm-url", "http://x"), "--lcm-url",
        "--lcm-url not an LCM URL"),
    BadInput((*_BASE, "--hardware", "--lcm-url", "udpm://239.255.76.67:7667?ttl=0"), "--lcm-url",
        "--lcm-url a driver in another process"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_nan_xy.yaml"), "block_xy", "r2: --scenario r2_nan_xy",
        subprocess=True),
    BadInput((*_BASE2, "--scenario", "{in}/r2_huge_xy.yaml"), "block_xy",
        "r2: --scenario r2_huge_xy", subprocess=True),
    BadInput((*_BASE2, "--scenario", "{in}/r2_far_xy.yaml"), "out of reach",
        "r2: --scenario r2_far_xy"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_mass.yaml"), "peg_mass", "r2: --scenario r2_mass"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_dissipation.yaml"), "dissipation",
        "r2: --scenario r2_dissipation"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_facets.yaml"), "hole_facets",
        "r2: --scenario r2_facets"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_hint.yaml"), "peg_resolution_hint",
        "r2: --scenario r2_hint"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_q0.yaml"), "q0", "r2: --scenario r2_q0"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_contact.yaml"), "contact_model",
        "r2: --scenario r2_contact"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_dt.yaml"), "time_step", "r2: --scenario r2_dt"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_gain.yaml"), "translational_stiffness",
        "r2: --scenario r2_gain"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_thresh_neg.yaml"), "continue_threshold",
        "r2: --scenario r2_thresh_neg"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_thresh_nan.yaml"), "continue_threshold",
        "r2: --scenario r2_thresh_nan"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_substeps.yaml"), "substeps_per_mm",
        "r2: --scenario r2_substeps"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_tolerance.yaml"), "success_tolerance",
        "r2: --scenario r2_tolerance"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_horizon.yaml"), "horizon",
        "r2: --scenario r2_horizon"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_dup.yaml"), "duplicate key", "r2: --scenario r2_dup"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_deep.yaml"), "nested", "r2: --scenario r2_deep"),
    BadInput((*_BASE2, "--scenario", "{in}/r2_big.yaml"), "larger", "r2: --scenario r2_big"),
    BadInput((*_BASE2, "--horizon", "1000000000"), "horizon", "r2: --horizon 1e9"),
    BadInput(("peg_in_hole", "--scenario", "{in}/r2_fifo.yaml"), "FIFO", "r2: --scenario a FIFO"),
)


def task_config(args):
    """The task's config: the scenario file, then the command-line overrides
    (UsageError naming the flag or the file on a bad value)."""
    from diagrams.tasks import load_task_config
    from frontend.runtime import WithErrors
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    config = checked("--scenario", load_task_config, args.task, args.scenario)
    return checked("--pose-error/--yaw-error/--horizon", WithErrors, args.task, config,
                   args.pose_error, args.yaw_error, args.horizon)


def policy_names() -> list:
    """Every policy name that a registered task's scenario can name."""
    from diagrams.tasks import TASKS, ordered
    return list(dict.fromkeys(n for t in ordered() for n in TASKS[t].policies))


def policy_options(args, config):
    """(config, builder options) for --policy: the policy the scenario names
    (shipped) or the one named here, inside the diagram (TaskSpec.perform_options)."""
    import dataclasses

    from diagrams.tasks import TASKS, ordered
    spec = TASKS[args.task]
    if args.policy != "shipped":
        if args.policy not in spec.policies:
            owners = [t for t in ordered() if args.policy in TASKS[t].policies]
            raise UsageError(f"--policy {args.policy} is a {' and '.join(owners)} policy, "
                             f"not a {args.task} one")
        config = dataclasses.replace(config, policy=args.policy)
    flag = "--scenario" if args.policy == "shipped" else "--policy"
    return config, checked(flag, spec.perform_options, config)


def hardware_config(args, config):
    """The config with the scenario's hardware set from --hardware/--lcm-url/--dry-run
    (unchanged without them); prints what the run connects to."""
    if not (args.hardware or args.dry_run or args.lcm_url is not None):
        return config
    import dataclasses
    if args.workers > 1:
        raise UsageError("--hardware: one robot, one worker (no --workers)")
    from diagrams.hardware_station import describe_connection
    config = dataclasses.replace(config, scenario=hardware_scenario(config.scenario, args))
    print(describe_connection(config.scenario))
    return config


def main_impl(argv=None):
    from frontend.runtime import ErrorsOf, RunEpisodes, Summarize, SummaryLine
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.record, "--record", suffixes=(".html",))
    prepare_output(args.graphviz, "--graphviz", suffixes=(".dot",))
    config = hardware_config(args, task_config(args))
    check_workers(args)
    config, options = policy_options(args, config)
    if args.graphviz:
        from d2a_io import write_text
        from diagrams.tasks import TASKS
        write_text(args.graphviz,
                   TASKS[args.task].make(config, **options).diagram.GetGraphvizString(max_depth=1))
        print(f"wrote {args.graphviz}")
    meshcat = start_meshcat(args.host) if (args.meshcat or args.record) else None
    t0 = time.perf_counter()
    from diagrams.hardware_station import SafetyStop
    try:
        runs = RunEpisodes(args.task, config, range(args.seed, args.seed + args.episodes),
                           args.workers, builder_options=options, meshcat=meshcat,
                           record=bool(args.record))
    except SafetyStop as stop:
        return report_safety_stop(stop)
    if args.record:
        save_replay(runs.visualizer, meshcat, args.record)
    if not runs.records:
        raise KeyboardInterrupt          # nothing finished: run_main exits 130
    summary = dict(task=args.task, seed=args.seed, wall_s=time.perf_counter() - t0,
                   **ErrorsOf(args.task, config), **Summarize(runs.records, runs.interrupted))
    print(SummaryLine(args.task, summary))
    if json_path:
        write_json(json_path, summary)
    if meshcat is not None and not args.record:
        serve_until_interrupted(meshcat)
    return EXIT_INTERRUPTED if runs.interrupted else 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
