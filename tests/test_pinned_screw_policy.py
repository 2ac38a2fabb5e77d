"""The screw policy's helpers, refusals and transitions, by hand (docs/testing.md, "Mutation
testing"; the fourth pass wrote the first part, the seventh the transitions): the tilt
correction, the wrist count's turns in the counts output, the turn left to a target or to
the seat, the chunk within joint 7's headroom (share 0.82 of the yaw), the nut's estimated
yaw, when a slip means the seat without a seat height, when the seat zone applies, and each
phase's transitions at their bounds (``next_state`` on hand-built states).
Defaults: 30 mm across flats, 2.5 mm pitch, joint 7 within +-(2.8973 - 0.1) rad."""

import math
import re

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from systems.screw import screw_policy as sp
from systems.screw.screw_policy import INIT, OPEN, TURN, ScrewPolicy, tilt_correction
from screw_probe import gripper_at

NUT = np.array([0.5, 0.0, 0.026, 0.2])       # top centre (m), yaw (rad)
Q7_HIGH = 2.8973 - 0.1


def _state(**entries):
    s = np.zeros(sp._STATE_SIZE)
    for name, value in entries.items():
        s[getattr(sp, "_" + name)] = value
    return s


def _X_WC(yaw, p=(0.5, 0.0, 0.02)):
    """C pointing down (z_C = -z_W), its x axis at ``yaw`` about z_W."""
    return RigidTransform(RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(math.pi),
                          list(p))


@pytest.mark.parametrize("axis", ["x", "y"])
def test_the_tilt_correction_turns_z_back_to_minus_z_w(axis):
    # C pointing down, then tilted by th about x_W (or y_W): its z is th off -z_W; the
    # small rotation back is -th about that axis, of size sin(th) (z x -z_W)
    th = 0.05
    tilt = RotationMatrix.MakeXRotation(th) if axis == "x" else RotationMatrix.MakeYRotation(th)
    R = tilt @ RotationMatrix.MakeXRotation(math.pi)
    expected = [-math.sin(th), 0.0] if axis == "x" else [0.0, -math.sin(th)]
    np.testing.assert_allclose(tilt_correction(RigidTransform(R, [0, 0, 0])), expected,
                               atol=1e-15)
    np.testing.assert_allclose(tilt_correction(_X_WC(0.7)), [0.0, 0.0], atol=1e-15)


def _counts(policy, s, yaw):
    ctx = policy.CreateDefaultContext()
    ctx.SetDiscreteState(s)
    policy.GetInputPort("X_WC").FixValue(ctx, _X_WC(yaw))
    return policy.GetOutputPort("counts").Eval(ctx).copy()


def test_the_counts_are_the_turns_done_with_the_chunk_under_way():
    policy = ScrewPolicy()
    # one turn done, a TURN chunk begun at yaw 1.0 now at 1.0 - pi/2 (clockwise):
    # 1.25 turns; last tick's yaw 0.1 rad behind (the measured yaw counts)
    s = _state(PHASE=TURN, TURNED=2 * math.pi, TURN_START=1.0, YAW=1.0 - math.pi / 2 + 0.1,
               REGRASPS=3, SLIPS=2)
    np.testing.assert_allclose(_counts(policy, s, 1.0 - math.pi / 2), [1.25, 3, 2], atol=1e-12)
    # not turning: the chunk's part is not counted
    s = _state(PHASE=OPEN, TURNED=3 * math.pi, TURN_START=1.0, YAW=0.0)
    np.testing.assert_allclose(_counts(policy, s, 1.0 - math.pi / 2), [1.5, 0, 0], atol=1e-12)
    # at INIT the yaw is not yet latched: nothing turned
    s = _state(PHASE=INIT)
    np.testing.assert_allclose(_counts(policy, s, 2.0), [0.0, 0, 0], atol=1e-12)


def test_the_turn_left_to_a_target_or_to_the_seat():
    policy = ScrewPolicy(target_turns=3.0)
    assert policy.turn_left(_state(TURNED=2 * math.pi), NUT) == pytest.approx(4 * math.pi)
    assert policy.turn_left(_state(TURNED=7 * math.pi), NUT) == 0.0          # past it
    # the seat 5 mm below the nut's top at 2.5 mm a turn: 2 turns; 1 turn done: 1 left
    policy = ScrewPolicy(seat_top_z=0.021)
    assert policy.turn_left(_state(TURNED=0.0), NUT) == pytest.approx(4 * math.pi)
    assert policy.turn_left(_state(TURNED=2 * math.pi), NUT) == pytest.approx(2 * math.pi)
    assert policy.turn_left(_state(TURNED=6 * math.pi), NUT) == 0.0          # counted past it
    assert ScrewPolicy().turn_left(_state(), NUT) is None


def test_the_chunk_is_joint_7s_headroom_over_its_share():
    policy = ScrewPolicy()                                   # turn_chunk 5.5 rad, share 0.82
    assert policy.chunk(_state(), 0.0) == pytest.approx(Q7_HIGH / 0.82, abs=1e-12)
    assert policy.chunk(_state(), -2.0) == pytest.approx(5.5)                # the chunk
    assert policy.chunk(_state(), Q7_HIGH + 0.1) == 0.0
    # a target of 1 turn with 5 rad done: 2 pi - 5 = 1.283 rad left
    policy = ScrewPolicy(target_turns=1.0)
    assert policy.chunk(_state(TURNED=5.0), 0.0) == pytest.approx(2 * math.pi - 5.0, abs=1e-12)


def test_the_nut_yaw_is_the_estimate_less_the_wrist_count_plus_the_correction():
    policy = ScrewPolicy()
    s = _state(TURNED=1.0, YAW_CORRECTION=0.05)
    assert policy.nut_yaw(s, NUT) == pytest.approx(0.2 - 1.0 + 0.05, abs=1e-15)


def test_without_a_seat_height_a_slip_is_the_seat_only_without_a_target():
    assert ScrewPolicy()._seated(_state(), NUT)
    assert not ScrewPolicy(target_turns=2.0)._seated(_state(), NUT)


def test_the_seat_zone_applies_only_toward_a_given_seat_without_a_target():
    s = _state(PHASE=TURN)
    assert ScrewPolicy(seat_zone=0.0, seat_top_z=0.021)._seat_zone_step(s, NUT, 0.0) is None
    assert ScrewPolicy()._seat_zone_step(s, NUT, 0.0) is None                # no seat
    assert ScrewPolicy(target_turns=2.0, seat_top_z=0.021)._seat_zone_step(s, NUT, 0.0) is None
    # toward the seat 2 turns away: up to the zone's edge, 4 pi - 0.35 rad
    step = ScrewPolicy(seat_top_z=0.021)._seat_zone_step(s, NUT, 0.0)
    assert step == pytest.approx(4 * math.pi - 0.35, abs=1e-12)


# -- the refusals, each with its whole message ------------------------------------
POSITIVE = ["across_flats", "pitch", "grasp_depth", "approach_height", "grasp_force",
            "open_force", "turn_chunk", "position_tolerance", "yaw_tolerance", "slip_width",
            "stall_time", "stall_angle", "close_timeout", "retreat_timeout", "period"]


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -0.5])
def test_each_setting_that_must_be_positive_is_refused_by_name(name, value):
    kw = {name: value}
    if name == "slip_width":                 # keep the straddle width's own check satisfied
        kw["straddle_width"] = 0.028
    with pytest.raises(ValueError, match="^" + re.escape(f"ScrewPolicy: {name} = {value}: "
                                                         "must be positive") + "$"):
        ScrewPolicy(**kw)


def _refused(message, **kw):
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        ScrewPolicy(**kw)


def test_the_other_refusals_and_their_boundaries():
    _refused("ScrewPolicy: aim_margin = -0.1: must be >= 0 or None", aim_margin=-0.1)
    ScrewPolicy(aim_margin=0.0)
    ScrewPolicy(aim_margin=None)
    _refused("ScrewPolicy: seat_zone = -0.1, seat_step = 0.17453292519943295: "
             "must be >= 0 and > 0 (rad)", seat_zone=-0.1)
    _refused("ScrewPolicy: seat_zone = 0.35, seat_step = 0.0: must be >= 0 and > 0 (rad)",
             seat_step=0.0)
    ScrewPolicy(seat_zone=0.0)
    _refused("ScrewPolicy: q7_share = 1.5: must be in [0.5, 1]", q7_share=1.5)
    _refused("ScrewPolicy: q7_share = 0.4: must be in [0.5, 1]", q7_share=0.4)
    ScrewPolicy(q7_share=0.5)
    ScrewPolicy(q7_share=1.0, turn_chunk=4.0)                  # 5.05 rad < 5.59
    _refused("ScrewPolicy: release_time = -0.1: must be >= 0", release_time=-0.1)
    ScrewPolicy(release_time=0.0)
    # the straddle width lies between the closed-past width (30 - 7 = 23 mm, excluded)
    # and the flats less the slip width (28 mm, included)
    message = ("ScrewPolicy: straddle_width = {}: must lie between the closed-past width "
               "and the flats less slip_width")
    _refused(message.format(0.022), straddle_width=0.022)
    _refused(message.format(0.023), straddle_width=0.023)                # 23 mm itself
    _refused(message.format(0.0285), straddle_width=0.0285)
    _refused(message.format(0.031), straddle_width=0.031)
    ScrewPolicy(straddle_width=0.0231)
    ScrewPolicy(straddle_width=0.028)
    # the open width clears the corners, 30 mm / cos 30 deg = 34.64 mm, by 4 mm
    _refused("ScrewPolicy: open_width = 0.0386: must clear the nut's corners (0.0346 m) by 4 mm",
             open_width=0.0386)
    ScrewPolicy(open_width=0.0387)
    # joint 7's range less its margins (-1.4 .. 1.4 rad: 2.8) must hold 0.82 of a chunk
    # and a sixth: 2.4 + 1.047 = 3.447 rad, 2.827 > 2.8
    _refused("ScrewPolicy: turn_chunk + 60 degrees must fit joint 7's range less its margins",
             q7_limits=(-1.5, 1.5), turn_chunk=2.4)
    ScrewPolicy(q7_limits=(-1.5, 1.5), turn_chunk=2.3)          # 2.76 < 2.8
    _refused("ScrewPolicy: target_turns = 0.0: must be positive", target_turns=0.0)


def test_the_period_is_one_millisecond_by_default():
    attribute = ScrewPolicy().GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == 0.001 and attribute.offset_sec() == 0.0


def test_the_tool_pose_input_takes_a_rigid_transform_in_a_diagram():
    builder = DiagramBuilder()
    policy = builder.AddSystem(ScrewPolicy())
    builder.Connect(builder.AddSystem(ConstantValueSource(AbstractValue.Make(_X_WC(0.3))))
                    .get_output_port(), policy.GetInputPort("X_WC"))
    for name, value in (("nut_estimate", NUT), ("finger_width", [0.042]), ("q7", [0.0])):
        builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(),
                        policy.GetInputPort(name))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = policy.GetMyMutableContextFromRoot(ctx)
    pctx.SetDiscreteState(_state(PHASE=TURN, TURNED=2 * math.pi, TURN_START=0.3 + math.pi))
    np.testing.assert_allclose(policy.GetOutputPort("counts").Eval(pctx), [1.5, 0, 0],
                               atol=1e-12)


# -- the transitions, tick by tick (docs/testing.md, "seventh pass") ------------------
# ``next_state`` is driven on hand-built states with the shipped tuning: open width 42 mm
# (open from 39 mm), close 0.12 s, open 0.2 s, release 0.1 s, stall 0.3 s, close and
# retreat timeouts 3 s, slip 2 mm, straddle 28 mm, yaw tolerance 2 degrees. C stands at
# the grasp point: the nut's top 26 mm less the grasp depth 7.25 mm.
GRASP = (0.5, 0.0, 0.026 - 0.00725)
SIXTH = math.pi / 3


def _tick(policy, s, t, yaw, p=GRASP, width=0.030, q7=0.0, nut=NUT):
    return policy.next_state(s, t, _X_WC(yaw, p), nut, width, q7)


def _gripper(policy, s):
    ctx = policy.CreateDefaultContext()
    ctx.SetDiscreteState(s)
    return policy.GetOutputPort("gripper_command").Eval(ctx).copy()


def _same_sixth(a, b):
    """a and b equal modulo 60 degrees (the hex's symmetry)."""
    r = (a - b) / SIXTH
    return abs(r - round(r)) < 1e-9


def test_the_phases_that_hold_take_the_measured_yaw_as_their_target():
    policy = ScrewPolicy()
    yaw = 0.3                             # 0.01 rad short of the target 0.31: within 2 deg
    # APPROACH -> DESCEND keeps the grasp yaw it aimed at
    s = _tick(policy, _state(PHASE=sp.APPROACH, TARGET_YAW=0.31, YAW=yaw), 1.0, yaw,
              p=(0.5, 0.0, GRASP[2] + 0.03), width=0.042)
    assert s[sp._PHASE] == sp.DESCEND and s[sp._TARGET_YAW] == 0.31
    # DESCEND -> CLOSE holds the yaw where the hand is: the action turns it by nothing
    s = _tick(policy, _state(PHASE=sp.DESCEND, TARGET_YAW=0.31, YAW=yaw), 1.0, yaw)
    assert s[sp._PHASE] == sp.CLOSE
    assert s[sp._TARGET_YAW] == pytest.approx(yaw, abs=1e-12)
    assert policy.action(s, _X_WC(yaw, GRASP), NUT)[5] == pytest.approx(0.0, abs=1e-12)
    # TURN_BACK -> CLOSE (reached the next grasp yaw within 2 degrees)
    s = _tick(policy, _state(PHASE=sp.TURN_BACK, TARGET_YAW=0.31, YAW=yaw, HX=0.5,
                             HZ=0.04), 1.0, yaw)
    assert s[sp._PHASE] == sp.CLOSE
    assert s[sp._TARGET_YAW] == pytest.approx(yaw, abs=1e-12)
    # CLOSE -> OPEN, closed past the nut (20 mm < 23 mm) or on its corners for 3 s (34 mm)
    for width, t in ((0.020, 0.2), (0.034, 3.5)):
        s = _tick(policy, _state(PHASE=sp.CLOSE, TARGET_YAW=0.31, YAW=yaw), t, yaw,
                  width=width)
        assert s[sp._PHASE] == sp.OPEN
        assert s[sp._TARGET_YAW] == pytest.approx(yaw, abs=1e-12)
    # TURN -> OPEN: a chunk to -1.0 rad arrived at -0.99 rad; held there, not at -1.0
    s = _tick(policy, _state(PHASE=TURN, TARGET_YAW=-1.0, TURN_START=0.0, YAW=-0.99,
                             PROGRESS_YAW=-0.99, PROGRESS_T=0.9), 1.0, -0.99)
    assert s[sp._PHASE] == OPEN
    assert s[sp._TARGET_YAW] == pytest.approx(-0.99, abs=1e-12)


def test_the_first_aim_counts_joint_7s_share_of_the_turn_still_to_go():
    # target 0.4 turn from yaw 0, q7 0, the nut's flat normal at -30 degrees: the first
    # flat grasp is yaw 0 (q7 0); the lowest q7 at or above -2.7973 is two sixths on, yaw
    # 120 degrees (q7 -2.0944). Still to go: 0.4 x 2 pi + 0.35 margin = 2.8633 rad, of which
    # joint 7 makes 0.82: 2.3479 rad. From q7 -2.0944 that leaves 2.7973 - 2.3479 + 2.0944
    # = 2.5438 rad below q7_high: two whole sixths back, yaw 0 (joint 7 making it all,
    # 2.8633 rad, would leave 1.937 rad: one sixth back, yaw 60 degrees)
    policy = ScrewPolicy(target_turns=0.4)
    s = _tick(policy, _state(), 0.001, 0.0, q7=0.0, nut=np.array([0.5, 0.0, 0.026, -SIXTH / 2]))
    assert s[sp._PHASE] == sp.APPROACH
    assert s[sp._TARGET_YAW] == pytest.approx(0.0, abs=1e-9)


def test_the_close_phase_at_each_of_its_bounds():
    policy = ScrewPolicy()
    close = _state(PHASE=sp.CLOSE, T0=0.0, YAW=0.3)
    # the squeeze ends at close_time itself (0.12 s after the close began)
    assert _tick(policy, close, 0.119, 0.3)[sp._PHASE] == sp.CLOSE
    assert _tick(policy, close, 0.12, 0.3)[sp._PHASE] == TURN
    # closed past the nut below 30 - 7 = 23 mm: 23 mm itself holds it and turns
    assert _tick(policy, close, 0.12, 0.3, width=0.030 - 0.007)[sp._PHASE] == TURN
    assert _tick(policy, close, 0.12, 0.3, width=0.0229)[sp._PHASE] == OPEN
    # held at most 30 + 2 mm apart: 32 mm turns, wider waits on the corners until 3 s
    assert _tick(policy, close, 0.12, 0.3, width=0.030 + 0.002)[sp._PHASE] == TURN
    assert _tick(policy, close, 0.12, 0.3, width=0.0321)[sp._PHASE] == sp.CLOSE
    assert _tick(policy, close, 2.999, 0.3, width=0.034)[sp._PHASE] == sp.CLOSE
    assert _tick(policy, close, 3.0, 0.3, width=0.034)[sp._PHASE] == OPEN


def test_a_grasp_measures_the_nut_yaw_flat_from_the_straddle_width_up():
    # nut estimate 0.2 rad, hand at 0.3 rad: pads flat (28 mm and more) measure the nut's
    # flat normal at the hand's yaw less 30 degrees; straddling (below 28 mm) at the hand's
    # yaw; each modulo 60 degrees, whatever correction the estimate carried before
    policy = ScrewPolicy()
    for correction in (0.0, 0.1):
        close = _state(PHASE=sp.CLOSE, T0=0.0, YAW=0.3, YAW_CORRECTION=correction)
        for width, measured in ((0.030, 0.3 - SIXTH / 2), (0.028, 0.3 - SIXTH / 2),
                                (0.0279, 0.3)):
            s = _tick(policy, close, 0.12, 0.3, width=width)
            assert s[sp._PHASE] == TURN
            assert _same_sixth(policy.nut_yaw(s, NUT), measured), (correction, width)


def test_closing_on_the_corners_moves_the_estimate_30_degrees_on():
    # the estimate 0.2 rad corrected by 0.1 rad before: 0.3 rad + 30 degrees after
    policy = ScrewPolicy()
    s = _tick(policy, _state(PHASE=sp.CLOSE, T0=0.0, YAW=0.3, YAW_CORRECTION=0.1), 3.0, 0.3,
              width=0.034)
    assert s[sp._PHASE] == OPEN
    assert _same_sixth(policy.nut_yaw(s, NUT), 0.3 + SIXTH / 2)
    assert not _same_sixth(policy.nut_yaw(s, NUT), 0.2 + SIXTH / 2)


def test_the_open_phase_at_each_of_its_bounds():
    policy = ScrewPolicy()
    # closed for release_time (0.1 s) after the turn, then the fingers open
    releasing = _state(PHASE=OPEN, T0=0.0, RELEASING=1.0, YAW=0.0, NEXT=sp._NEXT_TURN_BACK)
    np.testing.assert_array_equal(_gripper(policy, releasing), [0.0, 40.0])
    s = _tick(policy, releasing, 0.099, 0.0)
    np.testing.assert_array_equal(_gripper(policy, s), [0.0, 40.0])
    s = _tick(policy, releasing, 0.1, 0.0)
    np.testing.assert_array_equal(_gripper(policy, s), [0.042, 20.0])
    # open (42 mm) for open_time (0.2 s): the turn back, the third regrasp
    opening = _state(PHASE=OPEN, T0=0.0, YAW=0.0, NEXT=sp._NEXT_TURN_BACK, REGRASPS=2)
    assert _tick(policy, opening, 0.199, 0.0, width=0.042)[sp._PHASE] == OPEN
    s = _tick(policy, opening, 0.2, 0.0, width=0.042)
    assert s[sp._PHASE] == sp.TURN_BACK
    np.testing.assert_allclose(_counts(policy, s, 0.0), [0.0, 3, 0])


def test_a_release_short_of_the_target_by_exactly_the_final_fraction_retreats():
    # target 1 turn, yaw tolerance 0.15625 rad: the final fraction 0.2 of it is 1/32 rad.
    # Released exactly 1/32 rad short (2 pi - 1/32 turned; the hand at yaw 0 turned
    # nothing more): not more than the fraction short, so the retreat stands
    policy = ScrewPolicy(target_turns=1.0, yaw_tolerance=0.15625)
    s = _state(PHASE=OPEN, T0=0.0, RELEASING=1.0, YAW=0.0, TURN_START=0.0,
               TURNED=2 * math.pi - 0.03125, NEXT=sp._NEXT_RETREAT)
    s = _tick(policy, s, 0.1, 0.0)
    assert s[sp._TURNED] == 2 * math.pi - 0.03125
    s = _tick(policy, s, 0.31, 0.0, width=0.042)          # open_time 0.2 s after the release
    assert s[sp._PHASE] == sp.RETREAT
    # 1/16 rad short: a regrasp for the rest
    s = _state(PHASE=OPEN, T0=0.0, RELEASING=1.0, YAW=0.0, TURN_START=0.0,
               TURNED=2 * math.pi - 0.0625, NEXT=sp._NEXT_RETREAT)
    s = _tick(policy, _tick(policy, s, 0.1, 0.0), 0.31, 0.0, width=0.042)
    assert s[sp._PHASE] == sp.TURN_BACK


def test_the_retreat_ends_on_its_timeout_itself():
    policy = ScrewPolicy()
    s = _state(PHASE=sp.RETREAT, T0=0.0, HX=0.5, HZ=GRASP[2], YAW=0.0)
    assert _tick(policy, s, 2.999, 0.0)[sp._PHASE] == sp.RETREAT     # not lifted yet
    assert _tick(policy, s, 3.0, 0.0)[sp._PHASE] == sp.DONE


def _turning(**entries):
    """A TURN chunk begun at yaw 0 toward -3 rad, last progress at t = 0 at yaw 0."""
    return _state(**{**dict(PHASE=TURN, TURN_START=0.0, TARGET_YAW=-3.0, YAW=0.0,
                            PROGRESS_YAW=0.0, PROGRESS_T=0.0), **entries})


def test_a_turn_stalls_only_after_more_than_the_stall_time():
    policy = ScrewPolicy()
    assert _tick(policy, _turning(), 0.3, 0.0)[sp._PHASE] == TURN     # 0.3 s: not yet
    assert _tick(policy, _turning(), 0.301, 0.0)[sp._PHASE] == OPEN


def test_a_turn_slips_only_past_the_flats_and_the_slip_width():
    policy = ScrewPolicy(seat_top_z=0.016)      # the seat 4 turns down: a slip, not the seat
    assert _tick(policy, _turning(), 0.1, 0.0, width=0.030 + 0.002)[sp._PHASE] == TURN
    s = _tick(policy, _turning(SLIPS=2), 0.1, 0.0, width=0.0321)
    assert s[sp._PHASE] == OPEN and s[sp._NEXT] == sp._NEXT_TURN_BACK
    np.testing.assert_allclose(_counts(policy, s, 0.0), [0.0, 0, 3])     # the third slip


def test_a_chunk_arrives_within_the_yaw_tolerance_and_adds_to_the_turns_done():
    policy = ScrewPolicy()
    # one turn done before; the chunk toward -1.0 rad stops 1 degree short, at -0.98255
    # rad (within the 2 degrees): 1 turn + 0.98255 rad done
    yaw = -1.0 + math.radians(1)
    s = _tick(policy, _turning(TARGET_YAW=-1.0, TURNED=2 * math.pi, YAW=yaw), 0.1, yaw)
    assert s[sp._PHASE] == OPEN
    assert s[sp._TURNED] == pytest.approx(2 * math.pi + 1.0 - math.radians(1), abs=1e-12)
    np.testing.assert_allclose(_counts(policy, s, yaw),
                               [1 + (1.0 - math.radians(1)) / (2 * math.pi), 0, 0], atol=1e-12)


def test_a_chunk_short_of_a_target_regrasps_and_only_the_last_one_aims_past_its_end():
    # target 2 turns: a 3 rad chunk from nothing done is not the last; it turns back after
    policy = ScrewPolicy(target_turns=2.0)
    s = _tick(policy, _turning(), 0.1, -3.0)
    assert s[sp._PHASE] == OPEN and s[sp._NEXT] == sp._NEXT_TURN_BACK
    # target 1 turn: a 5.5 rad chunk is not the last (no lead), a 2 pi one is (2 deg lead)
    policy = ScrewPolicy(target_turns=1.0)
    _, yaw_target = policy.target(_turning(TARGET_YAW=-5.5), NUT, 0.0)
    assert yaw_target == -5.5
    _, yaw_target = policy.target(_turning(TARGET_YAW=-2 * math.pi), NUT, 0.0)
    assert yaw_target == pytest.approx(-2 * math.pi - math.radians(2), abs=1e-12)


@pytest.mark.parametrize("release_time, gripper", [(0.0, [0.042, 20.0]), (0.1, [0.0, 40.0])])
def test_without_a_release_time_the_fingers_open_as_the_turn_ends(release_time, gripper):
    policy = ScrewPolicy(release_time=release_time)
    s = _tick(policy, _turning(), 0.1, -3.0)
    assert s[sp._PHASE] == OPEN
    np.testing.assert_array_equal(_gripper(policy, s), gripper)


# -- the touch before the squeeze (issue 23; the eighth pass) ---------------------------------
def test_the_touch_refusals_and_their_boundaries():
    # touch_time >= 0 s, touch_gap in (0, across flats) m, touch_time below close_time
    # (0.12 s shipped), each refused with the whole message
    both = "ScrewPolicy: touch_time = {}, touch_gap = {}: must be >= 0 (s) and in (0, across_flats) (m)"
    _refused(both.format(-0.01, 0.0005), touch_time=-0.01)
    _refused(both.format(0.03, 0.0), touch_gap=0.0)
    _refused(both.format(0.03, -0.001), touch_gap=-0.001)
    _refused(both.format(0.03, 0.03), touch_gap=0.03)                    # the whole 30 mm
    _refused(both.format(0.03, 0.032), touch_gap=0.032, across_flats=0.032, straddle_width=0.03,
             open_width=0.05)
    ScrewPolicy(touch_gap=0.0299)
    ScrewPolicy(touch_time=0.0)
    _refused("ScrewPolicy: touch_time = 0.12: must be below close_time (0.12 s), which it is part of",
             touch_time=0.12)
    _refused("ScrewPolicy: touch_time = 0.2: must be below close_time (0.15 s), which it is part of",
             touch_time=0.2, close_time=0.15)
    ScrewPolicy(touch_time=0.1199)


def test_the_first_touch_time_of_a_close_commands_the_flats_less_the_touch_gap():
    # shipped: 30 ms at 30 - 0.5 = 29.5 mm, at the grasp force (40 N); CLOSE entered at
    # 0.5 s: touching at 0.5 and 0.5299 s, squeezing (width 0) from 0.53 s
    policy = ScrewPolicy()
    s = _state(PHASE=sp.CLOSE, T0=0.5)
    assert gripper_at(policy, s, 0.5) == pytest.approx([0.0295, 40.0], abs=1e-15)
    assert gripper_at(policy, s, 0.5299) == pytest.approx([0.0295, 40.0], abs=1e-15)
    assert gripper_at(policy, s, 0.53) == [0.0, 40.0]
    assert gripper_at(policy, s, 0.6) == [0.0, 40.0]
    # 32 mm across flats, 2 mm gap, 50 N, 0.1 s: 30 mm until 0.1 s
    policy = ScrewPolicy(across_flats=0.032, touch_gap=0.002, touch_time=0.1, grasp_force=50.0,
                         straddle_width=0.03, open_width=0.05)
    s = _state(PHASE=sp.CLOSE, T0=1.0)
    assert gripper_at(policy, s, 1.099) == pytest.approx([0.030, 50.0], abs=1e-15)
    assert gripper_at(policy, s, 1.1) == [0.0, 50.0]
    # only CLOSE touches: a turn, a release and a new approach within 30 ms of their start
    policy = ScrewPolicy()
    assert gripper_at(policy, _state(PHASE=sp.TURN, T0=0.5), 0.51) == [0.0, 40.0]
    assert gripper_at(policy, _state(PHASE=OPEN, T0=0.5, RELEASING=1.0), 0.51) == [0.0, 40.0]
    assert gripper_at(policy, _state(PHASE=OPEN, T0=0.5), 0.51) == [0.042, 20.0]
    assert gripper_at(policy, _state(PHASE=sp.APPROACH, T0=0.5), 0.51) == [0.042, 20.0]
    # touch_time 0: the squeeze at once
    assert gripper_at(ScrewPolicy(touch_time=0.0), _state(PHASE=sp.CLOSE, T0=0.5), 0.5) == [0.0, 40.0]


def test_the_phase_output_is_the_states_phase_and_done_only_in_done():
    # the module docstring's output ``phase`` (1: INIT 0, APPROACH 1, ... DONE 8), ``done``
    # (1 in DONE); read by the screw diagram's observers and the episode's records
    policy = ScrewPolicy()
    port = policy.GetOutputPort("phase")
    assert port.size() == 1
    for phase in range(9):
        c = policy.CreateDefaultContext()
        c.SetDiscreteState(_state(PHASE=phase, T0=0.25, YAW=0.3))
        np.testing.assert_array_equal(port.Eval(c), [float(phase)])
        np.testing.assert_array_equal(policy.GetOutputPort("done").Eval(c), [float(phase == 8)])


@pytest.mark.parametrize("value", [0.0, -0.5, math.inf, -math.inf, math.nan])
def test_the_seat_torque_refusal_and_its_bounds(value):
    # positive and finite (N m), or None (no seat detector), with the whole message
    _refused(f"ScrewPolicy: seat_torque = {value}: must be positive and finite (N m) or None",
             seat_torque=value)
    for fine in (None, 5e-324, 1e300):
        ScrewPolicy(seat_torque=fine)


def test_the_seat_is_felt_only_above_the_seat_torque():
    # "above seat_torque" (0.6 N m shipped): at 0.6 N m itself not yet, at the next
    # float above it the seat; no detector: never
    policy = ScrewPolicy(seat_torque=0.6)
    assert not policy.seat_felt(0.6)
    assert policy.seat_felt(math.nextafter(0.6, math.inf))
    assert not policy.seat_felt(-5.0)
    assert not ScrewPolicy(seat_torque=None).seat_felt(1e9)


def test_joint_7s_share_is_measured_once_the_minimum_turn_is_turned():
    # "once SHARE_MIN_TURN (0.2 rad) is turned": a TURN chunk started at yaw 0.5 rad, the
    # hand at 0.3 rad has turned 0.5 - 0.3 = 0.2 rad exactly (in floats too): joint 7's
    # rise 0.19 rad over it is a share of 0.95; 1e-12 rad short of it, the shipped 0.82
    assert sp.SHARE_MIN_TURN == 0.2 and 0.5 - 0.3 == 0.2
    policy = ScrewPolicy()
    s = _state(PHASE=TURN, TURN_START=0.5, Q7_START=-1.0)
    assert policy.share_now(s, 0.3, -1.0 + 0.19) == pytest.approx(0.95, abs=1e-12)
    assert policy.share_now(s, 0.3 + 1e-12, -1.0 + 0.19) == 0.82
