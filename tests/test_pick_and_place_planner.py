"""The pick-and-place moves' timing from the arm's predicted joint speeds
(systems.pick_and_place.joint_speed_planner) and the sub-stepper's move_time
input that carries it, checked against what can be derived by hand."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from diagrams.pick_and_place import PickAndPlaceConfig
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from models.panda import ARM_VELOCITY_LIMITS
from systems.control.cartesian_impedance_controller import rotation_vector
from systems.control.trajectory_substepper import TrajectorySubstepper
from systems.pick_and_place.joint_speed_planner import (JointSpeedPlanner, joint_rates_along,
                                                        peak_joint_speeds)

CONFIG = PickAndPlaceConfig()
PLANT = MakeControllerPlant(CONFIG.scenario, MakeStation(CONFIG.scenario).scene)
FRAME_C = PLANT.GetFrameByName(TOOL_FRAME)
Q0 = np.asarray(CONFIG.scenario.robot.q0, float)
# Another posture, the arm turned and reaching out (within the joint limits).
Q1 = np.array([0.6, 0.1, -0.3, -1.9, 0.2, 2.0, -0.4])


def _pose(q, frame):
    context = PLANT.CreateDefaultContext()
    PLANT.SetPositions(context, q)
    return frame.CalcPoseInWorld(context)


@pytest.mark.parametrize("q", [Q0, Q1], ids=["home", "turned"])
def test_the_predicted_joint_rates_make_the_move_with_the_least_norm(q):
    """Along the path, dq/ds reproduces the move (J dq/ds = V, Drake's
    Jacobian at each point of the returned path) and has no component along
    the arm's self-motion (the null space of J, from numpy's SVD): the
    pseudo-inverse's minimum-norm joint velocity. The rates are its absolute
    values, so the signed solution is recovered by fitting the path."""
    V = np.array([0.0, 0.0, 0.8, 0.12, -0.2, -0.05])
    s, path, rates = joint_rates_along(PLANT, FRAME_C, q, V, samples=32)
    context = PLANT.CreateDefaultContext()
    world = PLANT.world_frame()
    from pydrake.multibody.tree import JacobianWrtVariable
    for i in (0, 16, 31):
        PLANT.SetPositions(context, path[i])
        J = PLANT.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, FRAME_C,
                                              np.zeros(3), world, world)
        dq = (path[i + 1] - path[i]) / (s[i + 1] - s[i])       # the signed rate, midpoint
        np.testing.assert_allclose(J @ dq, V, atol=2e-2 * np.linalg.norm(V))
        n = np.linalg.svd(J)[2][-1]                            # the self-motion direction
        assert abs(n @ dq) < 2e-2 * np.linalg.norm(dq)
        np.testing.assert_allclose(np.abs(dq), rates[i], atol=0.05 * np.max(rates[i]))


def test_the_predicted_path_ends_at_the_moves_goal():
    """Integrated along dq/ds = Jbar V, the arm's forward kinematics (Drake's,
    not the planner's) put C at the straight move's goal: 0.25 m across and
    down, turned 0.6 rad about the vertical."""
    X_start = _pose(Q1, FRAME_C)
    dp = np.array([0.1, -0.2, -0.1])
    R_turn = RotationMatrix.MakeZRotation(0.6)
    _, path, _ = joint_rates_along(PLANT, FRAME_C, Q1, np.r_[0, 0, 0.6, dp], samples=32)
    X_end = _pose(path[-1], FRAME_C)
    np.testing.assert_allclose(X_end.translation(), X_start.translation() + dp, atol=2e-4)
    R_goal = R_turn @ X_start.rotation()
    assert np.linalg.norm(rotation_vector(R_goal.matrix() @ X_end.rotation().matrix().T)) < 1e-3


def test_the_ramped_profiles_peak_speed_by_hand():
    """Constant rates r: the peak is r over the cruise time, the ramps add
    time, not speed (ramp_fraction cruises at 1 / C per tick). A ramp as long
    as the move (R >= C: no cruise) peaks within its last tick, whose mean is
    v (1 + (C / pi) sin(pi / C)) / 2 (the rise v/2 (u - C/pi sin(pi u / C))
    from u = C - 1 to C). Rates rising
    linearly in s without a ramp (C ticks of 1 / C each): the last tick's, at
    its middle s = (C - 1/2) / C."""
    s = np.linspace(0, 1, 5)
    r = np.array([0.5, 1.0, 2.0, 0.0, 0.1, 0.2, 3.0])
    C, dt = 400, 0.001
    top = 0.5 * (1 + C / math.pi * math.sin(math.pi / C))
    for ramp, share in ((0, 1.0), (150, 1.0), (400, top), (1000, top)):
        np.testing.assert_allclose(peak_joint_speeds(s, np.tile(r, (5, 1)), C, ramp, dt),
                                   share * r / (C * dt), rtol=1e-9)
    linear = s[:, None] * r[None, :]
    np.testing.assert_allclose(peak_joint_speeds(s, linear, C, 0, dt),
                               r * (C - 0.5) / C / (C * dt), rtol=1e-9)


def test_a_planned_time_without_a_ramp_is_the_largest_rate_over_the_speed():
    """Without a ramp the progress is linear (1 / C per tick): joint j turns
    at |dq_j/ds| / T, so the least whole number of ticks is
    ceil(max_j max_s |dq_j/ds| / (margin v_j) / dt), or one tick less where
    the largest rate is at an end of the path (the ticks' middles stop half a
    tick short of it); nothing to move takes no time; the action is clipped as the sub-stepper clips it (0.6 m)."""
    planner = JointSpeedPlanner(PLANT, FRAME_C, velocity_limits=ARM_VELOCITY_LIMITS,
                                margin=0.9, max_translation=0.6, max_rotation=2.6,
                                ramp_ticks=0, time_step=0.001)
    action = np.array([0.0, 0.3, -0.1, 0.0, 0.0, 0.5])
    _, _, rates = joint_rates_along(PLANT, FRAME_C, Q1, planner.displacement(action))
    expected = math.ceil(np.max(rates / (0.9 * ARM_VELOCITY_LIMITS)) / 0.001) * 0.001
    assert expected - 0.001 - 1e-12 <= planner.move_time(action, Q1) <= expected + 1e-12
    assert planner.move_time(np.zeros(6), Q1) == 0.0
    np.testing.assert_allclose(planner.displacement([0, 0.9, -0.3, 0, 0, 0.5]),
                               [0, 0, 0.5, 0, 0.6 * 0.9 / math.hypot(0.9, 0.3),
                                -0.6 * 0.3 / math.hypot(0.9, 0.3)], atol=1e-12)


def test_the_planned_time_is_the_least_that_keeps_every_joint_within_the_margin():
    """A transport-like move from a reaching posture (0.3 m across, down, a
    turn): at the planned time the predicted peak of each joint is within its
    share of the datasheet, one tick less exceeds it for some joint."""
    planner = JointSpeedPlanner(PLANT, FRAME_C, velocity_limits=ARM_VELOCITY_LIMITS, margin=0.9,
                                max_translation=0.6, max_rotation=2.6, ramp_ticks=150,
                                time_step=0.001)
    action = [-0.1, 0.28, -0.05, 0, 0, 0.7]
    T = planner.move_time(action, Q1)
    s, _, rates = joint_rates_along(PLANT, FRAME_C, Q1, planner.displacement(action))
    ticks = round(T / 0.001)
    assert np.all(peak_joint_speeds(s, rates, ticks, 150, 0.001) <= 0.9 * ARM_VELOCITY_LIMITS)
    assert np.any(peak_joint_speeds(s, rates, ticks - 1, 150, 0.001) > 0.9 * ARM_VELOCITY_LIMITS)


def _substepper_plan_ticks(move_time):
    """Sub-set-points of the plan a 10 mm step starts at 10 per mm (1 ms each)."""
    sub = TrajectorySubstepper(substeps_per_mm=10.0, max_translation=0.05, max_rotation=1.0)
    context = sub.CreateDefaultContext()
    sub.GetInputPort("action").FixValue(context, [0.01, 0, 0, 0, 0, 0])
    sub.GetInputPort("X_WC").FixValue(context, RigidTransform())
    if move_time is not None:
        sub.GetInputPort("move_time").FixValue(context, [move_time])
    sub.Hold(context, RigidTransform())
    Simulator(sub, context).AdvanceTo(0.0005)        # the first tick starts the plan
    return sub.plan(context).n


def test_the_substepper_cruises_at_least_the_move_time():
    """10 mm at 10 per mm: 100 sub-set-points; a move time of 0.5 s at 1 ms
    each makes it 500; one shorter than the rate's 0.1 s leaves 100, and so
    does an unconnected input."""
    assert _substepper_plan_ticks(None) == 100
    assert _substepper_plan_ticks(0.5) == 500
    assert _substepper_plan_ticks(0.05) == 100
    assert _substepper_plan_ticks(0.1004) == 101     # whole sub-set-points, rounded up


def test_the_margin_is_a_share():
    import dataclasses
    for bad in (0.0, 1.2):
        with pytest.raises(ValueError, match="joint_speed_margin"):
            dataclasses.replace(PickAndPlaceConfig(), joint_speed_margin=bad).validate()


def _planner(**changes):
    kwargs = dict(velocity_limits=ARM_VELOCITY_LIMITS, margin=0.9, max_translation=0.6,
                  max_rotation=2.6, ramp_ticks=150, time_step=0.001)
    kwargs.update(changes)
    return JointSpeedPlanner(PLANT, FRAME_C, **kwargs)


@pytest.mark.parametrize("changes", [
    dict(margin=0.0), dict(margin=-0.1), dict(margin=1.0001),
    dict(velocity_limits=np.ones(6)), dict(velocity_limits=np.r_[np.ones(6), 0.0]),
    dict(velocity_limits=np.r_[np.ones(6), -1.0]), dict(samples=0), dict(ramp_ticks=-1),
    dict(time_step=0.0), dict(time_step=-0.001)], ids=str)
def test_each_bad_argument_is_refused(changes):
    with pytest.raises(ValueError, match=r"margin in \(0, 1\], 7 positive velocity limits \(rad/s\), "
                                         r"samples >= 1, ramp_ticks >= 0, time_step > 0"):
        _planner(**changes)


def test_the_bounds_themselves_are_accepted():
    for changes in (dict(margin=1.0), dict(samples=1), dict(ramp_ticks=0), dict(margin=1e-3)):
        _planner(**changes)


def test_the_ports_carry_the_move_time_of_the_inputs():
    """Inputs action (6) and panda_state (14: q then v), output move_time (1): in a
    context, the output is move_time(action, q) of the fixed inputs (v unused), and
    follows a new action."""
    planner = _planner()
    assert (planner.GetInputPort("action").size(), planner.GetInputPort("panda_state").size(),
            planner.GetOutputPort("move_time").size()) == (6, 14, 1)
    context = planner.CreateDefaultContext()
    action = np.array([-0.1, 0.28, -0.05, 0, 0, 0.7])
    planner.GetInputPort("action").FixValue(context, action)
    planner.GetInputPort("panda_state").FixValue(context, np.r_[Q1, np.full(7, 9.0)])
    out = planner.GetOutputPort("move_time").Eval(context)[0]
    assert out == planner.move_time(action, Q1) > 0.1
    planner.GetInputPort("action").FixValue(context, np.zeros(6))
    assert planner.GetOutputPort("move_time").Eval(context)[0] == 0.0


@pytest.mark.parametrize("limits", [ARM_VELOCITY_LIMITS, np.full(7, 0.3)], ids=["datasheet", "slow"])
@pytest.mark.parametrize("ramp", [0, 150])
def test_the_planned_ticks_are_the_least_on_several_moves(limits, ramp):
    """For moves from two postures and an arm whose joints may turn only 0.3 rad/s
    (below 1 rad/s: a bound on the search that scales with the limits, not against
    them, must still hold), the planned ticks keep every joint's predicted peak
    within its share, and one tick fewer does not."""
    planner = _planner(velocity_limits=limits, ramp_ticks=ramp)
    speed = 0.9 * np.asarray(limits)
    for q, action in ((Q0, [0.1, -0.2, 0.15, 0, 0, 0.3]), (Q1, [-0.1, 0.28, -0.05, 0, 0, 0.7]),
                      (Q1, [0.0, 0.0, 0.05, 0, 0, -1.2]), (Q0, [0.3, 0.1, -0.2, 0, 0, 0])):
        ticks = round(planner.move_time(action, q) / 0.001)
        s, _, rates = joint_rates_along(PLANT, FRAME_C, q, planner.displacement(action))
        assert np.all(peak_joint_speeds(s, rates, ticks, ramp, 0.001) <= speed), (q, action)
        assert np.any(peak_joint_speeds(s, rates, ticks - 1, ramp, 0.001) > speed), (q, action)


def test_the_path_is_integrated_in_samples_midpoint_steps():
    """The default is 16 steps (the docstring's); a coarser integration (2 steps) of
    a turning move predicts other rates, so another time."""
    action = [0.0, 0.0, 0.05, 0, 0, -1.2]
    s, _, rates = joint_rates_along(PLANT, FRAME_C, Q1, _planner().displacement(action))
    assert len(s) == 17
    coarse, fine = _planner(samples=2), _planner(samples=16)
    assert _planner().move_time(action, Q1) == fine.move_time(action, Q1)
    assert coarse.move_time(action, Q1) != fine.move_time(action, Q1)


# -- the set-point's acceleration (issue 23: docs/hardware.md, "The rate limit") --

def test_the_least_ramped_ticks_at_the_acceleration_bound_by_hand():
    """A cosine-ramped move of length L in C cruise ticks peaks at
    pi / 2 x (L / (C dt)) / (r dt), r = min(R, C). The regrip's 45 mm descent
    with 150-tick ramps at 13 m/s^2 (the Panda's datasheet): shorter than its
    ramp, it peaks at pi L / (2 C^2 dt^2): 12.91 m/s^2 in 74 ticks, 13.26 in
    73, so 74. A 0.3 m move peaks at pi L / (2 C R dt^2) once C >= R: 12.98
    in 242 ticks, 13.04 in 241. A 0.3 rad turn at 25 rad/s^2: 24.9 rad/s^2 in
    138 ticks, 25.3 in 137. Nothing to move, or no ramp: no bound (0)."""
    from systems.pick_and_place.joint_speed_planner import least_ramped_ticks
    dt = 0.001

    def peak(L, C, R=150):
        return 0.5 * math.pi * (L / (C * dt)) / (min(R, C) * dt)
    assert peak(0.045, 74) <= 13.0 < peak(0.045, 73)
    assert least_ramped_ticks(0.045, 13.0, 150, dt) == 74
    assert peak(0.3, 242) <= 13.0 < peak(0.3, 241)
    assert least_ramped_ticks(0.3, 13.0, 150, dt) == 242
    assert peak(0.3, 138) <= 25.0 < peak(0.3, 137)
    assert least_ramped_ticks(0.3, 25.0, 150, dt) == 138
    # A hair of a move still takes one tick; nothing or no ramp takes none.
    assert least_ramped_ticks(1e-9, 13.0, 150, dt) == 1
    assert least_ramped_ticks(0.0, 13.0, 150, dt) == 0
    assert least_ramped_ticks(0.045, 13.0, 0, dt) == 0


def _setpoint_peak_acceleration(planner, action, q):
    """The sub-stepper's set-point for ``action`` from C at q, cruising at
    least the planner's move_time (its rates 1.5 per mm, 8.5 per degree, 150-tick
    ramps as the shipped scenario): its largest second difference of p_WC
    over the plan (m/s^2), and the plan's cruise sub-set-points."""
    X_WC = _pose(q, FRAME_C)
    sub = TrajectorySubstepper(substeps_per_mm=1.5, substeps_per_degree=8.5, ramp_ticks=150,
                               max_translation=0.6, max_rotation=2.6, X_WC_initial=X_WC)
    context = sub.CreateDefaultContext()
    sub.GetInputPort("action").FixValue(context, action)
    sub.GetInputPort("X_WC").FixValue(context, X_WC)
    sub.GetInputPort("move_time").FixValue(context, [planner.move_time(action, q)])
    sub.Hold(context, X_WC)
    simulator = Simulator(sub, context)
    simulator.AdvanceTo(0.0005)                      # the first tick starts the plan
    n = sub.plan(context).n
    p = []
    for k in range(2 * n + 2):
        p.append(np.array(sub.GetOutputPort("X_WC_desired").Eval(context).translation()))
        simulator.AdvanceTo(0.0005 + 0.001 * (k + 1))
    p = np.array(p)
    return np.max(np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=1)) / 0.001 ** 2, n


def test_a_short_move_keeps_the_set_point_within_the_datasheet_acceleration():
    """The regrip's descent (45 mm straight down from home) at the shipped
    rates: 68 sub-set-points by the rate alone (45 x 1.5, rounded up), a
    ramp over its own length, whose set-point (the real sub-stepper's,
    differenced twice) peaks at pi 0.045 / (2 0.068^2) = 15.3 m/s^2, above
    the Panda's 13; with the planner's acceleration bound 74 ticks, within
    it. The joint speeds alone ask for fewer ticks than either."""
    action = np.array([0.0, 0.0, -0.045, 0.0, 0.0, 0.0])
    free = _planner()                                  # no acceleration bound
    bounded = _planner(max_acceleration=13.0, max_angular_acceleration=25.0)
    a_free, n_free = _setpoint_peak_acceleration(free, action, Q0)
    a_bounded, n_bounded = _setpoint_peak_acceleration(bounded, action, Q0)
    assert n_free == 68 and 14.5 < a_free < 15.4
    assert n_bounded == 74 and a_bounded <= 13.0
    assert free.move_time(action, Q0) < 0.068
    assert bounded.move_time(action, Q0) == pytest.approx(0.074, abs=1e-12)


def test_a_turn_is_bounded_by_the_angular_acceleration():
    """A 0.3 rad turn about the vertical in place: at 25 rad/s^2 (the
    datasheet) it cruises at least 138 ticks (by hand, above); the linear
    bound does not add to it, and a bound on one axis leaves a move along
    the other alone."""
    action = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    assert _planner(max_angular_acceleration=25.0).move_time(action, Q0) >= 0.138 - 1e-12
    only_linear = _planner(max_acceleration=13.0)
    assert only_linear.move_time(action, Q0) == _planner().move_time(action, Q0)


@pytest.mark.parametrize("changes", [dict(max_acceleration=0.0), dict(max_acceleration=-1.0),
                                     dict(max_angular_acceleration=0.0)], ids=str)
def test_a_bound_that_is_not_positive_is_refused(changes):
    with pytest.raises(ValueError, match=r"max_acceleration \(m/s\^2\) and "
                                         r"max_angular_acceleration \(rad/s\^2\) must be positive"):
        _planner(**changes)


def test_the_task_bounds_its_moves_by_the_datasheet_accelerations():
    """The pick-and-place diagram's planner takes models.panda's Cartesian
    acceleration limits (13 m/s^2, 25 rad/s^2): the 45 mm descent gets 74 ticks."""
    from diagrams.pick_and_place import MakePickAndPlace
    from models.panda import (CARTESIAN_ROTATION_ACCELERATION_LIMIT,
                              CARTESIAN_TRANSLATION_ACCELERATION_LIMIT)
    assert (CARTESIAN_TRANSLATION_ACCELERATION_LIMIT, CARTESIAN_ROTATION_ACCELERATION_LIMIT) == \
        (13.0, 25.0)
    task = MakePickAndPlace(PickAndPlaceConfig())
    planner = task.diagram.GetSubsystemByName("joint_speed_planner")
    assert planner.move_time([0.0, 0.0, -0.045, 0.0, 0.0, 0.0], Q0) == pytest.approx(0.074, abs=1e-12)
