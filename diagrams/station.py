"""The peg-in-hole station: Panda + peg + holed block in a MultibodyPlant."""


import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (AddCompliantHydroelasticProperties,
                              AddContactMaterial, AddRigidHydroelasticProperties,
                              Box, CollisionFilterDeclaration, Cylinder,
                              MeshcatVisualizer,
                              MeshcatVisualizerParams, ProximityProperties,
                              Role)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction, MultibodyPlant,
                                     MultibodyPlantConfig)
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, Multiplexer

from models.panda import AddPanda
from models.peg_hole import PegHoleConfig, block_boxes, collision_peg_radius

GRASPS = ("weld", "friction")
# A comfortable configuration with the hand pointing down above the table.
Q_HOME = [0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.785398]
# Where the peg's top sits along the hand's z axis (m): below the hand body,
# so that the finger tips (down to z = 0.1129 m) cover 21 mm of the peg.
PEG_TOP_IN_HAND_Z = 0.092


@dataclass
class StationConfig:
    """Everything that defines the station (SI units)."""
    peg_hole: PegHoleConfig = field(default_factory=PegHoleConfig)
    grasp: str = "weld"
    time_step: float = 0.001
    discrete_contact_approximation: str = "lagged"
    contact_model: str = "hydroelastic_with_fallback"
    q0: list[float] = field(default_factory=lambda: list(Q_HOME))
    grasp_force: float = 60.0          # N, per finger, friction grasp only
    visualize_contact: bool = True

    def validate(self) -> "StationConfig":
        self.peg_hole.validate()
        if self.grasp not in GRASPS:
            raise ValueError(f"StationConfig.grasp = {self.grasp!r}: choose one of {GRASPS}")
        if not 0 < self.time_step <= 0.01:
            raise ValueError(f"StationConfig.time_step = {self.time_step}: must be in (0, 0.01] s")
        if len(self.q0) != 7:
            raise ValueError("StationConfig.q0 must have 7 joint angles (rad)")
        if self.grasp_force <= 0:
            raise ValueError("StationConfig.grasp_force must be positive (N)")
        return self


def X_EEPeg(peg_hole: PegHoleConfig) -> RigidTransform:
    """Pose of the peg body frame (centre, z along the axis toward its top) in
    the hand frame EE (= panda_hand): the thesis's eq. 4.1 rigid coupling."""
    return RigidTransform(RollPitchYaw(np.pi, 0, 0),
                          [0, 0, PEG_TOP_IN_HAND_Z + 0.5 * peg_hole.peg_length])


def X_EEP(peg_hole: PegHoleConfig) -> RigidTransform:
    """Pose of P (peg bottom centre, z toward the top) in EE: Δd along z."""
    return X_EEPeg(peg_hole) @ RigidTransform([0, 0, -0.5 * peg_hole.peg_length])


def X_WH(peg_hole: PegHoleConfig) -> RigidTransform:
    """Pose of H (hole bottom centre, z up) in the world; the table top is z=0."""
    x, y = peg_hole.block_xy
    return RigidTransform([x, y, peg_hole.block_height - peg_hole.hole_depth])


def _props(friction, dissipation, compliant_modulus=None, hint=None, point_stiffness=None):
    props = ProximityProperties()
    AddContactMaterial(dissipation=dissipation, point_stiffness=point_stiffness,
                       friction=CoulombFriction(friction, friction), properties=props)
    if point_stiffness is not None:
        return props            # point contact only
    if compliant_modulus is None:
        AddRigidHydroelasticProperties(props)
    else:
        AddCompliantHydroelasticProperties(hint, compliant_modulus, props)
    return props


def AddPegHoleScene(plant, peg_hole: PegHoleConfig):
    """Table, block (welded to the world) and the peg body; frames H and P."""
    c = peg_hole
    world = plant.world_body()
    rigid = _props(c.friction, c.hunt_crossley_dissipation)
    X_WTable = RigidTransform([0.45, 0.0, -0.025])
    plant.RegisterCollisionGeometry(world, X_WTable, Box(1.2, 1.2, 0.05), "table", rigid)
    plant.RegisterVisualGeometry(world, X_WTable, Box(1.2, 1.2, 0.05), "table",
                                 np.array([0.55, 0.45, 0.35, 1.0]))
    X_WBk = RigidTransform([c.block_xy[0], c.block_xy[1], 0.0])
    point = _props(c.friction, c.hunt_crossley_dissipation, point_stiffness=c.point_stiffness)
    for name, size, (R, p) in block_boxes(c):
        X = X_WBk @ RigidTransform(RotationMatrix(np.asarray(R)), np.asarray(p))
        is_wall = not name.startswith(("frame", "floor"))
        props = point if (is_wall and c.wall_contact == "point") else rigid
        plant.RegisterCollisionGeometry(world, X, Box(*size), f"block_{name}", props)
        plant.RegisterVisualGeometry(world, X, Box(*size), f"block_{name}",
                                     np.array([0.2, 0.4, 0.8, 1.0]))
    instance = plant.AddModelInstance("peg")
    r = 0.5 * c.peg_diameter
    peg = plant.AddRigidBody("peg", instance, SpatialInertia.SolidCylinderWithMass(
        c.peg_mass, r, c.peg_length, [0, 0, 1]))
    plant.RegisterCollisionGeometry(
        peg, RigidTransform(), Cylinder(collision_peg_radius(c), c.peg_length), "peg",
        _props(c.friction, c.hunt_crossley_dissipation,
               c.peg_hydroelastic_modulus, c.peg_resolution_hint))
    plant.RegisterVisualGeometry(peg, RigidTransform(), Cylinder(r, c.peg_length),
                                 "peg", np.array([0.8, 0.8, 0.75, 1.0]))
    plant.AddFrame(FixedOffsetFrame("P", peg.body_frame(),
                                    RigidTransform([0, 0, -0.5 * c.peg_length])))
    plant.AddFrame(FixedOffsetFrame("H", plant.world_frame(), X_WH(c)))
    return peg


def _filter_collisions(plant, scene_graph, panda, peg):
    def bodies(*names):
        return plant.CollectRegisteredGeometries(
            [plant.GetBodyByName(n, panda) for n in names])
    manager = scene_graph.collision_filter_manager()
    hand = bodies("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7")
    hand.Add(plant.GetCollisionGeometriesForBody(peg))
    base = bodies("panda_link0", "panda_link1")
    base.Add(plant.GetCollisionGeometriesForBody(plant.world_body()))
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(hand))
    manager.Apply(CollisionFilterDeclaration().ExcludeWithin(base))


def AddStationPlant(builder, config: StationConfig):
    """Add the plant and scene graph; return (plant, scene_graph, panda, peg)."""
    config.validate()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=config.time_step,
        discrete_contact_approximation=config.discrete_contact_approximation,
        contact_model=config.contact_model), builder)
    opening = 0.5 * config.peg_hole.peg_diameter
    panda = AddPanda(plant, finger_opening=opening if config.grasp == "weld" else None)
    plant.AddFrame(FixedOffsetFrame("B", plant.GetFrameByName("panda_link0", panda),
                                    RigidTransform()))
    plant.AddFrame(FixedOffsetFrame("EE", plant.GetFrameByName("panda_hand", panda),
                                    RigidTransform()))
    peg = AddPegHoleScene(plant, config.peg_hole)
    X = X_EEPeg(config.peg_hole)
    if config.grasp == "weld":
        plant.WeldFrames(plant.GetFrameByName("panda_hand", panda), peg.body_frame(), X)
    plant.Finalize()
    q0 = np.array(config.q0, dtype=float)
    if config.grasp == "weld":
        plant.SetDefaultPositions(panda, q0)
    else:
        plant.SetDefaultPositions(panda, np.concatenate([q0, [opening, opening]]))
        ctx = plant.CreateDefaultContext()
        X_WPeg = plant.GetFrameByName("panda_hand", panda).CalcPoseInWorld(ctx) @ X
        plant.SetDefaultFloatingBaseBodyPose(peg, X_WPeg)
    _filter_collisions(plant, scene_graph, panda, peg)
    return plant, scene_graph, panda, peg


def MakePegInHoleStation(config: StationConfig, meshcat=None):
    """Build the station Diagram.

    Input ports: ``panda_actuation`` (7 arm joint torques, Nm).
    Output ports: ``panda_state`` (q, v of the 7 arm joints; rad, rad/s),
    ``body_poses`` (X_WB of every body), ``contact_results``, ``plant_state``,
    ``query_object`` (for visualizers outside the station).
    """
    config = dataclasses.replace(config)
    builder = DiagramBuilder()
    plant, scene_graph, panda, peg = AddStationPlant(builder, config)
    nq = plant.num_positions(panda)
    if config.grasp == "weld":
        builder.ExportInput(plant.get_actuation_input_port(panda), "panda_actuation")
        builder.ExportOutput(plant.get_state_output_port(panda), "panda_state")
    else:
        mux = builder.AddNamedSystem("actuation_mux", Multiplexer([7, 2]))
        squeeze = builder.AddNamedSystem("gripper_squeeze", ConstantVectorSource(
            np.full(2, -config.grasp_force)))
        builder.Connect(squeeze.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), plant.get_actuation_input_port(panda))
        builder.ExportInput(mux.get_input_port(0), "panda_actuation")
        select = np.zeros((14, 2 * nq))
        select[:7, :7] = np.eye(7)
        select[7:, nq:nq + 7] = np.eye(7)
        arm_state = builder.AddNamedSystem("arm_state_selector", MatrixGain(select))
        builder.Connect(plant.get_state_output_port(panda), arm_state.get_input_port())
        builder.ExportOutput(arm_state.get_output_port(), "panda_state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    if meshcat is not None:
        AddStationVisualizers(builder, scene_graph.get_query_output_port(),
                              plant.get_contact_results_output_port(), meshcat,
                              contact=config.visualize_contact)
    diagram = builder.Build()
    diagram.set_name("peg_in_hole_station")
    return diagram


def AddStationVisualizers(builder, query_object_port, contact_results_port, meshcat,
                          contact=True):
    """Meshcat (illustration) and contact visualizers fed from ports, so that
    they work whether the station is this builder's or a nested diagram."""
    vis = MeshcatVisualizer.AddToBuilder(
        builder, query_object_port, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    vis.set_name("meshcat_visualizer")
    if contact:
        cv = ContactVisualizer.AddToBuilder(builder, contact_results_port, query_object_port,
                                            meshcat, ContactVisualizerParams(newtons_per_meter=200))
        cv.set_name("contact_visualizer")


def MeasureEffectiveRadialClearance(diagram, peg_hole: PegHoleConfig):
    """(min, max) over horizontal directions of the free lateral travel of the
    peg in the hole, from the actual contact geometry: the peg's hydroelastic
    mesh, or (point-contact walls) its exact collision cylinder (m)."""
    from models.peg_hole import effective_radial_clearance
    if peg_hole.wall_contact == "point":
        th = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
        r = collision_peg_radius(peg_hole)
        return effective_radial_clearance(peg_hole, r * np.stack([np.cos(th), np.sin(th)], 1))
    plant = diagram.GetSubsystemByName("plant")
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    peg = plant.GetBodyByName("peg")
    (gid,) = plant.GetCollisionGeometriesForBody(peg)
    mesh = inspector.maybe_get_hydroelastic_mesh(gid)
    V = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    # Vertices are in the geometry frame, which coincides with the peg frame.
    return effective_radial_clearance(peg_hole, V[:, :2])


def MakeControllerPlant(config: StationConfig):
    """A continuous 7-DoF plant of the arm, the welded hand and the grasped
    peg's inertia, with frames EE and P, for the controller's model."""
    c = config.peg_hole
    plant = MultibodyPlant(0.0)
    panda = AddPanda(plant, finger_opening=0.5 * c.peg_diameter)
    peg = plant.AddRigidBody("peg", panda, SpatialInertia.SolidCylinderWithMass(
        c.peg_mass, 0.5 * c.peg_diameter, c.peg_length, [0, 0, 1]))
    hand = plant.GetFrameByName("panda_hand", panda)
    plant.WeldFrames(hand, peg.body_frame(), X_EEPeg(c))
    plant.AddFrame(FixedOffsetFrame("EE", hand, RigidTransform()))
    plant.AddFrame(FixedOffsetFrame("P", peg.body_frame(),
                                    RigidTransform([0, 0, -0.5 * c.peg_length])))
    plant.Finalize()
    plant.SetDefaultPositions(np.asarray(config.q0, float))
    return plant
