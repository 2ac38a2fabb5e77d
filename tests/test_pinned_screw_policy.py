"""The screw policy's helpers and refusals, by hand (docs/testing.md, "Mutation testing"; a first part:
the rest of its survivors are listed there, not yet pinned): the tilt correction, the
wrist count's turns in the counts output, the turn left to a target or to the seat, the
chunk within joint 7's headroom (share 0.82 of the yaw), the nut's estimated yaw, when a
slip means the seat without a seat height, and when the seat zone applies.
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
