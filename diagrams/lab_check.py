"""The first steps on a robot, before any task: each one the compliant stack
on the hardware station (no task, nothing that only simulation knows).

- ``dry-run``: read the status, hold the current pose, print the torques that
  would be commanded; publish nothing;
- ``gravity``: command zero torque for ``duration`` s: with the robot
  compensating gravity (torque mode) the arm must stay where it is; the
  joint drift is reported;
- ``first-move``: hold the current pose, then move the controlled frame by
  ``offset`` (m, world) at ``speed`` (m/s), then hold: the impedance
  controller's first motion, slowly.

``RunLabCheck(scenario, step, ...)`` runs one step against the station that
``scenario.hardware`` names: a driver at ``lcm_url`` (the robot's PC, or
apps.sim_driver in another process) or, on ``memq://``, the simulated driver
in this process. It raises SafetyStop when the command gate stops."""

import dataclasses
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.compliant import AddCompliantStack
from diagrams.hardware_station import GuardSimulator, MakeScenarioStation

STEPS = ("dry-run", "gravity", "first-move")


class NoStatus(RuntimeError):
    """No status came from the driver within the wait."""


def _wait_for_status(station, simulator, wait_s: float) -> None:
    """Deliver the driver's first status to the station's subscriber."""
    if station.rehearsal:
        station.Sync(simulator.get_mutable_context())
        return
    sub = station.status_subscriber
    sub_context = sub.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    if sub.WaitForMessage(0, timeout=wait_s) == 0:
        raise NoStatus(f"no status on {station.scenario_hardware.arm_status_channel} within "
                       f"{wait_s:g} s over {station.scenario_hardware.lcm_url}")
    sub.ExecuteInitializationEvents(sub_context)


def _hand_hold(builder, station, station_system, scenario):
    """Hold the hand as it is meant to start (open, or closed on the object)."""
    if station.has_fingers:
        width = 0.0 if station.scene.starts_in_hand else scenario.grasp.initial_width
        hand = builder.AddNamedSystem("hand_hold", ConstantVectorSource(
            [width, scenario.grasp.max_force]))
        builder.Connect(hand.get_output_port(), station_system.GetInputPort("gripper_command"))


def RunLabCheck(scenario, step: str, *, duration: float = 2.0, offset=(0.0, 0.0, 0.02),
                speed: float = 0.01, realtime: bool = True, wait_s: float = 2.0,
                print_every: float = 0.1, out=print) -> dict:
    """Run one step (see the module's docstring); returns what it measured:
    the joint drift (rad, max over joints), the controlled frame's start and
    end position (m; not for ``gravity``) and the control ticks' rate (per
    wall-clock second) and largest gap (s)."""
    if step not in STEPS:
        raise ValueError(f"step {step!r}: choose one of {', '.join(STEPS)}")
    if not (duration > 0 and speed > 0):
        raise ValueError("duration (s) and speed (m/s) must be positive")
    hw = dataclasses.replace(scenario.hardware,
                             dry_run=scenario.hardware.dry_run or step == "dry-run")
    scenario = dataclasses.replace(scenario, hardware=hw).validate()
    dt = scenario.plant_config.time_step
    builder = DiagramBuilder()
    stack = None
    if step == "gravity":                   # zero torque, no controller
        station = MakeScenarioStation(scenario)
        station_system = builder.AddNamedSystem("station", station.diagram)
        zero = builder.AddNamedSystem("zero_torque", ConstantVectorSource(np.zeros(7)))
        builder.Connect(zero.get_output_port(), station_system.GetInputPort("panda_actuation"))
    else:
        stack = AddCompliantStack(builder, scenario)
        station, station_system = stack.station, stack.station_system
    _hand_hold(builder, station, station_system, scenario)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0 if realtime else 0.0)
    context = simulator.get_mutable_context()
    _wait_for_status(station, simulator, wait_s)
    state = station_system.GetOutputPort("panda_state")
    x0 = state.Eval(station_system.GetMyContextFromRoot(context)).copy()
    X_WC0 = None
    if stack is not None:
        stack.substepper.GetInputPort("action").FixValue(
            stack.substepper.GetMyMutableContextFromRoot(context), np.zeros(6))
        cc = stack.controller.GetMyMutableContextFromRoot(context)
        X_WC0 = RigidTransform(stack.controller.GetOutputPort("X_WC").Eval(cc))
        stack.controller.SetInitialTorque(cc, np.zeros(7))
        sc = stack.substepper.GetMyMutableContextFromRoot(context)
        stack.substepper.Hold(sc, X_WC0)
    ticks, last_print = [], [-1.0]

    def on_tick(root_context):
        ticks.append(time.perf_counter())
        t = root_context.get_time()
        if hw.dry_run and stack is not None and t - last_print[0] >= print_every - 1e-9:
            last_print[0] = t
            tau = stack.controller.GetOutputPort("tau").Eval(
                stack.controller.GetMyContextFromRoot(root_context))
            out(f"t = {t:6.3f} s  would command tau = {np.array2string(tau, precision=2)} Nm")
    GuardSimulator(simulator, station.gate, on_tick=on_tick)
    simulator.Initialize()
    if step == "first-move":               # a ramp of the held pose, one tick at a time
        target = np.asarray(offset, float)
        k = max(1, int(np.ceil(np.linalg.norm(target) / speed / dt)))
        for i in range(1, k + 1):
            stack.substepper.Hold(sc, RigidTransform(X_WC0.rotation(),
                                                     X_WC0.translation() + (i / k) * target))
            simulator.AdvanceTo(i * dt)
    simulator.AdvanceTo(context.get_time() + duration)
    x1 = state.Eval(station_system.GetMyContextFromRoot(context))
    result = dict(step=step, sim_s=context.get_time(),
                  joint_drift_rad=float(np.abs(x1[:7] - x0[:7]).max()))
    if stack is not None:
        X_WC1 = RigidTransform(stack.controller.GetOutputPort("X_WC").Eval(cc))
        result.update(p_WC_start=X_WC0.translation().tolist(),
                      p_WC_end=X_WC1.translation().tolist())
    wall = np.array(ticks)
    if len(wall) > 1:
        result.update(ticks_per_s=float((len(wall) - 1) / (wall[-1] - wall[0])),
                      largest_gap_s=float(np.diff(wall).max()))
    return result
