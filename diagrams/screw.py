"""The screw task: a nut run down an M20 bolt by the fingers, with regrasps."""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from diagrams.compliant import AddCompliantStack, ResetCompliant
from diagrams.scenario import FingerGrasp, Scenario, SubstepperConfig, check_motion_limits
from diagrams.station import TOOL_FRAME
from diagrams.task_diagram import (FinishTaskDiagram, GivenEstimate, SetEstimate, TaskDiagram,
                                   check_scenario, draw_estimate_error, require)
from models.scenes.nut_bolt import GetNutAngle, NutBoltScene, SetNutAngle
from systems.control.external_wrench_estimator import ExternalWrenchEstimator
from systems.screw.screw_observer import ScrewObserver
from systems.screw.screw_policy import ScrewPolicy, ScrewTuning


def _default_scenario():
    # Turning needs a larger rotation clip than peg-in-hole's pi/50: 150
    # degrees a learning step (below 180: the sub-stepper slerps the shortest
    # way; systems/screw/screw_policy.py), near the seat the policy's seat_step (10).
    # Speeds within the Panda's datasheet (diagrams.scenario.check_motion_limits):
    # 2.5 sub-set-points per mm (0.4 m/s), 7.5 per degree (2.33 rad/s, under
    # the 2.5 rad/s Cartesian and joint 7's 2.61 rad/s), 150-tick speed ramps
    # (4.2 m/s^2, 24.4 rad/s^2 at most). Each step starts from the measured pose
    # (continue_threshold 0): the policy's actions are displacements from it,
    # and a step continued from the last goal while the nut resists would add
    # the hand's lag to the goal step after step (the yaw goal ran 1.5 rad ahead
    # at the seat, docs/screw.md).
    return Scenario(scene=NutBoltScene(), grasp=FingerGrasp(),
                    substepper=SubstepperConfig(substeps_per_mm=2.5, substeps_per_degree=7.5,
                                                ramp_ticks=150, max_translation=0.4,
                                                max_rotation=math.radians(150),
                                                continue_threshold=0.0))


@dataclass
class ScrewConfig:
    """The task: a scenario with a NutBoltScene and a FingerGrasp; the
    estimate errors the policy sees (bolt xy disk radius m, nut yaw rad); the
    target (None: seated) in turns; the squeeze (N per finger); horizon in
    learning steps; the policy's tuning (ScrewTuning)."""
    scenario: Scenario = field(default_factory=_default_scenario)
    horizon: int = 400
    pose_error: float = 0.0
    yaw_error: float = 0.0
    target_turns: float | None = None
    squeeze_force: float = 40.0
    seat_tolerance: float = 0.02       # rad of the joint from the target
    policy: ScrewTuning = field(default_factory=ScrewTuning)

    @property
    def scene(self) -> NutBoltScene:
        return self.scenario.scene

    def validate(self) -> "ScrewConfig":
        check_scenario(self, NutBoltScene, FingerGrasp,
                       " (a weld to the jointed nut would close a kinematic loop)")

        def need(ok, name, why):
            require(self, ok, name, why)
        need(int(self.horizon) == self.horizon and self.horizon >= 1, "horizon",
             "must be a positive integer")
        need(0 <= self.pose_error <= 0.01, "pose_error", "must be in [0, 0.01] m")
        need(0 <= self.yaw_error <= math.radians(30), "yaw_error", "must be in [0, 30 deg] rad")
        need(self.target_turns is None or 0 < self.target_turns <= self.scene.thread_turns,
             "target_turns", f"must be in (0, {self.scene.thread_turns}] (the thread) or null")
        need(0 < self.squeeze_force <= self.scenario.grasp.max_force, "squeeze_force",
             "must be in (0, FingerGrasp.max_force] N")
        need(self.seat_tolerance > 0, "seat_tolerance", "must be positive (rad)")
        seat = self.policy.seat_torque
        if not (seat is None or seat > self.scene.running_torque):
            raise ValueError(f"ScrewConfig.policy.seat_torque = {seat!r}: must exceed the scene's "
                             f"running_torque ({self.scene.running_torque} N m: the running "
                             "thread would read as the seat) or be null")
        check_motion_limits(type(self).__name__, self.scenario)
        return self


@dataclass
class ScrewEstimate:
    """What the policy is told at reset: the nut's top centre p_WN (m, W) and
    its yaw (rad) about the bolt axis."""
    p_WN: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0

    def vector(self) -> np.ndarray:
        return np.concatenate([self.p_WN, [self.yaw]])

    @classmethod
    def from_vector(cls, v) -> "ScrewEstimate":
        v = np.asarray(v, float)
        return cls(v[:3].copy(), float(v[3]))


@dataclass
class ScrewDiagram(TaskDiagram):
    policy: ScrewPolicy = None
    observer: ScrewObserver = None
    nut_estimate: ConstantVectorSource = None
    pitch: float = 0.0              # m per turn


def MakeScrew(config: ScrewConfig, meshcat=None) -> ScrewDiagram:
    """Outputs ``success``, ``done``, ``reward``, ``turns``, ``peak_torque``,
    ``counts`` (wrist-count turns, regrasps, slips), ``phase``, ``step_done``,
    ``contact_results``, ``panda_state``, ``gripper_state``."""
    config = dataclasses.replace(config).validate()
    scene = config.scene
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, config.scenario)
    station, controller, substepper = stack.station_system, stack.controller, stack.substepper
    target_z = None if config.target_turns is not None else scene.washer_thickness + scene.nut_height
    joint7 = controller.controller_plant().GetJointByName("panda_joint7")
    policy = builder.AddNamedSystem("screw_policy", ScrewPolicy(
        across_flats=scene.across_flats, pitch=scene.pitch, grasp_force=config.squeeze_force,
        target_turns=config.target_turns, seat_top_z=target_z,
        q7_limits=(joint7.position_lower_limits()[0], joint7.position_upper_limits()[0]),
        period=config.scenario.plant_config.time_step, tuning=config.policy))
    observer = builder.AddNamedSystem("observer", ScrewObserver(
        seat_tolerance=config.seat_tolerance, time_step=config.scenario.plant_config.time_step))
    estimate = builder.AddNamedSystem("nut_estimate", ConstantVectorSource(np.zeros(4)))
    width = builder.AddNamedSystem("finger_width", MatrixGain(np.array([[1.0, 1.0, 0, 0]])))
    q7 = builder.AddNamedSystem("joint7", MatrixGain(np.eye(1, 14, 6)))
    builder.Connect(station.GetOutputPort("gripper_state"), width.get_input_port())
    builder.Connect(station.GetOutputPort("panda_state"), q7.get_input_port())
    builder.Connect(controller.GetOutputPort("X_WC"), policy.GetInputPort("X_WC"))
    builder.Connect(estimate.get_output_port(), policy.GetInputPort("nut_estimate"))
    builder.Connect(width.get_output_port(), policy.GetInputPort("finger_width"))
    builder.Connect(q7.get_output_port(), policy.GetInputPort("q7"))
    # The seat detector's torque: the wrench on C from the arm's external joint
    # torques (the plant's contact forces in simulation, the status's
    # joint_torque_external on the hardware path). The nut is not carried: no
    # load is subtracted.
    wrench = builder.AddNamedSystem("wrench_estimator", ExternalWrenchEstimator(
        controller.controller_plant(), TOOL_FRAME))
    builder.Connect(station.GetOutputPort("panda_state"), wrench.GetInputPort("panda_state"))
    builder.Connect(station.GetOutputPort("panda_contact_forces"),
                    wrench.GetInputPort("tau_external"))
    builder.Connect(wrench.GetOutputPort("F_C_W"), policy.GetInputPort("F_C_W"))
    builder.Connect(policy.GetOutputPort("action"), substepper.GetInputPort("action"))
    builder.Connect(policy.GetOutputPort("gripper_command"),
                    station.GetInputPort("gripper_command"))
    builder.Connect(station.GetOutputPort("object_state"), observer.GetInputPort("nut_state"))
    builder.Connect(station.GetOutputPort("object_contact_forces"),
                    observer.GetInputPort("nut_contact_torque"))
    builder.Connect(policy.GetOutputPort("done"), observer.GetInputPort("done"))
    for name in ("success", "done", "reward", "turns", "peak_torque"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    builder.ExportOutput(policy.GetOutputPort("counts"), "counts")
    builder.ExportOutput(policy.GetOutputPort("phase"), "phase")
    diagram, visualizer = FinishTaskDiagram(
        builder, stack, config.scenario, meshcat, "screw",
        ("contact_results", "panda_state", "gripper_state"))
    # The source's value is its numeric parameter 0: the Estimate, set at reset.
    return ScrewDiagram(diagram=diagram, stack=stack, visualizer=visualizer, policy=policy,
                        observer=observer, nut_estimate=estimate, pitch=scene.pitch,
                        estimate_system=estimate, estimate_parameter=0)


def ResetScrew(task: ScrewDiagram, config: ScrewConfig, context, rng,
               estimate: ScrewEstimate = None) -> dict:
    """Seeded reset: the nut engaged at the top of its thread at a random
    angle, the arm at home with the hand open; the policy sees the nut's top
    centre and yaw plus drawn errors, or ``estimate`` given where it gives a
    value (diagrams.task_diagram.GivenEstimate: from a demonstration the
    bolt's xy, the nut's height and yaw NaN, the truth plus the drawn error).
    Returns what else was drawn (the episode runner records the estimate)."""
    scene = config.scene
    angle = scene.start_angle(rng.uniform(0, 2 * np.pi))
    dx, dy, e_yaw = draw_estimate_error(config.pose_error, config.yaw_error, rng)
    e_p = np.array([dx, dy, 0.0])
    truth = scene.nut_estimate_truth(angle)
    seen = GivenEstimate(ScrewEstimate.from_vector(truth + np.concatenate([e_p, [e_yaw]])),
                         estimate)
    plant = task.stack.station.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    SetNutAngle(plant, pc, angle)
    z0 = plant.EvalBodyPoseInWorld(pc, task.stack.station.scene.object_body).translation()[2]
    ResetCompliant(task.stack, context, config.scenario.robot.q0)
    SetEstimate(task, context, seen)
    target = 0.0 if config.target_turns is None else angle - 2 * np.pi * config.target_turns
    task.observer.SetEpisode(task.observer.GetMyMutableContextFromRoot(context), angle, target)
    return dict(start_angle_rad=float(angle), start_turns_above_seat=float(angle / (2 * np.pi)),
                start_height_m=float(z0),
                estimate_error=[float(v) for v in seen.vector() - truth])


def FromDemonstration(config: ScrewConfig, estimate, truth=None):
    """Config and reset options from a demonstration's screw parameters
    (world frame, classification.task_parameters.ScrewParameters): the bolt
    stands at the true axis (the synthesizer's, or the estimate for a
    recording), the policy's bolt estimate is the demonstrated axis, and the
    target is the demonstrated number of turns (tightening), or the seat when
    the thread ends first. The nut's height and yaw on the bolt are the
    robot's own perception: NaN in the estimate, the truth plus the errors
    drawn as configured at reset."""
    truth = truth or estimate
    scene = dataclasses.replace(config.scene, bolt_xy=[float(v) for v in truth.end.position[:2]])
    turns = abs(float(estimate.turns))
    config = dataclasses.replace(config, scenario=dataclasses.replace(config.scenario, scene=scene),
                        target_turns=turns if turns < scene.thread_turns - 1.0 else None)
    x, y = (float(v) for v in estimate.end.position[:2])
    return config.validate(), dict(estimate=ScrewEstimate(np.array([x, y, np.nan]), np.nan))


def ScrewRecord(task: ScrewDiagram, context, drawn: dict) -> dict:
    """Turns (true, from the joint), the policy's wrist count, regrasps,
    slips, the peak torque about the axis, and the thread relation: the nut's
    measured advance (its body's height) against pitch x turns (m)."""
    station = task.stack.station
    plant = station.plant
    pc = plant.GetMyContextFromRoot(context)
    oc = task.observer.GetMyContextFromRoot(context)
    counts = task.policy.GetOutputPort("counts").Eval(task.policy.GetMyContextFromRoot(context))
    turns = task.observer.turns(oc)
    z = plant.EvalBodyPoseInWorld(pc, station.scene.object_body).translation()[2]
    advance = drawn["start_height_m"] - z
    return dict(turns=float(turns), final_angle_rad=float(GetNutAngle(plant, pc)),
                wrist_count_turns=float(counts[0]), regrasps=int(counts[1]), slips=int(counts[2]),
                peak_torque_nm=float(task.observer.GetOutputPort("peak_torque").Eval(oc)[0]),
                advance_m=float(advance),
                thread_relation_error_m=float(abs(advance - task.pitch * turns)))
