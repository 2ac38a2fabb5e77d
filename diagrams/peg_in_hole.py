"""The full peg-in-hole task diagram (thesis figure 4.7)."""


import dataclasses
from dataclasses import dataclass, field

from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from diagrams.compliant import AddCompliantStack, CompliantConfig
from diagrams.station import AddStationVisualizers, X_WH
from systems.body_frame_pose import BodyFramePose
from systems.lambda_mixer import LambdaMixer
from systems.nominal_region_policy import NominalRegionPolicy
from systems.peg_hole_observer import PegHoleObserver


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


@dataclass
class TaskConfig:
    compliant: CompliantConfig = field(default_factory=CompliantConfig)
    nominal: NominalConfig = field(default_factory=NominalConfig)
    mixer: MixerConfig = field(default_factory=MixerConfig)
    success_tolerance: float = 0.005
    horizon: int = 60
    hole_xy_error: float = 0.0
    hole_yaw_error: float = 0.0
    # Initial peg bottom position in the true hole frame: a box (m) near the block.
    initial_min: list[float] = field(default_factory=lambda: [-0.14, -0.05, 0.005])
    initial_max: list[float] = field(default_factory=lambda: [-0.11, 0.05, 0.03])

    def validate(self) -> "TaskConfig":
        self.compliant.station.validate()
        if self.success_tolerance <= 0:
            raise ValueError(f"TaskConfig.success_tolerance = {self.success_tolerance}: must be positive (m)")
        if int(self.horizon) != self.horizon or self.horizon < 1:
            raise ValueError(f"TaskConfig.horizon = {self.horizon}: must be a positive integer")
        if self.hole_xy_error < 0:
            raise ValueError(f"TaskConfig.hole_xy_error = {self.hole_xy_error}: must be >= 0 (m)")
        if self.hole_yaw_error < 0:
            raise ValueError(f"TaskConfig.hole_yaw_error = {self.hole_yaw_error}: must be >= 0 (rad)")
        if any(lo > hi for lo, hi in zip(self.initial_min, self.initial_max)) or \
                len(self.initial_min) != 3 or len(self.initial_max) != 3:
            raise ValueError("TaskConfig.initial_min must be <= initial_max, 3 values each (m)")
        return self


def MakePegInHole(config: TaskConfig, meshcat=None, residual_actor=None):
    """Input ``a_l`` (6, residual action in [-1, 1]) unless ``residual_actor``
    (a models.residual_actor.ResidualActor) is given: then a ResidualPolicy
    system computes a_l from the observations inside the diagram. Outputs
    ``observations`` (10), ``reward``, ``success``, ``slipped``, ``lambda``,
    ``a_n``, ``a_t``, ``region``, ``step_done``, ``step_count``, ``contact_results``,
    ``panda_state``, ``tau``. One learning step is one sub-stepper plan."""
    config = dataclasses.replace(config).validate()
    station_config = config.compliant.station
    builder = DiagramBuilder()
    station, controller, substepper = AddCompliantStack(builder, config.compliant)
    plant = station.GetSubsystemByName("plant")
    peg = plant.GetBodyByName("peg")
    L = station_config.peg_hole.peg_length
    true_pose = builder.AddNamedSystem("peg_true_pose", BodyFramePose(
        int(peg.index()), RigidTransform([0, 0, -0.5 * L])))
    observer = builder.AddNamedSystem("observer", PegHoleObserver(
        X_WH(station_config.peg_hole), success_tolerance=config.success_tolerance,
        lateral_tolerance=station_config.peg_hole.radial_clearance + 0.5e-3))
    n = config.nominal
    nominal = builder.AddNamedSystem("nominal_policy", NominalRegionPolicy(
        hole_depth=station_config.peg_hole.hole_depth, plane_height=n.plane_height,
        align_radius=n.align_radius, search_radius=n.search_radius, step=n.step,
        descend_step=n.descend_step, touch_step=n.touch_step,
        touch_band=tuple(n.touch_band), peg_radius=0.5 * station_config.peg_hole.peg_diameter,
        block_half_width=(0.5 * station_config.peg_hole.block_width
                          if n.diagonal_approach else None)))
    m = config.mixer
    mixer = builder.AddNamedSystem("mixer", LambdaMixer(
        m.mode, m.lam, lambda_outside=m.lambda_outside, decay_scale=m.decay_scale,
        inserted_below=(station_config.peg_hole.hole_depth - m.inserted_depth
                        if m.inserted_depth > 0 else None)))
    builder.Connect(station.GetOutputPort("body_poses"), true_pose.GetInputPort("body_poses"))
    builder.Connect(true_pose.GetOutputPort("X_WF"), observer.GetInputPort("X_WP_true"))
    builder.Connect(controller.GetOutputPort("X_WC"), observer.GetInputPort("X_WP"))
    builder.Connect(substepper.GetOutputPort("X_WP_goal"), observer.GetInputPort("X_WP_goal"))
    builder.Connect(observer.GetOutputPort("p_HP_estimated"), nominal.GetInputPort("p_HP"))
    builder.Connect(observer.GetOutputPort("p_HP_estimated"), mixer.GetInputPort("p_HP"))
    builder.Connect(nominal.GetOutputPort("a_n"), mixer.GetInputPort("a_n"))
    builder.Connect(nominal.GetOutputPort("region"), mixer.GetInputPort("region"))
    builder.Connect(mixer.GetOutputPort("a_t"), substepper.GetInputPort("action"))
    if residual_actor is None:
        builder.ExportInput(mixer.GetInputPort("a_l"), "a_l")
    else:
        from systems.residual_policy import ResidualPolicy
        residual = builder.AddNamedSystem("residual_policy", ResidualPolicy(residual_actor))
        builder.Connect(observer.GetOutputPort("observations"), residual.GetInputPort("observations"))
        builder.Connect(residual.GetOutputPort("a_l"), mixer.GetInputPort("a_l"))
        builder.ExportOutput(residual.GetOutputPort("a_l"), "a_l")
    for name in ("observations", "reward", "success", "slipped"):
        builder.ExportOutput(observer.GetOutputPort(name), name)
    builder.ExportOutput(mixer.GetOutputPort("lambda"), "lambda")
    builder.ExportOutput(mixer.GetOutputPort("a_t"), "a_t")
    builder.ExportOutput(nominal.GetOutputPort("a_n"), "a_n")
    builder.ExportOutput(nominal.GetOutputPort("region"), "region")
    builder.ExportOutput(substepper.GetOutputPort("step_done"), "step_done")
    builder.ExportOutput(substepper.GetOutputPort("step_count"), "step_count")
    for name in ("contact_results", "panda_state"):
        builder.ExportOutput(station.GetOutputPort(name), name)
    builder.ExportOutput(controller.GetOutputPort("tau"), "tau")
    if meshcat is not None:
        AddStationVisualizers(builder, station.GetOutputPort("query_object"),
                              station.GetOutputPort("contact_results"), meshcat,
                              contact=station_config.visualize_contact)
    diagram = builder.Build()
    diagram.set_name("peg_in_hole")
    return diagram
