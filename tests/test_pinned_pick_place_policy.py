"""The nominal pick-and-place policy, by hand (docs/testing.md, "Mutation testing"):
each phase's target (the object's centre, raised by approach_height = 80 mm, regrip_lift
= 45 mm or place_clearance = 3 mm; the travel height above the higher of pick and
place), the grasp, regrip and place yaws from their definitions, the timed phases'
lengths in ticks of time_step = 1 ms, the blocked descent after blocked_time = 1.5 s,
the gripper command in each phase, the refusals. The defaults that the task's config
also holds are checked against PickAndPlaceConfig's."""

import math
import re

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from diagrams.pick_and_place import PickAndPlaceConfig
from systems.control.pose_math import R_down, hand_yaw, wrap
from systems.pick_and_place.pick_place_policy import (
    APPROACH, CLOSE, DESCEND, DONE, LIFT, LOWER, OPEN_WIDTH, PHASES, REGRIP_CLOSE, REGRIP_LOWER,
    REGRIP_OPEN, REGRIP_TURN, RELEASE, RETREAT, TRANSPORT, PickPlacePolicy)

P_O = np.array([0.5, 0.1, 0.025])       # m, the object's centre at rest
P_T = np.array([0.4, -0.2, 0.055])      # m, the place target's (on a support)
UP = np.array([0.0, 0.0, 1.0])


def _policy(phase=APPROACH, ticks=0, p_O=P_O, yaw_O=1.0, p_T=P_T, yaw_T=-2.0, **kw):
    kw.setdefault("reference_yaw", 0.0)
    policy = PickPlacePolicy(**kw)
    ctx = policy.CreateDefaultContext()
    policy.SetEstimates(ctx, p_O, yaw_O, p_T, yaw_T)
    policy.GetInputPort("gripper_state").FixValue(ctx, np.zeros(4))
    policy.GetInputPort("X_WC").FixValue(ctx, RigidTransform([0.3, 0.0, 0.4]))
    ctx.SetDiscreteState([phase, ticks])
    return policy, ctx


def test_each_phases_target_position_with_the_default_heights():
    config = PickAndPlaceConfig()
    h = config.approach_height                               # 0.08 m, the policy's default too
    policy, ctx = _policy()
    expected = {
        APPROACH: P_O + h * UP, DESCEND: P_O, CLOSE: P_O, REGRIP_OPEN: P_O,
        REGRIP_TURN: P_O + 0.045 * UP, REGRIP_LOWER: P_O, REGRIP_CLOSE: P_O,
        LIFT: [0.4, -0.2, 0.055 + h], TRANSPORT: [0.4, -0.2, 0.055 + h],   # above the higher
        LOWER: P_T + 0.003 * UP, RELEASE: P_T + 0.003 * UP,
        RETREAT: P_T + h * UP, DONE: P_T + h * UP}
    for phase, p in expected.items():
        np.testing.assert_allclose(policy.target(ctx, phase).translation(), p, atol=1e-15,
                                   err_msg=PHASES[phase])
    # the travel height is above the higher one: a pick higher than the place
    policy, ctx = _policy(p_O=[0.5, 0.1, 0.085], p_T=[0.4, -0.2, 0.025])
    np.testing.assert_allclose(policy.target(ctx, LIFT).translation(), [0.4, -0.2, 0.165],
                               atol=1e-15)


def test_each_phases_yaw_is_the_grasp_the_regrip_or_the_place():
    policy, ctx = _policy()
    grasp, regrip, place = policy.yaws(ctx)
    for phase in range(len(PHASES)):
        yaw = (grasp if phase <= REGRIP_OPEN else regrip if phase <= REGRIP_CLOSE else place)
        assert hand_yaw(policy.target(ctx, phase).rotation()) == pytest.approx(
            wrap(yaw), abs=1e-12), PHASES[phase]


def test_the_grasp_yaw_is_nearest_home_turned_by_the_objects_azimuth():
    # object at azimuth atan2(0.3, 0.4) = 0.6435 rad, yaw -0.2: of -0.2 + k pi/2 the
    # nearest 0.6435 is k = 1 (1.3708; k = 0 is 0.84 away, k = 1 0.73)
    policy, ctx = _policy(p_O=[0.4, 0.3, 0.025], yaw_O=-0.2)
    grasp, regrip, _ = policy.yaws(ctx)
    assert grasp == pytest.approx(-0.2 + math.pi / 2, abs=1e-12)
    assert regrip == pytest.approx(-0.2, abs=1e-12)            # a quarter turn toward 0.6435
    # home_yaw -1.0: nearest -1.0 + 0.6435 = -0.36 is k = 0
    policy, ctx = _policy(p_O=[0.4, 0.3, 0.025], yaw_O=-0.2, home_yaw=-1.0)
    assert policy.yaws(ctx)[0] == pytest.approx(-0.2, abs=1e-12)


def test_the_regrip_turns_toward_the_reference_over_the_object():
    # yaw 0.3 at azimuth 0.6435: grasp 0.3 (nearest 0.6435), the reference 0.6435
    # lies above it: the regrip turns +pi/2
    policy, ctx = _policy(p_O=[0.4, 0.3, 0.025], yaw_O=0.3)
    grasp, regrip, _ = policy.yaws(ctx)
    assert grasp == pytest.approx(0.3, abs=1e-12)
    assert regrip == pytest.approx(0.3 + math.pi / 2, abs=1e-12)
    # reference_yaw -1.0: the reference is -0.3565, below the grasp: -pi/2
    policy, ctx = _policy(p_O=[0.4, 0.3, 0.025], yaw_O=0.3, reference_yaw=-1.0, home_yaw=0.0)
    grasp, regrip, _ = policy.yaws(ctx)
    assert grasp == pytest.approx(0.3, abs=1e-12)
    assert regrip == pytest.approx(0.3 - math.pi / 2, abs=1e-12)


@pytest.mark.parametrize("symmetry", [math.pi / 2, 2 * math.pi])
def test_the_object_is_placed_at_the_target_yaw_near_the_places_reference(symmetry):
    """The object turns with the hand: its yaw in the hand (yaw_O - regrip) is kept,
    so the placed object's yaw is place - regrip + yaw_O, which must be the target
    yaw modulo the object's symmetry (2 pi: an object with one yaw only); the place
    yaw is within half the symmetry of the place's reference turned as the regrip."""
    yaw_O, yaw_T = 0.3, -2.0
    policy, ctx = _policy(p_O=[0.4, 0.3, 0.025], yaw_O=yaw_O, yaw_T=yaw_T, symmetry=symmetry)
    grasp, regrip, place = policy.yaws(ctx)
    placed = place - regrip + yaw_O
    assert math.remainder(placed - yaw_T, symmetry) == pytest.approx(0.0, abs=1e-12)
    ref_pick, ref_place = math.atan2(0.3, 0.4), math.atan2(-0.2, 0.4)
    assert abs(place - (ref_place + regrip - ref_pick)) <= symmetry / 2 + 1e-12


def test_the_timed_phases_last_their_times_in_ticks():
    config = PickAndPlaceConfig()
    policy, ctx = _policy()                                  # the defaults: 0.1 s, 0.08 s
    assert config.close_time == 0.1 and config.release_time == 0.08
    for phase, n in ((CLOSE, 100), (REGRIP_CLOSE, 100), (REGRIP_OPEN, 80), (RELEASE, 80)):
        assert policy.next_phase(ctx, phase, n - 1) == phase, PHASES[phase]
        assert policy.next_phase(ctx, phase, n) == phase + 1, PHASES[phase]
    policy, ctx = _policy(close_time=0.02, release_time=0.05, time_step=0.002)
    for phase, n in ((CLOSE, 10), (REGRIP_CLOSE, 10), (REGRIP_OPEN, 25), (RELEASE, 25)):
        assert policy.next_phase(ctx, phase, n - 1) == phase, PHASES[phase]
        assert policy.next_phase(ctx, phase, n) == phase + 1, PHASES[phase]


def test_a_blocked_descent_or_lowering_moves_on_after_one_and_a_half_seconds():
    policy, ctx = _policy()                                  # X_WC far from every target
    for phase in (DESCEND, LOWER):
        assert policy.next_phase(ctx, phase, 1499) == phase
        assert policy.next_phase(ctx, phase, 1500) == phase + 1
    for phase in (APPROACH, REGRIP_TURN, LIFT, RETREAT):     # not blocked by contact there
        assert policy.next_phase(ctx, phase, 10 ** 6) == phase
    assert policy.next_phase(ctx, DONE, 0) == DONE


def test_reached_within_three_millimetres_and_0_03_rad():
    policy, ctx = _policy()
    grasp = policy.yaws(ctx)[0]
    for dyaw, dp, ok in ((0.02, 0.002, True), (0.04, 0.0, False), (-0.04, 0.0, False),
                         (-0.029, 0.0, True), (0.0, 0.0031, False)):
        X = RigidTransform(R_down(grasp + dyaw), P_O + [dp, 0.0, 0.0])
        assert policy.reached(ctx, DESCEND, X) == ok, (dyaw, dp)


def test_a_tick_in_a_new_phase_starts_its_count_at_zero():
    policy, ctx = _policy(phase=DESCEND, ticks=7)
    grasp = policy.yaws(ctx)[0]
    policy.GetInputPort("X_WC").FixValue(ctx, RigidTransform(R_down(grasp), P_O))   # reached
    np.testing.assert_array_equal(
        policy.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).get_value(), [CLOSE, 0])
    ctx.SetDiscreteState([CLOSE, 7])
    np.testing.assert_array_equal(
        policy.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector(0).get_value(), [CLOSE, 8])


def test_the_gripper_is_closed_from_close_to_lower_but_the_regrip_and_squeezes_40_n():
    closed = {CLOSE, REGRIP_CLOSE, LIFT, TRANSPORT, LOWER}
    for phase in range(len(PHASES)):
        policy, ctx = _policy(phase=phase)
        cmd = policy.GetOutputPort("gripper_command").Eval(ctx)
        np.testing.assert_array_equal(
            cmd, [0.0 if phase in closed else OPEN_WIDTH, PickAndPlaceConfig().squeeze_force],
            err_msg=PHASES[phase])
        assert policy.GetOutputPort("done").Eval(ctx)[0] == float(phase == DONE)
        assert policy.GetOutputPort("phase").Eval(ctx)[0] == phase


def test_the_estimate_parameter_is_the_one_set_estimates_writes():
    policy = PickPlacePolicy(reference_yaw=0.0)
    ctx = policy.CreateDefaultContext()
    ctx.get_mutable_numeric_parameter(policy.estimate_parameter).SetFromVector(
        np.concatenate([P_O, [1.0], P_T, [-2.0]]))
    np.testing.assert_allclose(policy.target(ctx, DESCEND).translation(), P_O, atol=0)
    np.testing.assert_allclose(policy.target(ctx, LOWER).translation(), P_T + 0.003 * UP,
                               atol=1e-15)


def test_the_tool_pose_input_takes_a_rigid_transform_in_a_diagram():
    builder = DiagramBuilder()
    policy = builder.AddSystem(PickPlacePolicy(reference_yaw=0.0))
    X = RigidTransform(R_down(0.0), [0.3, 0.0, 0.4])
    builder.Connect(builder.AddSystem(ConstantValueSource(AbstractValue.Make(X))).get_output_port(),
                    policy.GetInputPort("X_WC"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(np.zeros(4))).get_output_port(),
                    policy.GetInputPort("gripper_state"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = policy.GetMyMutableContextFromRoot(ctx)
    policy.SetEstimates(pctx, P_O, 0.0, P_T, 0.0)
    a = policy.GetOutputPort("action").Eval(pctx)
    np.testing.assert_allclose(a[:3], P_O + 0.08 * UP - [0.3, 0.0, 0.4], atol=1e-15)


@pytest.mark.parametrize("name", ["approach_height", "position_tolerance", "yaw_tolerance",
                                  "close_time", "release_time", "blocked_time",
                                  "squeeze_force", "time_step"])
@pytest.mark.parametrize("value", [0.0, -0.01])
def test_each_non_positive_setting_is_refused(name, value):
    message = "heights, tolerances, times and the force must be positive"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PickPlacePolicy(reference_yaw=0.0, **{name: value})


def test_the_targets_are_computed_when_the_estimates_change_not_every_tick():
    """The targets are a function of the estimates alone (the module's cache entry):
    a tick (the state, the time, a new X_WC) gives back the very arrays already
    computed; new estimates, new targets."""
    policy, ctx = _policy()
    p_descend = policy.target_position_yaw(ctx, DESCEND)[0]
    ctx.SetDiscreteState([LIFT, 3])
    ctx.SetTime(0.5)
    policy.GetInputPort("X_WC").FixValue(ctx, RigidTransform([0.2, 0.1, 0.3]))
    policy.GetInputPort("gripper_state").FixValue(ctx, np.full(4, 0.01))
    assert policy.target_position_yaw(ctx, DESCEND)[0] is p_descend
    p_new = [0.45, 0.15, 0.03]
    policy.SetEstimates(ctx, p_new, 1.0, P_T, -2.0)
    again = policy.target_position_yaw(ctx, DESCEND)[0]
    assert again is not p_descend
    np.testing.assert_array_equal(again, p_new)
    np.testing.assert_array_equal(p_descend, P_O)            # the old one untouched


def test_the_cached_targets_are_read_only():
    """A caller writing into a target's position would change every later tick's
    target: each position is handed out read-only."""
    policy, ctx = _policy()
    for phase in range(len(PHASES)):
        p, _ = policy.target_position_yaw(ctx, phase)
        with pytest.raises(ValueError, match="read-only"):
            p[0] = 0.0
    np.testing.assert_array_equal(policy.target_position_yaw(ctx, DESCEND)[0], P_O)


def test_the_hand_holds_still_in_the_four_timed_phases_only():
    """The action is exactly zero in the closes and opens (CLOSE, REGRIP_OPEN,
    REGRIP_CLOSE, RELEASE) and in no other phase: there it is the displacement to the
    phase's target, the positions written out as in the first test, and the turn
    about the vertical from the hand's yaw to the target's (R_down(a) R_down(b)^T is
    a rotation of a - b about z_W, so roll and pitch are 0)."""
    h, timed = 0.08, (CLOSE, REGRIP_OPEN, REGRIP_CLOSE, RELEASE)
    target = {APPROACH: P_O + h * UP, DESCEND: P_O, REGRIP_TURN: P_O + 0.045 * UP,
              REGRIP_LOWER: P_O, LIFT: [0.4, -0.2, 0.055 + h],
              TRANSPORT: [0.4, -0.2, 0.055 + h], LOWER: P_T + 0.003 * UP,
              RETREAT: P_T + h * UP, DONE: P_T + h * UP}
    p_C = np.array([0.45, 0.05, 0.3])
    for phase in range(len(PHASES)):
        policy, ctx = _policy(phase=phase, ticks=5)
        grasp, regrip, place = policy.yaws(ctx)
        policy.GetInputPort("X_WC").FixValue(ctx, RigidTransform(R_down(grasp), p_C))
        a = policy.GetOutputPort("action").Eval(ctx)
        if phase in timed:
            np.testing.assert_array_equal(a, np.zeros(6), err_msg=PHASES[phase])
            continue
        yaw = grasp if phase <= REGRIP_OPEN else regrip if phase <= REGRIP_CLOSE else place
        np.testing.assert_allclose(a[:3], np.asarray(target[phase]) - p_C, atol=1e-15,
                                   err_msg=PHASES[phase])
        np.testing.assert_allclose(a[3:], [0.0, 0.0, wrap(yaw - grasp)], atol=1e-12,
                                   err_msg=PHASES[phase])
