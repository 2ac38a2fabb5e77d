"""The station over Drake's Panda LCM protocol: the same scenario, the same
ports the compliant stack uses, and a Franka Panda (or the simulated driver)
at the other end of the channels.

    MakeHardwareStation(scenario, meshcat=None, lcm=None) -> HardwareStation

as manipulation's ``MakeHardwareStation(scenario, meshcat, hardware=True)``
and Drake's ``hardware_sim.py``: built from ``LcmInterfaceSystem``,
``LcmSubscriberSystem``/``LcmPublisherSystem`` and pydrake.manipulation's
Panda and WSG senders and receivers, with the channels, URL and control
mode of ``scenario.hardware`` (drake-franka-driver's names by default).

- ``panda_state`` (q, v: 7 + 7; rad, rad/s) from ``lcmt_panda_status``'s
  joint_position and joint_velocity;
- ``panda_contact_forces`` (7, N m) from its ``joint_torque_external``
  (libfranka's tau_ext_hat_filtered), into the wrench estimator, in place of
  the simulation's generalized contact forces (same port name);
- ``panda_actuation`` (7 Nm) goes out as a torque-mode ``lcmt_panda_command``
  through the safety gate (systems.hardware.panda_command_gate). The robot
  compensates gravity itself: the station says so (``robot_compensates_gravity``,
  from ``scenario.hardware``: the one place), and the controller omits g(q);
- with a FingerGrasp, ``gripper_command`` (width m, force N) and
  ``gripper_state`` (q_left, q_right = width / 2 m and their rates) over the
  hand channels with the WSG messages, as franka_hand_driver speaks them.

What only simulation knows (the object's true pose, contact results) is not
here. ``MakeRehearsalStation`` puts the simulated driver (diagrams.sim_driver)
in the same Diagram over ``memq://``: its plant's truth is exported for
judging a rehearsal, never used by the command path.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
from drake import (lcmt_panda_command, lcmt_panda_status, lcmt_schunk_wsg_command,
                   lcmt_schunk_wsg_status)
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (PandaCommandSender, PandaControlMode, PandaStatusReceiver,
                                  SchunkWsgCommandSender, SchunkWsgStatusReceiver)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from diagrams.scenario import FingerGrasp, Scenario
from diagrams.station import (TOOL_FRAME, AddStationPlant, MakeControllerPlant, MakeStation,
                              Station)
from systems.hardware.panda_command_gate import PandaCommandGate
from systems.hardware.panda_status_check import PandaStatusCheck

#: pydrake.manipulation's control-mode bits by the scenario's name.
CONTROL_MODES = {"torque": PandaControlMode.kTorque}


@dataclass
class HardwareStation(Station):
    """The hardware station's Diagram and handles: the LCM instance, the
    command gate (its ``fault`` output: 0 while commands go out) and, in a
    rehearsal only, the simulated driver's plant (``plant``, ``panda``; None
    on the lab's robot)."""
    lcm: object = None
    gate: PandaCommandGate = None
    status_subscriber: object = None
    command_subscriber: object = None       # the rehearsal's simulated driver's
    rehearsal: bool = False
    scenario_hardware: object = None        # the scenario's HardwareConfig
    #: The robot's hand is on the hand channels (its controller is the hand's own).
    hand: bool = False

    @property
    def has_fingers(self) -> bool:
        return self.hand or self.finger_controller is not None

    def Sync(self, root_context) -> None:
        """A rehearsal after its plant's reset: drop the messages of before
        and deliver a status of the new state (and no command) to the
        subscribers, as the driver's next tick would."""
        if not self.rehearsal:
            return
        from diagrams.sim_driver import status_message
        pc = self.plant.GetMyContextFromRoot(root_context)
        x = np.concatenate([self.plant.GetPositions(pc, self.panda)[:7],
                            self.plant.GetVelocities(pc, self.panda)[:7]])
        hw = self.scenario_hardware
        self.lcm.HandleSubscriptions(0)
        self.lcm.Publish(hw.arm_status_channel,
                         status_message(x, np.zeros(7), np.zeros(7), np.zeros(7),
                                        utime=int(root_context.get_time() * 1e6)).encode())
        self.lcm.Publish(hw.arm_command_channel, lcmt_panda_command().encode())
        self.lcm.HandleSubscriptions(0)
        for sub in (self.status_subscriber, self.command_subscriber):
            sub.ExecuteInitializationEvents(sub.GetMyMutableContextFromRoot(root_context))


def _width_gain(rows):
    return MatrixGain(np.asarray(rows, float))


def AddPandaLcmInterface(builder, scenario: Scenario, lcm, lcm_system, scene, *, dry_run=False):
    """The robot side's LCM systems in ``builder`` (``scene``: the scene's
    handles, for the controlled frame's model); returns the ports to export
    (inputs: name -> ports, outputs: name -> port), the gate and the status
    subscriber."""
    hw = scenario.hardware
    period = hw.control_period
    status_sub = builder.AddNamedSystem("panda_status_subscriber", LcmSubscriberSystem.Make(
        hw.arm_status_channel, lcmt_panda_status, lcm_system, use_cpp_serializer=True))
    check = builder.AddNamedSystem("panda_status_check", PandaStatusCheck(7))
    receiver = builder.AddNamedSystem("panda_status_receiver", PandaStatusReceiver(7))
    state = builder.AddNamedSystem("panda_state_mux", Multiplexer([7, 7]))
    builder.Connect(status_sub.get_output_port(), check.GetInputPort("lcmt_panda_status"))
    builder.Connect(check.GetOutputPort("lcmt_panda_status"), receiver.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("position_measured"), state.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("velocity_measured"), state.get_input_port(1))
    sender = builder.AddNamedSystem("panda_command_sender", PandaCommandSender(
        7, CONTROL_MODES[hw.control_mode]))
    gate = builder.AddNamedSystem("panda_command_gate", PandaCommandGate(
        lcm, hw.arm_command_channel, MakeControllerPlant(scenario, scene), TOOL_FRAME,
        period=period, status_timeout=hw.status_timeout, workspace_min=hw.workspace_min,
        workspace_max=hw.workspace_max, dry_run=dry_run, clock=hw.clock))
    builder.Connect(sender.get_output_port(), gate.GetInputPort("lcmt_panda_command"))
    builder.Connect(state.get_output_port(), gate.GetInputPort("panda_state"))
    builder.Connect(check.GetOutputPort("valid"), gate.GetInputPort("status_valid"))
    builder.Connect(check.GetOutputPort("utime"), gate.GetInputPort("status_utime"))
    inputs = {"panda_actuation": [sender.get_input_port(0), gate.GetInputPort("tau")]}
    outputs = {"panda_state": state.get_output_port(),
               "panda_contact_forces": receiver.GetOutputPort("torque_external"),
               "panda_torque_measured": receiver.GetOutputPort("torque_measured"),
               "command_fault": gate.GetOutputPort("fault")}
    if isinstance(scenario.grasp, FingerGrasp):
        split = builder.AddNamedSystem("gripper_command_demux", Demultiplexer(2))
        hand_sender = builder.AddNamedSystem("hand_command_sender", SchunkWsgCommandSender(
            default_force_limit=scenario.grasp.max_force))
        hand_pub = builder.AddNamedSystem("hand_command_publisher", LcmPublisherSystem.Make(
            hw.hand_command_channel, lcmt_schunk_wsg_command, lcm, period,
            use_cpp_serializer=True))
        builder.Connect(split.get_output_port(0), hand_sender.GetInputPort("position"))
        builder.Connect(split.get_output_port(1), hand_sender.GetInputPort("force_limit"))
        builder.Connect(hand_sender.get_output_port(), hand_pub.get_input_port())
        hand_sub = builder.AddNamedSystem("hand_status_subscriber", LcmSubscriberSystem.Make(
            hw.hand_status_channel, lcmt_schunk_wsg_status, lcm_system, use_cpp_serializer=True))
        hand_receiver = builder.AddNamedSystem("hand_status_receiver", SchunkWsgStatusReceiver())
        # (width, width rate) -> each finger's opening from the centre and its rate.
        halves = builder.AddNamedSystem("gripper_state_from_width", _width_gain(
            [[0.5, 0], [0.5, 0], [0, 0.5], [0, 0.5]]))
        builder.Connect(hand_sub.get_output_port(), hand_receiver.get_input_port(0))
        builder.Connect(hand_receiver.GetOutputPort("state"), halves.get_input_port())
        inputs["gripper_command"] = [split.get_input_port(0)]
        outputs["gripper_state"] = halves.get_output_port()
    return inputs, outputs, gate, status_sub


def _scene_handles(scenario: Scenario):
    """The scene's handles (grasp, frames, payload) from a scratch plant of
    the scenario: what the controller's model needs, on any station."""
    plant, _, _, scene = AddStationPlant(DiagramBuilder(), dataclasses.replace(scenario))
    return scene


def _export(builder, inputs, outputs):
    for name, ports in inputs.items():
        port = builder.ExportInput(ports[0], name)
        for other in ports[1:]:
            builder.ConnectInput(name, other)
    for name, port in outputs.items():
        builder.ExportOutput(port, name)


def MakeHardwareStation(scenario: Scenario, meshcat=None, lcm=None,
                        dry_run: bool = False) -> HardwareStation:
    """The station against a driver at ``scenario.hardware.lcm_url`` (or the
    given DrakeLcm). Inputs ``panda_actuation`` (and ``gripper_command``);
    outputs ``panda_state``, ``panda_contact_forces`` (joint_torque_external),
    ``panda_torque_measured``, ``command_fault`` (and ``gripper_state``).
    ``meshcat`` is accepted for the same signature; the robot is drawn by
    nothing here (no plant). ``dry_run``: the gate publishes nothing."""
    scenario = dataclasses.replace(scenario)
    scenario.validate()
    lcm = lcm if lcm is not None else DrakeLcm(scenario.hardware.lcm_url)
    builder = DiagramBuilder()
    lcm_system = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    scene = _scene_handles(scenario)
    inputs, outputs, gate, status_sub = AddPandaLcmInterface(
        builder, scenario, lcm, lcm_system, scene, dry_run=dry_run or scenario.hardware.dry_run)
    _export(builder, inputs, outputs)
    diagram = builder.Build()
    diagram.set_name("hardware_station")
    return HardwareStation(diagram, None, None, None, scene, None, robot_compensates_gravity=
                           scenario.hardware.robot_compensates_gravity, lcm=lcm, gate=gate,
                           status_subscriber=status_sub, scenario_hardware=scenario.hardware,
                           hand=isinstance(scenario.grasp, FingerGrasp))


def MakeRehearsalStation(scenario: Scenario, meshcat=None, dry_run: bool = False) -> HardwareStation:
    """The hardware station and the simulated driver in one Diagram over one
    ``memq://`` LCM: the command path goes through the messages only. Besides
    the hardware station's ports it exports the driver plant's truth
    (``object_state``, ``object_contact_forces``, ``body_poses``,
    ``contact_results``, ``plant_state``, ``query_object``, input
    ``applied_spatial_force``) to judge the rehearsal by, and
    ``driver_command_ok``."""
    from diagrams.sim_driver import AddSimDriver
    scenario = dataclasses.replace(scenario)
    scenario.validate()
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    lcm_system = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    driver = AddSimDriver(builder, scenario, lcm, lcm_system, meshcat=meshcat)
    inputs, outputs, gate, status_sub = AddPandaLcmInterface(
        builder, scenario, lcm, lcm_system, driver.station.scene,
        dry_run=dry_run or scenario.hardware.dry_run)
    sim = driver.station_system
    for name in ("object_state", "object_contact_forces", "body_poses", "contact_results",
                 "plant_state", "query_object"):
        outputs[name] = sim.GetOutputPort(name)
    outputs["driver_command_ok"] = driver.torque_driver.GetOutputPort("command_ok")
    inputs["applied_spatial_force"] = [sim.GetInputPort("applied_spatial_force")]
    _export(builder, inputs, outputs)
    diagram = builder.Build()
    diagram.set_name("rehearsal_station")
    s = driver.station
    return HardwareStation(diagram, s.plant, s.scene_graph, s.panda, s.scene,
                           s.finger_controller, robot_compensates_gravity=
                           scenario.hardware.robot_compensates_gravity, lcm=lcm, gate=gate,
                           status_subscriber=status_sub,
                           command_subscriber=driver.command_subscriber, rehearsal=True,
                           scenario_hardware=scenario.hardware)


def MakeScenarioStation(scenario: Scenario, meshcat=None) -> Station:
    """The station ``scenario.hardware.station`` names: the simulation, the
    LCM interface to a driver, or the rehearsal in this process."""
    kind = scenario.hardware.station
    if kind == "lcm":
        return MakeHardwareStation(scenario, meshcat)
    if kind == "rehearsal":
        return MakeRehearsalStation(scenario, meshcat)
    return MakeStation(scenario, meshcat)


#: The exit status of an app whose commands the safety gate stopped.
EXIT_SAFETY_STOP = 4


class SafetyStop(RuntimeError):
    """The command gate stopped sending; ``code`` is a key of FAULTS."""
    def __init__(self, code: int, time_s: float):
        from systems.hardware.panda_command_gate import FAULTS
        self.code, self.time_s = int(code), float(time_s)
        super().__init__(f"commands stopped at t = {time_s:.3f} s: {FAULTS.get(code, code)}")


def GuardSimulator(simulator, gate: PandaCommandGate, on_tick=None) -> None:
    """A Simulator monitor that raises SafetyStop (out of AdvanceTo) once the
    gate's ``fault`` is set (the gate has already stopped publishing);
    ``on_tick`` (root context) runs first, e.g. to print a dry run's commands."""
    def monitor(root_context):
        if on_tick is not None:
            on_tick(root_context)
        code = gate.fault(gate.GetMyContextFromRoot(root_context))
        if code:
            raise SafetyStop(code, root_context.get_time())
    simulator.set_monitor(monitor)


def AdvanceGuarded(simulator, gate: PandaCommandGate, t_end: float) -> None:
    """AdvanceTo(t_end) with the gate's guard: raises SafetyStop on a fault."""
    GuardSimulator(simulator, gate)
    simulator.AdvanceTo(t_end)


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
