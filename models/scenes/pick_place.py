"""The pick-and-place scene: a table, a cube to move and two support blocks
of different heights on which the cube may start or be placed (the thesis
protocol stacks objects at random heights).

All three objects are free bodies: the task's seeded reset places them. The
cube is aluminium (50 mm, 2700 kg/m^3: 0.34 kg), the supports wood (700 kg/m^3).

Contact (chosen for fidelity where it matters and for speed, measured): the
objects are rigid-hydroelastic boxes, so the Panda's compliant rubber finger
pads (the station's FingerGrasp) hold the cube with an area contact, whose
torsional friction keeps it from pivoting between the pads. Where a box rests
on the table or on another box it stands on point-contact feet: small spheres
at its corners, the box itself ``FOOT_RADIUS`` smaller on each side so that
only the feet touch. A rigid box on a rigid box would otherwise fall back to
a single point pair (it rocks), and a compliant box on the table costs a
hydroelastic contact every tick (0.8 ms each, measured under load).
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import SpatialInertia

from models.panda import FINGERTIP_Z
from models import limits
from models.scenes.contact import AddTable, contact_properties
from models.scenes.handles import SceneHandles

# Where unused supports wait, out of the workspace (world x, y in m).
PARKING_XY = [[0.85, 0.45], [0.85, -0.45]]
# The radius of the point-contact feet at a box's corners (m).
FOOT_RADIUS = 0.0005


@dataclass
class PickPlaceScene:
    """Sizes in m, densities kg/m^3, moduli Pa, dissipation s/m."""
    object_size: float = 0.05
    object_density: float = 2700.0
    support_sizes: list[list[float]] = field(
        default_factory=lambda: [[0.09, 0.09, 0.03], [0.09, 0.09, 0.06]])
    support_density: float = 700.0
    friction: float = 0.6
    hunt_crossley_dissipation: float = 20.0
    point_stiffness: float = 1e6       # N/m, of the feet
    # The default place target on the table (x, y m; yaw rad), for a bare scene.
    target: list[float] = field(default_factory=lambda: [0.45, -0.2, 0.0])

    @property
    def grasp_width(self) -> float:
        """Distance between the finger pads holding the cube (m)."""
        return self.object_size

    @property
    def object_mass(self) -> float:
        return self.object_density * self.object_size ** 3

    def validate(self) -> "PickPlaceScene":
        def need(ok, name, why):
            if not ok:
                raise ValueError(f"PickPlaceScene.{name} = {getattr(self, name)!r}: {why}")
        limits.check_finite(self)
        for name in ("object_density", "support_density"):
            limits.check("PickPlaceScene", name, getattr(self, name), limits.DENSITY)
        limits.check("PickPlaceScene", "point_stiffness", self.point_stiffness, limits.POINT_STIFFNESS)
        limits.check("PickPlaceScene", "friction", self.friction, limits.FRICTION)
        limits.check("PickPlaceScene", "hunt_crossley_dissipation", self.hunt_crossley_dissipation,
                     limits.DISSIPATION)
        need(0.01 <= self.object_size <= 0.075, "object_size",
             "must be in [0.01, 0.075] m (the Panda hand opens 80 mm)")
        for name in ("object_density", "support_density", "point_stiffness"):
            need(getattr(self, name) > 0, name, "must be positive")
        need(self.friction > 0, "friction", "must be positive")
        need(self.hunt_crossley_dissipation >= 0, "hunt_crossley_dissipation", "must be >= 0")
        need(len(self.support_sizes) <= len(PARKING_XY) and
             all(len(s) == 3 and min(s) > 0 for s in self.support_sizes),
             "support_sizes", f"at most {len(PARKING_XY)} boxes of 3 positive sizes (m)")
        need(all(min(s[:2]) >= self.object_size for s in self.support_sizes),
             "support_sizes", "each support's top must be at least as wide as the object")
        need(len(self.target) == 3, "target", "must be [x, y, yaw]")
        limits.check_xy("PickPlaceScene", "target", self.target[:2])
        need(all(max(s) <= limits.LENGTH.hi for s in self.support_sizes), "support_sizes",
             f"each size at most {limits.LENGTH.hi} m ({limits.LENGTH.why})")
        limits.check("PickPlaceScene", "object_mass", self.object_mass, limits.PAYLOAD)
        return self


def X_HandCube(config: PickPlaceScene) -> RigidTransform:
    """The cube's frame O (its centre, z up when the hand points down) in the
    hand frame at grasp: the cube centred between the finger pads."""
    return RigidTransform(RollPitchYaw(np.pi, 0, 0), [0, 0, FINGERTIP_Z])


def AddPickPlaceScene(plant, config: PickPlaceScene) -> SceneHandles:
    """Table, cube ("object") and supports ("support_0", ...), all free."""
    c = config.validate()
    rigid = contact_properties(c.friction, c.hunt_crossley_dissipation)
    feet = contact_properties(c.friction, c.hunt_crossley_dissipation,
                              point_stiffness=c.point_stiffness)
    AddTable(plant, rigid)
    s = c.object_size
    # The cube may rest on any face: feet at all 8 corners.
    cube = _AddBox(plant, "object", [s, s, s], c.object_density, rigid, feet,
                   [0.8, 0.3, 0.2, 1.0], all_corners=True)
    supports = tuple(_AddBox(plant, f"support_{i}", size, c.support_density, rigid, feet,
                             [0.6, 0.6, 0.5, 1.0], all_corners=False)
                     for i, size in enumerate(c.support_sizes))
    # Default poses (the task's reset draws its own): the cube on the table
    # beside the target, the supports parked.
    plant.SetDefaultFloatingBaseBodyPose(cube, RigidTransform([0.45, 0.2, 0.5 * s]))
    for i, body in enumerate(supports):
        plant.SetDefaultFloatingBaseBodyPose(body, X_WParking(c, i))
    x, y, yaw = c.target
    X_WGoal = RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, 0.5 * s])
    return SceneHandles(
        name="pick_place", object_body=cube, X_HandObject=X_HandCube(c), grasp_width=c.grasp_width,
        X_WGoal=X_WGoal, R_WAction=RotationMatrix(),
        X_HandTool=RigidTransform([0, 0, FINGERTIP_Z]), fixtures=supports)


def X_WParking(config: PickPlaceScene, index: int) -> RigidTransform:
    """Where support ``index`` waits when an episode does not use it."""
    x, y = PARKING_XY[index]
    return RigidTransform([x, y, 0.5 * config.support_sizes[index][2]])


def _AddBox(plant, name, size, density, properties, feet, color, all_corners):
    """A free box (size m, density kg/m^3) with point-contact feet at its
    bottom corners (or all eight), the box geometry shrunk by FOOT_RADIUS."""
    instance = plant.AddModelInstance(name)
    size = np.asarray(size, float)
    mass = density * float(np.prod(size))
    body = plant.AddRigidBody(name, instance, SpatialInertia.SolidBoxWithMass(mass, *size))
    inner = size - 2 * FOOT_RADIUS
    plant.RegisterCollisionGeometry(body, RigidTransform(), Box(*inner), name, properties)
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(*size), name, np.array(color))
    z_signs = (-1, 1) if all_corners else (-1,)
    for k, (sx, sy, sz) in enumerate((x, y, z) for x in (-1, 1) for y in (-1, 1) for z in z_signs):
        p = (0.5 * size - FOOT_RADIUS) * [sx, sy, sz]
        plant.RegisterCollisionGeometry(body, RigidTransform(p), Sphere(FOOT_RADIUS),
                                        f"{name}_foot_{k}", feet)
    return body

