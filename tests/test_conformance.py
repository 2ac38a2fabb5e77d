"""One generic check over every LeafSystem in systems/: it is discovered (a
new system without a case here fails), its ports are named and sized as
declared, direct feedthrough is as intended, and a short run inside a
Simulator gives the outputs expected for the fixed inputs."""

import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

import systems
from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from models.residual_actor import ResidualActor
from models.panda import ARM_EFFORT_LIMITS
from systems.control.body_frame_pose import BodyFramePose
from systems.control.cartesian_impedance_controller import CartesianImpedanceController
from systems.control.external_wrench_estimator import ExternalWrenchEstimator
from systems.control.finger_controller import FingerController
from systems.control.trajectory_substepper import TrajectorySubstepper
from systems.peg_in_hole.force_guided_search import (LANDING, SEARCH_STATE_SIZE, ForceGuidedSearch,
                                                     SearchGeometry)
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import NominalRegionPolicy
from systems.peg_in_hole.peg_hole_observer import PegHoleObserver
from systems.peg_in_hole.residual_policy import ResidualPolicy
from systems.pick_and_place.joint_speed_planner import JointSpeedPlanner
from systems.pick_and_place.pick_place_observer import PickPlaceObserver
from systems.pick_and_place.pick_place_policy import APPROACH, PickPlacePolicy
from systems.screw.screw_observer import ScrewObserver
from systems.screw.screw_policy import APPROACH as SCREW_APPROACH, ScrewPolicy
from systems.hardware.franka_torque_driver import FrankaTorqueDriver
from systems.hardware.lcm_codec import PANDA_COMMAND_SERIALIZER, PANDA_STATUS_SERIALIZER
from systems.hardware.panda_command_gate import PandaCommandGate
from systems.hardware.panda_status_check import PandaStatusCheck
from systems.peg_in_hole.measured_insertion import MeasuredInsertion


def discover_leaf_systems():
    """Every LeafSystem subclass defined in a module under systems/."""
    found = set()
    for info in pkgutil.walk_packages(systems.__path__, "systems."):
        module = importlib.import_module(info.name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, LeafSystem) and cls.__module__ == module.__name__:
                found.add(cls)
    return found


SCENARIO = Scenario()
PLANT = MakeControllerPlant(SCENARIO, MakeStation(SCENARIO).scene)
Q = np.array(SCENARIO.robot.q0)
X_WC0 = PLANT.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(PLANT.CreateDefaultContext())


def _check_controller(system, context):
    tau = system.GetOutputPort("tau").Eval(context)
    assert np.all(np.abs(tau) <= ARM_EFFORT_LIMITS + 1e-9)
    # At the set-point at rest the pose error is zero.
    np.testing.assert_allclose(system.GetOutputPort("diagnostics").Eval(context)[:6], 0, atol=1e-9)


def _check_substepper(system, context):
    assert system.GetOutputPort("step_count").Eval(context)[0] >= 1   # plans ran
    X = system.GetOutputPort("X_WC_desired").Eval(context)
    np.testing.assert_allclose(X.GetAsMatrix4(), np.eye(4), atol=1e-12)  # zero action: holds


def _check_nominal(system, context):
    assert system.GetOutputPort("region").Eval(context)[0] in (1, 2, 3)
    assert np.linalg.norm(system.GetOutputPort("a_n").Eval(context)) > 0   # it moves


def _check_force_search(system, context):
    # Region III, 10 mm above the block top, no nominal proposal, the step
    # done at every tick: it has started landing, and the landing step (1.5 mm
    # below the top, 11.5 mm away, clipped to 10 mm) asks the mixer for
    # 10 mm / ((1 - 0.5) 10 mm) = 2, clipped to -1, downward.
    assert system.GetOutputPort("phase").Eval(context)[0] == LANDING
    np.testing.assert_allclose(system.GetOutputPort("a_l").Eval(context), [0, 0, -1, 0, 0, 0])


def _check_wrench_estimator(system, context):
    # No contact force, a load of mass m the model expects to weigh on the
    # joints: the estimate at C is m g upward, and (C on the load's axis
    # below its centre of mass) no horizontal force.
    m = PLANT.GetBodyByName("payload").default_mass()
    F = system.GetOutputPort("F_C_W").Eval(context)
    np.testing.assert_allclose(F[3:], [0, 0, 9.81 * m], atol=1e-6)


def _cpp_message(serializer, msg):
    """Drake's C++ message (an AbstractValue) of a Python one."""
    value = serializer().CreateDefaultValue()
    serializer().Deserialize(msg.encode(), value)
    return value


def _status(n=7):
    from drake import lcmt_panda_status
    from systems.hardware.lcm_codec import STATUS_ARRAYS
    msg = lcmt_panda_status()
    msg.utime, msg.num_joints = 1000, n
    for name in STATUS_ARRAYS:
        setattr(msg, name, list(Q[:n]) if name == "joint_position" else [0.0] * n)
    return msg


def _torque_command(tau, utime=0):
    from drake import lcmt_panda_command, lcmt_panda_status
    msg = lcmt_panda_command()
    msg.utime, msg.num_joint_torque, msg.joint_torque = utime, len(tau), list(tau)
    msg.control_mode_expected = lcmt_panda_status.CONTROL_MODE_TORQUE
    return msg


class _Bus:
    """A stand-in LCM bus that keeps what is published (no network)."""
    def __init__(self):
        self.sent = []

    def Publish(self, channel, data):
        self.sent.append((channel, data))


def _check_gate(system, context):
    # A status that never changes: past the 5 ms limit the gate has stopped.
    assert system.GetOutputPort("fault").Eval(context)[0] == 1


def _check_torque_driver(system, context):
    # Expired (utime 0, now 10 ms > expire 5 ms): gravity compensation and
    # damping; at rest that is -g(q) of the model.
    pc = PLANT.CreateDefaultContext()
    PLANT.SetPositions(pc, Q)
    np.testing.assert_allclose(system.GetOutputPort("actuation").Eval(context),
                               -PLANT.CalcGravityGeneralizedForces(pc), atol=1e-9)
    assert system.GetOutputPort("command_ok").Eval(context)[0] == 0


CASES = {
    MeasuredInsertion: (
        lambda: MeasuredInsertion(0.0, tolerance=0.005, held_width_min=0.048),
        {"X_WC": RigidTransform([0.5, 0, 0.003]), "gripper_state": [0.0245, 0.0245, 0, 0]},
        {"success": 1}, {("X_WC", "success"): True},
        # 3 mm above the hole bottom with 49 mm between the pads: inserted.
        lambda s, c: np.testing.assert_array_equal(s.GetOutputPort("success").Eval(c), [1])),
    PandaStatusCheck: (
        PandaStatusCheck, {"lcmt_panda_status": _cpp_message(PANDA_STATUS_SERIALIZER, _status(6))},
        {"lcmt_panda_status": None, "valid": 1, "utime": 1},
        {("lcmt_panda_status", "valid"): True},
        # Six joints: refused (the receiver downstream would abort on it).
        lambda s, c: np.testing.assert_array_equal(
            [s.GetOutputPort("valid").Eval(c)[0], s.GetOutputPort("utime").Eval(c)[0]], [0, 1000])),
    PandaCommandGate: (
        lambda: PandaCommandGate(_Bus(), "PANDA_COMMAND", PLANT, TOOL_FRAME, status_timeout=0.005),
        {"lcmt_panda_command": _cpp_message(PANDA_COMMAND_SERIALIZER, _torque_command(np.zeros(7))),
         "tau": np.zeros(7), "panda_state": np.concatenate([Q, np.zeros(7)]),
         "status_valid": [1.0], "status_utime": [1000.0]},
        {"fault": 1}, {}, _check_gate),
    FrankaTorqueDriver: (
        lambda: FrankaTorqueDriver(PLANT, expire_sec=0.005),
        {"lcmt_panda_command": _torque_command(np.ones(7)),
         "panda_state": np.concatenate([Q, np.zeros(7)])},
        {"actuation": 7, "command_ok": 1, "torque_commanded": 7},
        {("panda_state", "actuation"): True}, _check_torque_driver),
    ForceGuidedSearch: (
        lambda: ForceGuidedSearch(SearchGeometry(top=0.13, lam=0.5, inserted_below=0.12,
                                                 max_translation=0.01, continue_threshold=0.003,
                                                 peg_radius=0.025, hole_radius=0.0255),
                                  probe_shift=0.002),
        {"observations": np.r_[np.zeros(7), 0.0, 0.0, 0.14, np.zeros(8)], "a_n": np.zeros(6),
         "region": [3], "step_done": [1], "probe_shift": np.zeros(2)},
        {"a_l": 6, "phase": 1, "probes": 1, "search_state": SEARCH_STATE_SIZE},
        {("observations", "a_l"): True, ("step_done", "a_l"): False,
         ("probe_shift", "a_l"): True, ("observations", "search_state"): True,
         ("probe_shift", "search_state"): False},
        _check_force_search),
    ExternalWrenchEstimator: (
        lambda: ExternalWrenchEstimator(PLANT, TOOL_FRAME, load_body="payload",
                                        load_weight_in_contact=True),
        {"panda_state": np.concatenate([Q, np.zeros(7)]), "tau_external": np.zeros(7)},
        {"F_C_W": 6}, {("tau_external", "F_C_W"): True, ("panda_state", "F_C_W"): True},
        _check_wrench_estimator),
    CartesianImpedanceController: (
        lambda: CartesianImpedanceController(PLANT, TOOL_FRAME),
        {"panda_state": np.concatenate([Q, np.zeros(7)]), "X_WC_desired": X_WC0,
         "V_WC_desired": np.zeros(6)},
        {"tau": 7, "diagnostics": 21, "X_WC": None}, {("panda_state", "tau"): False},
        _check_controller),
    TrajectorySubstepper: (
        lambda: TrajectorySubstepper(max_translation=0.01, max_rotation=np.pi / 50),
        {"action": np.zeros(6), "X_WC": RigidTransform(), "move_time": [0.0]},
        {"X_WC_desired": None, "X_WC_goal": None, "step_done": 1, "step_count": 1},
        {("action", "X_WC_desired"): False}, _check_substepper),
    NominalRegionPolicy: (
        lambda: NominalRegionPolicy(hole_depth=0.13), {"p_HP": [0.1, 0, 0.05]},
        {"a_n": 6, "region": 1}, {("p_HP", "a_n"): True}, _check_nominal),
    LambdaMixer: (
        lambda: LambdaMixer(max_translation=0.01, max_rotation=np.pi / 50), {"a_n": np.zeros(6), "a_l": np.zeros(6), "region": [1], "p_HP": np.zeros(3)},
        {"a_t": 6, "lambda": 1}, {("a_l", "a_t"): True},
        lambda s, c: np.testing.assert_array_equal(s.GetOutputPort("a_t").Eval(c), 0)),
    PegHoleObserver: (
        lambda: PegHoleObserver(RigidTransform()),
        {"X_WP_goal": RigidTransform(), "X_WP": RigidTransform(), "X_WP_true": RigidTransform()},
        {"observations": 10, "p_HP_estimated": 3, "reward": 1, "success": 1, "done": 1,
         "slipped": 1}, {},
        lambda s, c: (s.GetOutputPort("success").Eval(c)[0] == 1
                      and s.GetOutputPort("done").Eval(c)[0] == 1
                      and s.GetOutputPort("reward").Eval(c)[0] == 0) or pytest.fail("peg at H")),
    BodyFramePose: (
        lambda: BodyFramePose(0, RigidTransform([0, 0, 0.1])), {"body_poses": [RigidTransform()]},
        {"X_WF": None}, {("body_poses", "X_WF"): True},
        lambda s, c: np.testing.assert_allclose(
            s.GetOutputPort("X_WF").Eval(c).translation(), [0, 0, 0.1])),
    ResidualPolicy: (
        lambda: ResidualPolicy(ResidualActor([8]).zero_last_layer()),
        {"observations": np.zeros(10)}, {"a_l": 6}, {("observations", "a_l"): True},
        lambda s, c: np.testing.assert_array_equal(s.GetOutputPort("a_l").Eval(c), 0)),
    FingerController: (
        lambda: FingerController(max_force=30.0),
        {"gripper_command": [0.08, 50.0], "finger_state": np.zeros(4)},
        {"finger_force": 2}, {("gripper_command", "finger_force"): True},
        # Far from the commanded width: both fingers open at the force limit.
        lambda s, c: np.testing.assert_allclose(s.GetOutputPort("finger_force").Eval(c), 30.0)),
    PickPlacePolicy: (
        lambda: PickPlacePolicy(reference_yaw=0.0),
        {"X_WC": RigidTransform([0.4, 0, 0.3]), "gripper_state": np.zeros(4)},
        {"action": 6, "gripper_command": 2, "phase": 1, "done": 1},
        {("X_WC", "action"): True},
        lambda s, c: (s.GetOutputPort("phase").Eval(c)[0] == APPROACH
                      and s.GetOutputPort("gripper_command").Eval(c)[0] == 0.08)
        or pytest.fail("should approach with the hand open")),
    JointSpeedPlanner: (
        lambda: JointSpeedPlanner(PLANT, PLANT.GetFrameByName(TOOL_FRAME),
                                  velocity_limits=[2.0] * 7, margin=0.5, max_translation=0.6,
                                  max_rotation=2.6, ramp_ticks=100, time_step=0.001),
        {"action": [0.0, 0.0, -0.1, 0.0, 0.0, 0.0], "panda_state": np.concatenate([Q, np.zeros(7)])},
        {"move_time": 1}, {("action", "move_time"): True, ("panda_state", "move_time"): True},
        # 0.1 m down: some joints turn, the move takes a positive time in whole ticks.
        lambda s, c: (0 < s.GetOutputPort("move_time").Eval(c)[0] < 1.0
                      and abs(s.GetOutputPort("move_time").Eval(c)[0] * 1000 % 1 - 0.5) > 0.5 - 1e-9)
        or pytest.fail("a 0.1 m move takes a positive whole number of ticks")),
    PickPlaceObserver: (
        lambda: PickPlaceObserver(0, object_size=0.05),
        {"body_poses": [RigidTransform()], "X_WC": RigidTransform(), "gripper_state": np.zeros(4),
         "phase": [0]},
        {"success": 1, "done": 1, "dropped": 1, "reward": 1, "place_error": 2}, {},
        lambda s, c: np.testing.assert_array_equal(
            [s.GetOutputPort(n).Eval(c)[0] for n in ("success", "done", "dropped")], 0)),
    ScrewPolicy: (
        ScrewPolicy,
        {"X_WC": RigidTransform([0.4, 0, 0.3]), "nut_estimate": [0.5, 0.0, 0.05, 0.0],
         "finger_width": [0.08], "q7": [0.0], "F_C_W": np.zeros(6)},
        {"action": 6, "gripper_command": 2, "phase": 1, "done": 1, "counts": 3},
        {("X_WC", "action"): True},
        lambda s, c: (s.GetOutputPort("phase").Eval(c)[0] == SCREW_APPROACH
                      and s.GetOutputPort("gripper_command").Eval(c)[0] > 0.03)
        or pytest.fail("should approach the nut with the hand open")),
    ScrewObserver: (
        ScrewObserver, {"nut_state": [0.0, 0.0], "nut_contact_torque": [-0.4], "done": [1.0]},
        {"success": 1, "done": 1, "reward": 1, "turns": 1, "peak_torque": 1},
        {("nut_state", "success"): True},
        # Seated (angle 0 = the default target) and done; the peak holds |-0.4|.
        lambda s, c: np.testing.assert_allclose(
            [s.GetOutputPort(n).Eval(c)[0] for n in ("success", "peak_torque")], [1.0, 0.4])),
}


def test_every_leaf_system_has_a_conformance_case():
    missing = {cls.__name__ for cls in discover_leaf_systems()} - {c.__name__ for c in CASES}
    assert not missing, f"LeafSystems without a conformance case: {sorted(missing)}"


@pytest.mark.parametrize("cls", list(CASES), ids=lambda c: c.__name__)
def test_system_conformance(cls):
    make, inputs, outputs, feedthrough, check = CASES[cls]
    system = make()
    assert isinstance(system, cls)
    assert {system.get_input_port(i).get_name() for i in range(system.num_input_ports())} == set(inputs)
    assert {system.get_output_port(i).get_name() for i in range(system.num_output_ports())} == set(outputs)
    for port, size in outputs.items():
        if size is not None:
            assert system.GetOutputPort(port).size() == size
    for (i, o), expected in feedthrough.items():
        assert system.HasDirectFeedthrough(system.GetInputPort(i).get_index(),
                                           system.GetOutputPort(o).get_index()) == expected
    context = system.CreateDefaultContext()
    for port, value in inputs.items():
        system.GetInputPort(port).FixValue(context, value)
    sim = Simulator(system, context)
    sim.AdvanceTo(0.01)
    check(system, context)
