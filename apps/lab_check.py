"""The first steps on a Panda, before any task, in this order:

    python -m apps.lab_check dry-run    --lcm-url URL   # status in, nothing out
    python -m apps.lab_check gravity    --lcm-url URL   # zero torque: the arm stays put
    python -m apps.lab_check first-move --lcm-url URL   # +2 cm up at 1 cm/s, then hold

Each runs the compliant stack (no task) on the hardware station over Drake's
Panda LCM protocol against the driver at URL: drake-franka-driver on the
robot's PC (franka_driver --control_mode=torque, see README: From simulation
to the lab), or apps.sim_driver in another process. With --lcm-url memq://
(the default) the simulated driver runs in this process. It waits for the
first status (--wait, s; exit 4 if none), runs in real time and stops, with
a one-line error and exit status 4, when the status goes stale or any limit
or the workspace box is crossed.
"""

import argparse
import dataclasses
import json
import sys

from apps.common import (ArgumentParser, UsageError, add_hardware_arguments, checked,
                         hardware_scenario, input_file, length_m, positive_float,
                         report_safety_stop, run_main)
from apps.common import BadInput, bad_numbers, bad_outputs


def build_parser():
    from diagrams.lab_check import STEPS
    from diagrams.tasks import TASKS
    p = ArgumentParser(prog="python -m apps.lab_check", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("step", choices=STEPS, help="which check")
    p.add_argument("--task", choices=sorted(TASKS), default="peg_in_hole",
                   help="whose scenario (grasp, load, tool frame; default peg_in_hole)")
    p.add_argument("--scenario", metavar="FILE.yaml", help="that task's config YAML")
    add_hardware_arguments(p, tasks=False)
    p.add_argument("--duration", type=positive_float, default=2.0,
                   help="seconds to hold (after the move) (default 2)")
    p.add_argument("--up", type=length_m(0.0, 0.05), default=0.02,
                   help="first-move: how far up to move (m, default 0.02, at most 0.05)")
    p.add_argument("--speed", type=positive_float, default=0.01,
                   help="first-move: speed (m/s, default 0.01)")
    p.add_argument("--wait", type=positive_float, default=2.0,
                   help="seconds to wait for the first status (default 2)")
    p.add_argument("--json", metavar="PATH", help="write what was measured as JSON")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("teleport",), "step", "an unknown step"),
    BadInput(("dry-run", "--task", "juggle"), "--task", "--task unknown"),
    BadInput(("dry-run", "--scenario", "{in}/missing.yaml"), "--scenario", "--scenario missing"),
    BadInput(("dry-run", "--scenario", "{in}/scn_old_squeeze.yaml", "--task", "screw"),
        "squeeze_force", "--scenario the screw's old key grasp_force"),
    BadInput(("dry-run", "--lcm-url", "http://x"), "--lcm-url", "--lcm-url not an LCM URL"),
    *bad_numbers(("first-move",), "--duration", ("0", "-1", "nan")),
    *bad_numbers(("first-move",), "--up", ("0.5", "-0.01")),
    *bad_numbers(("first-move",), "--speed", ("0", "0.2")),
    *bad_numbers(("first-move",), "--wait", ("0", "x")),
    *bad_outputs(("dry-run",), "--json", ".json"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    from apps.common import prepare_output, write_json
    from diagrams.hardware_station import SafetyStop
    from diagrams.lab_check import NoStatus, RunLabCheck
    from diagrams.tasks import load_task_config
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    if args.speed > 0.05:
        raise UsageError(f"--speed {args.speed}: at most 0.05 m/s for a first move")
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    config = checked("--scenario", load_task_config, args.task, args.scenario)
    scenario = hardware_scenario(config.scenario, args, allow_network=True)
    from diagrams.hardware_station import describe_connection
    print(describe_connection(scenario))
    try:
        result = RunLabCheck(scenario, args.step, duration=args.duration,
                             offset=(0.0, 0.0, args.up), speed=args.speed, wait_s=args.wait)
    except (SafetyStop, NoStatus) as stop:
        return report_safety_stop(stop)
    print(json.dumps(result))
    if json_path:
        write_json(json_path, result)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
