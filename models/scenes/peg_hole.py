"""The peg and the block with a round hole, parametric.

Reading of the thesis (figure 4.3): it prints a 16 x 16 x 13 "mm" block with a
30 mm hole radius and a 25 mm peg radius of height 16 "mm"; only a centimetre
reading of the block and peg sizes is consistent, so the defaults are a
160 x 160 x 130 mm block with a 60 mm through-hole 130 mm deep, and a 50 mm peg
160 mm long (5 mm radial clearance).

Contact representation (chosen for fidelity and speed, see README):
- the peg is a compliant-hydroelastic Drake ``Cylinder``; its tetrahedral mesh is
  an n-sided prism (n = ceil(2 pi r / resolution_hint), 32 at the default 5 mm)
  whose vertices lie on the cylinder's radius. That radius is set so that the
  prism's vertex and flat radii straddle the nominal radius equally
  (``collision_peg_radius``); a finer mesh is faithful too but costs contact time;
- the block is made of primitive boxes: a square frame (the top surface), and
  a ring of ``hole_facets`` boxes whose inner faces are tangent to the
  nominal hole circle, so the hole is a regular polygon circumscribing the
  circle (64 facets: corners 0.04 mm beyond it). Boxes are far cheaper in
  contact than a triangle mesh, and a compliant mesh could not have a hole.
  By default every block box is point contact against the peg's collision
  cylinder (``wall_contact``, ``top_contact``); either can be rigid
  hydroelastic instead. The table stays rigid hydroelastic.
"""


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import FixedOffsetFrame, SpatialInertia

from models import limits
from models.scenes.contact import AddTable, contact_properties
from models.scenes.handles import SceneHandles

PRESETS = ("thesis", "tight")
#: Coulomb friction of the thesis's conditions (figure 6.3): small and big.
FRICTION = {"small": 0.3, "big": 1.0}
# Where the peg's top sits along the hand's z axis (m): below the hand body,
# so that the finger tips (down to z = 0.1129 m) cover 21 mm of the peg.
PEG_TOP_IN_HAND_Z = 0.092


@dataclass
class PegHoleScene:
    """Geometry and contact parameters (SI units: m, kg, Pa, s/m)."""
    peg_diameter: float = 0.050
    peg_length: float = 0.160
    peg_mass: float = 0.3
    hole_diameter: float = 0.060
    hole_depth: float = 0.130
    block_height: float = 0.130
    block_width: float = 0.160
    chamfer: float = 0.0
    friction: float = 0.3
    peg_hydroelastic_modulus: float = 1e8
    hunt_crossley_dissipation: float = 20.0
    peg_resolution_hint: float = 0.005
    hole_facets: int = 64
    # "point" (default): the hole's wall boxes use point contact against the
    # peg's collision cylinder (about 10x cheaper queries than hydroelastic
    # boxes, measured); the block's frame (its top surface), the table and the
    # floor stay rigid hydroelastic. "hydroelastic": every block box is.
    wall_contact: str = "point"
    # The block's top surface (its frame boxes) and the hole's floor: "point"
    # (default: point contact against the peg's collision cylinder, 2 to 3
    # times cheaper per tick pressing on the top, same task results on the
    # standard seeds, docs/throughput.md) or "hydroelastic" (rigid
    # hydroelastic against the compliant peg: a pressure patch).
    top_contact: str = "point"
    point_stiffness: float = 1e7
    block_xy: list[float] = field(default_factory=lambda: [0.55, 0.0])

    @property
    def grasp_width(self) -> float:
        """Distance between the finger pads holding the peg (m)."""
        return self.peg_diameter

    @property
    def radial_clearance(self) -> float:
        return 0.5 * (self.hole_diameter - self.peg_diameter)

    def validate(self) -> "PegHoleScene":
        """Raise ValueError naming the offending field; return self."""
        def need(ok, name, why):
            if not ok:
                raise ValueError(f"PegHoleScene.{name} = {getattr(self, name)!r}: {why}")
        limits.check_finite(self)
        for name in ("peg_diameter", "peg_length", "hole_diameter", "hole_depth",
                     "block_height", "block_width"):
            limits.check("PegHoleScene", name, getattr(self, name), limits.LENGTH)
        limits.check("PegHoleScene", "peg_mass", self.peg_mass, limits.PAYLOAD)
        limits.check("PegHoleScene", "peg_hydroelastic_modulus", self.peg_hydroelastic_modulus,
                     limits.MODULUS)
        limits.check("PegHoleScene", "peg_resolution_hint", self.peg_resolution_hint,
                     limits.RESOLUTION_HINT)
        limits.check("PegHoleScene", "hole_facets", self.hole_facets, limits.HOLE_FACETS, integer=True)
        limits.check("PegHoleScene", "friction", self.friction, limits.FRICTION)
        limits.check("PegHoleScene", "hunt_crossley_dissipation", self.hunt_crossley_dissipation,
                     limits.DISSIPATION)
        limits.check("PegHoleScene", "point_stiffness", self.point_stiffness, limits.POINT_STIFFNESS)
        need(self.hole_diameter > self.peg_diameter, "hole_diameter",
             f"must exceed peg_diameter {self.peg_diameter} (radial clearance "
             f"{self.radial_clearance:.4g} m must be positive)")
        need(self.radial_clearance <= limits.CLEARANCE.hi, "hole_diameter",
             f"a peg of {self.peg_diameter} m does not fit a hole of it: radial clearance "
             f"{self.radial_clearance:.4g} m exceeds {limits.CLEARANCE.hi} m")
        need(self.hole_depth <= self.block_height, "hole_depth",
             f"must not exceed block_height {self.block_height}")
        need(self.peg_length > self.hole_depth, "peg_length",
             f"must exceed hole_depth {self.hole_depth} so the grasp stays out")
        need(0 <= self.chamfer <= 0.25 * self.hole_depth, "chamfer",
             "must be in [0, hole_depth / 4]")
        need(self.block_width >= self.hole_diameter + 2 * self.chamfer + 0.02,
             "block_width", "must leave at least 10 mm of wall around the hole")
        need(self.friction >= 0, "friction", "must be >= 0")
        need(self.hunt_crossley_dissipation >= 0, "hunt_crossley_dissipation",
             "must be >= 0")
        need(int(self.hole_facets) == self.hole_facets and self.hole_facets >= 16,
             "hole_facets", "must be an integer >= 16")
        need(len(self.block_xy) == 2, "block_xy", "must be [x, y]")
        limits.check_xy("PegHoleScene", "block_xy", self.block_xy)
        need(self.wall_contact in ("hydroelastic", "point"), "wall_contact",
             "must be hydroelastic or point")
        need(self.top_contact in ("hydroelastic", "point"), "top_contact",
             "must be hydroelastic or point")
        need(self.point_stiffness > 0, "point_stiffness", "must be positive (N/m)")
        return self


def peg_hole_preset(name: str, **overrides) -> PegHoleScene:
    """``thesis``: 5 mm radial clearance; ``tight``: 0.5 mm."""
    if name not in PRESETS:
        raise ValueError(f"preset {name!r} is unknown; choose one of {PRESETS}")
    config = PegHoleScene()
    if name == "tight":
        config.hole_diameter = config.peg_diameter + 2 * 0.0005
    return dataclasses.replace(config, **overrides).validate()


def peg_mesh_sides(radius: float, resolution_hint: float) -> int:
    """Sides of Drake's compliant cylinder mesh (its rule, checked in tests)."""
    return int(math.ceil(2 * math.pi * radius / resolution_hint - 1e-9))


def collision_peg_radius(config: PegHoleScene) -> float:
    """Radius for the peg's collision Cylinder such that the n-gon prism of its
    hydroelastic mesh has vertex radius r' and flat radius r' cos(pi/n) centred
    on the nominal radius r (m)."""
    r = 0.5 * config.peg_diameter
    rc = r
    for _ in range(5):
        n = peg_mesh_sides(rc, config.peg_resolution_hint)
        rc = 2 * r / (1 + math.cos(math.pi / n))
    return rc


def block_boxes(config: PegHoleScene):
    """The block as boxes: list of (name, size xyz, X_BkBox as (R, p)) in the
    block frame Bk (origin at the block's bottom centre, z up)."""
    W, h = config.block_width, config.block_height
    R, c, M = 0.5 * config.hole_diameter, config.chamfer, int(config.hole_facets)
    z_floor = h - config.hole_depth
    a = R + c + 0.002                      # half-size of the frame's opening
    boxes = []
    eye = np.eye(3)
    side = 0.5 * W - a
    for s in (-1, 1):
        boxes.append((f"frame_y{s:+d}", (W, side, h), (eye, (0, s * (a + side / 2), h / 2))))
        boxes.append((f"frame_x{s:+d}", (side, 2 * a, h), (eye, (s * (a + side / 2), 0, h / 2))))
    if z_floor > 0:
        boxes.append(("floor", (2 * a, 2 * a, z_floor), (eye, (0, 0, z_floor / 2))))

    def ring(tag, r_in, z0, z1):
        t = a * math.sqrt(2) - r_in + 0.002
        w = 2 * (r_in + t) * math.tan(math.pi / M) * 1.02
        for i in range(M):
            th = 2 * math.pi * i / M
            Rz = np.array([[math.cos(th), -math.sin(th), 0],
                           [math.sin(th), math.cos(th), 0], [0, 0, 1]])
            p = Rz @ np.array([r_in + t / 2, 0, 0.5 * (z0 + z1)])
            boxes.append((f"{tag}_{i}", (t, w, z1 - z0), (Rz, tuple(p))))

    ring("wall", R, z_floor, h - c)
    if c > 0:
        ring("wall_top", R + c, h - c, h)
        s = c / math.sqrt(2)
        d = np.array([1.0, 0.0, -1.0]) / math.sqrt(2)   # outward-down, in the x-z plane
        centre0 = np.array([R + c / 2, 0.0, h - c / 2]) + 0.5 * s * d
        Ry = np.array([[math.cos(math.pi / 4), 0, math.sin(math.pi / 4)],
                       [0, 1, 0], [-math.sin(math.pi / 4), 0, math.cos(math.pi / 4)]])
        w = 2 * (R + 1.5 * c) * math.tan(math.pi / M) * 1.02
        for i in range(M):
            th = 2 * math.pi * i / M
            Rz = np.array([[math.cos(th), -math.sin(th), 0],
                           [math.sin(th), math.cos(th), 0], [0, 0, 1]])
            boxes.append((f"chamfer_{i}", (s, w, c * math.sqrt(2)),
                          (Rz @ Ry, tuple(Rz @ centre0))))
    return boxes


def hole_wall_planes(config: PegHoleScene) -> np.ndarray:
    """Unit outward normals (M x 2) of the hole's wall faces; each face lies at
    distance hole_diameter / 2 from the hole axis."""
    M = int(config.hole_facets)
    th = 2 * np.pi * np.arange(M) / M
    return np.stack([np.cos(th), np.sin(th)], axis=1)


def effective_radial_clearance(config: PegHoleScene, peg_vertices_xy: np.ndarray,
                               n_directions: int = 3600) -> tuple[float, float]:
    """Min and max, over horizontal directions, of how far the peg (given by
    the boundary vertices of its actual hydroelastic mesh, in the hole frame,
    axis-centred) can translate before a vertex crosses a wall face (m)."""
    normals = hole_wall_planes(config)
    R = 0.5 * config.hole_diameter
    support = (peg_vertices_xy @ normals.T).max(axis=0)        # per face
    th = 2 * np.pi * np.arange(n_directions) / n_directions
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    mu = u @ normals.T                                         # dirs x faces
    with np.errstate(divide="ignore"):
        limits = np.where(mu > 1e-12, (R - support)[None, :] / mu, np.inf)
    reach = limits.min(axis=1)
    return float(reach.min()), float(reach.max())


def X_HandPeg(config: PegHoleScene) -> RigidTransform:
    """Pose of the peg body frame (centre, z along the axis toward its top) in
    the hand frame (panda_hand): the thesis's eq. 4.1 rigid coupling."""
    return RigidTransform(RollPitchYaw(np.pi, 0, 0),
                          [0, 0, PEG_TOP_IN_HAND_Z + 0.5 * config.peg_length])


def X_PegP(config: PegHoleScene) -> RigidTransform:
    """P (peg bottom centre, z toward the top) in the peg body frame."""
    return RigidTransform([0, 0, -0.5 * config.peg_length])


def X_WH(config: PegHoleScene) -> RigidTransform:
    """Pose of H (hole bottom centre, z up) in the world; the table top is z=0."""
    x, y = config.block_xy
    return RigidTransform([x, y, config.block_height - config.hole_depth])


def AddPegHoleScene(plant, config: PegHoleScene) -> SceneHandles:
    """Table, block (welded to the world) and the free peg body; frames P (on
    the peg) and H (the goal, hole bottom centre). The peg starts in the hand."""
    c = config.validate()
    world = plant.world_body()
    rigid = contact_properties(c.friction, c.hunt_crossley_dissipation)
    AddTable(plant, rigid)
    X_WBk = RigidTransform([c.block_xy[0], c.block_xy[1], 0.0])
    point = contact_properties(c.friction, c.hunt_crossley_dissipation,
                               point_stiffness=c.point_stiffness)
    for name, size, (R, p) in block_boxes(c):
        X = X_WBk @ RigidTransform(RotationMatrix(np.asarray(R)), np.asarray(p))
        is_wall = not name.startswith(("frame", "floor"))
        mode = c.wall_contact if is_wall else c.top_contact
        props = point if mode == "point" else rigid
        plant.RegisterCollisionGeometry(world, X, Box(*size), f"block_{name}", props)
        plant.RegisterVisualGeometry(world, X, Box(*size), f"block_{name}",
                                     np.array([0.2, 0.4, 0.8, 1.0]))
    instance = plant.AddModelInstance("peg")
    r = 0.5 * c.peg_diameter
    inertia = SpatialInertia.SolidCylinderWithMass(c.peg_mass, r, c.peg_length, [0, 0, 1])
    peg = plant.AddRigidBody("peg", instance, inertia)
    plant.RegisterCollisionGeometry(
        peg, RigidTransform(), Cylinder(collision_peg_radius(c), c.peg_length), "peg",
        contact_properties(c.friction, c.hunt_crossley_dissipation,
                           c.peg_hydroelastic_modulus, c.peg_resolution_hint))
    plant.RegisterVisualGeometry(peg, RigidTransform(), Cylinder(r, c.peg_length),
                                 "peg", np.array([0.8, 0.8, 0.75, 1.0]))
    plant.AddFrame(FixedOffsetFrame("P", peg.body_frame(), X_PegP(c)))
    plant.AddFrame(FixedOffsetFrame("H", plant.world_frame(), X_WH(c)))
    return SceneHandles(
        name="peg_hole", object_body=peg, X_HandObject=X_HandPeg(c),
        grasp_width=c.grasp_width, X_WGoal=X_WH(c), R_WAction=X_WH(c).rotation(),
        X_HandTool=X_HandPeg(c) @ X_PegP(c), payload=inertia, X_ObjectTool=X_PegP(c))


def MeasureEffectiveRadialClearance(plant, scene_graph, config: PegHoleScene):
    """(min, max) over horizontal directions of the free lateral travel of the
    peg in the hole, from the actual contact geometry: the peg's hydroelastic
    mesh, or (point-contact walls) its exact collision cylinder (m)."""
    if config.wall_contact == "point":
        th = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
        r = collision_peg_radius(config)
        return effective_radial_clearance(config, r * np.stack([np.cos(th), np.sin(th)], 1))
    inspector = scene_graph.model_inspector()
    peg = plant.GetBodyByName("peg")
    (gid,) = plant.GetCollisionGeometriesForBody(peg)
    mesh = inspector.maybe_get_hydroelastic_mesh(gid)
    V = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    # Vertices are in the geometry frame, which coincides with the peg frame.
    return effective_radial_clearance(config, V[:, :2])
