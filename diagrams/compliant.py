"""Station + Cartesian impedance controller + trajectory sub-stepper."""


import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from diagrams.station import (AddStationVisualizers, MakeControllerPlant,
                              MakePegInHoleStation, StationConfig, X_EEPeg, X_WH)
from systems.cartesian_impedance_controller import CartesianImpedanceController
from systems.trajectory_substepper import TrajectorySubstepper


@dataclass
class ControllerConfig:
    """Gains: acceleration-level stiffness (s^-2), rotation then translation."""
    translational_stiffness: float = 1600.0
    rotational_stiffness: float = 1600.0
    damping_ratio: float = 1.0
    nullspace_stiffness: float = 10.0
    coriolis: bool = False
    torque_rate_limit: float = 1000.0
    controlled_frame: str = "P"


@dataclass
class SubstepperConfig:
    substeps_per_mm: float = 10.0
    ticks_per_substep: int = 1
    settle_ticks: int = 30
    continue_threshold: float = 0.003


@dataclass
class CompliantConfig:
    station: StationConfig = field(default_factory=StationConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    substepper: SubstepperConfig = field(default_factory=SubstepperConfig)


def MakeController(config: CompliantConfig):
    c = config.controller
    plant = MakeControllerPlant(config.station)
    return CartesianImpedanceController(
        plant, c.controlled_frame,
        stiffness=[c.rotational_stiffness] * 3 + [c.translational_stiffness] * 3,
        damping_ratio=c.damping_ratio, nullspace_stiffness=c.nullspace_stiffness,
        q_nominal=config.station.q0, coriolis=c.coriolis,
        torque_rate_limit=c.torque_rate_limit, time_step=config.station.time_step)


def AddCompliantStack(builder, config: CompliantConfig):
    """Add station, controller and sub-stepper; return them."""
    station = builder.AddNamedSystem("station", MakePegInHoleStation(config.station))
    controller = builder.AddNamedSystem("controller", MakeController(config))
    s = config.substepper
    substepper = builder.AddNamedSystem("substepper", TrajectorySubstepper(
        R_WA=X_WH(config.station.peg_hole).rotation(), substeps_per_mm=s.substeps_per_mm,
        ticks_per_substep=s.ticks_per_substep, settle_ticks=s.settle_ticks,
        continue_threshold=s.continue_threshold, time_step=config.station.time_step))
    builder.Connect(station.GetOutputPort("panda_state"), controller.GetInputPort("panda_state"))
    builder.Connect(controller.GetOutputPort("tau"), station.GetInputPort("panda_actuation"))
    builder.Connect(controller.GetOutputPort("X_WC"), substepper.GetInputPort("X_WP"))
    builder.Connect(substepper.GetOutputPort("X_WP_desired"),
                    controller.GetInputPort("X_WC_desired"))
    return station, controller, substepper


def MakeCompliantStation(config: CompliantConfig, meshcat=None):
    """Diagram with input ``action`` (6: m, rad in the hole frame H) and
    outputs ``panda_state``, ``body_poses``, ``contact_results``, ``tau``,
    ``diagnostics``, ``X_WP``, ``X_WP_desired``, ``X_WP_goal``, ``step_done``."""
    config = dataclasses.replace(config)
    builder = DiagramBuilder()
    station, controller, substepper = AddCompliantStack(builder, config)
    builder.ExportInput(substepper.GetInputPort("action"), "action")
    for name in ("panda_state", "body_poses", "contact_results"):
        builder.ExportOutput(station.GetOutputPort(name), name)
    builder.ExportOutput(controller.GetOutputPort("tau"), "tau")
    builder.ExportOutput(controller.GetOutputPort("diagnostics"), "diagnostics")
    builder.ExportOutput(controller.GetOutputPort("X_WC"), "X_WP")
    for name in ("X_WP_desired", "X_WP_goal", "step_done"):
        builder.ExportOutput(substepper.GetOutputPort(name), name)
    if meshcat is not None:
        AddStationVisualizers(builder, station.GetOutputPort("query_object"),
                              station.GetOutputPort("contact_results"), meshcat,
                              contact=config.station.visualize_contact)
    diagram = builder.Build()
    diagram.set_name("compliant_station")
    return diagram


def ResetCompliant(diagram, context, q, peg_hole):
    """Put the arm at q (rad) at rest, the controller's torque at gravity
    compensation, and the sub-stepper holding the current pose."""
    station = diagram.GetSubsystemByName("station")
    plant = station.GetSubsystemByName("plant")
    controller = diagram.GetSubsystemByName("controller")
    substepper = diagram.GetSubsystemByName("substepper")
    pc = plant.GetMyMutableContextFromRoot(context)
    panda = plant.GetModelInstanceByName("panda::panda")
    q = np.asarray(q, float)
    nq = plant.num_positions(panda)
    plant.SetPositions(pc, panda, np.concatenate([q, plant.GetPositions(pc, panda)[7:nq]]))
    plant.SetVelocities(pc, panda, np.zeros(plant.num_velocities(panda)))
    cc = controller.GetMyMutableContextFromRoot(context)
    cplant = controller.controller_plant()
    cpc = cplant.CreateDefaultContext()
    cplant.SetPositions(cpc, q)
    controller.SetInitialTorque(cc, -cplant.CalcGravityGeneralizedForces(cpc))
    peg = plant.GetBodyByName("peg")
    if peg.is_floating_base_body():        # friction grasp: the peg sits in the hand
        X_WEE = plant.GetFrameByName("panda_hand").CalcPoseInWorld(pc)
        plant.SetFreeBodyPose(pc, peg, X_WEE @ X_EEPeg(peg_hole))
    X_WP = RigidTransform(controller.GetOutputPort("X_WC").Eval(cc))
    substepper.Hold(substepper.GetMyMutableContextFromRoot(context), X_WP)
    return X_WP
