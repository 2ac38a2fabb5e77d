"""The station: the Panda and a scene in a MultibodyPlant, built from a Scenario.

``MakeStation(scenario, meshcat=None)`` returns a ``Station``: the Diagram and
named handles (plant, scene graph, the Panda's model instance, the scene's
handles, the finger controller), in the manner of manipulation's
``MakeHardwareStation``. Clients never look subsystems up by string.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (CollisionFilterDeclaration, MeshcatVisualizer,
                              MeshcatVisualizerParams, Role, Sphere)
from pydrake.math import RigidTransform
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, Multiplexer

from diagrams.scenario import FingerGrasp, Scenario, WeldGrasp
from models.panda import FINGER_PAD_CENTRE, FINGER_PAD_SIZE, AddPanda
from models.scenes import SCENES, SceneHandles
from models.scenes.contact import contact_properties
from systems.control.finger_controller import FingerController

# The name of the controlled (tool) frame C in the controller's plant.
TOOL_FRAME = "C"


@dataclass
class Station:
    """The station Diagram and handles into it."""
    diagram: object
    plant: MultibodyPlant
    scene_graph: object
    panda: object                 # ModelInstanceIndex
    scene: SceneHandles
    finger_controller: FingerController | None
    #: True where the robot compensates gravity itself (the hardware build):
    #: the controller then omits its gravity term.
    robot_compensates_gravity: bool = False

    @property
    def has_fingers(self) -> bool:
        return self.finger_controller is not None

    def Sync(self, root_context) -> None:
        """After a reset of the plant's state: make the station's outputs
        report it (nothing to do in simulation; the hardware rehearsal
        delivers the status of the new state)."""


def _filter_collisions(plant, scene_graph, panda, scene: SceneHandles, welded: bool):
    """No contact within the hand (and with a welded object), nor between the
    robot's base and the world."""
    def bodies(*names):
        return plant.CollectRegisteredGeometries(
            [plant.GetBodyByName(n, panda) for n in names])
    manager = scene_graph.collision_filter_manager()
    hand = bodies("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7")
    if welded:
        hand.Add(plant.GetCollisionGeometriesForBody(scene.object_body))
    base = bodies("panda_link0", "panda_link1")
    base.Add(plant.GetCollisionGeometriesForBody(plant.world_body()))
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(hand))
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(base))


def AddStationPlant(builder, scenario: Scenario):
    """Add the plant and scene graph with the Panda and the scene; return
    (plant, scene_graph, panda, scene handles)."""
    scenario.validate()
    welded = isinstance(scenario.grasp, WeldGrasp)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    add_scene = SCENES[type(scenario.scene)]
    panda = AddPanda(plant, finger_opening=0.5 * scenario.scene.grasp_width if welded else None)
    plant.AddFrame(FixedOffsetFrame("B", plant.GetFrameByName("panda_link0", panda),
                                    RigidTransform()))
    plant.AddFrame(FixedOffsetFrame("EE", plant.GetFrameByName("panda_hand", panda),
                                    RigidTransform()))
    scene = add_scene(plant, scenario.scene)
    hand = plant.GetFrameByName("panda_hand", panda)
    if welded:
        if not scene.starts_in_hand:
            raise ValueError(f"Scenario.grasp: WeldGrasp needs an object that starts in the "
                             f"hand; the {scene.name} scene's does not (use !FingerGrasp)")
        plant.WeldFrames(hand, scene.object_body.body_frame(), scene.X_HandObject)
    else:
        _AddPadContacts(plant, panda, scenario.grasp)
    plant.Finalize()
    q0 = np.asarray(scenario.robot.q0, dtype=float)
    if welded:
        plant.SetDefaultPositions(panda, q0)
    else:
        w = scene.grasp_width if scene.starts_in_hand else scenario.grasp.initial_width
        plant.SetDefaultPositions(panda, np.concatenate([q0, [0.5 * w, 0.5 * w]]))
        if scene.starts_in_hand:
            X_WHand = hand.CalcPoseInWorld(plant.CreateDefaultContext())
            plant.SetDefaultFloatingBaseBodyPose(scene.object_body, X_WHand @ scene.X_HandObject)
    _filter_collisions(plant, scene_graph, panda, scene, welded)
    if not welded:
        _RemoveTipBoxes(plant, scene_graph, panda)
    return plant, scene_graph, panda, scene


def _AddPadContacts(plant, panda, grasp: FingerGrasp):
    """The rubber tips' gripping faces as four point contacts each (spheres
    of ``pad_point_radius`` at the face's corners): a pad then resists an
    object pivoting between the fingers with friction at four points, as an
    area contact does, at a fraction of a hydroelastic pad's cost."""
    r = grasp.pad_point_radius
    props = contact_properties(grasp.pad_friction, grasp.pad_dissipation,
                               point_stiffness=grasp.pad_stiffness)
    hx, hz = 0.5 * FINGER_PAD_SIZE[0] - r, 0.5 * FINGER_PAD_SIZE[2] - r
    y_face = FINGER_PAD_CENTRE[1] - 0.5 * FINGER_PAD_SIZE[1]      # the face toward the object
    for name, sign in (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)):
        finger = plant.GetBodyByName(name, panda)
        for k, (x, z) in enumerate((x, z) for x in (-hx, hx) for z in (-hz, hz)):
            p = [x, sign * (y_face + r), FINGER_PAD_CENTRE[2] + z]
            plant.RegisterCollisionGeometry(finger, RigidTransform(p), Sphere(r),
                                            f"{name}_pad_{k}", props)


def _RemoveTipBoxes(plant, scene_graph, panda):
    """The URDF's rubber-tip boxes give way to the pad contacts."""
    inspector = scene_graph.model_inspector()
    for name in ("panda_leftfinger", "panda_rightfinger"):
        for gid in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name, panda)):
            X = inspector.GetPoseInFrame(gid)
            if abs(X.translation()[2] - FINGER_PAD_CENTRE[2]) < 1e-6 and \
                    inspector.GetShape(gid).__class__.__name__ == "Box":
                scene_graph.RemoveRole(plant.get_source_id(), gid, Role.kProximity)


def _selector(rows, n_in):
    """A MatrixGain picking ``rows`` (input indices) of an n_in vector."""
    D = np.zeros((len(rows), n_in))
    D[np.arange(len(rows)), rows] = 1.0
    return MatrixGain(D)


def MakeStation(scenario: Scenario, meshcat=None) -> Station:
    """Build the station Diagram.

    Input ports: ``panda_actuation`` (7 arm joint torques, Nm); with a
    FingerGrasp also ``gripper_command`` (target width m, force limit N);
    ``applied_spatial_force`` (optional: the plant's externally applied
    spatial forces, a disturbance for tests).
    Output ports: ``panda_state`` (q, v of the 7 arm joints; rad, rad/s),
    ``gripper_state`` (with fingers: q_left, q_right m, their rates m/s),
    ``object_state`` and ``object_contact_forces`` (the object's model
    instance: its generalized positions and velocities, and the generalized
    contact forces on them),
    ``panda_contact_forces`` (7, N m: the generalized contact forces on the
    arm joints, what the robot's external torque estimate measures),
    ``body_poses`` (X_WB of every body), ``contact_results``, ``plant_state``,
    ``query_object`` (for visualizers outside the station)."""
    scenario = dataclasses.replace(scenario)
    builder = DiagramBuilder()
    plant, scene_graph, panda, scene = AddStationPlant(builder, scenario)
    fingers = None
    if isinstance(scenario.grasp, WeldGrasp):
        builder.ExportInput(plant.get_actuation_input_port(panda), "panda_actuation")
        builder.ExportOutput(plant.get_state_output_port(panda), "panda_state")
    else:
        fingers = _AddFingers(builder, plant, panda, scenario.grasp)
    _ExportArmContactForces(builder, plant, panda)
    builder.ExportInput(plant.get_applied_spatial_force_input_port(), "applied_spatial_force")
    if scene.connect is not None:
        scene.connect(builder, plant)
    instance = scene.object_body.model_instance()
    builder.ExportOutput(plant.get_state_output_port(instance), "object_state")
    builder.ExportOutput(plant.get_generalized_contact_forces_output_port(instance),
                         "object_contact_forces")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    if meshcat is not None:
        AddStationVisualizers(builder, scene_graph.get_query_output_port(),
                              plant.get_contact_results_output_port(), meshcat,
                              contact=scenario.visualize_contact)
    diagram = builder.Build()
    diagram.set_name(f"{scene.name}_station")
    return Station(diagram, plant, scene_graph, panda, scene, fingers)


def _ExportArmContactForces(builder, plant, panda):
    """The Panda instance's generalized contact forces, its 7 arm joints only."""
    port = plant.get_generalized_contact_forces_output_port(panda)
    n = plant.num_velocities(panda)
    if n != 7:
        arm = builder.AddNamedSystem("arm_contact_force_selector", _selector(list(range(7)), n))
        builder.Connect(port, arm.get_input_port())
        port = arm.get_output_port()
    builder.ExportOutput(port, "panda_contact_forces")


def _AddFingers(builder, plant, panda, grasp: FingerGrasp) -> FingerController:
    """Arm actuation and the finger controller into the plant's 9 actuators;
    the arm's and the fingers' states out."""
    nq = plant.num_positions(panda)                  # 9: arm 7, fingers 2
    mux = builder.AddNamedSystem("actuation_mux", Multiplexer([7, 2]))
    fingers = builder.AddNamedSystem("finger_controller", FingerController(
        stiffness=grasp.stiffness, damping=grasp.damping, max_force=grasp.max_force))
    arm_state = builder.AddNamedSystem("arm_state_selector", _selector(
        list(range(7)) + list(range(nq, nq + 7)), 2 * nq))
    finger_state = builder.AddNamedSystem("finger_state_selector", _selector(
        [7, 8, nq + 7, nq + 8], 2 * nq))
    state = plant.get_state_output_port(panda)
    builder.Connect(state, arm_state.get_input_port())
    builder.Connect(state, finger_state.get_input_port())
    builder.Connect(finger_state.get_output_port(), fingers.GetInputPort("finger_state"))
    builder.Connect(fingers.GetOutputPort("finger_force"), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), plant.get_actuation_input_port(panda))
    builder.ExportInput(mux.get_input_port(0), "panda_actuation")
    builder.ExportInput(fingers.GetInputPort("gripper_command"), "gripper_command")
    builder.ExportOutput(arm_state.get_output_port(), "panda_state")
    builder.ExportOutput(finger_state.get_output_port(), "gripper_state")
    return fingers


def AddStationVisualizers(builder, query_object_port, contact_results_port, meshcat,
                          contact=True):
    """Meshcat (illustration) and contact visualizers fed from ports, so that
    they work whether the station is this builder's or a nested diagram.
    Returns the Meshcat visualizer."""
    vis = MeshcatVisualizer.AddToBuilder(
        builder, query_object_port, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    vis.set_name("meshcat_visualizer")
    if contact:
        cv = ContactVisualizer.AddToBuilder(builder, contact_results_port, query_object_port,
                                            meshcat, ContactVisualizerParams(newtons_per_meter=200))
        cv.set_name("contact_visualizer")
    return vis


def MakeControllerPlant(scenario: Scenario, scene: SceneHandles):
    """A continuous 7-DoF plant of the arm and the hand (fingers welded at the
    grasp width) with frames EE and C (the controlled frame). When the object
    starts in the hand, its inertia is welded at the grasp pose and C sits on
    it, as the controller's model of the grasp."""
    plant = MultibodyPlant(0.0)
    panda = AddPanda(plant, finger_opening=0.5 * scene.grasp_width)
    hand = plant.GetFrameByName("panda_hand", panda)
    if scene.starts_in_hand:
        payload = plant.AddRigidBody("payload", panda, scene.payload)
        plant.WeldFrames(hand, payload.body_frame(), scene.X_HandObject)
        plant.AddFrame(FixedOffsetFrame("EE", hand, RigidTransform()))
        plant.AddFrame(FixedOffsetFrame(TOOL_FRAME, payload.body_frame(), scene.X_ObjectTool))
    else:
        plant.AddFrame(FixedOffsetFrame("EE", hand, RigidTransform()))
        plant.AddFrame(FixedOffsetFrame(TOOL_FRAME, hand, scene.X_HandTool))
    plant.Finalize()
    plant.SetDefaultPositions(np.asarray(scenario.robot.q0, float))
    return plant
