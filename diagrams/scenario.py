"""The scenario: everything that defines the station, as typed dataclasses
loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``.

It holds Drake's own ``MultibodyPlantConfig``, the robot, the grasp strategy
(a tagged union: ``!WeldGrasp`` or ``!FingerGrasp``), the scene (``!PegHoleScene``,
``!PickPlaceScene``, ``!NutBoltScene``), the impedance controller's gains and the
sub-stepper, and Drake's ``SimulatorConfig`` (as ``hardware_sim.py``'s Scenario
does), applied to every episode's Simulator. No postponed annotations here: yaml_load_typed needs real types.
"""

import math
from dataclasses import dataclass, field
from typing import Union

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from d2a_io.yaml_check import checked_yaml_text
from models import limits
from models.scenes import SCENES, NutBoltScene, PegHoleScene, PickPlaceScene

# A comfortable configuration with the hand pointing down above the table (rad).
Q_HOME = [0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.785398]


@dataclass
class RobotConfig:
    """The Panda: its initial arm configuration q0 (7 joint angles, rad)."""
    q0: list[float] = field(default_factory=lambda: list(Q_HOME))


@dataclass
class WeldGrasp:
    """The object is welded to the hand at the scene's grasp pose (thesis eq.
    4.1); the fingers are welded open at the object's width."""


@dataclass
class FingerGrasp:
    """Prismatic fingers driven by a FingerController from the station's
    ``gripper_command`` input (target width m, force limit N). ``closed``:
    the fingers start closed on an object that starts in the hand, held by
    friction; otherwise they start ``initial_width`` apart (m)."""
    max_force: float = 60.0          # N per finger; the Panda hand: 70 N continuous
    stiffness: float = 2000.0        # N/m of width error per finger
    # Critically damped for a 15 g finger (2 sqrt(k m) = 11 N s/m); a 1 ms loop on
    # so light a finger goes unstable above m / dt = 15 N s/m.
    damping: float = 10.0            # N s/m
    initial_width: float = 0.08      # m (the Panda hand opens 80 mm)
    # The rubber finger tips' gripping faces as four point contacts each: they
    # resist the object pivoting between the pads (one point per pad would not).
    pad_stiffness: float = 1e5       # N/m per point
    pad_friction: float = 1.0
    pad_dissipation: float = 20.0    # s/m
    pad_point_radius: float = 0.001  # m

    def validate(self):
        for name in ("max_force", "stiffness", "damping", "pad_stiffness", "pad_friction",
                     "pad_point_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"FingerGrasp.{name} = {getattr(self, name)}: must be positive")
        for name, lim in (("max_force", limits.FINGER_FORCE), ("stiffness", limits.FINGER_STIFFNESS),
                          ("damping", limits.FINGER_DAMPING), ("pad_stiffness", limits.POINT_STIFFNESS),
                          ("pad_friction", limits.FRICTION), ("pad_dissipation", limits.DISSIPATION),
                          ("pad_point_radius", limits.POINT_RADIUS)):
            limits.check("FingerGrasp", name, getattr(self, name), lim)
        if not 0 <= self.initial_width <= 0.08:
            raise ValueError(f"FingerGrasp.initial_width = {self.initial_width}: must be in [0, 0.08] m")
        return self


@dataclass
class ControllerConfig:
    """Cartesian impedance gains: acceleration-level stiffness (s^-2)."""
    translational_stiffness: float = 1600.0
    rotational_stiffness: float = 1600.0
    damping_ratio: float = 1.0
    nullspace_stiffness: float = 10.0
    coriolis: bool = False
    torque_rate_limit: float = 1000.0    # Nm/s


@dataclass
class SubstepperConfig:
    """The trajectory sub-stepper: clip per learning step (m, rad), sub-set-
    points per mm, ticks each, settle ticks, continue threshold (m); sub-set-
    points per degree of rotation (0: substeps_per_mm, a degree counts as a
    mm) and the ticks of the cosine speed ramps at each end of a step (0: the
    thesis's sub-set-points, held ``ticks_per_substep`` each); whether a hold
    (a step of zero action) ends as soon as the action asks for a move
    (systems.control.trajectory_substepper.TrajectorySubstepper's
    ``end_holds_on_move``; off: it runs its full length); and how far (m) a
    step the task's policy takes in free space may move
    (``free_space_translation``: peg-in-hole's approach, its nominal policy's
    regions I and II; 0: ``max_translation``, which stays the limit of every
    other step and the scale of a learned action). The set-point's speed is
    the same either way: a longer step takes as many more sub-set-points."""
    substeps_per_mm: float = 10.0
    ticks_per_substep: int = 1
    settle_ticks: int = 30
    continue_threshold: float = 0.003
    max_translation: float = 0.010
    max_rotation: float = 0.06283185307179587      # pi / 50
    substeps_per_degree: float = 0.0
    ramp_ticks: int = 0
    end_holds_on_move: bool = False
    free_space_translation: float = 0.0

    @property
    def largest_translation(self) -> float:
        """The sub-stepper's clip (m): the larger of the two step limits."""
        return max(self.max_translation, self.free_space_translation)

    def set_point_speeds(self, time_step: float):
        """The set-point's cruise speeds: translation (m/s) and rotation (rad/s)."""
        per_degree = self.substeps_per_degree or self.substeps_per_mm
        tick = self.ticks_per_substep * time_step
        return 1e-3 / (self.substeps_per_mm * tick), math.radians(1.0) / (per_degree * tick)


def check_motion_limits(owner: str, scenario: "Scenario") -> None:
    """The sub-stepper's set-point within the Panda's datasheet Cartesian limits
    (models.panda): its cruise speeds, and with speed ramps their peak
    accelerations, pi / 2 x speed / ramp; ValueError naming the field otherwise."""
    from models import panda
    s, dt = scenario.substepper, scenario.plant_config.time_step
    v, w = s.set_point_speeds(dt)
    for name, value, limit, unit in (
            ("substeps_per_mm", v, panda.CARTESIAN_TRANSLATION_SPEED_LIMIT, "m/s"),
            ("substeps_per_degree", w, panda.CARTESIAN_ROTATION_SPEED_LIMIT, "rad/s")):
        if value > limit + 1e-9:
            raise ValueError(f"{owner}.scenario.substepper.{name}: the set-point moves at "
                             f"{value:.3g} {unit}, above the Panda's {limit:g} {unit} (datasheet)")
    if s.ramp_ticks > 0:
        ramp = s.ramp_ticks * dt
        for value, limit, unit in (
                (v, panda.CARTESIAN_TRANSLATION_ACCELERATION_LIMIT, "m/s^2"),
                (w, panda.CARTESIAN_ROTATION_ACCELERATION_LIMIT, "rad/s^2")):
            if 0.5 * math.pi * value / ramp > limit + 1e-9:
                raise ValueError(f"{owner}.scenario.substepper.ramp_ticks = {s.ramp_ticks}: the "
                                 f"set-point accelerates at {0.5 * math.pi * value / ramp:.3g} "
                                 f"{unit}, above the Panda's {limit:g} {unit} (datasheet)")


@dataclass
class HardwareConfig:
    """The station over Drake's Panda LCM protocol (diagrams.hardware_station),
    with drake-franka-driver's defaults: its channels, torque mode, its
    command expiry (``--expire_sec``, s) and the hand driver's 100 ms status
    period. ``station``: ``simulation`` (MakeStation), ``lcm`` (a driver
    elsewhere on ``lcm_url``: the robot's PC, or apps.sim_driver in another
    process) or ``rehearsal`` (the simulated driver in this process, over
    ``memq://``). ``lcm_url`` defaults to ``memq://`` so that nothing leaves
    the process unless a URL is given. ``clock``: the utime stamps, the
    simulation's (deterministic, one process) or the wall clock's (what
    drake-franka-driver compares command stamps against).
    ``robot_compensates_gravity``: the one place that says the robot adds
    g(q) itself in torque mode (the controller then omits it).
    ``status_timeout`` (s): commands stop when the newest status is older;
    ``workspace_min``/``max`` (m, world): the controlled frame's box.
    ``dry_run``: read the status, publish no command."""
    station: str = "simulation"
    lcm_url: str = "memq://"
    arm_command_channel: str = "PANDA_COMMAND"
    arm_status_channel: str = "PANDA_STATUS"
    hand_command_channel: str = "PANDA_HAND_COMMAND"
    hand_status_channel: str = "PANDA_HAND_STATUS"
    control_mode: str = "torque"
    clock: str = "simulation"
    robot_compensates_gravity: bool = True
    control_period: float = 0.001        # s: libfranka's 1 kHz
    hand_status_period: float = 0.1      # s: franka_hand_driver's --control_loop_period_ms
    expire_sec: float = 0.1              # s: franka_driver's --expire_sec default
    status_timeout: float = 0.02         # s
    # The world z = 0 is the table top (and the hole bottom); 2 cm below it for contact.
    workspace_min: list[float] = field(default_factory=lambda: [0.2, -0.6, -0.02])
    workspace_max: list[float] = field(default_factory=lambda: [0.9, 0.6, 0.8])
    dry_run: bool = False

    def validate(self) -> "HardwareConfig":
        def bad(name, why):
            raise ValueError(f"Scenario.hardware.{name} = {getattr(self, name)!r}: {why}")
        if self.station not in ("simulation", "lcm", "rehearsal"):
            bad("station", "must be simulation, lcm or rehearsal")
        if self.control_mode != "torque":
            bad("control_mode", "only torque is supported (the impedance controller commands torques)")
        if self.clock not in ("simulation", "wall"):
            bad("clock", "must be simulation or wall")
        if self.station == "rehearsal" and self.lcm_url != "memq://":
            bad("lcm_url", "a rehearsal in one process runs over memq:// only")
        for name in ("control_period", "hand_status_period", "expire_sec", "status_timeout"):
            if not getattr(self, name) > 0:
                bad(name, "must be positive (s)")
        if len(self.workspace_min) != 3 or len(self.workspace_max) != 3 or \
                any(lo >= hi for lo, hi in zip(self.workspace_min, self.workspace_max)):
            bad("workspace_min", "workspace_min < workspace_max, 3 values each (m)")
        return self


@dataclass
class Scenario:
    """One station: plant, robot, grasp, scene, controller, sub-stepper."""
    plant_config: MultibodyPlantConfig = field(default_factory=MultibodyPlantConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    grasp: Union[WeldGrasp, FingerGrasp] = field(default_factory=WeldGrasp)
    scene: Union[PegHoleScene, PickPlaceScene, NutBoltScene] = field(default_factory=PegHoleScene)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    substepper: SubstepperConfig = field(default_factory=SubstepperConfig)
    # Drake's: the integrator (no continuous state here: the plant is discrete),
    # the real-time rate (0: as fast as it can) and publishing.
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    visualize_contact: bool = True
    hardware: HardwareConfig = field(default_factory=HardwareConfig)

    def validate(self) -> "Scenario":
        """Raise ValueError naming the offending field; return self."""
        p = self.plant_config
        limits.check_plant_config("Scenario.plant_config", p)
        limits.check_finite(self, "Scenario")
        limits.check_q0("Scenario.robot", self.robot.q0)
        c = self.controller
        for name, lim in (("translational_stiffness", limits.IMPEDANCE_STIFFNESS),
                          ("rotational_stiffness", limits.IMPEDANCE_STIFFNESS),
                          ("nullspace_stiffness", limits.NULLSPACE_STIFFNESS),
                          ("damping_ratio", limits.DAMPING_RATIO),
                          ("torque_rate_limit", limits.TORQUE_RATE)):
            limits.check("Scenario.controller", name, getattr(c, name), lim)
        s = self.substepper
        for name, lim, integer in (("substeps_per_mm", limits.SUBSTEPS_PER_MM, False),
                                   ("ticks_per_substep", limits.TICKS_PER_SUBSTEP, True),
                                   ("settle_ticks", limits.SETTLE_TICKS, True),
                                   ("continue_threshold", limits.CONTINUE_THRESHOLD, False),
                                   ("max_translation", limits.MAX_TRANSLATION, False),
                                   ("ramp_ticks", limits.SETTLE_TICKS, True)):
            limits.check("Scenario.substepper", name, getattr(s, name), lim, integer=integer)
        if s.substeps_per_degree:
            limits.check("Scenario.substepper", "substeps_per_degree", s.substeps_per_degree,
                         limits.SUBSTEPS_PER_MM)
        if type(self.scene) not in SCENES:
            raise ValueError(f"Scenario.scene: {type(self.scene).__name__} is not a registered scene")
        self.scene.validate()
        if isinstance(self.grasp, FingerGrasp):
            self.grasp.validate()
        s = self.substepper
        if s.substeps_per_mm <= 0 or s.ticks_per_substep < 1 or s.settle_ticks < 0:
            raise ValueError("Scenario.substepper: substeps_per_mm > 0, ticks_per_substep >= 1, "
                             "settle_ticks >= 0")
        if not (s.max_translation > 0 and 0 < s.max_rotation < 3.14):
            raise ValueError("Scenario.substepper: max_translation > 0 m, max_rotation in (0, pi) rad")
        if s.free_space_translation and not \
                s.max_translation <= s.free_space_translation <= limits.MAX_TRANSLATION.hi:
            raise ValueError(f"Scenario.substepper.free_space_translation = "
                             f"{s.free_space_translation}: 0 (off) or in [max_translation "
                             f"{s.max_translation}, {limits.MAX_TRANSLATION.hi}] m")
        if not isinstance(s.end_holds_on_move, bool):
            raise ValueError("Scenario.substepper.end_holds_on_move must be true or false")
        self.hardware.validate()
        if self.hardware.station != "simulation" and \
                abs(self.hardware.control_period - p.time_step) > 1e-12:
            raise ValueError("Scenario.hardware.control_period must equal plant_config.time_step "
                             "(the controller ticks once per control period)")
        return self


def load_yaml(schema, path=None, data=None, defaults=None):
    """Load a typed config from a YAML file or string; errors name the file
    and the field and raise ValueError (unknown keys are refused)."""
    import yaml
    where = path or "YAML"
    # a regular file within the size limit, UTF-8, no duplicate keys, nesting bounded
    data = checked_yaml_text(path, data, str(where))
    try:
        return yaml_load_typed(schema=schema, data=data,
                               defaults=defaults if defaults is not None else schema())
    except (RuntimeError, yaml.YAMLError, UnicodeDecodeError) as e:   # keys, tags, syntax
        raise ValueError(f"{where}: {_one_line(e)}") from None
    except (ValueError, TypeError) as e:     # a value of the wrong type
        fields = _fields_holding(data, str(e))
        named = f" (field {', '.join(fields)})" if fields else ""
        raise ValueError(f"{where}{named}: {e}") from None


def _one_line(error) -> str:
    return " ".join(str(error).split())


def _fields_holding(text, message):
    """Dotted paths of the YAML leaves whose value the error message quotes."""
    import re

    import yaml

    class _Loader(yaml.SafeLoader):
        pass
    _Loader.add_multi_constructor("!", lambda loader, suffix, node: (
        loader.construct_mapping(node) if isinstance(node, yaml.MappingNode) else None))
    quoted = set(re.findall(r"'([^']*)'", message))
    try:
        tree = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError:
        return []
    found = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else str(k))
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}[{i}]")
        elif str(node) in quoted:
            found.append(path)
    walk(tree, "")
    return found
