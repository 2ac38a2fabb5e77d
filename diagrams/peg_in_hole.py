"""The peg-in-hole task (thesis figure 4.7): its config, diagram and seeded reset."""

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.compliant import AddCompliantStack, ResetCompliant
from diagrams.kinematics import SolvePoseIK
from diagrams.peg_force_search import (AddForceGuidedSearch, AddSearchObservations,
                                       ForceSearchConfig, searching)
from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME
from diagrams.task_diagram import (FinishTaskDiagram, GivenEstimate, SetEstimate, TaskDiagram,
                                   check_scenario, draw_estimate_error, require)
from models import limits
from models.scenes.peg_hole import PegHoleScene, X_PegP, X_WH
from systems.control.body_frame_pose import BodyFramePose
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import NominalRegionPolicy
from systems.control.external_wrench_estimator import ExternalWrenchEstimator
from systems.peg_in_hole.force_guided_search import SEARCH_STATE_SIZE
from systems.peg_in_hole.peg_hole_observer import PegHoleObserver, observation_size


@dataclass
class NominalConfig:
    plane_height: float = 0.01
    align_radius: float = 0.003
    search_radius: float = 0.02
    step: float = 0.010
    descend_step: float = 0.020     # unclipped; with lambda = 0.5 it gives 10 mm per step
    # Within (3 mm below, 2 mm above) the block top: 1.5 mm per step after the
    # mixer, a light press under which the peg slides on the surface (against
    # 10 mm, friction held it even with a residual lifting at full scale).
    touch_step: float = 0.003
    touch_band: list[float] = field(default_factory=lambda: [0.003, 0.002])
    diagonal_approach: bool = True


@dataclass
class MixerConfig:
    mode: str = "region"
    lam: float = 0.5
    lambda_outside: float = 0.99
    decay_scale: float = 0.13
    # Depth (m below the block top, estimated frame) from which the nominal
    # descent alone drives (lambda = 1); 0 lets the residual act everywhere.
    inserted_depth: float = 0.010
    # A learned residual on top of the force-guided search adds this times its
    # a_r (in [-1, 1]) to the search's a_l (diagrams.peg_force_search).
    residual_scale: float = 1.0


@dataclass
class ObservationConfig:
    """What the residual observes (one place for training and evaluation):
    the thesis's 10-D observation, with ``wrench`` the external wrench at the
    peg bottom estimated from the joint torques (6), with ``tilt`` the peg's
    tilt in the hand (2), with ``search`` the force search's state
    (systems.peg_in_hole.force_guided_search.SEARCH_STATE_SIZE: what a
    residual on its probes observes; with wrench, tilt and a history of 1
    only), and the last ``history`` of them stacked (newest first; the stack
    is cleared at each episode's start)."""
    wrench: bool = False
    tilt: bool = False
    history: int = 1
    search: bool = False

    @property
    def size(self) -> int:
        """Size of one observation."""
        return observation_size(self.wrench, self.tilt) + SEARCH_STATE_SIZE * bool(self.search)

    @property
    def stacked_size(self) -> int:
        return self.size * self.history

    def validate(self) -> "ObservationConfig":
        if isinstance(self.history, bool) or int(self.history) != self.history or \
                not 1 <= self.history <= 64:
            raise ValueError(f"ObservationConfig.history = {self.history!r}: must be an "
                             "integer in [1, 64]")
        if self.search and not (self.wrench and self.tilt and self.history == 1):
            raise ValueError("ObservationConfig.search observes the force search, which reads "
                             "the wrench and the tilt: it needs wrench and tilt true, history 1")
        return self


@dataclass
class SpiralConfig:
    """The scripted spiral search baseline (diagrams.baselines.SpiralSearchPolicy):
    pitch, distance between targets, restart radius, the depth below the block
    top at which it stops searching (m) and its height residual (in [-1, 1]).
    Defaults: tuned at the thesis geometry; the tight scenario sets its own."""
    pitch: float = 0.006
    arc_step: float = 0.004
    max_radius: float = 0.014
    inside_depth: float = 0.005
    lift: float = 0.0


#: The policies a peg-in-hole scenario can name (PegInHoleConfig.policy), each
#: run inside the diagram when the task is performed (PerformOptions):
#: ``residual`` the shipped residual TD3 actor (models/policies/residual.pt) over
#: the nominal region policy, ``force_search`` the force-guided search
#: (diagrams.peg_force_search, the config's ``force_search:``).
POLICIES = ("residual", "force_search")


@dataclass
class PegInHoleConfig:
    """The task: a scenario with a PegHoleScene, the policy that performs it
    (one of POLICIES), the nominal policy, the mixer, success tolerance (m),
    horizon (learning steps), the hole-estimate error drawn at reset (disk
    radius m, yaw rad) and, with a FingerGrasp, the squeeze the fingers hold
    the peg with throughout (N per finger, at most the grasp's max_force)."""
    scenario: Scenario = field(default_factory=lambda: Scenario(scene=PegHoleScene()))
    policy: str = "residual"
    nominal: NominalConfig = field(default_factory=NominalConfig)
    mixer: MixerConfig = field(default_factory=MixerConfig)
    spiral: SpiralConfig = field(default_factory=SpiralConfig)
    force_search: ForceSearchConfig = field(default_factory=ForceSearchConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    success_tolerance: float = 0.005
    horizon: int = 60
    hole_xy_error: float = 0.0
    hole_yaw_error: float = 0.0
    squeeze_force: float = 60.0
    # Initial peg bottom position in the true hole frame: a box (m) near the block.
    initial_min: list[float] = field(default_factory=lambda: [-0.14, -0.05, 0.005])
    initial_max: list[float] = field(default_factory=lambda: [-0.11, 0.05, 0.03])

    @property
    def scene(self) -> PegHoleScene:
        return self.scenario.scene

    def validate(self) -> "PegInHoleConfig":
        check_scenario(self, PegHoleScene)
        require(self, self.policy in POLICIES, "policy", f"must be one of {', '.join(POLICIES)}")
        self.observation.validate()
        self.force_search.validate()
        require(self, 0 < self.mixer.residual_scale <= 1, "mixer",
                "residual_scale must be in (0, 1]")
        s = self.spiral
        require(self, min(s.pitch, s.arc_step, s.max_radius, s.inside_depth) > 0, "spiral",
                "pitch, arc_step, max_radius and inside_depth must be positive (m)")
        require(self, -1 <= s.lift <= 1, "spiral", "lift must be in [-1, 1]")
        require(self, 0 < self.success_tolerance <= limits.TOLERANCE.hi, "success_tolerance",
                f"must be in (0, {limits.TOLERANCE.hi}] m ({limits.TOLERANCE.why})")
        require(self, int(self.horizon) == self.horizon and self.horizon >= 1, "horizon",
                "must be a positive integer")
        require(self, 0 <= self.hole_xy_error <= 0.05, "hole_xy_error", "must be in [0, 0.05] m")
        require(self, 0 <= self.hole_yaw_error <= np.pi, "hole_yaw_error",
                "must be in [0, pi] rad")
        from diagrams.scenario import FingerGrasp
        if isinstance(self.scenario.grasp, FingerGrasp):
            require(self, 0 < self.squeeze_force <= self.scenario.grasp.max_force, "squeeze_force",
                    "must be in (0, FingerGrasp.max_force] N")
        if len(self.initial_min) != 3 or len(self.initial_max) != 3 or \
                any(lo > hi for lo, hi in zip(self.initial_min, self.initial_max)):
            raise ValueError("PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)")
        return self


@dataclass
class PegInHoleEstimate:
    """What the policies are told of the hole at reset: the estimated hole
    frame's error from the true one (dx, dy, dz m in W, dyaw rad about z)."""
    dx: float = 0.0
    dy: float = 0.0
    dz: float = 0.0
    dyaw: float = 0.0

    def vector(self) -> np.ndarray:
        return np.array([self.dx, self.dy, self.dz, self.dyaw], float)

    @classmethod
    def from_vector(cls, v) -> "PegInHoleEstimate":
        return cls(*(float(x) for x in v))


@dataclass
class PegInHoleDiagram(TaskDiagram):
    """Handles of the peg-in-hole task's systems."""
    observer: PegHoleObserver = None
    nominal: NominalRegionPolicy = None
    mixer: LambdaMixer = None
    residual: object = None
    search: object = None


def MakePegInHole(config: PegInHoleConfig, meshcat=None, residual_actor=None,
                  force_search: bool = False, residual_input: bool = False,
                  probe_residual: bool = False) -> PegInHoleDiagram:
    """Input ``a_l`` (6, residual action in [-1, 1]) unless ``residual_actor``
    (a models.residual_actor.ResidualActor) is given: then a ResidualPolicy
    system computes a_l from the observations inside the diagram. Outputs
    ``observations`` (config.observation.size: 10, + 6 wrench, + 2 tilt),
    ``F_C_W`` (with the wrench observation), ``reward``, ``success``, ``done``, ``slipped``,
    ``lambda``, ``a_n``, ``a_t``, ``region``, ``step_done``, ``step_count``,
    ``contact_results``, ``panda_state``, ``tau``. One learning step is one
    sub-stepper plan. With ``force_search`` the force-guided search
    (diagrams.peg_force_search) computes a_l inside the diagram instead; the
    diagram then observes what the search reads, the wrench and the tilt
    (``observations`` of 18), whatever ``config.observation`` says. A learned
    residual then sits on top of the search (its a_l plus
    ``mixer.residual_scale`` times the residual's, AddResidualOverSearch):
    ``residual_actor`` trained on that base inside the diagram, or with
    ``residual_input`` the input ``a_l`` (the search's own command is then
    the output ``a_search``). A residual on the search's probes instead
    (``probe_residual`` with ``residual_input``, or an actor of base
    ``search_probes``) moves each probe the search chooses by
    ``force_search.probe_shift`` times its first two components; the
    diagram then observes the search's state too (``observations`` of 29:
    the observer's, then the search's search_state)."""
    probes = probe_residual or getattr(residual_actor, "base", None) == "search_probes"
    if probes and not force_search:
        raise ValueError("a residual on the search's probes needs force_search")
    if probe_residual and not residual_input:
        raise ValueError("probe_residual takes the residual as the input a_l (residual_input)")
    config = (searching(config, probes) if force_search
              else dataclasses.replace(config)).validate()
    scene = config.scene
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, config.scenario)
    station, controller, substepper = stack.station_system, stack.controller, stack.substepper
    true_pose = builder.AddNamedSystem("peg_true_pose", BodyFramePose(
        int(stack.station.scene.object_body.index()), X_PegP(scene)))
    o = config.observation
    observer = builder.AddNamedSystem("observer", PegHoleObserver(
        X_WH(scene), success_tolerance=config.success_tolerance,
        lateral_tolerance=scene.radial_clearance + 0.5e-3, wrench=o.wrench, tilt=o.tilt))
    if o.wrench:
        estimator = builder.AddNamedSystem("wrench_estimator", ExternalWrenchEstimator(
            controller.controller_plant(), TOOL_FRAME, load_body="payload",
            load_weight_in_contact=stack.station.has_fingers))
        builder.Connect(station.GetOutputPort("panda_state"),
                        estimator.GetInputPort("panda_state"))
        builder.Connect(station.GetOutputPort("panda_contact_forces"),
                        estimator.GetInputPort("tau_external"))
        builder.Connect(estimator.GetOutputPort("F_C_W"), observer.GetInputPort("F_C_W"))
        builder.ExportOutput(estimator.GetOutputPort("F_C_W"), "F_C_W")
    n, sub = config.nominal, config.scenario.substepper
    nominal = builder.AddNamedSystem("nominal_policy", NominalRegionPolicy(
        hole_depth=scene.hole_depth, plane_height=n.plane_height,
        align_radius=n.align_radius, search_radius=n.search_radius, step=n.step,
        descend_step=n.descend_step, touch_step=n.touch_step,
        touch_band=tuple(n.touch_band), peg_radius=0.5 * scene.peg_diameter,
        block_half_width=(0.5 * scene.block_width if n.diagonal_approach else None),
        approach_step=sub.free_space_translation or None))
    m = config.mixer
    mixer = builder.AddNamedSystem("mixer", LambdaMixer(
        m.mode, m.lam, max_translation=sub.max_translation,
        max_rotation=sub.max_rotation, lambda_outside=m.lambda_outside, decay_scale=m.decay_scale,
        inserted_below=(scene.hole_depth - m.inserted_depth if m.inserted_depth > 0 else None),
        free_translation=sub.largest_translation))
    builder.Connect(station.GetOutputPort("body_poses"), true_pose.GetInputPort("body_poses"))
    builder.Connect(true_pose.GetOutputPort("X_WF"), observer.GetInputPort("X_WP_true"))
    builder.Connect(controller.GetOutputPort("X_WC"), observer.GetInputPort("X_WP"))
    builder.Connect(substepper.GetOutputPort("X_WC_goal"), observer.GetInputPort("X_WP_goal"))
    builder.Connect(observer.GetOutputPort("p_HP_estimated"), nominal.GetInputPort("p_HP"))
    builder.Connect(observer.GetOutputPort("p_HP_estimated"), mixer.GetInputPort("p_HP"))
    builder.Connect(nominal.GetOutputPort("a_n"), mixer.GetInputPort("a_n"))
    builder.Connect(nominal.GetOutputPort("region"), mixer.GetInputPort("region"))
    builder.Connect(mixer.GetOutputPort("a_t"), substepper.GetInputPort("action"))
    if stack.station.has_fingers:       # the peg held by friction: squeeze throughout
        squeeze = builder.AddNamedSystem("gripper_squeeze", ConstantVectorSource(
            [0.0, config.squeeze_force]))
        builder.Connect(squeeze.get_output_port(), station.GetInputPort("gripper_command"))
    residual = search = None
    if residual_input and (residual_actor is not None or not force_search):
        raise ValueError("residual_input takes a residual over the force search (force_search, "
                         "no residual_actor)")
    base = ("search_probes" if probes else "force_search") if force_search else "nominal"
    if residual_actor is not None and residual_actor.base != base:
        raise ValueError(f"the residual actor was trained on the {residual_actor.base} base; "
                         f"this diagram's is {base}")
    scale_name, scale = (("force_search.probe_shift", config.force_search.probe_shift) if probes
                         else ("mixer.residual_scale", config.mixer.residual_scale))
    if force_search and residual_actor is not None and residual_actor.residual_scale != scale:
        raise ValueError(f"the residual actor was trained at {scale_name} "
                         f"{residual_actor.residual_scale}; this task's is {scale}")
    a_l = mixer.GetInputPort("a_l")             # where the learned residual goes
    if force_search:
        learned = residual_input or residual_actor is not None
        search, a_l = AddForceGuidedSearch(builder, config, scene, observer, nominal, mixer,
                                           substepper, residual=learned, probes=probes)
        builder.ExportOutput(search.GetOutputPort("a_l"), "a_search" if learned else "a_l")
        builder.ExportOutput(search.GetOutputPort("phase"), "phase")
    observations = (AddSearchObservations(builder, observer, search) if probes
                    else observer.GetOutputPort("observations"))
    if residual_actor is not None:
        from systems.peg_in_hole.residual_policy import ResidualPolicy
        if residual_actor.observation_size != o.size or residual_actor.history != 1:
            raise ValueError(
                f"the residual actor takes {residual_actor.history} x "
                f"{residual_actor.observation_size} observations; inside the diagram it must "
                f"take this task's 1 x {o.size} (run a stacked actor with "
                "diagrams.baselines.ActorPolicy)")
        residual = builder.AddNamedSystem("residual_policy", ResidualPolicy(residual_actor))
        builder.Connect(observations, residual.GetInputPort("observations"))
        builder.Connect(residual.GetOutputPort("a_l"), a_l)
        builder.ExportOutput(residual.GetOutputPort("a_l"), "a_l")
    elif a_l is not None:                       # the search's alone leaves None
        builder.ExportInput(a_l, "a_l")
    builder.ExportOutput(observations, "observations")
    for name in ("reward", "success", "slipped", "done"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    builder.ExportOutput(mixer.GetOutputPort("lambda"), "lambda")
    builder.ExportOutput(mixer.GetOutputPort("a_t"), "a_t")
    builder.ExportOutput(nominal.GetOutputPort("a_n"), "a_n")
    builder.ExportOutput(nominal.GetOutputPort("region"), "region")
    builder.ExportOutput(substepper.GetOutputPort("step_count"), "step_count")
    builder.ExportOutput(controller.GetOutputPort("tau"), "tau")
    diagram, visualizer = FinishTaskDiagram(builder, stack, config.scenario, meshcat,
                                            "peg_in_hole")
    return PegInHoleDiagram(diagram=diagram, stack=stack, visualizer=visualizer,
                            observer=observer, nominal=nominal, mixer=mixer, residual=residual,
                            search=search, estimate_system=observer,
                            estimate_parameter=observer.estimate_parameter,
                            takes_residual=residual is None and (search is None or residual_input),
                            computes_residual=residual is not None or (search is not None
                                                                       and not residual_input))


def initial_peg_position(config: PegInHoleConfig, rng) -> np.ndarray:
    """p_WP (m): uniform in the config's box, given in the true hole frame."""
    return X_WH(config.scene) @ rng.uniform(config.initial_min, config.initial_max)


def ResetPegInHole(task: PegInHoleDiagram, config: PegInHoleConfig, context, rng,
                   estimate: PegInHoleEstimate = None) -> dict:
    """Seeded reset: the peg upright in the hand at a random start near the
    block (hand yaw of the home posture), the hole estimate error drawn, or
    ``estimate`` given (e.g. from a demonstration; diagrams.task_diagram.GivenEstimate).
    Returns what else was drawn: nothing (the episode runner records the estimate)."""
    p_WP0 = initial_peg_position(config, rng)
    dx, dy, dyaw = draw_estimate_error(config.hole_xy_error, config.hole_yaw_error, rng)
    cplant = task.stack.controller.controller_plant()
    R_home = cplant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(
        cplant.CreateDefaultContext()).rotation()
    q = SolvePoseIK(cplant, TOOL_FRAME, RigidTransform(R_home, p_WP0), config.scenario.robot.q0)
    ResetCompliant(task.stack, context, q)
    SetEstimate(task, context, GivenEstimate(PegInHoleEstimate(dx, dy, 0.0, dyaw), estimate))
    return {}


def PegInHoleRecord(task: PegInHoleDiagram, context, drawn=None) -> dict:
    """Task-specific fields of an episode's record at its end."""
    p = task.observer.p_HP_true(task.observer.GetMyContextFromRoot(context))
    return dict(final_distance_m=float(np.linalg.norm(p)))


def FromDemonstration(config: PegInHoleConfig, estimate, truth=None):
    """Config and reset options from a demonstration's hole pose (world
    frame, classification.task_parameters.PegInHoleParameters): the block
    stands at the true hole (the synthesizer's, or the estimate for a
    recording), the policy's hole estimate error is estimate - truth (the
    hole is round: no yaw)."""
    truth = truth or estimate
    scene = dataclasses.replace(config.scene, block_xy=[float(v) for v in truth.hole.position[:2]])
    config = dataclasses.replace(config, scenario=dataclasses.replace(config.scenario, scene=scene))
    dx, dy = estimate.hole.position[:2] - truth.hole.position[:2]
    return config.validate(), dict(estimate=PegInHoleEstimate(float(dx), float(dy)))


SHIPPED_RESIDUAL = Path(__file__).resolve().parents[1] / "models" / "policies" / "residual.pt"


def ShippedResidual() -> dict:
    """Builder options that run the shipped residual TD3 actor inside the diagram."""
    from models.residual_actor import load_actor
    return dict(residual_actor=load_actor(SHIPPED_RESIDUAL))


def PerformOptions(config: PegInHoleConfig) -> dict:
    """Builder options that run the policy the config names (``config.policy``,
    one of POLICIES) inside the diagram: the shipped residual actor, or the
    force-guided search (which acts through the region mixer: ValueError for
    another ``mixer.mode``)."""
    config.validate()
    if config.policy == "force_search":
        if config.mixer.mode != "region":
            raise ValueError("PegInHoleConfig.policy = 'force_search' acts through the region "
                             f"mixer (mixer.mode is {config.mixer.mode!r})")
        return dict(force_search=True)
    return ShippedResidual()


def ZeroResidual():
    """The policy of a diagram whose ``a_l`` is an input: a zero residual
    (the nominal region policy alone)."""
    from diagrams.peg_in_hole_baselines import NominalPolicy
    return NominalPolicy()


def Configure(config: PegInHoleConfig, *, preset=None, grasp=None, friction=None,
              wall_contact=None, top_contact=None, mixer=None, lam=None, hole_xy_error=None,
              horizon=None) -> PegInHoleConfig:
    """The config with the thesis's options replaced where given: ``preset``
    (models.scenes.peg_hole.PRESETS: thesis or tight geometry, keeping the
    friction and contact models), ``grasp`` (weld or friction), ``friction``
    (small or big, models.scenes.peg_hole.FRICTION), the contact models of the
    walls and the top, the mixer mode and its ``lam``, the hole estimate error
    (m) and the horizon; validated (ValueError naming the field)."""
    from diagrams.scenario import FingerGrasp, WeldGrasp
    from models.scenes.peg_hole import FRICTION, peg_hole_preset
    m = dataclasses.replace(config.mixer, **{k: v for k, v in (("mode", mixer), ("lam", lam))
                                             if v is not None})
    scene = config.scene
    if preset is not None:
        scene = peg_hole_preset(preset, friction=scene.friction,
                                wall_contact=scene.wall_contact, top_contact=scene.top_contact)
    extra = {k: v for k, v in (("wall_contact", wall_contact), ("top_contact", top_contact))
             if v is not None}
    if friction is not None:
        extra["friction"] = FRICTION[friction]
    scene = dataclasses.replace(scene, **extra)
    g = config.scenario.grasp
    if grasp == "weld":
        g = WeldGrasp()
    elif grasp == "friction" and not isinstance(g, FingerGrasp):
        g = FingerGrasp()
    changes = {k: v for k, v in (("hole_xy_error", hole_xy_error), ("horizon", horizon))
               if v is not None}
    return dataclasses.replace(config, mixer=m, **changes, scenario=dataclasses.replace(
        config.scenario, scene=scene, grasp=g)).validate()


def GraspName(config: PegInHoleConfig) -> str:
    """friction (the peg between the fingers) or weld."""
    from diagrams.scenario import FingerGrasp
    return "friction" if isinstance(config.scenario.grasp, FingerGrasp) else "weld"


def PresetName(scene: PegHoleScene) -> str:
    """The preset whose geometry the scene has (its friction and contact models
    aside), or custom."""
    from models.scenes.peg_hole import PRESETS, peg_hole_preset
    for name in PRESETS:
        if peg_hole_preset(name, friction=scene.friction, wall_contact=scene.wall_contact,
                           top_contact=scene.top_contact) == scene:
            return name
    return "custom"


def Observing(config: PegInHoleConfig, actor) -> PegInHoleConfig:
    """The config observing what a residual actor was trained on (its policy
    file records the observation: wrench, tilt, search, history); unchanged
    for None."""
    if actor is None:
        return config
    return dataclasses.replace(config, observation=ObservationConfig(
        wrench=actor.wrench, tilt=actor.tilt, history=actor.history,
        search=actor.search)).validate()
