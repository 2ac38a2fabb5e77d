"""Station + Cartesian impedance controller + trajectory sub-stepper: the
compliant layer that every task drives with learning-step actions."""

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from diagrams.scenario import Scenario
from diagrams.station import (TOOL_FRAME, AddStationVisualizers, MakeControllerPlant,
                              MakeStation, Station)
from systems.control.cartesian_impedance_controller import CartesianImpedanceController
from systems.control.trajectory_substepper import TrajectorySubstepper


@dataclass
class CompliantStack:
    """Handles: the station (with its own handles), controller, sub-stepper."""
    station: Station
    station_system: object        # the station Diagram as added to the builder
    controller: CartesianImpedanceController
    substepper: TrajectorySubstepper


def MakeController(scenario: Scenario, station: Station) -> CartesianImpedanceController:
    """The impedance controller of the tool frame C, on the controller's plant."""
    c = scenario.controller
    plant = MakeControllerPlant(scenario, station.scene)
    return CartesianImpedanceController(
        plant, TOOL_FRAME,
        stiffness=[c.rotational_stiffness] * 3 + [c.translational_stiffness] * 3,
        damping_ratio=c.damping_ratio, nullspace_stiffness=c.nullspace_stiffness,
        q_nominal=scenario.robot.q0, coriolis=c.coriolis,
        torque_rate_limit=c.torque_rate_limit, time_step=scenario.plant_config.time_step,
        gravity=not station.robot_compensates_gravity)


def AddCompliantStack(builder, scenario: Scenario) -> CompliantStack:
    """Add station, controller and sub-stepper, wired; return their handles."""
    from diagrams.hardware_station import MakeScenarioStation
    station = MakeScenarioStation(scenario)
    station_system = builder.AddNamedSystem("station", station.diagram)
    controller = builder.AddNamedSystem("controller", MakeController(scenario, station))
    s = scenario.substepper
    substepper = builder.AddNamedSystem("substepper", TrajectorySubstepper(
        R_WA=station.scene.R_WAction, substeps_per_mm=s.substeps_per_mm,
        ticks_per_substep=s.ticks_per_substep, settle_ticks=s.settle_ticks,
        continue_threshold=s.continue_threshold, time_step=scenario.plant_config.time_step,
        max_translation=s.largest_translation, max_rotation=s.max_rotation,
        substeps_per_degree=s.substeps_per_degree, ramp_ticks=s.ramp_ticks,
        end_holds_on_move=s.end_holds_on_move))
    builder.Connect(station_system.GetOutputPort("panda_state"),
                    controller.GetInputPort("panda_state"))
    builder.Connect(controller.GetOutputPort("tau"),
                    station_system.GetInputPort("panda_actuation"))
    builder.Connect(controller.GetOutputPort("X_WC"), substepper.GetInputPort("X_WC"))
    builder.Connect(substepper.GetOutputPort("X_WC_desired"),
                    controller.GetInputPort("X_WC_desired"))
    return CompliantStack(station, station_system, controller, substepper)


def AddVisualizers(builder, stack: CompliantStack, scenario: Scenario, meshcat):
    """Meshcat and contact visualizers fed from the station's ports."""
    return AddStationVisualizers(builder, stack.station_system.GetOutputPort("query_object"),
                                 stack.station_system.GetOutputPort("contact_results"),
                                 meshcat, contact=scenario.visualize_contact)


@dataclass
class CompliantStation:
    """The compliant station's Diagram, its stack and its Meshcat visualizer."""
    diagram: object
    stack: CompliantStack
    visualizer: object = None


def MakeCompliantStation(scenario: Scenario, meshcat=None) -> CompliantStation:
    """Diagram with input ``action`` (6: m, rad in the scene's action frame A;
    and ``gripper_command`` with fingers) and outputs ``panda_state``,
    ``body_poses``, ``contact_results``, ``tau``, ``diagnostics``, ``X_WC``,
    ``X_WC_desired``, ``X_WC_goal``, ``step_done``."""
    scenario = dataclasses.replace(scenario)
    builder = DiagramBuilder()
    stack = AddCompliantStack(builder, scenario)
    station = stack.station_system
    builder.ExportInput(stack.substepper.GetInputPort("action"), "action")
    if stack.station.has_fingers:
        builder.ExportInput(station.GetInputPort("gripper_command"), "gripper_command")
        builder.ExportOutput(station.GetOutputPort("gripper_state"), "gripper_state")
    for name in ("panda_state", "body_poses", "contact_results"):
        builder.ExportOutput(station.GetOutputPort(name), name)
    builder.ExportOutput(stack.controller.GetOutputPort("tau"), "tau")
    builder.ExportOutput(stack.controller.GetOutputPort("diagnostics"), "diagnostics")
    builder.ExportOutput(stack.controller.GetOutputPort("X_WC"), "X_WC")
    builder.ExportOutput(stack.substepper.GetOutputPort("X_WC_desired"), "X_WC_desired")
    builder.ExportOutput(stack.substepper.GetOutputPort("X_WC_goal"), "X_WC_goal")
    builder.ExportOutput(stack.substepper.GetOutputPort("step_done"), "step_done")
    visualizer = AddVisualizers(builder, stack, scenario, meshcat) if meshcat else None
    diagram = builder.Build()
    diagram.set_name("compliant_station")
    return CompliantStation(diagram, stack, visualizer)


def ResetCompliant(stack: CompliantStack, context, q) -> RigidTransform:
    """Put the arm at q (rad) at rest, the controller's torque at gravity
    compensation, an object that starts in the hand at its grasp pose, and the
    sub-stepper holding the current pose of C; return X_WC."""
    plant, panda, scene = stack.station.plant, stack.station.panda, stack.station.scene
    pc = plant.GetMyMutableContextFromRoot(context)
    q = np.asarray(q, float)
    nq = plant.num_positions(panda)
    plant.SetPositions(pc, panda, np.concatenate([q, plant.GetPositions(pc, panda)[7:nq]]))
    plant.SetVelocities(pc, panda, np.zeros(plant.num_velocities(panda)))
    controller = stack.controller
    cc = controller.GetMyMutableContextFromRoot(context)
    cplant = controller.controller_plant()
    cpc = cplant.CreateDefaultContext()
    cplant.SetPositions(cpc, q)
    controller.SetInitialTorque(cc, -cplant.CalcGravityGeneralizedForces(cpc)
                                if controller.compensates_gravity() else np.zeros(7))
    stack.station.Sync(context)        # the hardware build: the status of this state
    if scene.starts_in_hand and scene.object_body.is_floating_base_body():
        X_WHand = plant.GetFrameByName("panda_hand", panda).CalcPoseInWorld(pc)
        plant.SetFreeBodyPose(pc, scene.object_body, X_WHand @ scene.X_HandObject)
    X_WC = RigidTransform(controller.GetOutputPort("X_WC").Eval(cc))
    stack.substepper.Hold(stack.substepper.GetMyMutableContextFromRoot(context), X_WC)
    return X_WC
