"""A task's physics floor: the same scene driven by Drake's own C++ systems.

Issue 24 judges our stack's cost per tick against a floor measured in the same
run: the task's scene (the same station plant, plant config and contact
model, the same initial state) with the arm and the fingers driven along the
joint trajectory that the task's standard episode recorded, by Drake's own
systems only, so that the contacts are about the same and no Python system
runs in the loop. The ratio of the two real-time factors is what our stack
(the Python controller, sub-stepper, policies, observers) costs on top of the
physics.

* ``RecordEpisode`` runs a seeded episode of a task (diagrams.episode) and
  records, at every tick of the plant (time step h), the robot's joint
  positions q and velocities v (the Panda model instance: 7 arm joints, rad,
  and the 2 finger joints, m, where the fingers are prismatic) and the
  actuation u the stack commanded (N m, N), read from the plant's state and
  its actuation input; and the whole plant state at the start, which is what
  the task's reset set (object pose, supports, nut angle).
* ``MakePhysicsFloor(config, record)`` builds the task's station plant
  (diagrams.station.AddStationPlant, and the scene's own wiring) with a
  ``TrajectorySource`` of the recorded [q; v] (first-order hold between the
  ticks) into a ``JointStiffnessController`` on a model of the robot alone,
  plus, by default, a second ``TrajectorySource`` of the feedforward
  u_ff = u - controller(x_rec, x_rec) (zero-order hold, as the plant holds its
  actuation over a tick): where the floor's state is the record's, its
  actuation is the episode's, so it presses and squeezes as hard as the
  episode did; the stiffness only corrects the drift.
* ``SimulateFloor`` and ``BenchmarkTask`` time the floor and the episode in
  one process: wall time, rtf (simulated s per wall s) and rtf_cpu
  (simulated s per CPU s of this process).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import JointStiffnessController
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePolynomial
from pydrake.systems.primitives import Adder, TrajectorySource

from diagrams.scenario import WeldGrasp
from diagrams.station import AddStationPlant, AddStationVisualizers, MakeControllerPlant
from models.panda import AddPanda


@dataclass
class PhysicsFloorConfig:
    """How the floor drives the robot along the record.

    The arm joints' stiffness and damping are set per joint from the robot's
    mass matrix M at the record's first configuration: with m_i = 1 / (M^-1)_ii,
    the inertia joint i moves when the others are free (not M_ii: at the home
    posture joints 1 and 3 turn nearly the same axis, and their opposed motion
    has far less inertia than either alone; gains on M_ii made that motion
    unstable at 1 ms), kp_i = m_i w^2 and kd_i = 2 zeta m_i w
    (w = ``arm_natural_frequency`` rad/s, zeta = ``arm_damping_ratio``; stable
    at 60 and 120 rad/s on the record, measured). The fingers (where
    prismatic) take the scenario's FingerGrasp stiffness and damping (N/m,
    N s/m), what the episode's finger controller uses. ``feedforward``: add the recorded actuation less the
    controller's own output on the record (see the module docstring)."""
    arm_natural_frequency: float = 60.0
    arm_damping_ratio: float = 1.0
    feedforward: bool = True

    def validate(self) -> "PhysicsFloorConfig":
        if not (np.isfinite(self.arm_natural_frequency) and self.arm_natural_frequency > 0):
            raise ValueError(f"PhysicsFloorConfig.arm_natural_frequency = "
                             f"{self.arm_natural_frequency}: must be positive (rad/s)")
        if not (np.isfinite(self.arm_damping_ratio) and self.arm_damping_ratio >= 0):
            raise ValueError(f"PhysicsFloorConfig.arm_damping_ratio = "
                             f"{self.arm_damping_ratio}: must be >= 0")
        return self


@dataclass
class EpisodeRecord:
    """One recorded episode. ``t`` (N,) the plant's tick times (s) from the
    reset; ``q``, ``v``, ``u`` (N, n): the Panda model instance's joint
    positions (rad; m for fingers), velocities (rad/s; m/s) and the actuation
    commanded at each tick (N m; N), the value the plant's update at that
    tick used; ``x0`` the whole plant state at ``t[0]`` (the reset);
    ``sim_s`` the episode's simulated end time (s); ``q_end`` the Panda's
    joint positions and ``p_WO_end`` the object's position in W (m) then;
    ``result`` the episode runner's record."""
    task: str
    seed: int
    time_step: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    x0: np.ndarray
    sim_s: float
    q_end: np.ndarray
    p_WO_end: np.ndarray
    result: dict = field(default_factory=dict)

    @property
    def num_joints(self) -> int:
        return self.q.shape[1]


def StandardConfig(task: str, config=None):
    """The task's config (default: its shipped scenario) with its standard
    episode's estimate errors (``TaskSpec.standard_episode``) in its
    ``TaskSpec.error_fields``."""
    from diagrams.tasks import TASKS, load_task_config
    config = load_task_config(task) if config is None else config
    std = TASKS[task].standard_episode
    xy, yaw = TASKS[task].error_fields
    return dataclasses.replace(config, **{xy: std.pose_error, yaw: std.yaw_error}).validate()


def RecordEpisode(episode, seed: int, policy=None, **reset_options) -> EpisodeRecord:
    """Run one seeded episode of ``episode`` (a diagrams.episode.TaskEpisode)
    with ``policy`` (None: the task's default) and record it (EpisodeRecord).

    The recording is the simulator's monitor, called after every simulator
    step: at each tick time it reads the state and evaluates the plant's
    actuation input (the value the coming update uses; cached, so the episode
    runs as it does unrecorded). Steps that end between ticks (the runner
    stops half a tick into a plan's end) are skipped: the state is held
    there."""
    from diagrams.episode import run_episode
    station = episode.task.stack.station
    plant, panda = station.plant, station.panda
    actuation = plant.get_actuation_input_port(panda)
    h = episode.config.scenario.plant_config.time_step
    ticks, t, q, v, u, x0 = set(), [], [], [], [], []

    def monitor(root_context):
        now = root_context.get_time()
        k = int(round(now / h))
        if abs(now - k * h) > 1e-9 or k in ticks:
            return None
        ticks.add(k)
        pc = plant.GetMyContextFromRoot(root_context)
        if not x0:
            x0.append(np.array(plant.GetPositionsAndVelocities(pc)))
        t.append(now)
        q.append(np.array(plant.GetPositions(pc, panda)))
        v.append(np.array(plant.GetVelocities(pc, panda)))
        u.append(np.array(actuation.Eval(pc)))
        return None

    episode.simulator.set_monitor(monitor)
    try:
        result = run_episode(episode, policy, seed=seed, **reset_options)
    finally:
        episode.simulator.clear_monitor()
    pc = plant.GetMyContextFromRoot(episode.context)
    p_WO = plant.EvalBodyPoseInWorld(pc, station.scene.object_body).translation()
    if len(t) < 2 or t[0] != 0.0:
        raise RuntimeError(f"the {episode.spec.name} episode recorded {len(t)} ticks, "
                           f"from t = {t[0] if t else None}")
    return EpisodeRecord(task=episode.spec.name, seed=int(seed), time_step=h, t=np.array(t),
                         q=np.array(q), v=np.array(v), u=np.array(u), x0=x0[0],
                         sim_s=float(episode.context.get_time()),
                         q_end=np.array(plant.GetPositions(pc, panda)), p_WO_end=np.array(p_WO),
                         result=result)


def MakeRobotPlant(scenario, scene) -> MultibodyPlant:
    """A continuous model of the robot alone, with the station's Panda joints
    and actuators in the same order: the arm and its welded object (the
    controller's model of the grasp) where the grasp is a weld, else the arm
    and its two prismatic fingers."""
    if isinstance(scenario.grasp, WeldGrasp):
        return MakeControllerPlant(scenario, scene)
    plant = MultibodyPlant(0.0)
    AddPanda(plant)
    plant.Finalize()
    return plant


def FloorGains(scenario, robot: MultibodyPlant, q, floor: PhysicsFloorConfig):
    """(kp, kd) of the floor's JointStiffnessController: the arm's from the
    mass matrix at q (PhysicsFloorConfig), the fingers' the scenario's
    FingerGrasp stiffness (N/m) and damping (N s/m)."""
    context = robot.CreateDefaultContext()
    robot.SetPositions(context, np.asarray(q, float))
    m = 1.0 / np.diag(np.linalg.inv(robot.CalcMassMatrix(context)))
    w, zeta = floor.arm_natural_frequency, floor.arm_damping_ratio
    kp, kd = m * w * w, 2.0 * zeta * w * m
    if robot.num_positions() > 7:
        kp[7:] = scenario.grasp.stiffness
        kd[7:] = scenario.grasp.damping
    return kp, kd


def Feedforward(controller: JointStiffnessController, record: EpisodeRecord) -> np.ndarray:
    """(N, n): the recorded actuation less the controller's output where the
    state and its set-point are both the record's (its gravity compensation):
    with it the floor commands the episode's actuation on the record."""
    context = controller.CreateDefaultContext()
    x = np.hstack([record.q, record.v])
    own = np.empty_like(record.u)
    for k in range(len(record.t)):
        controller.get_input_port_estimated_state().FixValue(context, x[k])
        controller.get_input_port_desired_state().FixValue(context, x[k])
        own[k] = controller.get_output_port_actuation().Eval(context)
    return record.u - own


@dataclass
class PhysicsFloor:
    """The floor's Diagram and handles: the station plant, scene graph and
    scene, the Panda instance, the robot model and its
    JointStiffnessController, the sources of the recorded state and of the
    feedforward (None without), the Meshcat visualizer (None without Meshcat)."""
    diagram: object
    plant: MultibodyPlant
    scene_graph: object
    panda: object
    scene: object
    robot_plant: MultibodyPlant
    controller: JointStiffnessController
    desired_state: TrajectorySource
    feedforward: TrajectorySource | None
    visualizer: object = None


def MakePhysicsFloor(config, record: EpisodeRecord, meshcat=None,
                     floor: PhysicsFloorConfig | None = None) -> PhysicsFloor:
    """Build the physics floor of the task whose ``config`` (a task config,
    with ``scenario``) ``record`` was recorded on: the station plant of the
    scenario driven along the record by a TrajectorySource into a
    JointStiffnessController (and the feedforward's TrajectorySource through
    an Adder). Every system in it is one of Drake's C++ systems."""
    floor = (floor or PhysicsFloorConfig()).validate()
    scenario = config.scenario
    builder = DiagramBuilder()
    plant, scene_graph, panda, scene = AddStationPlant(builder, scenario)
    if scene.connect is not None:
        scene.connect(builder, plant)
    robot = MakeRobotPlant(scenario, scene)
    n = plant.num_positions(panda)
    if robot.num_positions() != n or record.num_joints != n:
        raise ValueError(f"the record has {record.num_joints} joints, the station's Panda {n}, "
                         f"its model {robot.num_positions()}")
    kp, kd = FloorGains(scenario, robot, record.q[0], floor)
    controller = builder.AddNamedSystem("joint_stiffness_controller",
                                        JointStiffnessController(robot, kp, kd))
    x = np.hstack([record.q, record.v])
    desired = builder.AddNamedSystem("recorded_state", TrajectorySource(
        PiecewisePolynomial.FirstOrderHold(record.t, x.T)))
    builder.Connect(plant.get_state_output_port(panda),
                    controller.get_input_port_estimated_state())
    builder.Connect(desired.get_output_port(), controller.get_input_port_desired_state())
    feedforward = None
    if floor.feedforward:
        # A zero-order hold holds sample i on [t_i, t_i+1): the last tick's own
        # sample needs a segment of its own (a hold of n samples has n - 1), else
        # the last tick would take the one before it.
        u_ff = Feedforward(controller, record).T
        h = scenario.plant_config.time_step
        feedforward = builder.AddNamedSystem("recorded_feedforward", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(np.append(record.t, record.t[-1] + h),
                                              np.hstack([u_ff, u_ff[:, -1:]]))))
        adder = builder.AddNamedSystem("actuation_sum", Adder(2, robot.num_actuated_dofs()))
        builder.Connect(controller.get_output_port_actuation(), adder.get_input_port(0))
        builder.Connect(feedforward.get_output_port(), adder.get_input_port(1))
        builder.Connect(adder.get_output_port(), plant.get_actuation_input_port(panda))
    else:
        builder.Connect(controller.get_output_port_actuation(),
                        plant.get_actuation_input_port(panda))
    visualizer = None
    if meshcat is not None:
        visualizer = AddStationVisualizers(builder, scene_graph.get_query_output_port(),
                                           plant.get_contact_results_output_port(), meshcat,
                                           contact=scenario.visualize_contact)
    diagram = builder.Build()
    diagram.set_name(f"{record.task}_physics_floor")
    return PhysicsFloor(diagram, plant, scene_graph, panda, scene, robot, controller, desired,
                        feedforward, visualizer)


def FloorSimulator(floor: PhysicsFloor, config, record: EpisodeRecord) -> Simulator:
    """A Simulator of the floor (the scenario's SimulatorConfig), its plant at
    the record's initial state and time, initialized."""
    simulator = Simulator(floor.diagram)
    ApplySimulatorConfig(config.scenario.simulator_config, simulator)
    ResetFloor(floor, simulator, record)
    return simulator


def ResetFloor(floor: PhysicsFloor, simulator: Simulator, record: EpisodeRecord) -> None:
    """Put the floor's plant at the record's initial state and time; initialize."""
    context = simulator.get_mutable_context()
    context.SetTime(float(record.t[0]))
    floor.plant.SetPositionsAndVelocities(floor.plant.GetMyMutableContextFromRoot(context),
                                          record.x0)
    simulator.Initialize()


def _timed(fn):
    wall0, cpu0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall0, time.process_time() - cpu0


def _rates(sim_s, wall_s, cpu_s) -> dict:
    return dict(sim_s=sim_s, wall_s=wall_s, cpu_s=cpu_s, rtf=sim_s / wall_s,
                rtf_cpu=sim_s / cpu_s if cpu_s > 0 else float("inf"))


def SimulateFloor(floor: PhysicsFloor, simulator: Simulator, record: EpisodeRecord,
                  until: float | None = None) -> dict:
    """Reset the floor and simulate it to ``until`` (s; default the episode's
    end), timed (the reset too: the episode's timing holds its reset):
    sim_s, wall_s, cpu_s, rtf, rtf_cpu; and how far it ended
    from the episode, for a full run: the largest joint error at the end
    (rad or m) and the object's distance from where the episode left it (m)."""
    end = record.sim_s if until is None else float(until)
    context = simulator.get_mutable_context()

    def run():          # timed with its reset, as the episode runner's record is
        ResetFloor(floor, simulator, record)
        simulator.AdvanceTo(end)
    _, wall, cpu = _timed(run)
    out = _rates(end - float(record.t[0]), wall, cpu)
    if until is None:
        pc = floor.plant.GetMyContextFromRoot(context)
        q = floor.plant.GetPositions(pc, floor.panda)
        p_WO = floor.plant.EvalBodyPoseInWorld(pc, floor.scene.object_body).translation()
        out["final_joint_error"] = float(np.max(np.abs(q - record.q_end)))
        out["object_final_offset_m"] = float(np.linalg.norm(p_WO - record.p_WO_end))
    return out


def BenchmarkTask(task: str, config=None, seed: int | None = None, floor: bool = True,
                  floor_config: PhysicsFloorConfig | None = None) -> dict:
    """Time the task's standard episode (its standard config and seed unless
    given; its default policy) and, with ``floor``, its physics floor, in
    this process, one after the other. The episode runs twice: recorded (the
    warm-up, and the record the floor replays), then timed; the floor runs
    10 ticks as its warm-up, then timed over the episode's simulated time.
    Returns the episode's and the floor's sim_s, wall_s, cpu_s, rtf, rtf_cpu,
    and their ratio (episode rtf / floor rtf, and the same of rtf_cpu)."""
    from diagrams.episode import TaskEpisode, run_episode
    config = StandardConfig(task, config)
    from diagrams.tasks import TASKS
    seed = TASKS[task].standard_episode.seed if seed is None else int(seed)
    episode = TaskEpisode(task, config)
    record = RecordEpisode(episode, seed)
    result, wall, cpu = _timed(lambda: run_episode(episode, seed=seed))
    same = {k: result[k] for k in ("success", "steps", "sim_s")} == \
        {k: record.result[k] for k in ("success", "steps", "sim_s")}
    errors = {name: float(getattr(config, name)) for name in TASKS[task].error_fields}
    out = dict(task=task, seed=seed, **errors, success=bool(result["success"]),
               steps=result["steps"], record_repeats=bool(same),
               episode=_rates(float(result["sim_s"]), wall, cpu))
    if floor:
        physics = MakePhysicsFloor(config, record, floor=floor_config)
        simulator = FloorSimulator(physics, config, record)
        SimulateFloor(physics, simulator, record, until=10 * record.time_step)   # warm-up
        out["floor"] = SimulateFloor(physics, simulator, record)
        out["floor"]["feedforward"] = physics.feedforward is not None
        out["rtf_ratio"] = out["episode"]["rtf"] / out["floor"]["rtf"]
        out["rtf_cpu_ratio"] = out["episode"]["rtf_cpu"] / out["floor"]["rtf_cpu"]
    return out
