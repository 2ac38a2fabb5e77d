"""The pick-and-place task: fingers, the nominal state machine, episodes."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from arm_monitor import track_peak_arm_speed
from diagrams.episode import TaskEpisode, run_episode
from diagrams.pick_and_place import PickAndPlaceConfig, draw_layout
from diagrams.scenario import FingerGrasp, Scenario
from diagrams.station import MakeStation
from models.panda import FINGERTIP_Z
from models.scenes.pick_place import FOOT_RADIUS, PickPlaceScene
from systems.control.finger_controller import FingerController
from systems.pick_and_place.pick_place_policy import (APPROACH, CLOSE, DESCEND, REGRIP_CLOSE,
                                                      REGRIP_LOWER, REGRIP_OPEN, REGRIP_TURN, LIFT,
                                                      RELEASE, PickPlacePolicy)
from systems.control.pose_math import R_down, hand_yaw


# -- the finger controller ------------------------------------------------------
def test_finger_force_law_by_hand():
    fc = FingerController(stiffness=1000.0, damping=10.0, max_force=20.0)
    # 5 mm short of a 40 mm width (20 mm per finger), at rest: 1000 * 0.005 = 5 N open.
    np.testing.assert_allclose(fc.force([0.04, 50.0], [0.015, 0.015, 0, 0]), [5.0, 5.0])
    # Moving apart at 0.1 m/s at the target: damping -1 N.
    np.testing.assert_allclose(fc.force([0.04, 50.0], [0.02, 0.02, 0.1, 0.1]), [-1.0, -1.0])
    # Squeezing an object: saturates at the commanded force, then at max_force.
    np.testing.assert_allclose(fc.force([0.0, 8.0], [0.025, 0.025, 0, 0]), [-8.0, -8.0])
    np.testing.assert_allclose(fc.force([0.0, 80.0], [0.025, 0.025, 0, 0]), [-20.0, -20.0])
    # Commands beyond the hand's opening are clipped to 80 mm.
    np.testing.assert_allclose(fc.force([0.5, 80.0], [0.04, 0.04, 0, 0]), [0.0, 0.0])


def _hand_station(object_in_hand):
    scene = PickPlaceScene()
    station = MakeStation(Scenario(scene=scene, grasp=FingerGrasp(max_force=60.0)))
    sim = Simulator(station.diagram)
    ctx = sim.get_mutable_context()
    plant, pc = station.plant, station.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    station.diagram.GetInputPort("panda_actuation").FixValue(
        ctx, -plant.CalcGravityGeneralizedForces(pc)[:7])
    X_WHand = plant.GetFrameByName("panda_hand").CalcPoseInWorld(pc)
    if object_in_hand:
        plant.SetFreeBodyPose(pc, station.scene.object_body, X_WHand @ station.scene.X_HandObject)
    return station, sim, ctx, pc


def _width(station, ctx):
    return float(np.sum(station.diagram.GetOutputPort("gripper_state").Eval(ctx)[:2]))


def test_fingers_open_and_close_to_the_commanded_width_in_simulation():
    station, sim, ctx, _ = _hand_station(object_in_hand=False)
    for width in (0.02, 0.07, 0.0):
        station.diagram.GetInputPort("gripper_command").FixValue(ctx, [width, 40.0])
        sim.AdvanceTo(ctx.get_time() + 0.5)
        assert _width(station, ctx) == pytest.approx(width, abs=1e-3)


def test_squeeze_force_on_a_held_cube_is_bounded_by_the_command():
    station, sim, ctx, pc = _hand_station(object_in_hand=True)
    station.diagram.GetInputPort("gripper_command").FixValue(ctx, [0.0, 25.0])
    sim.AdvanceTo(0.5)
    # The pads stop on the cube's collision box (its size less the feet's
    # radius on each side), sinking in by force / stiffness: 25 N / 4 points
    # at 1e5 N/m is 0.06 mm per pad.
    expected = PickPlaceScene().object_size - 2 * FOOT_RADIUS - 2 * 25.0 / 4 / 1e5
    assert _width(station, ctx) == pytest.approx(expected, abs=5e-5)
    cube = station.scene.object_body
    contacts = station.diagram.GetOutputPort("contact_results").Eval(ctx)
    plant = station.plant
    inspector = station.scene_graph.model_inspector()
    squeeze = {"panda_leftfinger": 0.0, "panda_rightfinger": 0.0}
    for i in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(i)
        bodies = {plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
                  for g in (info.point_pair().id_A, info.point_pair().id_B)}
        for finger in squeeze:
            if bodies == {finger, cube.name()}:
                squeeze[finger] += abs(info.contact_force() @ info.point_pair().nhat_BA_W)
    for finger, f in squeeze.items():
        assert 20.0 < f <= 25.0 + 0.5, (finger, f)   # the command bounds it
    # Held: the cube has not dropped out of the hand.
    X_WHand = plant.GetFrameByName("panda_hand").CalcPoseInWorld(pc)
    p_HandCube = X_WHand.inverse() @ cube.EvalPoseInWorld(pc).translation()
    assert p_HandCube[2] == pytest.approx(FINGERTIP_Z, abs=3e-3)


# -- the state machine on hand-built inputs --------------------------------------
def _policy_context(phase=None, ticks=0):
    policy = PickPlacePolicy(reference_yaw=0.0, close_time=0.01, blocked_time=0.02)
    ctx = policy.CreateDefaultContext()
    policy.SetEstimates(ctx, [0.5, 0.1, 0.025], 1.0, [0.4, -0.2, 0.055], -2.0)
    policy.GetInputPort("gripper_state").FixValue(ctx, np.zeros(4))
    if phase is not None:
        ctx.SetDiscreteState([phase, ticks])
    return policy, ctx


def test_grasp_yaw_is_the_objects_modulo_90_degrees_nearest_home():
    policy, ctx = _policy_context()
    grasp, regrip, place = policy.yaws(ctx)
    assert grasp == pytest.approx(1.0 - math.pi / 2)        # nearest 0 of 1 + k pi/2
    assert regrip == pytest.approx(grasp + math.pi / 2)     # a quarter turn toward home (0)
    # The cube turns with the hand: its yaw in the hand is kept, modulo 90 degrees,
    # and the place yaw is the equivalent nearest the reference (joint 7 mid-range).
    assert math.remainder(place - regrip - (-2.0 - 1.0), math.pi / 2) == pytest.approx(0, abs=1e-12)
    assert abs(place) <= math.pi / 4 + 1e-12


def _advance(policy, ctx, X_WC, seconds):
    policy.GetInputPort("X_WC").FixValue(ctx, X_WC)
    sim = Simulator(policy, ctx)
    sim.AdvanceTo(ctx.get_time() + seconds)
    return policy.phase(ctx)


def test_approach_then_descend_once_the_tool_is_above_the_object():
    policy, ctx = _policy_context()
    far = RigidTransform(R_down(0.0), [0.3, 0.0, 0.4])
    assert _advance(policy, ctx, far, 0.01) == APPROACH
    a = policy.GetOutputPort("action").Eval(ctx)
    above = policy.target(ctx, APPROACH)
    np.testing.assert_allclose(a[:3], above.translation() - far.translation())
    assert a[5] == pytest.approx(hand_yaw(above.rotation()))   # turn toward the grasp yaw
    assert policy.GetOutputPort("gripper_command").Eval(ctx)[0] == 0.08   # open
    assert _advance(policy, ctx, above, 0.002) == DESCEND


def test_a_blocked_descent_closes_and_a_close_lifts_after_its_time():
    policy, ctx = _policy_context(DESCEND)
    stuck = RigidTransform(R_down(1.0 - math.pi / 2), [0.5, 0.1, 0.05])   # 25 mm short
    assert _advance(policy, ctx, stuck, 0.01) == DESCEND
    assert _advance(policy, ctx, stuck, 0.015) == CLOSE
    assert policy.GetOutputPort("gripper_command").Eval(ctx)[0] == 0.0    # closing
    assert _advance(policy, ctx, stuck, 0.015) == REGRIP_OPEN
    assert policy.GetOutputPort("gripper_command").Eval(ctx)[0] == 0.08   # opens again


@pytest.mark.parametrize("phase", [CLOSE, REGRIP_OPEN, REGRIP_CLOSE, RELEASE])
def test_a_timed_phase_holds_the_hand_still(phase):
    """In the closes and opens the action is zero, wherever C is (a hold step of the
    sub-stepper's fixed length), where a move toward the phase's target would
    depend on a millimetre of C's height (the hardware path's 47-tick shift)."""
    policy, ctx = _policy_context(phase)
    off = RigidTransform(R_down(0.3), [0.51, 0.09, 0.02])       # 10 mm, 5 mm off the target
    policy.GetInputPort("X_WC").FixValue(ctx, off)
    np.testing.assert_array_equal(policy.GetOutputPort("action").Eval(ctx), np.zeros(6))
    ctx.SetDiscreteState([REGRIP_TURN, 0])                      # a move: toward its target
    a = policy.GetOutputPort("action").Eval(ctx)
    np.testing.assert_allclose(a[:3], policy.target(ctx, REGRIP_TURN).translation() - off.translation())


def test_the_regrip_opens_rises_turns_a_quarter_comes_down_and_closes():
    policy, ctx = _policy_context(REGRIP_OPEN)
    grasp, regrip, _ = policy.yaws(ctx)
    at_grasp = RigidTransform(R_down(grasp), [0.5, 0.1, 0.025])
    assert _advance(policy, ctx, at_grasp, 0.25) == REGRIP_TURN   # after the release time
    a = policy.GetOutputPort("action").Eval(ctx)
    assert a[5] == pytest.approx(regrip - grasp)                  # a quarter turn ...
    np.testing.assert_allclose(a[:3], [0, 0, 0.045], atol=1e-12)  # ... clear of the cube
    turned = RigidTransform(R_down(regrip), [0.5, 0.1, 0.07])
    assert _advance(policy, ctx, turned, 0.002) == REGRIP_LOWER
    down = RigidTransform(R_down(regrip), [0.5, 0.1, 0.025])
    assert _advance(policy, ctx, down, 0.002) == REGRIP_CLOSE
    assert policy.GetOutputPort("gripper_command").Eval(ctx)[0] == 0.0
    assert _advance(policy, ctx, turned, 0.02) == LIFT


# -- episodes ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def episode():
    return TaskEpisode("pick_and_place")


def test_a_seeded_episode_succeeds_and_repeats_exactly(episode):
    ends = []

    def on_step(ep, obs, a_l, info):       # the sub-stepper's plan as each step ends
        p = ep._substepper.plan(ep._substepper.GetMyContextFromRoot(ep.context))
        ends.append((ep.steps, p.count, p.done, p.tick, p.hold))
    a = run_episode(episode, None, 8, on_step=on_step)
    b = run_episode(episode, None, 8)
    assert a["success"] and a["drop_steps"] == 0 and a["final_distance_m"] < 0.01
    for r in (a, b):
        r.pop("wall_s")
    assert a == b
    # One learning step, one plan (the sub-stepper ends holds on a move here):
    # a step ends with its plan completed, or with a hold cut short by the
    # move that started on that very tick (the next step's plan, at tick 0).
    assert episode._substepper.end_holds_on_move
    cut = [e for e in ends if not e[2]]
    assert all(count == steps for steps, count, done, _, _ in ends if done)
    assert all(count == steps + 1 and tick == 0 and not hold
               for steps, count, _, tick, hold in cut)
    assert cut, "the timed phases' holds end on their moves"


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_exact_estimates_in_the_regrip_keep_the_arm_stable(episode, seed):
    """The shipped scenario (exact estimates) on the seeds where, while the timed
    phases still moved the hand, the shipped set-point (1.5 sub-set-points per mm,
    0.67 m/s; seed 6 at 1.6) set the arm bouncing on joints 2 and 4 from the regrip's
    close until it went unstable in the turn (joint 1 at 53 times its speed limit,
    the episode at its horizon): each succeeds in the few simulated seconds a
    pick-and-place takes."""
    r = run_episode(episode, None, seed)
    assert r["success"] and r["drop_steps"] == 0, r
    assert r["sim_s"] < 5.0, r


def test_a_dropped_object_is_a_failure():
    """Squeezed with 0.5 N per finger (friction 0.75: 0.75 N < its 3.3 N
    weight), the cube slides out of the hand when it is lifted."""
    config = dataclasses.replace(PickAndPlaceConfig(), squeeze_force=0.5, horizon=60)
    r = run_episode(TaskEpisode("pick_and_place", config), None, 8)
    assert not r["success"] and r["drop_steps"] > 0


def test_layouts_keep_start_and_target_apart_and_supports_distinct():
    config = PickAndPlaceConfig()
    for seed in range(50):
        start, target, _, on_start, on_target = draw_layout(config, np.random.default_rng(seed))
        assert np.linalg.norm(start - target) >= config.min_separation
        assert on_start is None or on_start != on_target


@pytest.mark.parametrize("field, value", [("pose_error", -0.001), ("workspace_x", [0.6, 0.4]),
                                          ("squeeze_force", 500.0), ("horizon", 0)])
def test_invalid_pick_and_place_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(PickAndPlaceConfig(), **{field: value}).validate()


@pytest.mark.parametrize("seed, pose_error, yaw_error", [(3, 0.005, math.radians(5)), (0, 0.0, 0.0)])
def test_joint_speeds_stay_within_the_datasheet(episode, seed, pose_error, yaw_error):
    """Over a seeded episode, every arm joint's speed read from the plant's
    state stays within Franka's datasheet (2.175 rad/s for joints 1-4, 2.61
    rad/s for 5-7): the first fast version drove joint 7 to 3.3 rad/s (the
    hand's yaw against joint 1's turn), the second to 2.90 rad/s in seed 0's
    transport with exact estimates at a fixed 0.67 m/s (planned from the
    predicted joint speeds, that transport keeps joint 7 at 0.89 of its
    limit)."""
    config = dataclasses.replace(episode.config, pose_error=pose_error, yaw_error=yaw_error)
    fast = TaskEpisode("pick_and_place", config)
    peak = track_peak_arm_speed(fast)
    r = run_episode(fast, None, seed)
    limits = np.array([2.175] * 4 + [2.61] * 3)
    assert r["success"]
    assert np.all(peak <= limits), peak / limits
    assert peak.max() > 1.0          # the arm did move fast (the monitor saw it)
