"""The nominal screw policy on hand-built inputs: transitions, the grasp yaw
modulo 60 degrees, joint 7's budget, the follow-down. Expected values are
derived by hand in the comments (defaults: 30 mm across flats, 2.5 mm pitch,
C 7.25 mm below the nut's top at the grasp, 30 mm approach, 240-degree chunk,
joint 7 within +-(2.8973 - 0.1) rad)."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from screw_probe import gripper_at
from systems.screw.screw_policy import (APPROACH, CLOSE, DESCEND, DONE, INIT, OPEN, RETREAT,
                                        TURN, TURN_BACK, ScrewPolicy as _ScrewPolicy,
                                        choose_grasp_yaw)

#: The tuning the hand derivations below use (the first version's; the shipped
#: cycle-time tuning's aiming, seat zone and q7 share are tested on their own).
HAND = dict(open_width=0.05, turn_chunk=math.radians(240), close_time=0.3, open_time=0.2,
            stall_time=1.0, release_time=0.4, aim_margin=None, seat_zone=0.0, q7_share=1.0,
            touch_time=0.0)


def ScrewPolicy(**kwargs):
    return _ScrewPolicy(**{**HAND, **kwargs})

Q7_LOW, Q7_HIGH = -2.7973, 2.7973
CHUNK = math.radians(240)
NUT = np.array([0.5, 0.0, 0.026, 0.1])      # top centre (m), yaw (rad)
GRASP_Z = 0.026 - 0.00725
# First grasp yaw from yaw 0 and q7 0: 0.1 + 30 deg = 0.6236 rad, q7 -0.6236;
# two more sixths bring q7 to -2.7180 >= -2.7973 (a third would pass it).
YAW_1 = 0.1 + math.pi / 6 + 2 * math.pi / 3


def X_WC(p, yaw) -> RigidTransform:
    """C pointing down (z_C = -z_W) with its x axis at ``yaw`` about z_W."""
    R_WC = RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(math.pi)
    return RigidTransform(R_WC, p)


class Driver:
    """Steps ``next_state`` by hand, 1 ms a tick."""

    def __init__(self, policy, nut=NUT):
        self.policy, self.nut, self.t = policy, nut, 0.0
        self.s = np.zeros(policy.CreateDefaultContext().get_discrete_state_vector().size())

    def tick(self, p, yaw, width, q7, dt=0.001, torque=0.0):
        self.t += dt
        self.s = self.policy.next_state(self.s, self.t, X_WC(p, yaw), self.nut, width, q7,
                                        torque)
        return int(self.s[0])

    def action(self, p, yaw):
        return self.policy.action(self.s, X_WC(p, yaw), self.nut)


@pytest.mark.parametrize("nut_yaw, yaw_now, q7_now, yaw, q7", [
    (0.1, 0.0, 0.0, YAW_1, -YAW_1 + 0.0),
    # yaw0 = 100 + wrap(-25 + 30 - 100) = 5 deg, q7_0 = 57.30 + 95 = 152.30 deg;
    # five sixths down: 305 deg, q7 = -147.70 deg.
    (math.radians(-25), math.radians(100), 1.0, math.radians(305), 1.0 - math.radians(205)),
])
def test_grasp_yaw_by_hand(nut_yaw, yaw_now, q7_now, yaw, q7):
    got = choose_grasp_yaw(nut_yaw, yaw_now, q7_now, Q7_LOW)
    np.testing.assert_allclose(got, (yaw, q7), atol=1e-9)


def test_grasp_yaw_is_a_flat_and_keeps_joint7_low():
    for nut_yaw in np.linspace(-3, 3, 13):
        for yaw_now in np.linspace(-3, 3, 7):
            for q7_now in np.linspace(-2.5, 2.5, 5):
                yaw, q7 = choose_grasp_yaw(nut_yaw, yaw_now, q7_now, Q7_LOW)
                # the closing axis on a flat normal: yaw = nut + 30 deg mod 60 deg
                r = (yaw - nut_yaw - math.pi / 6) / (math.pi / 3)
                assert abs(r - round(r)) < 1e-9
                assert Q7_LOW <= q7 < Q7_LOW + math.pi / 3 + 1e-12
                assert q7 == pytest.approx(q7_now - (yaw - yaw_now))
                # so a whole chunk fits before the upper limit
                assert q7 + CHUNK <= Q7_HIGH


def _to_turn(d, q7=-YAW_1, grasp_z=GRASP_Z):
    """Drive INIT -> APPROACH -> DESCEND -> CLOSE -> TURN at the first grasp."""
    above = np.array([0.5, 0.0, grasp_z + 0.03])
    grasp = np.array([0.5, 0.0, grasp_z])
    assert d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0) == APPROACH
    np.testing.assert_allclose(d.s[3], YAW_1)
    np.testing.assert_allclose(d.action([0.4, 0.1, 0.2], 0.0),
                               [0.1, -0.1, grasp_z + 0.03 - 0.2, 0, 0, YAW_1], atol=1e-12)
    assert d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0) == APPROACH          # not there yet
    assert d.tick(above, 1.4, 0.05, 0.0) == APPROACH                    # wrong yaw
    assert d.tick(above, YAW_1, 0.02, q7) == APPROACH                   # fingers not open
    assert d.tick(above, YAW_1, 0.05, q7) == DESCEND
    assert d.tick(grasp, YAW_1, 0.05, q7) == CLOSE
    assert list(d.policy.GetOutputPort("gripper_command").Eval(_context(d))) == [0.0, 40.0]
    assert d.tick(grasp, YAW_1, 0.0301, q7, dt=0.1) == CLOSE            # squeezing 0.1 s
    assert d.tick(grasp, YAW_1, 0.0301, q7, dt=0.25) == TURN
    return grasp


def _context(d):
    c = d.policy.CreateDefaultContext()
    c.SetDiscreteState(d.s)
    return c


def _gripper(d):
    return list(d.policy.GetOutputPort("gripper_command").Eval(_context(d)))


def _release(d, p, yaw, width, q7):
    """A turn's OPEN first holds the pads closed for ``release_time`` (0.4 s)
    where the hand is, then opens them."""
    assert int(d.s[0]) == OPEN and _gripper(d) == [0.0, 40.0]
    assert d.tick(p, yaw, width, q7, dt=0.401) == OPEN
    assert _gripper(d) == [0.05, 20.0]


def test_turn_open_turn_back_regrasp_and_follow_down():
    d = Driver(ScrewPolicy())
    grasp = _to_turn(d)
    np.testing.assert_allclose(d.s[3], YAW_1 - CHUNK)       # clockwise by one chunk
    # A quarter turn clockwise done: the target has followed the nut down by
    # pitch / 4 = 0.625 mm; the yaw still to go is 240 - 90 deg.
    d.tick(grasp, YAW_1 - math.pi / 2, 0.0301, -YAW_1 + math.pi / 2)
    a = d.action(grasp, YAW_1 - math.pi / 2)
    np.testing.assert_allclose(a[:3], [0, 0, -0.000625], atol=1e-12)
    np.testing.assert_allclose(a[5], -(CHUNK - math.pi / 2), atol=1e-12)
    assert d.tick(grasp, YAW_1 - math.radians(170), 0.0301, -YAW_1 + math.radians(170)) == TURN
    assert d.tick(grasp, YAW_1 - CHUNK, 0.0301, -YAW_1 + CHUNK) == OPEN
    np.testing.assert_allclose(d.s[5], CHUNK)               # wrist count: 2/3 turn
    _release(d, grasp, YAW_1 - CHUNK, 0.0301, -YAW_1 + CHUNK)
    assert d.tick(grasp, YAW_1 - CHUNK, 0.04, -YAW_1 + CHUNK, dt=0.3) == OPEN   # still opening
    assert d.tick(grasp, YAW_1 - CHUNK, 0.05, -YAW_1 + CHUNK, dt=0.3) == TURN_BACK
    assert d.s[6] == 1                                       # one regrasp
    # The nut now at 0.1 - 240 deg; 240 deg is four sixths, so turning back
    # the whole chunk returns joint 7 to -2.718: the same grasp yaw.
    np.testing.assert_allclose(d.s[3], YAW_1, atol=1e-9)
    # ... at the nut's new height: 2/3 turn x 2.5 mm = 1.667 mm lower.
    new_z = GRASP_Z - 0.0025 * 2 / 3
    a = d.action(grasp, YAW_1 - CHUNK)
    np.testing.assert_allclose(a[2], new_z - GRASP_Z, atol=1e-12)
    np.testing.assert_allclose(a[5], CHUNK, atol=1e-9)      # counter-clockwise, the long way
    regrasp = np.array([0.5, 0.0, new_z])
    assert d.tick(regrasp, YAW_1 - 2.0, 0.05, -YAW_1 + 2.0) == TURN_BACK
    assert d.tick(regrasp, YAW_1 - 1.0, 0.05, -YAW_1 + 1.0) == TURN_BACK
    assert d.tick(regrasp, YAW_1, 0.05, -YAW_1) == CLOSE


def test_joint7_budget_bounds_the_chunk_and_stops_the_turn():
    d = Driver(ScrewPolicy())
    grasp = _to_turn(d, q7=2.0)                              # joint 7 already high
    np.testing.assert_allclose(d.s[3], YAW_1 - (Q7_HIGH - 2.0))   # chunk = 0.7973 rad
    # Joint 7 at its budget before the yaw target (the other joints moved): stop.
    assert d.tick(grasp, YAW_1 - 0.5, 0.0301, Q7_HIGH) == OPEN
    np.testing.assert_allclose(d.s[5], 0.5)


@pytest.mark.parametrize("turns_above_seat, next_phase, slips", [(0.5, RETREAT, 0),
                                                                  (2.0, TURN_BACK, 1)])
def test_slip_is_the_seat_only_near_it(turns_above_seat, next_phase, slips):
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * turns_above_seat
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    # The corners cam the pads open to 34.6 mm: the nut did not follow.
    assert d.tick(grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3) == OPEN
    assert d.s[7] == slips
    _release(d, grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3)
    assert d.tick(grasp, YAW_1 - 0.3, 0.05, -YAW_1 + 0.3, dt=0.3) == next_phase
    if next_phase == RETREAT:
        assert d.tick(grasp + [0, 0, 0.03], YAW_1 - 0.3, 0.05, 0.0) == DONE
        assert d.policy.GetOutputPort("done").Eval(_context(d))[0] == 1.0


def test_target_turns_then_retreat():
    d = Driver(ScrewPolicy(target_turns=0.5))
    grasp = _to_turn(d)
    np.testing.assert_allclose(d.s[3], YAW_1 - math.pi)     # half a turn, not the chunk
    d.tick(grasp, YAW_1 - 2.0, 0.0301, -YAW_1 + 2.0)
    assert d.tick(grasp, YAW_1 - math.pi, 0.0301, -YAW_1 + math.pi) == OPEN
    _release(d, grasp, YAW_1 - math.pi, 0.0301, -YAW_1 + math.pi)
    assert d.tick(grasp, YAW_1 - math.pi, 0.05, 0.0, dt=0.3) == RETREAT
    assert d.s[6] == 0


def test_the_chunk_that_completes_a_target_turns_it_all():
    """Within the 2-degree yaw tolerance but 1.5 degrees short of a target
    number of turns, the turn goes on; 0.2 degrees short, it ends."""
    d = Driver(ScrewPolicy(target_turns=0.5))
    grasp = _to_turn(d)
    short = YAW_1 - math.pi + math.radians(1.5)
    assert d.tick(grasp, short, 0.0301, -short) == TURN
    nearly = YAW_1 - math.pi + math.radians(0.2)
    assert d.tick(grasp, nearly, 0.0301, -nearly) == OPEN


def test_the_last_chunk_aims_past_its_end_other_chunks_do_not():
    d = Driver(ScrewPolicy(target_turns=0.5))
    grasp = _to_turn(d)
    a = d.action(grasp, YAW_1)
    assert a[5] == pytest.approx(-math.pi - math.radians(2))     # half a turn and 2 degrees
    d = Driver(ScrewPolicy())
    grasp = _to_turn(d)
    assert d.action(grasp, YAW_1)[5] == pytest.approx(-CHUNK)      # a chunk, no lead


def test_short_of_the_target_after_the_release_regrasps_for_the_rest():
    """The hand turned the whole half turn, but while the controller let go
    of the lead the nut turned back 1.5 degrees with it: regrasp, not retreat."""
    d = Driver(ScrewPolicy(target_turns=0.5))
    grasp = _to_turn(d)
    done = YAW_1 - math.pi
    assert d.tick(grasp, done, 0.0301, -done) == OPEN
    back = done + math.radians(1.5)
    _release(d, grasp, back, 0.0301, -back)
    assert d.tick(grasp, back, 0.05, 0.0, dt=0.3) == TURN_BACK


def test_closing_past_the_nut_reapproaches():
    d = Driver(ScrewPolicy())
    grasp = np.array([0.5, 0.0, GRASP_Z])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(grasp + [0, 0, 0.03], YAW_1, 0.05, -YAW_1)
    d.tick(grasp, YAW_1, 0.05, -YAW_1)
    assert d.tick(grasp, YAW_1, 0.004, -YAW_1, dt=0.35) == OPEN
    assert d.tick(grasp, YAW_1, 0.05, -YAW_1, dt=0.3) == APPROACH
    assert d.s[6] == 0


def test_in_a_simulator():
    policy = ScrewPolicy()
    context = policy.CreateDefaultContext()
    policy.GetInputPort("X_WC").FixValue(context, X_WC([0.4, 0.1, 0.2], 0.0))
    policy.GetInputPort("nut_estimate").FixValue(context, NUT)
    policy.GetInputPort("finger_width").FixValue(context, [0.05])
    policy.GetInputPort("q7").FixValue(context, [0.0])
    assert policy.phase(context) == INIT
    np.testing.assert_array_equal(policy.GetOutputPort("action").Eval(context), np.zeros(6))
    Simulator(policy, context).AdvanceTo(0.01)
    assert policy.phase(context) == APPROACH
    np.testing.assert_allclose(policy.GetOutputPort("action").Eval(context)[5], YAW_1)
    assert policy.GetOutputPort("done").Eval(context)[0] == 0.0
    np.testing.assert_array_equal(policy.GetOutputPort("counts").Eval(context), [0, 0, 0])
    # The cached action follows its inputs (the prerequisites are declared).
    policy.GetInputPort("X_WC").FixValue(context, X_WC([0.45, 0.1, 0.2], 0.0))
    np.testing.assert_allclose(policy.GetOutputPort("action").Eval(context)[0], 0.05)
    policy.Reset(context)
    assert policy.phase(context) == INIT


@pytest.mark.parametrize("kwargs, words", [
    (dict(open_width=0.035), "open_width"),
    (dict(turn_chunk=math.radians(300)), "turn_chunk"),
    (dict(target_turns=0.0), "target_turns"),
    (dict(pitch=-0.001), "pitch"),
    (dict(release_time=-0.1), "release_time"),
    (dict(straddle_width=0.022), "straddle_width"),
])
def test_bad_arguments(kwargs, words):
    with pytest.raises(ValueError, match=words):
        ScrewPolicy(**kwargs)


def test_phases_are_distinct():
    assert len({INIT, APPROACH, DESCEND, CLOSE, TURN, OPEN, TURN_BACK, RETREAT, DONE}) == 9


def test_a_stalled_turn_near_the_seat_ends_it():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 0.5
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    # 10 degrees done, then 1 degree in the next 1.2 s (< 2 degrees a second).
    assert d.tick(grasp, YAW_1 - math.radians(10), 0.0301, -YAW_1) == TURN
    assert d.tick(grasp, YAW_1 - math.radians(10.5), 0.0301, -YAW_1, dt=0.6) == TURN
    assert d.tick(grasp, YAW_1 - math.radians(11), 0.0301, -YAW_1, dt=0.6) == OPEN
    np.testing.assert_allclose(d.s[5], math.radians(11))
    assert d.s[7] == 0                                       # the seat, not a slip
    _release(d, grasp, YAW_1 - math.radians(11), 0.0301, -YAW_1)
    assert d.tick(grasp, YAW_1, 0.05, 0.0, dt=0.3) == RETREAT


def test_each_grasp_measures_the_nut_yaw_modulo_60_degrees():
    d = Driver(ScrewPolicy())
    grasp = np.array([0.5, 0.0, GRASP_Z])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(grasp + [0, 0, 0.03], YAW_1, 0.05, -YAW_1)
    d.tick(grasp, YAW_1, 0.05, -YAW_1)
    assert int(d.s[0]) == CLOSE
    # Closing cammed the hand 0.1 rad on (the estimate was 0.1 rad off): the
    # pads are on the flats, so the nut's yaw is YAW_1 + 0.1 - 30 deg = 0.2 mod 60 deg.
    assert d.tick(grasp, YAW_1 + 0.1, 0.0301, -YAW_1 - 0.1, dt=0.35) == TURN
    np.testing.assert_allclose(d.policy.nut_yaw(d.s, NUT), 0.2, atol=1e-12)
    np.testing.assert_allclose(d.s[3], YAW_1 + 0.1 - CHUNK)


def test_closing_on_the_corners_regrasps_30_degrees_on():
    d = Driver(ScrewPolicy())
    grasp = np.array([0.5, 0.0, GRASP_Z])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(grasp + [0, 0, 0.03], YAW_1, 0.05, -YAW_1)
    d.tick(grasp, YAW_1, 0.05, -YAW_1)
    assert d.tick(grasp, YAW_1, 0.0346, -YAW_1, dt=1.0) == CLOSE       # across corners
    assert d.tick(grasp, YAW_1, 0.0346, -YAW_1, dt=2.1) == OPEN        # 3.1 s > 3 s
    assert d.tick(grasp, YAW_1, 0.05, -YAW_1, dt=0.3) == TURN_BACK
    # Nut yaw now 0.1 + 30 deg: grasp yaws 0.1 + 60 deg + k 60 deg; the lowest
    # q7 at or above -2.7973 from q7 = -2.718 at YAW_1 is joint 7 +30 deg (yaw -30 deg).
    np.testing.assert_allclose(d.s[3], YAW_1 - math.pi / 6)
    assert d.s[6] == 1


def test_a_second_slip_in_a_row_is_the_seat():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 2.0                              # 2 turns up by the estimate
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    assert d.tick(grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3) == OPEN
    _release(d, grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3)
    assert d.tick(grasp, YAW_1 - 0.3, 0.05, -YAW_1 + 0.3, dt=0.3) == TURN_BACK
    target = d.s[3]
    assert d.tick(grasp, target, 0.05, -target) == CLOSE
    assert d.tick(grasp, target, 0.0301, -target, dt=0.35) == TURN
    assert d.tick(grasp, target - 0.05, 0.0346, -target + 0.05) == OPEN
    assert d.s[7] == 1                                         # the first one was a slip
    _release(d, grasp, target - 0.05, 0.0346, -target + 0.05)
    assert d.tick(grasp, target - 0.05, 0.05, 0.0, dt=0.3) == RETREAT


def test_closing_on_the_corners_right_after_a_slip_is_the_seat():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 2.0
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    assert d.tick(grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3) == OPEN      # a slip
    _release(d, grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3)
    assert d.tick(grasp, YAW_1 - 0.3, 0.05, -YAW_1 + 0.3, dt=0.3) == TURN_BACK
    target = d.s[3]
    assert d.tick(grasp, target, 0.05, -target) == CLOSE
    assert d.tick(grasp, target, 0.0346, -target, dt=3.1) == OPEN
    assert d.tick(grasp, target, 0.05, -target, dt=0.3) == RETREAT


def test_release_holds_the_measured_pose_before_opening_and_counts_its_turn():
    # After a turn the pads stay closed while the controller lets go of the
    # turn's lead: the action holds wherever the hand is (no yaw back, which
    # would loosen the nut), and the yaw it still turns, gripping, is counted.
    d = Driver(ScrewPolicy())
    grasp = _to_turn(d)
    assert d.tick(grasp, YAW_1 - 2.0, 0.0301, -YAW_1 + 2.0) == TURN
    assert d.tick(grasp, YAW_1 - CHUNK, 0.0301, -YAW_1 + CHUNK) == OPEN
    on = YAW_1 - CHUNK - 0.2                                   # the plan turned it on
    assert d.tick(grasp + [0, 0, -0.0005], on, 0.0301, -on, dt=0.1) == OPEN
    assert _gripper(d) == [0.0, 40.0]
    np.testing.assert_allclose(d.action(grasp + [0, 0, -0.0005], on), np.zeros(6), atol=1e-12)
    _release(d, grasp + [0, 0, -0.0005], on, 0.0301, -on)
    np.testing.assert_allclose(d.s[5], CHUNK + 0.2)
    # Opening holds that pose too.
    assert d.tick(grasp + [0, 0, -0.0005], on, 0.04, -on, dt=0.3) == OPEN
    np.testing.assert_allclose(d.action(grasp + [0, 0, -0.0005], on), np.zeros(6), atol=1e-12)


def test_retreat_is_straight_up_and_ends_lifted_or_on_its_timeout():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 0.5
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    assert d.tick(grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3) == OPEN      # the seat
    _release(d, grasp, YAW_1 - 0.3, 0.0346, -YAW_1 + 0.3)
    assert d.tick(grasp, YAW_1 - 0.3, 0.05, -YAW_1 + 0.3, dt=0.3) == RETREAT
    # Up 30 mm, no yaw, no sideways motion.
    np.testing.assert_allclose(d.action(grasp, YAW_1 - 0.3), [0, 0, 0.03, 0, 0, 0], atol=1e-12)
    # 20 mm up: not yet; 26 mm of 30 (within 5 mm), 3 mm aside: done.
    assert d.tick(grasp + [0.003, 0, 0.020], YAW_1 - 0.25, 0.05, 0.0) == RETREAT
    d2 = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    d2.s, d2.t = d.s.copy(), d.t
    assert d2.tick(grasp + [0.003, 0, 0.026], YAW_1 - 0.25, 0.05, 0.0) == DONE
    # Stuck 1 mm up: done after retreat_timeout (3 s) all the same.
    assert d.tick(grasp + [0, 0, 0.001], YAW_1 - 0.3, 0.05, 0.0, dt=2.9) == RETREAT
    assert d.tick(grasp + [0, 0, 0.001], YAW_1 - 0.3, 0.05, 0.0, dt=0.2) == DONE


def test_pads_straddling_corners_measure_the_nut_yaw_and_turn():
    # Each pad's contact points can take a corner between them (closing axis on
    # a corner, about 26 mm apart): that is a grasp too, and the nut's yaw is
    # then the hand's (modulo 60 degrees), not the hand's less 30 degrees.
    d = Driver(ScrewPolicy())
    grasp = np.array([0.5, 0.0, GRASP_Z])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(grasp + [0, 0, 0.03], YAW_1, 0.05, -YAW_1)
    d.tick(grasp, YAW_1, 0.05, -YAW_1)
    assert d.tick(grasp, YAW_1 + 0.1, 0.026, -YAW_1 - 0.1, dt=0.35) == TURN
    # YAW_1 + 0.1 = 0.1 + 30 deg + 120 deg + 0.1: modulo 60 deg, 0.2 + 30 deg.
    np.testing.assert_allclose(math.remainder(d.policy.nut_yaw(d.s, NUT) - 0.2 - math.pi / 6,
                                              math.pi / 3), 0.0, atol=1e-12)


def test_the_follow_down_stops_at_the_seat():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 0.1                              # 0.1 turn above the seat
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    # Half a turn of wrist (the pads slipping at the seat): the target stays at
    # the seat's grasp height, 0.25 mm down, not 1.25 mm.
    d.tick(grasp, YAW_1 - math.pi, 0.0301, -YAW_1 + math.pi)
    np.testing.assert_allclose(d.action(grasp, YAW_1 - math.pi)[2], -0.00025, atol=1e-12)


def test_a_regrasp_aims_only_as_far_back_as_the_rest_needs():
    # From yaw 0, q7 0: the lowest grasp is YAW_1 at q7 = -YAW_1 = -2.7180. With
    # 2.0 rad still needed below Q7_HIGH = 2.7973, the highest grasp that leaves
    # it is floor((2.7973 - 2.0 + 2.7180) / (pi/3)) = 3 sixths higher:
    # q7 = -2.7180 + pi = 0.4236 (0.4236 + 2.0 = 2.42 <= 2.7973; one more sixth, 3.47, is not).
    yaw, q7 = choose_grasp_yaw(0.1, 0.0, 0.0, Q7_LOW, needed=2.0, q7_high=Q7_HIGH)
    assert yaw == pytest.approx(YAW_1 - math.pi) and q7 == pytest.approx(-YAW_1 + math.pi)
    # More than the range needs: the lowest, as without a need.
    assert choose_grasp_yaw(0.1, 0.0, 0.0, Q7_LOW, needed=6.0, q7_high=Q7_HIGH)[0] == \
        pytest.approx(YAW_1)
    # 2.5 rad needed: floor((2.7973 - 2.5 + 2.7180) / (pi/3)) = 2 sixths up; with
    # joint 7 making 0.8 of the yaw it needs 2.0 rad of joint 7: 3 sixths up, as above.
    assert choose_grasp_yaw(0.1, 0.0, 0.0, Q7_LOW, needed=2.5, q7_high=Q7_HIGH)[0] == \
        pytest.approx(YAW_1 - 2 * math.pi / 3)
    yaw, q7 = choose_grasp_yaw(0.1, 0.0, 0.0, Q7_LOW, needed=2.5, q7_high=Q7_HIGH, share=0.8)
    assert yaw == pytest.approx(YAW_1 - math.pi) and q7 == pytest.approx(-YAW_1 + math.pi)
    # The policy aims its first grasp so: 0.6 turn to the seat and a 0.35 rad
    # margin need 4.1199 rad: floor((2.7973 - 4.1199 + 2.7180) / (pi/3)) = 1 sixth up.
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 0.6
    d = Driver(ScrewPolicy(seat_top_z=0.021, aim_margin=0.35), nut)
    assert d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0) == APPROACH
    np.testing.assert_allclose(d.s[3], YAW_1 - math.pi / 3)


def test_near_the_seat_a_step_turns_at_most_the_seat_step():
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 0.5                       # half a turn (pi) above the seat
    d = Driver(ScrewPolicy(seat_top_z=0.021, seat_zone=0.45, seat_step=math.pi / 60), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    # pi left, outside the 0.45 rad zone: the step ends at the zone's edge,
    # pi - 0.45 rad on (short of the 240-degree chunk's end).
    np.testing.assert_allclose(d.action(grasp, YAW_1)[5], -(math.pi - 0.45), atol=1e-12)
    d.tick(grasp, YAW_1 - 1.5, 0.0301, -YAW_1 + 1.5)
    d.tick(grasp, YAW_1 - (math.pi - 0.3), 0.0301, -YAW_1 + math.pi - 0.3)
    # 0.3 rad left: inside the zone, one step turns 3 degrees at most.
    a = d.action(grasp, YAW_1 - (math.pi - 0.3))
    np.testing.assert_allclose(a[5], -math.pi / 60, atol=1e-12)


def test_a_grasp_touches_the_flats_before_the_squeeze():
    # touch_time 0.05 s, touch_gap 1 mm: CLOSE entered at t0 commands 30 - 1 =
    # 29 mm at the grasp force (40 N) up to t0 + 0.05 s, then 0 (the squeeze);
    # the turn keeps squeezing; the close time still counts from t0.
    d = Driver(ScrewPolicy(touch_time=0.05, touch_gap=0.001))
    above, grasp = np.array([0.5, 0.0, GRASP_Z + 0.03]), np.array([0.5, 0.0, GRASP_Z])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(above, YAW_1, 0.05, -YAW_1)
    assert d.tick(grasp, YAW_1, 0.05, -YAW_1) == CLOSE
    t0 = d.t
    for dt, width in ((0.0, 0.029), (0.049, 0.029), (0.05, 0.0), (0.2, 0.0)):
        np.testing.assert_allclose(gripper_at(d.policy, d.s, t0 + dt), [width, 40.0], atol=1e-12)
    assert d.tick(grasp, YAW_1, 0.0301, -YAW_1, dt=0.29) == CLOSE         # 0.29 s < close_time
    assert d.tick(grasp, YAW_1, 0.0301, -YAW_1, dt=0.011) == TURN
    assert gripper_at(d.policy, d.s, d.t) == [0.0, 40.0]


def test_without_touch_the_squeeze_starts_at_once():
    d = Driver(ScrewPolicy(touch_time=0.0))
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(np.array([0.5, 0.0, GRASP_Z + 0.03]), YAW_1, 0.05, -YAW_1)
    assert d.tick(np.array([0.5, 0.0, GRASP_Z]), YAW_1, 0.05, -YAW_1) == CLOSE
    assert gripper_at(d.policy, d.s, d.t) == [0.0, 40.0]


def test_the_shipped_tuning_touches_within_the_close_time():
    from systems.screw.screw_policy import ScrewTuning
    t = ScrewTuning()
    assert 0 < t.touch_time < t.close_time and 0 < t.touch_gap < 0.002


@pytest.mark.parametrize("kwargs, words", [
    (dict(touch_time=0.3), "below close_time"),        # HAND's close_time is 0.3 s
    (dict(touch_time=-0.01), "touch_time"),
    (dict(touch_gap=0.0), "touch_gap"),
    (dict(touch_gap=0.03), "touch_gap"),                # the whole 30 mm across flats
])
def test_touch_settings_are_checked(kwargs, words):
    with pytest.raises(ValueError, match=words):
        ScrewPolicy(**kwargs)


# -- the seat detector (issue 23) ----------------------------------------------------
# The thread's friction holds the torque the nut needs while it runs at the
# scene's running torque (0.3 N m); seated, the hard stop takes what the pads
# give. The shipped seat_torque, 0.6 N m, lies between. A hand-built thread
# state: the nut a whole turn above its seat by the estimates (outside the
# seat window's "a slip here is the seat" and the seat zone), so that only the
# torque can tell the seat.
SEAT_TORQUE = 0.6


def _one_turn_up(seat_torque=SEAT_TORQUE):
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 1.5                       # 1.5 turns above the seat
    d = Driver(ScrewPolicy(seat_top_z=0.021, seat_torque=seat_torque), nut)
    return d, _to_turn(d, grasp_z=nut[2] - 0.00725)


def test_the_running_torque_keeps_turning_and_the_seat_torque_ends_the_turn():
    d, grasp = _one_turn_up()
    yaw = YAW_1 - 0.2
    # The running thread: 0.3 N m, and just under the threshold: still turning.
    assert d.tick(grasp, yaw, 0.0301, -yaw, torque=0.3) == TURN
    assert d.tick(grasp, yaw - 0.01, 0.0301, -yaw + 0.01, torque=0.599) == TURN
    # A torque the other way (the hand pushed back) is no seat either.
    assert d.tick(grasp, yaw - 0.02, 0.0301, -yaw + 0.02, torque=-0.9) == TURN
    # The hard stop: 0.91 N m (seed 0's first seated tick). The turn ends where
    # the wrist is, 0.22 rad turned, counted as a turn, not a slip.
    assert d.tick(grasp, yaw - 0.02, 0.0301, -yaw + 0.02, torque=0.91) == OPEN
    np.testing.assert_allclose(d.s[5], 0.22, atol=1e-12)
    assert d.s[7] == 0 and d.s[15] == 0
    # Released and opened: the retreat, although the estimates put the seat a
    # turn and a quarter below (a slip there would be regrasped).
    _release(d, grasp, yaw - 0.02, 0.0301, -yaw + 0.02)
    assert d.tick(grasp, yaw - 0.02, 0.05, 0.0, dt=0.3) == RETREAT


def test_a_high_torque_outside_the_turn_is_not_the_seat():
    # The squeeze presses on the nut before the turn (0.43 N m measured in a
    # CLOSE of seed 0); in CLOSE even 1 N m is not read: the grasp goes on to TURN.
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 1.5
    d = Driver(ScrewPolicy(seat_top_z=0.021, seat_torque=SEAT_TORQUE), nut)
    grasp = np.array([0.5, 0.0, nut[2] - 0.00725])
    d.tick([0.4, 0.1, 0.2], 0.0, 0.05, 0.0)
    d.tick(grasp + [0, 0, 0.03], YAW_1, 0.05, -YAW_1)
    assert d.tick(grasp, YAW_1, 0.05, -YAW_1, torque=1.0) == CLOSE
    assert d.tick(grasp, YAW_1, 0.0301, -YAW_1, dt=0.35, torque=1.0) == TURN


def test_without_the_detector_the_torque_is_ignored():
    d, grasp = _one_turn_up(seat_torque=None)
    assert d.tick(grasp, YAW_1 - 0.2, 0.0301, -YAW_1 + 0.2, torque=5.0) == TURN
    assert not d.policy.seat_felt(5.0)


def test_toward_a_target_the_felt_seat_retreats_instead_of_turning_the_rest():
    # A target of 1.5 turns beyond where the nut seats: short of the target after
    # the release, a gripped turn would regrasp and turn the rest; a felt seat
    # cannot be turned further: retreat.
    d = Driver(ScrewPolicy(target_turns=1.5, seat_torque=SEAT_TORQUE))
    grasp = _to_turn(d)
    assert d.tick(grasp, YAW_1 - 0.5, 0.0301, -YAW_1 + 0.5, torque=1.2) == OPEN
    _release(d, grasp, YAW_1 - 0.5, 0.0301, -YAW_1 + 0.5)
    assert d.tick(grasp, YAW_1 - 0.5, 0.05, 0.0, dt=0.3) == RETREAT


def test_the_seat_torque_is_read_from_the_wrench_port_in_a_simulator():
    policy = ScrewPolicy(seat_top_z=0.021, seat_torque=SEAT_TORQUE)
    d, grasp = _one_turn_up()
    context = policy.CreateDefaultContext()
    context.SetDiscreteState(d.s)
    context.SetTime(d.t)
    policy.GetInputPort("X_WC").FixValue(context, X_WC(grasp, YAW_1 - 0.2))
    policy.GetInputPort("nut_estimate").FixValue(context, d.nut)
    policy.GetInputPort("finger_width").FixValue(context, [0.0301])
    policy.GetInputPort("q7").FixValue(context, [-YAW_1 + 0.2])
    wrench = np.zeros(6)
    wrench[2] = 0.3                         # about z_W: the running thread
    wrench[5] = 5.0                         # a force along z_W is no torque
    port = policy.GetInputPort("F_C_W")
    port.FixValue(context, wrench)
    simulator = Simulator(policy, context)
    simulator.AdvanceTo(d.t + 0.0105)
    assert policy.phase(context) == TURN
    wrench[2] = 0.9
    port.FixValue(context, wrench)
    simulator.AdvanceTo(d.t + 0.0205)
    assert policy.phase(context) == OPEN


@pytest.mark.parametrize("value", [0.0, -0.5, math.inf, math.nan])
def test_seat_torque_is_checked(value):
    with pytest.raises(ValueError, match="seat_torque"):
        ScrewPolicy(seat_torque=value)


# -- joint 7's stop (issue 23) ----------------------------------------------------------
def test_a_turning_step_stops_joint7_short_of_its_limit():
    # The shipped q7 share (0.82) and chunk (5.5 rad), the stop margin 0.05:
    # a grasp at q7 = -1.0 plans min(5.5, (2.7973 + 1.0) / 0.82) = 4.6309 rad.
    # Joint 7 in fact makes 0.9 of the yaw: at the planned end it would stand at
    # -1.0 + 0.9 x 4.6309 = 3.168 rad, past its 2.8973 limit.
    d = Driver(ScrewPolicy(q7_share=0.82, turn_chunk=5.5, q7_stop_margin=0.05))
    grasp = _to_turn(d, q7=-1.0)
    chunk = (2.7973 + 1.0) / 0.82
    np.testing.assert_allclose(d.s[3], YAW_1 - chunk, atol=1e-9)
    # 0.1 rad turned (below SHARE_MIN_TURN, 0.2): the planned share, 0.82; the
    # cap (2.8473 + 0.91) / 0.82 = 4.582 rad is beyond the chunk's rest (4.5309).
    assert d.tick(grasp, YAW_1 - 0.1, 0.0301, -0.91) == TURN
    np.testing.assert_allclose(d.action(grasp, YAW_1 - 0.1)[5], -(chunk - 0.1), atol=1e-9)
    np.testing.assert_allclose(
        d.policy.action(d.s, X_WC(grasp, YAW_1 - 0.1), NUT, -0.91)[5], -(chunk - 0.1), atol=1e-9)
    # 3.0 rad turned, q7 = -1.0 + 0.9 x 3.0 = 1.7: the measured share 0.9 caps the
    # step at (2.8473 - 1.7) / 0.9 = 1.2748 rad (joint 7 then at 2.8473), short of
    # the chunk's rest, 1.6309 rad.
    assert d.tick(grasp, YAW_1 - 3.0, 0.0301, 1.7) == TURN
    np.testing.assert_allclose(d.policy.share_now(d.s, YAW_1 - 3.0, 1.7), 0.9, atol=1e-12)
    np.testing.assert_allclose(d.policy.action(d.s, X_WC(grasp, YAW_1 - 3.0), NUT, 1.7)[5],
                               -(2.8473 - 1.7) / 0.9, atol=1e-9)
    # Past the stop: no yaw at all (the budget, 2.7973, ends the turn anyway).
    np.testing.assert_allclose(d.policy.action(d.s, X_WC(grasp, YAW_1 - 3.0), NUT, 2.86)[5],
                               0.0, atol=1e-12)
    # A joint 7 making less than the planned share is capped at that share:
    # q7 = -1.0 + 0.5 x 3.0 = 0.5, the cap (2.8473 - 0.5) / 0.82 = 2.8626 > 1.6309.
    np.testing.assert_allclose(d.policy.share_now(d.s, YAW_1 - 3.0, 0.5), 0.82, atol=1e-12)
    # ... and one making more than all of the yaw (joint 1 turning against it) at 1:
    # q7 = -1.0 + 1.2 x 3.0 = 2.6 gives a share of 1.0, not 1.2.
    np.testing.assert_allclose(d.policy.share_now(d.s, YAW_1 - 3.0, 2.6), 1.0, atol=1e-12)
    np.testing.assert_allclose(d.policy.action(d.s, X_WC(grasp, YAW_1 - 3.0), NUT, 0.5)[5],
                               -(chunk - 3.0), atol=1e-9)
    # Without q7 (outside the diagram) the action is the chunk's.
    np.testing.assert_allclose(d.action(grasp, YAW_1 - 3.0)[5], -(chunk - 3.0), atol=1e-9)


def test_the_stop_caps_only_the_turn():
    # Turning back (counter-clockwise) lowers q7: no cap there, even with q7 at the stop.
    nut = NUT.copy()
    nut[2] = 0.021 + 0.0025 * 2.0                  # 2 turns up: a slip is regrasped
    d = Driver(ScrewPolicy(seat_top_z=0.021), nut)
    grasp = _to_turn(d, grasp_z=nut[2] - 0.00725)
    assert d.tick(grasp, YAW_1 - 0.3, 0.0346, 2.86) == OPEN            # cammed open
    _release(d, grasp, YAW_1 - 0.3, 0.0346, 2.86)
    assert d.tick(grasp, YAW_1 - 0.3, 0.05, 2.86, dt=0.3) == TURN_BACK
    a = d.policy.action(d.s, X_WC(grasp, YAW_1 - 0.3), nut, 2.86)
    np.testing.assert_allclose(a[5], d.s[3] - (YAW_1 - 0.3), atol=1e-12)
    assert a[5] > 0


def test_the_action_follows_q7_in_a_context():
    policy = ScrewPolicy()
    d = Driver(policy)
    grasp = _to_turn(d)
    context = _context(d)
    policy.GetInputPort("X_WC").FixValue(context, X_WC(grasp, YAW_1))
    policy.GetInputPort("nut_estimate").FixValue(context, NUT)
    policy.GetInputPort("q7").FixValue(context, [2.5473])
    np.testing.assert_allclose(policy.GetOutputPort("action").Eval(context)[5], -0.3,
                               atol=1e-12)
    policy.GetInputPort("q7").FixValue(context, [2.6473])   # the cache follows q7
    np.testing.assert_allclose(policy.GetOutputPort("action").Eval(context)[5], -0.2,
                               atol=1e-12)


@pytest.mark.parametrize("value", [0.0, 0.1, 0.2])           # HAND's q7_margin is 0.1
def test_q7_stop_margin_is_checked(value):
    with pytest.raises(ValueError, match="q7_stop_margin"):
        ScrewPolicy(q7_stop_margin=value)
