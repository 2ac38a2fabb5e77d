import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.scenario import Scenario
from diagrams.station import MakeStation
from models.scenes.peg_hole import (AddPegHoleScene, MeasureEffectiveRadialClearance,
                                    PegHoleScene, X_HandPeg, X_PegP, X_WH, peg_hole_preset,
                                    peg_mesh_sides)


def _station(scene=None):
    s = MakeStation(Scenario(scene=scene or PegHoleScene()))
    return s


@pytest.fixture(scope="module")
def station():
    return _station()


def X_EEP(c):
    return X_HandPeg(c) @ X_PegP(c)


@pytest.mark.parametrize("top_contact", ["point", "hydroelastic"])
def test_the_peg_is_compliant_and_the_block_boxes_follow_their_contact_options(top_contact):
    station = _station(peg_hole_preset("thesis", top_contact=top_contact))
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    (peg_id,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("peg"))
    peg_mesh = inspector.maybe_get_hydroelastic_mesh(peg_id)
    assert type(peg_mesh).__name__ == "VolumeMesh"            # compliant
    block = [g for g in plant.GetCollisionGeometriesForBody(plant.world_body())
             if inspector.GetName(g).startswith("plant::block_")
             or inspector.GetName(g).startswith("block_")]
    assert len(block) > 60
    for g in block:
        name = inspector.GetName(g)
        is_wall = not any(k in name for k in ("frame", "floor"))
        hydro = inspector.GetProximityProperties(g).HasGroup("hydroelastic")
        # point-contact walls (the default); the top as top_contact says
        assert hydro == (not is_wall and top_contact == "hydroelastic"), name
        if hydro:   # rigid hydroelastic: a surface mesh, not a volume mesh
            assert type(inspector.maybe_get_hydroelastic_mesh(g)).__name__ == "TriangleSurfaceMesh"


def test_all_hydroelastic_block_option():
    station = _station(peg_hole_preset("thesis", wall_contact="hydroelastic",
                                       top_contact="hydroelastic"))
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    block = [g for g in plant.GetCollisionGeometriesForBody(plant.world_body())
             if "block_" in inspector.GetName(g)]
    assert block and all(inspector.GetProximityProperties(g).HasGroup("hydroelastic") for g in block)


def test_peg_mesh_has_the_predicted_number_of_sides(station):
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    (gid,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("peg"))
    mesh = inspector.maybe_get_hydroelastic_mesh(gid)
    V = np.array([mesh.vertex(i) for i in range(mesh.num_vertices())])
    r = np.hypot(V[:, 0], V[:, 1])
    ring = V[np.isclose(r, r.max())]
    angles = np.unique(np.round(np.arctan2(ring[:, 1], ring[:, 0]), 6))
    assert len(angles) == peg_mesh_sides(r.max(), PegHoleScene().peg_resolution_hint)


@pytest.mark.parametrize("preset", ["thesis", "tight"])
@pytest.mark.parametrize("wall_contact", ["hydroelastic", "point"])
def test_effective_clearance_is_within_a_tenth_of_a_millimetre(preset, wall_contact):
    scene = peg_hole_preset(preset, wall_contact=wall_contact)
    station = _station(scene)
    lo, hi = MeasureEffectiveRadialClearance(station.plant, station.scene_graph, scene)
    nominal = scene.radial_clearance
    assert abs(lo - nominal) < 1e-4 and abs(hi - nominal) < 1e-4


def test_frames_P_and_H_are_where_the_geometry_says(station):
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    c = PegHoleScene()
    X_WH_actual = plant.GetFrameByName("H").CalcPoseInWorld(ctx)
    np.testing.assert_allclose(X_WH_actual.translation(), [*c.block_xy, c.block_height - c.hole_depth])
    X_WEE = plant.GetFrameByName("EE").CalcPoseInWorld(ctx)
    X_WP = plant.GetFrameByName("P").CalcPoseInWorld(ctx)
    np.testing.assert_allclose((X_WEE @ X_EEP(c)).GetAsMatrix4(), X_WP.GetAsMatrix4(), atol=1e-12)
    # P is the bottom centre of the peg: the peg body centre is L/2 along P's z.
    X_WPeg = plant.GetBodyByName("peg").EvalPoseInWorld(ctx)
    np.testing.assert_allclose(X_WP.inverse() @ X_WPeg.translation(), [0, 0, c.peg_length / 2], atol=1e-12)


def test_fingers_clear_the_block_at_full_insertion(station):
    """With P at H, the lowest finger geometry stays above the block top."""
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    c = PegHoleScene()
    X_EEH = X_EEP(c)        # at full insertion X_HP = I, so EE is at X_HP X_EEP^-1
    X_HEE = X_EEH.inverse()
    lowest = np.inf
    for name in ("panda_leftfinger", "panda_rightfinger"):
        body = plant.GetBodyByName(name)
        X_EEF = plant.CalcRelativeTransform(plant.CreateDefaultContext(),
                                            plant.GetFrameByName("EE"), body.body_frame())
        for g in plant.GetCollisionGeometriesForBody(body):
            shape = inspector.GetShape(g)
            half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            X_FG = inspector.GetPoseInFrame(g)
            for corner in np.array(np.meshgrid(*[[-1, 1]] * 3)).T.reshape(-1, 3):
                p_H = X_HEE @ X_EEF @ X_FG @ (corner * half)
                lowest = min(lowest, p_H[2])
    depth_of_hole_top = c.hole_depth
    assert lowest > depth_of_hole_top + 0.003, lowest


def _free_peg(c):
    """A simulator of the scene ``c`` with its peg free (no robot): (simulator, plant,
    the plant's context, the peg body)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.001, discrete_contact_approximation="lagged",
        contact_model="hydroelastic_with_fallback"), builder)
    peg = AddPegHoleScene(plant, c).object_body
    plant.Finalize()
    sim = Simulator(builder.Build())
    return sim, plant, plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), peg


def _drop(xy_offset, z_above_top=0.01, seconds=0.8, wall_contact="hydroelastic",
          top_contact="point"):
    c = peg_hole_preset("thesis", wall_contact=wall_contact, top_contact=top_contact)
    sim, plant, pc, peg = _free_peg(c)
    x, y = c.block_xy
    plant.SetFreeBodyPose(pc, peg, RigidTransform(
        [x + xy_offset[0], y + xy_offset[1], c.block_height + z_above_top + c.peg_length / 2]))
    sim.AdvanceTo(seconds)
    X_HP = X_WH(c).inverse() @ plant.GetFrameByName("P").CalcPoseInWorld(pc)
    return c, X_HP


@pytest.mark.parametrize("wall_contact", ["hydroelastic", "point"])
def test_free_peg_dropped_above_the_hole_lands_at_the_bottom(wall_contact):
    c, X_HP = _drop((0.0, 0.0), wall_contact=wall_contact)
    np.testing.assert_allclose(X_HP.translation(), [0, 0, 0], atol=2e-3)


@pytest.mark.parametrize("wall_contact", ["hydroelastic", "point"])
@pytest.mark.parametrize("top_contact", ["hydroelastic", "point"])
def test_free_peg_dropped_off_centre_rests_on_the_top_surface(wall_contact, top_contact):
    c, X_HP = _drop((0.05, 0.05), wall_contact=wall_contact, top_contact=top_contact)
    assert abs(X_HP.rotation().matrix()[2, 2]) > np.cos(np.radians(1.0))    # upright
    assert X_HP.translation()[2] == pytest.approx(c.hole_depth, abs=2e-3)
    np.testing.assert_allclose(X_HP.translation()[:2], [0.05, 0.05], atol=3e-3)


def test_a_wall_stops_a_tilted_peg_thrown_at_it():
    """A peg 40 mm down the hole, tilted 1.5 degrees, thrown sideways at 0.3 m/s: with no
    wall it would be 0.15 m away after 0.5 s (the block's frame, 7 mm from it, would stop
    it first); the wall stops it at the clearance (its bottom centre never beyond radial
    clearance + 0.5 mm of penetration from the axis), and it rests down the
    hole and against a wall (it rebounds from the first: which wall it rests on is not
    pinned, that it rests on one is)."""
    from pydrake.math import RollPitchYaw
    from pydrake.multibody.math import SpatialVelocity
    c = peg_hole_preset("thesis")
    sim, plant, pc, peg = _free_peg(c)
    x, y = c.block_xy
    R = RollPitchYaw(0.0, np.radians(1.5), 0.0).ToRotationMatrix()
    p_bottom = np.array([x, y, c.block_height - 0.04])
    plant.SetFreeBodyPose(pc, peg, RigidTransform(R, p_bottom + R @ [0, 0, c.peg_length / 2]))
    plant.SetFreeBodySpatialVelocity(peg, SpatialVelocity(np.zeros(3), [0.3, 0.0, 0.0]), pc)
    X_HW = X_WH(c).inverse()
    rho = []
    for k in range(1, 101):                  # every 5 ms: the peg never passes the wall
        sim.AdvanceTo(0.005 * k)
        p_HP = (X_HW @ plant.GetFrameByName("P").CalcPoseInWorld(pc)).translation()
        rho.append(np.hypot(*p_HP[:2]))
    assert max(rho) <= c.radial_clearance + 5e-4, max(rho)
    assert rho[-1] > c.radial_clearance / 2 and p_HP[2] < c.hole_depth - 0.02, p_HP