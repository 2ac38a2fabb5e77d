"""The hardware station over Drake's Panda LCM protocol and the simulated
driver, in one process over memq:// only (nothing goes to the network)."""

import dataclasses

import numpy as np
import pytest
from drake import (lcmt_panda_command, lcmt_panda_status, lcmt_schunk_wsg_command,
                   lcmt_schunk_wsg_status)
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import PandaCommandSender, PandaControlMode
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmPublisherSystem
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.hardware_station import (AdvanceGuarded, GuardSimulator, MakeHardwareStation,
                                       SafetyStop)
from diagrams.scenario import FingerGrasp, Scenario, WeldGrasp
from diagrams.sim_driver import AddSimDriver
from diagrams.station import MakeControllerPlant
from models.scenes import PegHoleScene, PickPlaceScene
from pydrake.systems.lcm import LcmInterfaceSystem

Q = np.array([0.1, -0.4, 0.2, -2.2, 0.3, 1.8, 0.7])      # rad, inside the joint limits
FIELDS = ("joint_position", "joint_position_desired", "joint_velocity", "joint_velocity_desired",
          "joint_acceleration_desired", "joint_torque", "joint_torque_desired",
          "joint_torque_external")


def hand_written_status(utime, q=Q, v=None, tau_ext=None, n=7):
    """A status as drake-franka-driver writes it, by hand."""
    msg = lcmt_panda_status()
    msg.utime, msg.num_joints = int(utime), n
    v = np.arange(1, n + 1) * 0.01 if v is None else v
    tau_ext = np.arange(1, n + 1) * -0.5 if tau_ext is None else tau_ext
    values = {"joint_position": q[:n], "joint_velocity": v[:n],
              "joint_torque_external": tau_ext[:n]}
    for f in FIELDS:
        setattr(msg, f, [float(x) for x in values.get(f, np.zeros(n))])
    return msg


class Listener:
    """Counts and keeps the messages of a channel (memq://: this process)."""
    def __init__(self, lcm, channel, kind):
        self.messages = []
        lcm.Subscribe(channel, lambda data: self.messages.append(kind.decode(data)))


def _station(grasp=None, dry_run=False, **hardware):
    scene = PickPlaceScene() if isinstance(grasp, FingerGrasp) else PegHoleScene()
    scenario = Scenario(scene=scene, grasp=grasp or WeldGrasp())
    scenario.hardware = dataclasses.replace(scenario.hardware, station="lcm", **hardware)
    lcm = DrakeLcm("memq://")
    station = MakeHardwareStation(scenario, lcm=lcm, dry_run=dry_run)
    simulator = Simulator(station.diagram)
    return scenario, lcm, station, simulator


def _tick(lcm, simulator, k, msg=None, period=0.001):
    """Publish the driver's status of tick k (unless None: lost), advance a tick."""
    if msg is not None:
        lcm.Publish("PANDA_STATUS", msg.encode())
    simulator.AdvanceTo((k + 1) * period)
    lcm.HandleSubscriptions(0)


def test_status_fields_to_ports_and_torque_to_command_fields():
    _, lcm, station, simulator = _station()
    commands = Listener(lcm, "PANDA_COMMAND", lcmt_panda_command)
    context = simulator.get_mutable_context()
    # Nm, each joint its own, a step within the 1000 Nm/s rate limit (1 Nm a tick).
    tau = np.array([0.1, -0.2, 0.3, -0.4, 0.5, -0.25, 0.125])
    station.diagram.GetInputPort("panda_actuation").FixValue(context, tau * 0)
    simulator.Initialize()
    for k in range(3):
        _tick(lcm, simulator, k, hand_written_status(1000 * (k + 1)))
    x = station.diagram.GetOutputPort("panda_state").Eval(context)
    np.testing.assert_array_equal(x[:7], Q)                              # rad, joint order kept
    np.testing.assert_allclose(x[7:], np.arange(1, 8) * 0.01)            # rad/s
    np.testing.assert_allclose(station.diagram.GetOutputPort("panda_contact_forces").Eval(context),
                               np.arange(1, 8) * -0.5)                   # joint_torque_external
    station.diagram.GetInputPort("panda_actuation").FixValue(context, tau)
    n_before = len(commands.messages)
    for k in range(3, 6):
        _tick(lcm, simulator, k, hand_written_status(1000 * (k + 1)))
    assert len(commands.messages) > n_before
    last = commands.messages[-1]
    assert last.num_joint_torque == 7 and last.num_joint_position == 0
    assert last.control_mode_expected == lcmt_panda_status.CONTROL_MODE_TORQUE
    np.testing.assert_array_equal(last.joint_torque, tau)               # Nm, joint order kept
    # utime: the context time in microseconds at the publish (a 1 ms grid).
    assert last.utime % 1000 == 0 and 0 < last.utime <= 6000


def test_hand_width_and_force_over_the_hand_channels():
    _, lcm, station, simulator = _station(FingerGrasp())
    hand = Listener(lcm, "PANDA_HAND_COMMAND", lcmt_schunk_wsg_command)
    context = simulator.get_mutable_context()
    station.diagram.GetInputPort("panda_actuation").FixValue(context, np.zeros(7))
    station.diagram.GetInputPort("gripper_command").FixValue(context, [0.04, 30.0])  # m, N
    status = lcmt_schunk_wsg_status()
    status.utime, status.actual_position_mm, status.actual_speed_mm_per_s = 5, 50.0, -10.0
    lcm.Publish("PANDA_HAND_STATUS", status.encode())
    simulator.AdvanceTo(0.003)
    lcm.HandleSubscriptions(0)
    assert hand.messages and hand.messages[-1].target_position_mm == pytest.approx(40.0)
    assert hand.messages[-1].force == pytest.approx(30.0)
    # 50 mm between the fingers: each 25 mm from the centre, closing 5 mm/s each.
    np.testing.assert_allclose(station.diagram.GetOutputPort("gripper_state").Eval(context),
                               [0.025, 0.025, -0.005, -0.005])


def test_status_loss_stops_commands_within_the_limit():
    scenario, lcm, station, simulator = _station(status_timeout=0.02)
    commands = Listener(lcm, "PANDA_COMMAND", lcmt_panda_command)
    context = simulator.get_mutable_context()
    station.diagram.GetInputPort("panda_actuation").FixValue(context, np.zeros(7))
    GuardSimulator(simulator, station.gate)
    simulator.Initialize()
    for k in range(50):                                    # 50 ms of status, then none
        _tick(lcm, simulator, k, hand_written_status(1000 * (k + 1)))
    assert commands.messages
    with pytest.raises(SafetyStop) as stop:
        for k in range(50, 200):
            if simulator.get_context().get_time() >= 0.2:
                break
            AdvanceGuarded(simulator, station.gate, (k + 1) * 0.001)
            lcm.HandleSubscriptions(0)
    assert stop.value.code == 1 and "status older" in str(stop.value)
    assert stop.value.time_s <= 0.050 + 0.02 + 0.002
    lcm.HandleSubscriptions(0)
    last_sent = max(m.utime for m in commands.messages) * 1e-6
    assert last_sent <= 0.050 + 0.02 + 1e-9                  # nothing sent past the limit


def test_wrong_joint_count_is_refused_on_both_sides():
    _, lcm, station, simulator = _station()
    commands = Listener(lcm, "PANDA_COMMAND", lcmt_panda_command)
    context = simulator.get_mutable_context()
    station.diagram.GetInputPort("panda_actuation").FixValue(context, np.zeros(7))
    GuardSimulator(simulator, station.gate)
    simulator.Initialize()
    for k in range(5):
        _tick(lcm, simulator, k, hand_written_status(1000 * (k + 1)))
    sent = len(commands.messages)
    # Drake's PandaStatusReceiver would abort the process on this message.
    lcm.Publish("PANDA_STATUS", hand_written_status(6000, n=6).encode())
    with pytest.raises(SafetyStop) as stop:
        for k in range(5, 10):
            AdvanceGuarded(simulator, station.gate, (k + 1) * 0.001)
            lcm.HandleSubscriptions(0)
    assert stop.value.code == 2
    assert len(commands.messages) <= sent + 1       # the tick's publish came before the message
    # The driver side: a 6-joint torque command is not applied (damping instead).
    from systems.hardware.franka_torque_driver import FrankaTorqueDriver
    scenario = Scenario(scene=PegHoleScene())
    from diagrams.station import AddStationPlant
    from pydrake.systems.framework import DiagramBuilder as B
    scene = AddStationPlant(B(), scenario)[3]
    driver = FrankaTorqueDriver(MakeControllerPlant(scenario, scene))
    dc = driver.CreateDefaultContext()
    msg = lcmt_panda_command()
    msg.utime, msg.num_joint_torque, msg.joint_torque = 0, 6, [5.0] * 6
    msg.control_mode_expected = lcmt_panda_status.CONTROL_MODE_TORQUE
    driver.GetInputPort("lcmt_panda_command").FixValue(dc, msg)
    driver.GetInputPort("panda_state").FixValue(dc, np.concatenate([Q, np.zeros(7)]))
    assert driver.GetOutputPort("command_ok").Eval(dc)[0] == 0
    msg.num_joint_torque, msg.joint_torque = 7, [5.0] * 7
    driver.GetInputPort("lcmt_panda_command").FixValue(dc, msg)
    assert driver.GetOutputPort("command_ok").Eval(dc)[0] == 1


def test_dry_run_publishes_nothing():
    for dry_run, expect_any in ((True, False), (False, True)):
        _, lcm, station, simulator = _station(dry_run=dry_run)
        commands = Listener(lcm, "PANDA_COMMAND", lcmt_panda_command)
        station.diagram.GetInputPort("panda_actuation").FixValue(
            simulator.get_mutable_context(), np.zeros(7))
        for k in range(20):
            _tick(lcm, simulator, k, hand_written_status(1000 * (k + 1)))
        assert bool(commands.messages) == expect_any, dry_run


def test_zero_command_with_the_driver_compensating_gravity_holds_still():
    """drake-franka-driver's torque mode: zero torque and the robot's gravity
    compensation leave the arm where it is (1 s, fresh commands each tick)."""
    scenario = Scenario(scene=PegHoleScene())
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    lcm_system = builder.AddSystem(LcmInterfaceSystem(lcm))
    driver = AddSimDriver(builder, scenario, lcm, lcm_system)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    sender = builder.AddSystem(PandaCommandSender(7, PandaControlMode.kTorque))
    pub = builder.AddSystem(LcmPublisherSystem.Make("PANDA_COMMAND", lcmt_panda_command, lcm,
                                                    0.001, use_cpp_serializer=True))
    builder.Connect(zero.get_output_port(), sender.get_input_port(0))
    builder.Connect(sender.get_output_port(), pub.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant, panda = driver.station.plant, driver.station.panda
    pc = plant.GetMyContextFromRoot(context)
    q0 = plant.GetPositions(pc, panda)[:7].copy()
    simulator.AdvanceTo(1.0)
    tc = driver.torque_driver.GetMyContextFromRoot(context)
    assert driver.torque_driver.GetOutputPort("command_ok").Eval(tc)[0] == 1   # commands fresh
    g = driver.torque_driver.gravity_compensation(tc)
    assert np.abs(g).max() > 10.0                    # the arm would fall without it (Nm)
    np.testing.assert_allclose(plant.GetPositions(pc, panda)[:7], q0, atol=2e-3)


def test_driver_applies_fresh_commands_and_damps_once_they_expire():
    """franka_driver's torque mode: a fresh command plus the robot's gravity
    compensation; older than --expire_sec, gravity compensation and damping."""
    from diagrams.station import AddStationPlant
    from systems.hardware.franka_torque_driver import EXPIRED_DAMPING, FrankaTorqueDriver
    scenario = Scenario(scene=PegHoleScene())
    plant = MakeControllerPlant(scenario, AddStationPlant(DiagramBuilder(), scenario)[3])
    driver = FrankaTorqueDriver(plant, expire_sec=0.05)
    context = driver.CreateDefaultContext()
    v = np.array([0.1, -0.2, 0.3, -0.1, 0.2, -0.3, 0.4])                 # rad/s
    driver.GetInputPort("panda_state").FixValue(context, np.concatenate([Q, v]))
    msg = lcmt_panda_command()
    msg.utime, msg.num_joint_torque = 1_000_000, 7                       # stamped at t = 1 s
    msg.joint_torque = [1.0, 2.0, 3.0, 4.0, 0.5, 0.25, 0.125]
    msg.control_mode_expected = lcmt_panda_status.CONTROL_MODE_TORQUE
    driver.GetInputPort("lcmt_panda_command").FixValue(context, msg)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, Q)
    g = -plant.CalcGravityGeneralizedForces(pc)
    context.SetTime(1.04)                                                 # 40 ms old: fresh
    np.testing.assert_allclose(driver.GetOutputPort("actuation").Eval(context),
                               np.array(msg.joint_torque) + g, atol=1e-9)
    context.SetTime(1.06)                                                 # 60 ms old: expired
    np.testing.assert_allclose(driver.GetOutputPort("actuation").Eval(context),
                               -np.array(EXPIRED_DAMPING) * v + g, atol=1e-9)
    assert driver.GetOutputPort("command_ok").Eval(context)[0] == 0
