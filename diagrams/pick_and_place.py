"""The pick-and-place task: its config, diagram and seeded reset."""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from diagrams.compliant import AddCompliantStack, ResetCompliant
from diagrams.station import TOOL_FRAME
from diagrams.scenario import FingerGrasp, Scenario, SubstepperConfig, check_motion_limits
from diagrams.task_diagram import (FinishTaskDiagram, GivenEstimate, SetEstimate, TaskDiagram,
                                   check_scenario, draw_estimate_error, require)
from models.scenes.pick_place import PickPlaceScene, X_WParking
from models.panda import (ARM_VELOCITY_LIMITS, CARTESIAN_ROTATION_ACCELERATION_LIMIT,
                          CARTESIAN_TRANSLATION_ACCELERATION_LIMIT)
from systems.pick_and_place.joint_speed_planner import JointSpeedPlanner
from systems.pick_and_place.pick_place_observer import PickPlaceObserver
from systems.control.pose_math import hand_yaw
from systems.pick_and_place.pick_place_policy import PHASES, PickPlacePolicy


def _default_scenario():
    # Each move in one step (the approach, the transport: up to 0.6 m) with
    # cosine speed ramps of 150 ticks, the set-point at most 1.5 sub-set-points
    # per mm (0.67 m/s, 7.0 m/s^2 over a full ramp) and 8.5 per degree (2.05 rad/s, 21.5
    # rad/s^2), within the Panda's datasheet (diagrams.scenario.
    # check_motion_limits); a move goes slower where the arm's predicted joint
    # speeds need it (PickAndPlaceConfig.joint_speed_margin), and a move shorter
    # than its ramps (which then ramp over its own length, faster) where its
    # set-point would accelerate past the datasheet's 13 m/s^2 or 25 rad/s^2
    # (JointSpeedPlanner's max_acceleration: a 45 mm move made 15.3 m/s^2, the
    # controller's torque then ran at the 1000 N m/s rate limit, docs/hardware.md,
    # "The rate limit"): at a fixed 0.67
    # m/s joint 7 reached 1.11 of its speed limit (seed 0), and while the timed
    # phases still moved the hand the arm went unstable in the regrip (seeds 4
    # and 5). The first version's 30 mm steps at 4 per mm without ramps (0.25
    # m/s, 250 deg/s: joint 7 at 3.11 rad/s) and larger steps without ramps
    # (40 mm at 3 per mm) had driven the arm unstable (seeds 4 and 5).
    # The timed phases hold the hand still (zero actions), and each hold ends
    # on the tick the next phase asks for its move (end_holds_on_move): a
    # phase's end is not rounded up to the holds' 33-tick grid, so a one-tick
    # difference before it stays one tick (docs/hardware.md, "The rate limit").
    return Scenario(scene=PickPlaceScene(), grasp=FingerGrasp(),
                    substepper=SubstepperConfig(substeps_per_mm=1.5, substeps_per_degree=8.5,
                                                ramp_ticks=150, max_translation=0.6,
                                                max_rotation=math.radians(150),
                                                continue_threshold=0.01,
                                                end_holds_on_move=True))


@dataclass
class PickAndPlaceConfig:
    """The task: a scenario with a PickPlaceScene and a FingerGrasp, the
    workspace from which start and target are drawn (world x, y ranges in m),
    their minimum separation (m), the estimate errors the policy sees (xy
    disk radius m, yaw rad), the chance that the object starts, and that the
    target lies, on a support, and the policy's settings (heights m, squeeze
    N, how long it squeezes before it lifts and opens before it moves, s),
    and the share of each joint's datasheet speed (models.panda) that a
    move's predicted joint speeds may reach (systems.pick_and_place.
    joint_speed_planner: a move slower than the set-point's rates only where
    the arm's kinematics need it)."""
    scenario: Scenario = field(default_factory=_default_scenario)
    horizon: int = 200
    workspace_x: list[float] = field(default_factory=lambda: [0.40, 0.62])
    workspace_y: list[float] = field(default_factory=lambda: [-0.25, 0.25])
    min_separation: float = 0.15
    pose_error: float = 0.0
    yaw_error: float = 0.0
    stacked_probability: float = 0.5
    approach_height: float = 0.08
    squeeze_force: float = 40.0
    close_time: float = 0.1
    release_time: float = 0.08
    joint_speed_margin: float = 0.9

    @property
    def scene(self) -> PickPlaceScene:
        return self.scenario.scene

    def validate(self) -> "PickAndPlaceConfig":
        check_scenario(self, PickPlaceScene, FingerGrasp)

        def need(ok, name, why):
            require(self, ok, name, why)
        need(int(self.horizon) == self.horizon and self.horizon >= 1, "horizon",
             "must be a positive integer")
        for name in ("workspace_x", "workspace_y"):
            v = getattr(self, name)
            need(len(v) == 2 and v[0] < v[1], name, "must be [low, high] (m)")
        need(0.2 <= self.workspace_x[0] and self.workspace_x[1] <= 0.75, "workspace_x",
             "must lie within the Panda's reach, [0.2, 0.75] m")
        need(-0.4 <= self.workspace_y[0] and self.workspace_y[1] <= 0.4, "workspace_y",
             "must lie within [-0.4, 0.4] m")
        need(self.min_separation >= 0.12, "min_separation", "must be >= 0.12 m (the supports)")
        need(0 <= self.pose_error <= 0.02, "pose_error", "must be in [0, 0.02] m")
        need(0 <= self.yaw_error <= math.radians(30), "yaw_error", "must be in [0, 30 deg] rad")
        need(0 <= self.stacked_probability <= 1, "stacked_probability", "must be in [0, 1]")
        need(self.approach_height > 0, "approach_height", "must be positive (m)")
        need(0 < self.squeeze_force <= self.scenario.grasp.max_force, "squeeze_force",
             "must be in (0, FingerGrasp.max_force] N")
        need(self.close_time > 0, "close_time", "must be positive (s)")
        need(self.release_time > 0, "release_time", "must be positive (s)")
        need(0 < self.joint_speed_margin <= 1, "joint_speed_margin",
             "must be in (0, 1] (a share of the datasheet's joint speeds)")
        check_motion_limits(type(self).__name__, self.scenario)
        return self


@dataclass
class PickAndPlaceEstimate:
    """What the policy is told at reset: the object's estimated centre p_WO
    (m, W) and yaw (rad), and the place target's, p_WTarget and yaw."""
    p_WO: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_O: float = 0.0
    p_WTarget: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_Target: float = 0.0

    def vector(self) -> np.ndarray:
        return np.concatenate([self.p_WO, [self.yaw_O], self.p_WTarget, [self.yaw_Target]])

    @classmethod
    def from_vector(cls, v) -> "PickAndPlaceEstimate":
        v = np.asarray(v, float)
        return cls(v[:3].copy(), float(v[3]), v[4:7].copy(), float(v[7]))


@dataclass
class PickAndPlaceDiagram(TaskDiagram):
    policy: PickPlacePolicy = None
    observer: PickPlaceObserver = None


def MakePickAndPlace(config: PickAndPlaceConfig, meshcat=None) -> PickAndPlaceDiagram:
    """Outputs ``success``, ``done``, ``dropped``, ``reward``, ``place_error``,
    ``phase``, ``step_done``, ``contact_results``, ``panda_state``,
    ``gripper_state``. The policy drives the sub-stepper and the fingers."""
    config = dataclasses.replace(config).validate()
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, config.scenario)
    station, scene = stack.station_system, stack.station.scene
    controller, substepper = stack.controller, stack.substepper
    cplant = controller.controller_plant()
    # With the hand pointing down its yaw falls as joint 7 rises: the yaw at
    # which joint 7 is mid-range (0 rad) is the home yaw plus its home angle.
    home_yaw = hand_yaw(cplant.GetFrameByName("C").CalcPoseInWorld(
        cplant.CreateDefaultContext()).rotation())
    reference_yaw = home_yaw + config.scenario.robot.q0[6]
    policy = builder.AddNamedSystem("pick_place_policy", PickPlacePolicy(
        reference_yaw=reference_yaw, home_yaw=home_yaw, approach_height=config.approach_height,
        squeeze_force=config.squeeze_force, close_time=config.close_time,
        release_time=config.release_time, time_step=config.scenario.plant_config.time_step))
    observer = builder.AddNamedSystem("observer", PickPlaceObserver(
        int(scene.object_body.index()), [int(b.index()) for b in scene.fixtures],
        object_size=config.scene.object_size))
    builder.Connect(controller.GetOutputPort("X_WC"), policy.GetInputPort("X_WC"))
    builder.Connect(station.GetOutputPort("gripper_state"), policy.GetInputPort("gripper_state"))
    builder.Connect(policy.GetOutputPort("action"), substepper.GetInputPort("action"))
    s = config.scenario.substepper
    planner = builder.AddNamedSystem("joint_speed_planner", JointSpeedPlanner(
        cplant, cplant.GetFrameByName(TOOL_FRAME), velocity_limits=ARM_VELOCITY_LIMITS,
        margin=config.joint_speed_margin, max_translation=s.max_translation,
        max_rotation=s.max_rotation, ramp_ticks=s.ramp_ticks,
        time_step=config.scenario.plant_config.time_step, R_WA=scene.R_WAction,
        max_acceleration=CARTESIAN_TRANSLATION_ACCELERATION_LIMIT,
        max_angular_acceleration=CARTESIAN_ROTATION_ACCELERATION_LIMIT))
    builder.Connect(policy.GetOutputPort("action"), planner.GetInputPort("action"))
    builder.Connect(station.GetOutputPort("panda_state"), planner.GetInputPort("panda_state"))
    builder.Connect(planner.GetOutputPort("move_time"), substepper.GetInputPort("move_time"))
    builder.Connect(policy.GetOutputPort("gripper_command"),
                    station.GetInputPort("gripper_command"))
    builder.Connect(station.GetOutputPort("body_poses"), observer.GetInputPort("body_poses"))
    builder.Connect(controller.GetOutputPort("X_WC"), observer.GetInputPort("X_WC"))
    builder.Connect(station.GetOutputPort("gripper_state"), observer.GetInputPort("gripper_state"))
    builder.Connect(policy.GetOutputPort("phase"), observer.GetInputPort("phase"))
    for name in ("success", "done", "dropped", "reward", "place_error"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    builder.ExportOutput(policy.GetOutputPort("phase"), "phase")
    diagram, visualizer = FinishTaskDiagram(
        builder, stack, config.scenario, meshcat, "pick_and_place",
        ("contact_results", "panda_state", "gripper_state"))
    return PickAndPlaceDiagram(diagram=diagram, stack=stack, visualizer=visualizer,
                               policy=policy, observer=observer, estimate_system=policy,
                               estimate_parameter=policy.estimate_parameter)


def draw_layout(config: PickAndPlaceConfig, rng):
    """Seeded start and target: (x, y) of each, their yaws (rad) and which
    support (index or None) each stands on."""
    lo, hi = np.array([config.workspace_x[0], config.workspace_y[0]]), \
        np.array([config.workspace_x[1], config.workspace_y[1]])
    while True:
        start, target = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if np.linalg.norm(start - target) >= config.min_separation:
            break
    n = len(config.scene.support_sizes)
    supports = list(rng.permutation(n))
    on_start = supports.pop() if n and rng.uniform() < config.stacked_probability else None
    on_target = supports.pop() if supports and rng.uniform() < config.stacked_probability else None
    yaws = rng.uniform(-np.pi, np.pi, size=4)     # object, target, two support yaws
    return start, target, yaws, on_start, on_target


def ResetPickAndPlace(task: PickAndPlaceDiagram, config: PickAndPlaceConfig, context, rng,
                      estimate: PickAndPlaceEstimate = None, layout=None) -> dict:
    """Seeded reset: the arm at home with the hand open; the object on the
    table or on a support, a place target on the table or on the other
    support, random yaws; the policy's estimates are the truth plus drawn
    errors. A demonstration gives both instead: ``layout`` = (start xy, target
    xy, yaws (object, target, supports), start support, target support) is the
    truth and ``estimate`` what the policy sees (diagrams.task_diagram.GivenEstimate).
    Returns what else was drawn (the episode runner records the estimate)."""
    scene, s = config.scene, config.scene.object_size
    start, target, yaws, on_start, on_target = draw_layout(config, rng) if layout is None \
        else layout
    plant = task.stack.station.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    fixtures = task.stack.station.scene.fixtures
    fixture_p = []
    heights = {None: 0.0}
    for i, body in enumerate(fixtures):
        heights[i] = scene.support_sizes[i][2]
        if i in (on_start, on_target):
            xy = start if i == on_start else target
            X = RigidTransform(RollPitchYaw(0, 0, yaws[2 + i]), [xy[0], xy[1], 0.5 * heights[i]])
        else:                        # out of the workspace, on the table
            X = X_WParking(scene, i)
        plant.SetFreeBodyPose(pc, body, X)
        fixture_p.append(X.translation())
    p_WO = np.array([start[0], start[1], heights[on_start] + 0.5 * s])
    p_WT = np.array([target[0], target[1], heights[on_target] + 0.5 * s])
    plant.SetFreeBodyPose(pc, task.stack.station.scene.object_body,
                          RigidTransform(RollPitchYaw(0, 0, yaws[0]), p_WO))
    dx, dy, e_pick_yaw = draw_estimate_error(config.pose_error, config.yaw_error, rng)
    e_pick = np.array([dx, dy, 0.0])
    dx, dy, e_place_yaw = draw_estimate_error(config.pose_error, config.yaw_error, rng)
    e_place = np.array([dx, dy, 0.0])
    est = GivenEstimate(PickAndPlaceEstimate(p_WO + e_pick, yaws[0] + e_pick_yaw, p_WT + e_place,
                                             yaws[1] + e_place_yaw), estimate)
    ResetCompliant(task.stack, context, config.scenario.robot.q0)
    SetEstimate(task, context, est)
    task.observer.SetTruth(task.observer.GetMyMutableContextFromRoot(context), p_WT, yaws[1],
                           fixtures, fixture_p)
    return dict(start=[float(v) for v in p_WO] + [float(yaws[0])],
                target=[float(v) for v in p_WT] + [float(yaws[1])],
                start_support=None if on_start is None else int(on_start),
                target_support=None if on_target is None else int(on_target),
                pick_error_m=float(np.linalg.norm(est.p_WO - p_WO)),
                place_error_estimate_m=float(np.linalg.norm(est.p_WTarget - p_WT)))


def support_for_height(config: PickAndPlaceConfig, z: float, taken=None):
    """The support (index, or None for the table) whose top puts the object's
    centre nearest the height ``z`` (m), other than ``taken``."""
    s = config.scene.object_size
    options = [(None, 0.5 * s)] + [(i, h[2] + 0.5 * s) for i, h in
                                   enumerate(config.scene.support_sizes) if i != taken]
    return min(options, key=lambda o: abs(o[1] - z))[0]


def FromDemonstration(config: PickAndPlaceConfig, estimate, truth=None):
    """Reset options from a demonstration's pick and place poses (world
    frame, classification.task_parameters.PickAndPlaceParameters): the
    truth (the synthesizer's, or the estimate itself for a recording that
    has none) lays out the scene, the estimate is what the policy sees. The
    object rests on the table or on the support whose height is nearest the
    demonstrated one; the estimate takes that support's height."""
    truth = truth or estimate
    on_start = support_for_height(config, truth.pick.position[2])
    on_target = support_for_height(config, truth.place.position[2], taken=on_start)
    start, target = truth.pick.position[:2], truth.place.position[:2]
    if np.linalg.norm(start - target) < config.min_separation and \
            (on_start is not None or on_target is not None):
        on_start = on_target = None          # supports this close would collide
    layout = (np.array(start), np.array(target),
              np.array([truth.pick.yaw, truth.place.yaw, 0.0, 0.0]), on_start, on_target)
    s = config.scene.object_size
    height = {None: 0.5 * s, **{i: h[2] + 0.5 * s for i, h in
                                enumerate(config.scene.support_sizes)}}
    p_pick = np.array([*estimate.pick.position[:2], height[on_start]])
    p_place = np.array([*estimate.place.position[:2], height[on_target]])
    return config, dict(layout=layout, estimate=PickAndPlaceEstimate(
        p_pick, float(estimate.pick.yaw), p_place, float(estimate.place.yaw)))


def PickAndPlaceRecord(task: PickAndPlaceDiagram, context, drawn=None) -> dict:
    distance, tilt = task.observer.place_error(task.observer.GetMyContextFromRoot(context))
    phase = task.policy.phase(task.policy.GetMyContextFromRoot(context))
    return dict(final_distance_m=float(distance), final_tilt_rad=float(tilt),
                final_phase=PHASES[phase])
