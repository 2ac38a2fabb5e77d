"""The simulated driver: the station's plant behind exactly what
drake-franka-driver (franka_driver and franka_hand_driver) speaks.

- ``PANDA_COMMAND`` (lcmt_panda_command, torque mode) in: the command's
  torques plus the robot's own gravity compensation; a command older than
  ``expire_sec`` (or none, or one of the wrong joint count or mode) gives
  gravity compensation and damping, so the arm holds where it is
  (systems.hardware.franka_torque_driver);
- ``PANDA_STATUS`` (lcmt_panda_status) out every control period (1 kHz):
  q, dq, q_d = q and dq_d = dq (torque mode), ddq_d = 0, tau_J (the applied
  torque), tau_J_d (the command), joint_torque_external (the plant's
  generalized contact forces on the arm joints, in place of libfranka's
  tau_ext_hat_filtered); utime on the driver's clock;
- with fingers, ``PANDA_HAND_COMMAND`` (lcmt_schunk_wsg_command: target
  width mm, force N) in, and ``PANDA_HAND_STATUS`` (lcmt_schunk_wsg_status:
  width mm, speed mm/s, force 0 as franka_hand_driver sends) out every
  ``hand_status_period`` (100 ms).

Channels, rates and expiry are the scenario's (``scenario.hardware``).
``AddSimDriver`` puts it in a builder beside the hardware station (one
process, ``memq://``: diagrams.hardware_station.MakeRehearsalStation);
``MakeSimDriver`` builds it alone for apps.sim_driver (its own process)."""

import dataclasses
from dataclasses import dataclass

import numpy as np
from drake import (lcmt_panda_command, lcmt_panda_status, lcmt_schunk_wsg_command,
                   lcmt_schunk_wsg_status)
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (PandaStatusSender, SchunkWsgCommandReceiver,
                                  SchunkWsgStatusSender)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, MatrixGain, Multiplexer

from diagrams.scenario import FingerGrasp, Scenario
from diagrams.station import AddStationVisualizers, MakeControllerPlant, MakeStation, Station
from systems.hardware.franka_torque_driver import FrankaTorqueDriver
from systems.hardware.lcm_codec import STATUS_ARRAYS


@dataclass
class SimDriver:
    """Handles: the simulated station, its system in the builder, the torque
    driver, the command subscriber and the LCM instance."""
    station: Station
    station_system: object
    torque_driver: FrankaTorqueDriver
    command_subscriber: object
    lcm: object


def status_message(x, tau_measured, tau_commanded, tau_external, utime: int) -> lcmt_panda_status:
    """A lcmt_panda_status of 7 joints as drake-franka-driver fills it in
    torque mode (x = q, v: rad, rad/s; torques Nm; utime us)."""
    msg = lcmt_panda_status()
    msg.utime, msg.num_joints = int(utime), 7
    q, v = list(map(float, x[:7])), list(map(float, x[7:14]))
    values = dict(joint_position=q, joint_position_desired=q, joint_velocity=v,
                  joint_velocity_desired=v, joint_acceleration_desired=[0.0] * 7,
                  joint_torque=list(map(float, tau_measured)),
                  joint_torque_desired=list(map(float, tau_commanded)),
                  joint_torque_external=list(map(float, tau_external)))
    for name in STATUS_ARRAYS:
        setattr(msg, name, values[name])
    msg.control_mode = lcmt_panda_status.CONTROL_MODE_TORQUE
    msg.robot_mode = lcmt_panda_status.kMove
    msg.control_command_success_rate = 1.0
    return msg


def AddSimDriver(builder, scenario: Scenario, lcm, lcm_system, meshcat=None) -> SimDriver:
    """The simulated station and the driver's message handling in ``builder``."""
    hw = scenario.hardware
    station = MakeStation(scenario)
    sim = builder.AddNamedSystem("sim_station", station.diagram)
    cmd_sub = builder.AddNamedSystem("driver_command_subscriber", LcmSubscriberSystem.Make(
        hw.arm_command_channel, lcmt_panda_command, lcm_system))
    driver = builder.AddNamedSystem("franka_torque_driver", FrankaTorqueDriver(
        MakeControllerPlant(scenario, station.scene), expire_sec=hw.expire_sec, clock=hw.clock))
    builder.Connect(cmd_sub.get_output_port(), driver.GetInputPort("lcmt_panda_command"))
    builder.Connect(sim.GetOutputPort("panda_state"), driver.GetInputPort("panda_state"))
    builder.Connect(driver.GetOutputPort("actuation"), sim.GetInputPort("panda_actuation"))
    split = builder.AddNamedSystem("driver_state_demux", Demultiplexer([7, 7]))
    builder.Connect(sim.GetOutputPort("panda_state"), split.get_input_port())
    status = builder.AddNamedSystem("driver_status_sender", PandaStatusSender(7))
    zeros = builder.AddNamedSystem("driver_zero_acceleration", ConstantVectorSource(np.zeros(7)))
    for name, port in (("position_commanded", split.get_output_port(0)),
                       ("position_measured", split.get_output_port(0)),
                       ("velocity_commanded", split.get_output_port(1)),
                       ("velocity_measured", split.get_output_port(1)),
                       ("acceleration_commanded", zeros.get_output_port()),
                       ("torque_commanded", driver.GetOutputPort("torque_commanded")),
                       ("torque_measured", driver.GetOutputPort("actuation")),
                       ("torque_external", sim.GetOutputPort("panda_contact_forces"))):
        builder.Connect(port, status.GetInputPort(name))
    status_pub = builder.AddNamedSystem("driver_status_publisher", LcmPublisherSystem.Make(
        hw.arm_status_channel, lcmt_panda_status, lcm, hw.control_period,
        use_cpp_serializer=True))
    builder.Connect(status.get_output_port(), status_pub.get_input_port())
    if isinstance(scenario.grasp, FingerGrasp):
        _AddSimHand(builder, scenario, station, sim, lcm, lcm_system)
    if meshcat is not None:
        AddStationVisualizers(builder, sim.GetOutputPort("query_object"),
                              sim.GetOutputPort("contact_results"), meshcat,
                              contact=scenario.visualize_contact)
    return SimDriver(station, sim, driver, cmd_sub, lcm)


def _AddSimHand(builder, scenario, station, sim, lcm, lcm_system):
    hw, grasp, scene = scenario.hardware, scenario.grasp, station.scene
    width0 = scene.grasp_width if scene.starts_in_hand else grasp.initial_width
    sub = builder.AddNamedSystem("driver_hand_command_subscriber", LcmSubscriberSystem.Make(
        hw.hand_command_channel, lcmt_schunk_wsg_command, lcm_system, use_cpp_serializer=True))
    receiver = builder.AddNamedSystem("driver_hand_command_receiver", SchunkWsgCommandReceiver(
        initial_position=width0, initial_force=grasp.max_force))
    mux = builder.AddNamedSystem("driver_gripper_command_mux", Multiplexer([1, 1]))
    builder.Connect(sub.get_output_port(), receiver.GetInputPort("command_message"))
    builder.Connect(receiver.GetOutputPort("position"), mux.get_input_port(0))
    builder.Connect(receiver.GetOutputPort("force_limit"), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), sim.GetInputPort("gripper_command"))
    width = builder.AddNamedSystem("driver_hand_width", MatrixGain(
        np.array([[1.0, 1.0, 0, 0], [0, 0, 1.0, 1.0]])))
    force = builder.AddNamedSystem("driver_hand_force", ConstantVectorSource([0.0]))
    sender = builder.AddNamedSystem("driver_hand_status_sender", SchunkWsgStatusSender())
    pub = builder.AddNamedSystem("driver_hand_status_publisher", LcmPublisherSystem.Make(
        hw.hand_status_channel, lcmt_schunk_wsg_status, lcm, hw.hand_status_period,
        use_cpp_serializer=True))
    builder.Connect(sim.GetOutputPort("gripper_state"), width.get_input_port())
    builder.Connect(width.get_output_port(), sender.get_input_port(0))
    builder.Connect(force.get_output_port(), sender.get_input_port(1))
    builder.Connect(sender.get_output_port(), pub.get_input_port())


def MakeSimDriver(scenario: Scenario, lcm=None, meshcat=None):
    """The simulated driver alone (for its own process): returns (Diagram,
    SimDriver). ``lcm``: a DrakeLcm, else one on ``scenario.hardware.lcm_url``."""
    scenario = dataclasses.replace(scenario)
    scenario.validate()
    lcm = lcm if lcm is not None else DrakeLcm(scenario.hardware.lcm_url)
    builder = DiagramBuilder()
    lcm_system = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    handles = AddSimDriver(builder, scenario, lcm, lcm_system, meshcat)
    diagram = builder.Build()
    diagram.set_name("sim_driver")
    return diagram, handles


def RunSimDriver(scenario: Scenario, *, duration: float = float("inf"), realtime: bool = True,
                 meshcat=None, report_every: float = 1.0, out=print) -> dict:
    """Run the simulated driver on ``scenario.hardware.lcm_url`` from the
    scenario's initial state for ``duration`` s (Ctrl-C stops it), in real
    time unless ``realtime`` is False; every ``report_every`` s prints the
    sim time and whether a fresh command is being applied. Returns the sim
    time reached and the fraction of ticks that applied a fresh command."""
    from pydrake.systems.analysis import Simulator
    diagram, handles = MakeSimDriver(scenario, meshcat=meshcat)
    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(1.0 if realtime else 0.0)
    context = simulator.get_mutable_context()
    driver = handles.torque_driver
    counts = [0, 0]

    def monitor(root_context):
        ok = driver.GetOutputPort("command_ok").Eval(driver.GetMyContextFromRoot(root_context))[0]
        counts[0] += 1
        counts[1] += int(ok)
    simulator.set_monitor(monitor)
    simulator.Initialize()
    t = 0.0
    try:
        while t < duration:
            t = min(duration, t + report_every)
            simulator.AdvanceTo(t)
            out(f"t = {t:8.3f} s  commands applied in {counts[1]} of {counts[0]} ticks")
    except KeyboardInterrupt:
        pass
    return dict(sim_s=context.get_time(), ticks=counts[0],
                command_fraction=counts[1] / counts[0] if counts[0] else 0.0)
