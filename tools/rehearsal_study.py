"""The hardware path against the plain simulation (docs/hardware.md):

    PYTHONPATH=. nice -n 10 python tools/rehearsal_study.py peg_in_hole 0,1
    PYTHONPATH=. nice -n 10 python tools/rehearsal_study.py pick_and_place 0 --ticks-per-substep 2
    PYTHONPATH=. nice -n 19 python tools/rehearsal_study.py screw 0 --phases

prints diagrams.rehearsal.CompareRehearsal's records as JSON; a third mode,
``--controller-only``, times the controller side alone over memq:// (the
hardware station, impedance controller and sub-stepper, a status fed every
tick, no plant)."""

import argparse
import dataclasses
import json
import time

import numpy as np


def controller_only(task: str, ticks: int = 3000) -> dict:
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from diagrams.compliant import AddCompliantStack
    from diagrams.sim_driver import status_message
    from diagrams.tasks import load_task_config
    sc = load_task_config(task).scenario
    sc = dataclasses.replace(sc, hardware=dataclasses.replace(sc.hardware, station="lcm"))
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, sc)
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    lcm, dt = stack.station.lcm, sc.plant_config.time_step
    sent = []
    lcm.Subscribe(sc.hardware.arm_command_channel, lambda data: sent.append(1))
    x = np.concatenate([sc.robot.q0, np.zeros(7)])
    zeros = np.zeros(7)

    def status(k):
        lcm.Publish(sc.hardware.arm_status_channel,
                    status_message(x, zeros, zeros, zeros, k * 1000).encode())
    status(0)
    lcm.HandleSubscriptions(0)
    sub = stack.station.status_subscriber
    sub.ExecuteInitializationEvents(sub.GetMyMutableContextFromRoot(context))
    sub_ctx = stack.substepper.GetMyMutableContextFromRoot(context)
    stack.substepper.GetInputPort("action").FixValue(sub_ctx, np.zeros(6))
    cc = stack.controller.GetMyMutableContextFromRoot(context)
    stack.substepper.Hold(sub_ctx, RigidTransform(stack.controller.GetOutputPort("X_WC").Eval(cc)))
    simulator.Initialize()
    wall = []
    for k in range(ticks):
        status(k + 1)
        simulator.AdvanceTo((k + 1) * dt)
        lcm.HandleSubscriptions(0)
        wall.append(time.perf_counter())
    w = np.array(wall[100:])
    gaps = np.diff(w)
    return dict(task=task, ticks=len(w) - 1, ticks_per_s=(len(w) - 1) / (w[-1] - w[0]),
                median_tick_s=float(np.median(gaps)), largest_gap_s=float(gaps.max()),
                commands_sent=len(sent))


def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task")
    p.add_argument("seeds", nargs="?", default="0", help="comma-separated seeds")
    p.add_argument("--ticks-per-substep", type=int, default=None)
    p.add_argument("--controller-only", action="store_true")
    p.add_argument("--phases", action="store_true",
                   help="also each run's policy phases: [phase, first tick, ticks, finger "
                        "width the policy read at the phase's last tick (m)]")
    args = p.parse_args()
    if args.controller_only:
        print(json.dumps(controller_only(args.task)))
        return
    from diagrams.rehearsal import CompareRehearsal
    from diagrams.tasks import load_task_config
    config = load_task_config(args.task)
    if args.ticks_per_substep is not None:
        s = config.scenario
        config = dataclasses.replace(config, scenario=dataclasses.replace(
            s, substepper=dataclasses.replace(s.substepper,
                                              ticks_per_substep=args.ticks_per_substep)))
    print(json.dumps(CompareRehearsal(args.task, [int(v) for v in args.seeds.split(",")],
                                      config, phases=args.phases), indent=1))


if __name__ == "__main__":
    main()
