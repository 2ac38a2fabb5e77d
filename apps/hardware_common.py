"""Command-line pieces shared by the apps that can run on the hardware
station (apps.run_task, apps.reproduce, apps.lab_check): its flags, the
scenario they set, the line that says what the run connects to, and the
safety stop's exit status."""

import dataclasses
import sys

from apps.common import UsageError

#: Exit status when the safety gate stopped the commands (stale status, a
#: refused message, a limit or the workspace box).
EXIT_SAFETY_STOP = 4


def add_hardware_arguments(p, tasks: bool = True) -> None:
    if tasks:
        p.add_argument("--hardware", action="store_true",
                       help="run on the hardware station over Drake's Panda LCM protocol "
                            "(with the default --lcm-url memq:// against the simulated driver "
                            "in this process)")
    p.add_argument("--lcm-url", metavar="URL", default=None,
                   help="LCM URL of the driver (default: the scenario's, memq://: this "
                        "process only; the lab: e.g. udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("--dry-run", action="store_true",
                   help="read the status and print what would be commanded; publish nothing")


def hardware_scenario(scenario, args, allow_network: bool = False):
    """The scenario with ``hardware`` set from the flags: memq:// gives the
    rehearsal in this process; another URL a driver elsewhere (only where
    ``allow_network``). UsageError before any work on a bad combination."""
    if getattr(args, "dry_run", False) and not getattr(args, "hardware", True):
        raise UsageError("--dry-run: only with --hardware")
    if args.lcm_url is not None and not getattr(args, "hardware", True):
        raise UsageError("--lcm-url: only with --hardware")
    hw = scenario.hardware
    url = args.lcm_url if args.lcm_url is not None else hw.lcm_url
    if not (url.startswith("memq://") or url.startswith("udpm://") or url.startswith("tcpq://")):
        raise UsageError(f"--lcm-url {url}: not an LCM URL (memq://, udpm://HOST:PORT?ttl=N)")
    if url == "memq://":
        station = "rehearsal"
    elif allow_network:
        station, hw = "lcm", dataclasses.replace(hw, clock="wall")
    else:
        raise UsageError(f"--lcm-url {url}: a task reads the simulation's truth (object poses, "
                         "contact) to reset and to judge success, which a driver in another "
                         "process does not send; rehearse a task with memq:// and take the "
                         "lab steps with apps.lab_check (README: From simulation to the lab)")
    hw = dataclasses.replace(hw, station=station, lcm_url=url, dry_run=bool(args.dry_run))
    return dataclasses.replace(scenario, hardware=hw).validate()


def describe_connection(scenario) -> str:
    """One line: what the run connects to."""
    hw = scenario.hardware
    where = ("the simulated driver in this process" if hw.station == "rehearsal"
             else "a driver (drake-franka-driver or apps.sim_driver)")
    line = (f"hardware: {where} over {hw.lcm_url}: {hw.control_mode} commands on "
            f"{hw.arm_command_channel}, status on {hw.arm_status_channel}")
    if type(scenario.grasp).__name__ == "FingerGrasp":
        line += f", hand on {hw.hand_command_channel} / {hw.hand_status_channel}"
    line += f"; stop when the status is older than {hw.status_timeout * 1e3:.0f} ms"
    return line + ("; dry run: nothing is published" if hw.dry_run else "")


def report_safety_stop(stop) -> int:
    """The one-line error and the exit status of a safety stop."""
    print(f"error: {stop}", file=sys.stderr)
    return EXIT_SAFETY_STOP
