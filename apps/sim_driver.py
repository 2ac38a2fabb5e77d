"""A simulated Franka Panda behind drake-franka-driver's LCM protocol: rehearse
a run before the lab.

    python -m apps.sim_driver peg_in_hole --lcm-url memq:// --duration 1   # smoke run
    python -m apps.sim_driver pick_and_place --lcm-url "udpm://239.255.76.67:7667?ttl=0"

It runs the task's station (its shipped scenario, or --scenario) in real time
and speaks what franka_driver --control_mode=torque and franka_hand_driver
speak: lcmt_panda_command in on PANDA_COMMAND (torques; the robot's own
gravity compensation added; a command older than --expire-sec, or of the
wrong joint count, gives gravity compensation and damping), lcmt_panda_status
out on PANDA_STATUS every 1 ms, and with fingers the hand on
PANDA_HAND_COMMAND / PANDA_HAND_STATUS (status every 100 ms). The channel
names are the scenario's (scenario.hardware). Over udpm:// (multicast: on
your own machine or lab network only) another process, e.g.
`python -m apps.lab_check first-move --lcm-url URL`, drives it as it would
drive the robot; command stamps are compared with the wall clock, as the
real driver does. Ctrl-C stops it.
"""

import argparse
import dataclasses
import sys

from apps.common import (ArgumentParser, UsageError, checked, input_file, positive_float,
                         run_main, start_meshcat)
from apps.common import BadInput, bad_numbers


def build_parser():
    from diagrams.tasks import TASKS
    p = ArgumentParser(prog="python -m apps.sim_driver", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=sorted(TASKS), help="whose station (scene and grasp) to simulate")
    p.add_argument("--scenario", metavar="FILE.yaml", help="task config YAML (default: the shipped one)")
    p.add_argument("--lcm-url", metavar="URL", required=True,
                   help="LCM URL to serve on: memq:// (this process only) or udpm://HOST:PORT?ttl=0")
    p.add_argument("--duration", type=positive_float, default=float("inf"),
                   help="simulated seconds to run (default: until Ctrl-C)")
    p.add_argument("--expire-sec", type=positive_float, default=None,
                   help="command expiry (s; default the scenario's, franka_driver's 0.1)")
    p.add_argument("--meshcat", action="store_true", help="draw the simulated robot in Meshcat")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    return p


_BASE = ("peg_in_hole", "--lcm-url", "memq://")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("peg_in_hole",), "--lcm-url", "--lcm-url missing"),
    BadInput(("peg_in_hole", "--lcm-url", "http://x"), "--lcm-url", "--lcm-url not an LCM URL"),
    BadInput(("juggle", "--lcm-url", "memq://"), "juggle", "an unknown task"),
    BadInput((*_BASE, "--scenario", "{in}/missing.yaml"), "--scenario", "--scenario missing"),
    BadInput(("screw", "--lcm-url", "memq://", "--scenario", "{in}/scn_peg.yaml"), "--scenario",
        "--scenario of another task"),
    *bad_numbers(_BASE, "--duration", ("0", "-1", "x")),
    *bad_numbers(_BASE, "--expire-sec", ("0", "-0.1", "nan")),
    BadInput((*_BASE, "--meshcat", "--host", "no.such.host.invalid"), "--host",
        "--host unresolvable"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    from diagrams.sim_driver import RunSimDriver
    from diagrams.tasks import load_task_config
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    if not (args.lcm_url.startswith("memq://") or args.lcm_url.startswith("udpm://")):
        raise UsageError(f"--lcm-url {args.lcm_url}: give memq:// or udpm://HOST:PORT?ttl=N")
    config = checked("--scenario", load_task_config, args.task, args.scenario)
    hw = dataclasses.replace(config.scenario.hardware, lcm_url=args.lcm_url,
                             clock="simulation" if args.lcm_url == "memq://" else "wall")
    if args.expire_sec is not None:
        hw = dataclasses.replace(hw, expire_sec=args.expire_sec)
    scenario = checked("--expire-sec", lambda: dataclasses.replace(
        config.scenario, hardware=hw).validate())
    print(f"sim_driver: {args.task} station on {hw.lcm_url}: commands on {hw.arm_command_channel}"
          f" (torque mode, gravity compensated here, expiry {hw.expire_sec:g} s), status on "
          f"{hw.arm_status_channel} every {hw.control_period * 1e3:g} ms"
          + (f", hand on {hw.hand_command_channel} / {hw.hand_status_channel}"
             if type(scenario.grasp).__name__ == "FingerGrasp" else ""))
    meshcat = start_meshcat(args.host) if args.meshcat else None
    result = RunSimDriver(scenario, duration=args.duration, meshcat=meshcat)
    print(f"sim_driver: stopped at t = {result['sim_s']:.3f} s; commands applied in "
          f"{result['command_fraction']:.1%} of {result['ticks']} ticks")
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
