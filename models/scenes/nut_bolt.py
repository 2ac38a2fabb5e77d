"""The nut-and-bolt scene: an M20 bolt upright on the table and a hex nut on it
joined by Drake's ``ScrewJoint``.

Geometry (defaults, ISO figures):
  * thread M20 x 2.5 (ISO 261 coarse pitch), pitch diameter d2 = 18.376 mm;
  * nut ISO 4032 M20: 30 mm across flats s, 18 mm high, steel, 65 g; its six
    flats are 17.3 mm long (s / sqrt 3), about the Panda finger pad's 17.5 mm
    width, and 30 mm across flats is well inside the hand's 80 mm opening;
  * a washer ISO 7089 (37 mm outside diameter, 3 mm thick) on the table is the
    seat; the bolt is a 20 mm cylinder welded to the world.

Frames: W world (table top z = 0); S the seat (on the bolt axis at the washer's
top face, axes of W); O the nut's body frame at its bottom-face centre, z along
the bolt axis (up), x along the outward normal of one flat (flat normals at
k x 60 degrees about z). The screw joint's coordinate ``angle`` (rad) is the
rotation of O about S's z: O = S at angle 0, the nut seated; the height of O
above S is pitch x angle / 2 pi (a right-hand thread: turning the nut
clockwise seen from above, angle decreasing, drives it down). The lower
position limit 0 is the seat, the upper limit the top of the thread.

Thread friction. Drake's joints have viscous damping only, and a regularised
Coulomb torque applied explicitly (a LeafSystem feeding generalized forces)
is unstable on the free nut: its slope T_c / w_s must stay below
2 I_zz / h = 0.02 N m s/rad (I_zz = 1.2e-5 kg m^2, h = 1 ms), i.e. it could not
hold any stiction. So the friction is a PD-controlled joint actuator with
Kp = 0, Kd = ``friction_damping`` and effort limit = ``running_torque``:
SAP treats it implicitly and clamps it inside the solve, so the torque is
-clamp(Kd w, -T_c, T_c), a regularised Coulomb friction with a creep speed
T / Kd below the breakaway torque (measured: 5e-6 rad/s under the nut's own
weight; SAP caps the effective Kd near 50 N m s/rad for this small inertia).
Its desired-state input port must be connected (``ConnectNutFriction``):
unconnected, Drake disarms it and the nut spins freely (tested).

The running torque's default, 0.3 N m, is a snug, oiled, free-running
(non-locking) M20 thread before seating. Before seating there is no preload,
so the thread torque of VDI 2230, T = F (0.16 P + 0.58 d2 mu_G), with the nut's
weight F = 0.64 N and mu_G = 0.12 (oiled) gives only 1.1 mN m
(``thread_torque``); what a hand feels while running a nut down is the flank
contact of the thread tolerances (6H/6g), burrs and lubricant, a few tenths of
a newton metre for this size, which we take as the scenario's parameter. It is
about an eighth of the torque the Panda fingers can transmit on the flats at
70 N (2.6 N m, ``tools/screw_turning_study.py``); tightening an M20 8.8 joint
to its preload takes some 320 to 410 N m, so the task runs the nut down to
its seat finger-tight. Seating (the preload that a torque wrench builds) is
not modelled beyond the hard stop.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, Convex, Cylinder
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import (FixedOffsetFrame, PdControllerGains, RotationalInertia,
                                    ScrewJoint, SpatialInertia)
from pydrake.systems.primitives import ConstantVectorSource

from models.panda import FINGER_PAD_SIZE, FINGERTIP_Z
from models import limits
from models.scenes.contact import AddTable, contact_properties
from models.scenes.handles import SceneHandles

NUT_CONTACTS = ("point", "hydroelastic")
NUT_INSTANCE = "nut"
NUT_BODY = "nut"
SCREW_JOINT = "nut_screw"
FRICTION_ACTUATOR = "nut_thread_friction"
# The Panda finger pads (models.panda: FINGER_PAD_SIZE, FINGERTIP_Z): their
# inner faces lie at y = the finger joint position (to 0.02 mm), so the pads
# are 2 q apart.
STEEL_DENSITY = 7850.0                     # kg/m^3
# R_HandO at the grasp: O's x (a flat normal) along the hand's y (the fingers'
# closing axis), O's y along the hand's x, O's z (up the bolt) along -z_Hand.
R_HAND_NUT = RotationMatrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
NUT_COLOR = np.array([0.75, 0.75, 0.78, 1.0])
BOLT_COLOR = np.array([0.45, 0.45, 0.5, 1.0])


@dataclass
class NutBoltScene:
    """The nut-and-bolt scene (SI units: m, kg, N m, s)."""
    bolt_xy: list[float] = field(default_factory=lambda: [0.5, 0.0])
    #: Thread pitch, advance per turn (m); M20 coarse.
    pitch: float = 0.0025
    #: Nominal (major) thread diameter (m); the bolt's collision cylinder.
    bolt_diameter: float = 0.020
    #: Pitch diameter d2 (m), for the VDI 2230 thread torque.
    pitch_diameter: float = 0.018376
    across_flats: float = 0.030
    nut_height: float = 0.018
    nut_density: float = STEEL_DENSITY
    washer_outer_diameter: float = 0.037
    washer_thickness: float = 0.003
    #: Turns of thread between the seat and the top of the thread (the upper
    #: joint limit; the bolt's end is flush with the nut's top there).
    thread_turns: float = 2.0
    #: Coulomb (running) thread friction torque (N m), see the module docstring.
    running_torque: float = 0.3
    #: Slope of the regularised Coulomb friction (N m s/rad): creep speed is
    #: torque / friction_damping below the breakaway torque.
    friction_damping: float = 300.0
    #: Viscous joint damping (N m s/rad), the lubricant.
    joint_damping: float = 1e-3
    #: Coulomb friction of the nut's faces (and the bolt, washer, table).
    friction: float = 0.5
    hunt_crossley_dissipation: float = 20.0
    #: "point" or "hydroelastic" (compliant nut; hydroelastic only against
    #: geometry that has hydroelastic properties, e.g. finger pads given them).
    nut_contact: str = "point"
    point_stiffness: float = 1e6
    nut_hydroelastic_modulus: float = 1e8
    nut_resolution_hint: float = 0.005
    #: Height of the fingertip (pad) centre above the nut's bottom face at the
    #: grasp (m): the 18.5 mm pads then end 1.5 mm above the nut's bottom (clear
    #: of the washer when seated) and 2 mm above its top.
    grasp_height: float = 0.01075

    def validate(self) -> "NutBoltScene":
        def need(ok, name, why):
            if not ok:
                raise ValueError(f"NutBoltScene.{name} = {getattr(self, name)!r}: {why}")
        limits.check_finite(self)
        need(0 < self.thread_turns <= 100, "thread_turns", "must be in (0, 100] turns")
        need(len(self.bolt_xy) == 2, "bolt_xy", "must be [x, y]")
        limits.check_xy("NutBoltScene", "bolt_xy", self.bolt_xy)
        need(len(self.bolt_xy) == 2 and 0.3 <= math.hypot(*self.bolt_xy) <= 0.75, "bolt_xy",
             "must be (x, y) within the Panda's reach, 0.3 to 0.75 m from its base")
        for name in ("pitch", "bolt_diameter", "pitch_diameter", "across_flats", "nut_height",
                     "nut_density", "washer_thickness", "thread_turns", "point_stiffness",
                     "nut_hydroelastic_modulus", "nut_resolution_hint", "grasp_height"):
            need(getattr(self, name) > 0, name, "must be positive")
        for name in ("running_torque", "friction_damping", "joint_damping", "friction",
                     "hunt_crossley_dissipation"):
            need(getattr(self, name) >= 0, name, "must be >= 0")
        limits.check("NutBoltScene", "nut_density", self.nut_density, limits.DENSITY)
        limits.check("NutBoltScene", "nut_hydroelastic_modulus", self.nut_hydroelastic_modulus,
                     limits.MODULUS)
        limits.check("NutBoltScene", "nut_resolution_hint", self.nut_resolution_hint,
                     limits.RESOLUTION_HINT)
        limits.check("NutBoltScene", "point_stiffness", self.point_stiffness, limits.POINT_STIFFNESS)
        limits.check("NutBoltScene", "friction", self.friction, limits.FRICTION)
        limits.check("NutBoltScene", "hunt_crossley_dissipation", self.hunt_crossley_dissipation,
                     limits.DISSIPATION)
        for name in ("bolt_diameter", "pitch_diameter", "across_flats", "nut_height",
                     "washer_outer_diameter", "washer_thickness", "grasp_height"):
            limits.check("NutBoltScene", name, getattr(self, name), limits.LENGTH)
        need(self.pitch <= 0.01, "pitch", "must be <= 0.01 m (M64's pitch is 6 mm)")
        for name, hi in (("running_torque", 100.0), ("friction_damping", 1e6), ("joint_damping", 1e3)):
            need(getattr(self, name) <= hi, name, f"must be <= {hi:g} (N m, N m s/rad: an M20 "
                 "thread runs at 0.3 N m; larger only stiffens the solve)")
        need(self.pitch_diameter < self.bolt_diameter, "pitch_diameter",
             "must be smaller than bolt_diameter")
        need(self.across_flats > self.bolt_diameter, "across_flats",
             "must exceed bolt_diameter (the nut's wall)")
        need(self.across_flats <= 0.075, "across_flats",
             "must fit the Panda hand's 80 mm opening with 5 mm to spare")
        need(self.washer_outer_diameter > self.bolt_diameter, "washer_outer_diameter",
             "must exceed bolt_diameter")
        limits.check("NutBoltScene", "nut_mass", self.nut_mass, limits.PAYLOAD)
        need(self.nut_contact in NUT_CONTACTS, "nut_contact", f"choose one of {NUT_CONTACTS}")
        need(self.grasp_height - 0.5 * FINGER_PAD_SIZE[2] > 0, "grasp_height",
             f"the pads ({FINGER_PAD_SIZE[2]} m high) would reach below the nut's bottom")
        return self

    @property
    def grasp_width(self) -> float:
        """Distance between the finger pads on two opposite flats (m)."""
        return self.across_flats

    @property
    def nut_mass(self) -> float:
        return self.nut_density * self.nut_height * (
            0.5 * math.sqrt(3) * self.across_flats ** 2 - 0.25 * math.pi * self.bolt_diameter ** 2)

    @property
    def upper_angle(self) -> float:
        """The top of the thread (rad): the joint's upper limit."""
        return 2 * math.pi * self.thread_turns

    def X_WSeat(self) -> RigidTransform:
        """S: the seat on the bolt axis at the washer's top face (m)."""
        return RigidTransform([self.bolt_xy[0], self.bolt_xy[1], self.washer_thickness])

    def X_WNut(self, angle: float) -> RigidTransform:
        """X_WO of the nut at joint angle ``angle`` (rad)."""
        return self.X_WSeat() @ RigidTransform(
            RotationMatrix.MakeZRotation(angle), [0, 0, self.pitch * angle / (2 * math.pi)])

    def start_angle(self, offset: float) -> float:
        """The reset's joint angle (rad): ``offset`` in [0, 2 pi) below the top
        of the thread, so the nut starts engaged, thread_turns - offset / 2 pi
        turns above its seat, at any yaw."""
        if not 0.0 <= offset < 2 * math.pi:
            raise ValueError(f"start offset {offset} rad: must be in [0, 2 pi)")
        return self.upper_angle - offset

    def nut_estimate_truth(self, angle: float) -> np.ndarray:
        """What the policy's ``nut_estimate`` is an estimate of: the nut's top
        centre in W (m) and its yaw (rad) at joint angle ``angle``."""
        p = self.X_WNut(angle).translation() + [0.0, 0.0, self.nut_height]
        return np.array([p[0], p[1], p[2], angle])

    def X_HandNut(self) -> RigidTransform:
        """X_HandO at the grasp: fingers on the flats normal to O's x."""
        return RigidTransform(R_HAND_NUT, [0, 0, FINGERTIP_Z + self.grasp_height])


def hex_prism_vertices(across_flats: float, height: float) -> np.ndarray:
    """3 x 12 vertices of the hexagonal prism in O: bottom face at z = 0, flat
    normals at k x 60 degrees, corners at 30 + k x 60 degrees (m)."""
    r = across_flats / math.sqrt(3)                # circumradius
    a = np.radians(30.0 + 60.0 * np.arange(6))
    ring = np.stack([r * np.cos(a), r * np.sin(a)])
    return np.hstack([np.vstack([ring, np.zeros(6)]), np.vstack([ring, np.full(6, height)])])


def hex_wall_boxes(c: "NutBoltScene"):
    """The nut's collision geometry: six boxes, one behind each flat, from the
    flat inward to 0.5 mm outside the bolt, so that the nut does not overlap
    the bolt (Drake does not filter a body against the world it is jointed
    to). Their outer faces are exactly the six flats and meet at the corners.
    Returns (X_OBox, (size_x, size_y, size_z)) pairs, m."""
    r_out, r_in = 0.5 * c.across_flats, 0.5 * c.bolt_diameter + 0.0005
    flat = c.across_flats / math.sqrt(3)
    boxes = []
    for k in range(6):
        R = RotationMatrix.MakeZRotation(k * math.pi / 3)
        p = R @ np.array([0.5 * (r_out + r_in), 0.0, 0.5 * c.nut_height])
        boxes.append((RigidTransform(R, p), (r_out - r_in, flat, c.nut_height)))
    return boxes


def nut_spatial_inertia(c: NutBoltScene) -> SpatialInertia:
    """The nut's inertia about O, expressed in O: a steel hex prism less the
    bore (bore at the nominal diameter)."""
    s, h, rb = c.across_flats, c.nut_height, 0.5 * c.bolt_diameter
    a2 = s * s / 3.0                                   # hexagon side squared
    J = 5 * math.sqrt(3) / 8 * a2 * a2 - 0.5 * math.pi * rb ** 4   # polar area moment
    m = c.nut_mass
    Izz = c.nut_density * h * J
    Ixx = 0.5 * Izz + m * h * h / 12.0                 # both in-plane moments are J / 2
    return SpatialInertia.MakeFromCentralInertia(m, [0, 0, 0.5 * h],
                                                 RotationalInertia(Ixx, Ixx, Izz))


def thread_torque(axial_force: float, pitch: float, pitch_diameter: float,
                  thread_friction: float) -> float:
    """VDI 2230 thread torque (N m) to turn a 60-degree metric thread against an
    axial force (N): F (0.16 P + 0.58 d2 mu_G), P and d2 in m."""
    return axial_force * (0.16 * pitch + 0.58 * pitch_diameter * thread_friction)


def _nut_properties(c: NutBoltScene):
    if c.nut_contact == "point":
        return contact_properties(c.friction, c.hunt_crossley_dissipation,
                                  point_stiffness=c.point_stiffness)
    return contact_properties(c.friction, c.hunt_crossley_dissipation,
                              c.nut_hydroelastic_modulus, c.nut_resolution_hint)


def AddNutBoltScene(plant, config: NutBoltScene) -> SceneHandles:
    """Table, washer and bolt (welded to the world), the nut on a ScrewJoint
    with its seat limit, damping and thread-friction actuator. Call
    ``ConnectNutFriction`` after ``Finalize`` to arm the friction."""
    c = config.validate()
    rigid = contact_properties(c.friction, c.hunt_crossley_dissipation)
    AddTable(plant, rigid)
    world = plant.world_body()
    x, y = c.bolt_xy
    washer = Cylinder(0.5 * c.washer_outer_diameter, c.washer_thickness)
    X_WWasher = RigidTransform([x, y, 0.5 * c.washer_thickness])
    # The washer and bolt meet only the fingers, which have no hydroelastic
    # properties: point contact.
    point = contact_properties(c.friction, c.hunt_crossley_dissipation,
                               point_stiffness=c.point_stiffness)
    plant.RegisterCollisionGeometry(world, X_WWasher, washer, "washer", point)
    plant.RegisterVisualGeometry(world, X_WWasher, washer, "washer", BOLT_COLOR)
    top = c.washer_thickness + c.nut_height + c.pitch * c.thread_turns
    bolt = Cylinder(0.5 * c.bolt_diameter, top)
    X_WBolt = RigidTransform([x, y, 0.5 * top])
    plant.RegisterCollisionGeometry(world, X_WBolt, bolt, "bolt", point)
    plant.RegisterVisualGeometry(world, X_WBolt, bolt, "bolt", BOLT_COLOR)

    instance = plant.AddModelInstance(NUT_INSTANCE)
    nut = plant.AddRigidBody(NUT_BODY, instance, nut_spatial_inertia(c))
    props = _nut_properties(c)
    for k, (X_OBox, size) in enumerate(hex_wall_boxes(c)):
        plant.RegisterCollisionGeometry(nut, X_OBox, Box(*size), f"nut_flat_{k}", props)
    hexagon = Convex(hex_prism_vertices(c.across_flats, c.nut_height), "nut_hex")
    plant.RegisterVisualGeometry(nut, RigidTransform(), hexagon, "nut", NUT_COLOR)
    seat = plant.AddFrame(FixedOffsetFrame("nut_seat", plant.world_frame(), c.X_WSeat()))
    joint = plant.AddJoint(ScrewJoint(SCREW_JOINT, seat, nut.body_frame(), [0, 0, 1],
                                      c.pitch, c.joint_damping))
    joint.set_position_limits([0.0], [c.upper_angle])
    joint.set_default_positions([c.upper_angle])
    actuator = plant.AddJointActuator(FRICTION_ACTUATOR, joint,
                                      effort_limit=max(c.running_torque, 1e-12))
    actuator.set_controller_gains(PdControllerGains(p=0.0, d=c.friction_damping))
    X_WGoal = c.X_WNut(0.0)
    return SceneHandles(
        name="nut_bolt", object_body=nut, X_HandObject=c.X_HandNut(), grasp_width=c.grasp_width,
        X_WGoal=X_WGoal, R_WAction=RotationMatrix(),
        X_HandTool=RigidTransform([0, 0, FINGERTIP_Z]), connect=ConnectNutFriction)


def ConnectNutFriction(builder, plant):
    """Arm the thread friction: feed the nut's PD actuator its (zero) desired
    state. Without it Drake disarms the actuator and the nut spins freely."""
    source = builder.AddNamedSystem("nut_friction_reference", ConstantVectorSource(np.zeros(2)))
    builder.Connect(source.get_output_port(),
                    plant.get_desired_state_input_port(plant.GetModelInstanceByName(NUT_INSTANCE)))
    return source


def nut_joint(plant) -> ScrewJoint:
    return plant.GetJointByName(SCREW_JOINT)


def SetNutAngle(plant, plant_context, angle: float) -> None:
    """Put the nut at joint angle ``angle`` (rad, 0 = seated), at rest."""
    joint = nut_joint(plant)
    lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
    if not lo <= angle <= hi:
        raise ValueError(f"nut angle {angle} rad outside the thread [{lo}, {hi}]")
    instance = plant.GetModelInstanceByName(NUT_INSTANCE)
    plant.SetPositions(plant_context, instance, [angle])
    plant.SetVelocities(plant_context, instance, [0.0])


def GetNutAngle(plant, plant_context) -> float:
    """The nut's joint angle (rad, 0 = seated)."""
    return float(plant.GetPositions(plant_context, plant.GetModelInstanceByName(NUT_INSTANCE))[0])


def nut_yaw(angle: float) -> float:
    """The nut's yaw modulo its 60-degree symmetry, in [-30, 30) degrees (rad)."""
    sixth = math.pi / 3
    return (angle + 0.5 * sixth) % sixth - 0.5 * sixth
