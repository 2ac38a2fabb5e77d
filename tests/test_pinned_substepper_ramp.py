"""The sub-stepper's ramped set-point, its slerp and its plan, by hand (docs/testing.md,
"Tenth pass"): ramp_fraction from its docstring's speed law (a cosine rise over R ticks
to the cruise speed 1 / cruise_ticks, integrated by hand), moving_ticks' lengths, the
set-point along a ramped move in a context, the slerp against Eigen's
(``Quaternion.slerp``), the plan's start and its ramped end, the refusals."""

import math
import re

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from systems.control import trajectory_substepper as ts
from systems.control.trajectory_substepper import TrajectorySubstepper, moving_ticks, ramp_fraction

LIMITS = dict(max_translation=0.010, max_rotation=math.pi / 50)
P0 = np.array([0.1, 0.2, 0.3])          # m, a start with three different coordinates


def _rise(u, v, r):
    # the distance made over the first u ticks of the rise: the integral of
    # v (1 - cos(pi t / r)) / 2 from 0 to u
    return 0.5 * v * (u - r / math.pi * math.sin(math.pi * u / r))


def test_the_ramp_fraction_by_hand():
    # cruise 10 ticks (v = 0.1 a tick), ramp 4: 14 ticks in all; rises over 0..4,
    # cruises (0.1 (t - 2)), falls over 10..14
    v, r = 0.1, 4
    assert ramp_fraction(-1, 10, 4) == 0.0
    assert ramp_fraction(0, 10, 4) == 0.0
    assert ramp_fraction(2, 10, 4) == pytest.approx(0.05 * (2 - 4 / math.pi), abs=1e-15)
    assert ramp_fraction(1, 10, 4) == pytest.approx(_rise(1, v, r), abs=1e-15)
    assert ramp_fraction(7, 10, 4) == pytest.approx(0.5, abs=1e-15)
    assert ramp_fraction(12, 10, 4) == pytest.approx(1 - 0.05 * (2 - 4 / math.pi), abs=1e-15)
    assert ramp_fraction(14, 10, 4) == 1.0
    assert ramp_fraction(15, 10, 4) == 1.0
    # the speed is continuous at the ends of the ramps: the cruise's 0.1 a tick
    for t in (4, 10):
        assert (ramp_fraction(t + 1e-6, 10, 4) - ramp_fraction(t - 1e-6, 10, 4)) / 2e-6 == \
            pytest.approx(v, rel=1e-6)
    # a move shorter than its ramp ramps over its own length: cruise 2, ramp 5 -> r = 2,
    # 4 ticks, half-way at tick 2
    assert ramp_fraction(2, 2, 5) == pytest.approx(0.5, abs=1e-15)
    assert ramp_fraction(1, 2, 5) == pytest.approx(_rise(1, 0.5, 2), abs=1e-15)


def test_the_moving_ticks_are_the_cruise_plus_the_ramp_or_its_own_length():
    assert moving_ticks(10, 0) == 10
    assert moving_ticks(0, 5) == 0
    assert moving_ticks(10, 4) == 14
    assert moving_ticks(2, 5) == 4                # ramps over its own 2 ticks
    assert moving_ticks(1, 1) == 2
    assert moving_ticks(1, 3) == 2


def _substepper(**kw):
    kw = {**LIMITS, "settle_ticks": 0, **kw}
    s = TrajectorySubstepper(**kw)
    ctx = s.CreateDefaultContext()
    return s, ctx


def _plan_state(p0, p1, n, tick, R0=RotationMatrix(), R1=RotationMatrix()):
    return ts._plan_vector(RigidTransform(R0, p0), RigidTransform(R1, p1), n, tick, 1)


@pytest.mark.parametrize("tps", [1, 2])
def test_a_ramped_setpoint_follows_the_ramp_fraction_of_the_move(tps):
    # 10 sub-steps of tps ticks, a 4-tick ramp: after tick k the set-point is the start
    # plus ramp_fraction(k + 1, 10 tps, 4) of the move (the tick's own step included)
    s, ctx = _substepper(ramp_ticks=4, ticks_per_substep=tps)
    d = np.array([0.001, -0.002, 0.0005])
    v, r = 1.0 / (10 * tps), 4
    for tick in (0, 1, 2, 6, 10 * tps + 1):
        ctx.SetDiscreteState(_plan_state(P0, P0 + d, 10, tick))
        u = tick + 1
        total = 10 * tps + r
        f = (_rise(u, v, r) if u < r else 1 - _rise(total - u, v, r) if u > total - r
             else v * (u - 0.5 * r))
        X = s.GetOutputPort("X_WC_desired").Eval(ctx)
        np.testing.assert_allclose(X.translation(), P0 + f * d, atol=1e-15, err_msg=str(tick))


def test_a_ramp_of_one_tick_and_a_plan_of_one_substep_still_ramp():
    # ramp 1: 0.1 (t - 0.5) of a 10-tick move, not the step profile's t / 10
    s, ctx = _substepper(ramp_ticks=1)
    d = np.array([0.001, 0.0, 0.0])
    ctx.SetDiscreteState(_plan_state(P0, P0 + d, 10, 3))
    np.testing.assert_allclose(s.GetOutputPort("X_WC_desired").Eval(ctx).translation(),
                               P0 + 0.35 * d, atol=1e-15)
    # one sub-step with a 4-tick ramp: r = 1, 2 ticks, half-way after the first
    s, ctx = _substepper(ramp_ticks=4)
    ctx.SetDiscreteState(_plan_state(P0, P0 + d, 1, 0))
    np.testing.assert_allclose(s.GetOutputPort("X_WC_desired").Eval(ctx).translation(),
                               P0 + 0.5 * d, atol=1e-15)


def test_a_ramped_substepper_holds_its_initial_pose_before_any_plan():
    X0 = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), P0)
    s, ctx = _substepper(ramp_ticks=4, X_WC_initial=X0)
    X = s.GetOutputPort("X_WC_desired").Eval(ctx)
    np.testing.assert_allclose(X.GetAsMatrix4(), X0.GetAsMatrix4(), atol=1e-15)


def test_a_ramped_plan_is_done_after_its_ramp_and_settle():
    # 10 sub-steps, ramp 4, settle 3: 17 ticks; the plan's start is the state's
    s, ctx = _substepper(ramp_ticks=4, settle_ticks=3)
    ctx.SetDiscreteState(_plan_state(P0, P0 + [0.001, 0, 0], 10, 16))
    assert s.GetOutputPort("step_done").Eval(ctx)[0] == 0.0
    np.testing.assert_allclose(s.plan(ctx).X_start.translation(), P0, atol=0)
    assert s.plan(ctx).ramp_ticks == 4 and s.plan(ctx).total_ticks == 17
    ctx.SetDiscreteState(_plan_state(P0, P0 + [0.001, 0, 0], 10, 17))
    assert s.GetOutputPort("step_done").Eval(ctx)[0] == 1.0


def _q(rpy):
    return RotationMatrix(RollPitchYaw(rpy)).ToQuaternion()


def _wxyz(q):
    return np.array([q.w(), q.x(), q.y(), q.z()])


@pytest.mark.parametrize("rpy1", [(0.4, -0.1, 0.5), (0.1 + 2e-6, 0.2, 0.3), (3.0, -1.0, 2.5)])
def test_the_slerp_is_eigens_along_the_shortest_path(rpy1):
    """Both slerps against Eigen's (the shortest path, q and -q the same rotation):
    rotations with all three axes, one 2 urad away (the near-equal branch) and one
    more than 90 degrees away in quaternion space (the sign flip)."""
    q0, q1 = _q((0.1, 0.2, 0.3)), _q(rpy1)
    for s in (0.25, 0.5, 0.8):
        expected = _wxyz(q0.slerp(s, q1))
        for got in (ts._slerp(_wxyz(q0), _wxyz(q1), s),
                    np.array(ts._slerp_scalars(list(_wxyz(q0)), list(_wxyz(q1)), s))):
            if got @ expected < 0:
                got = -got
            np.testing.assert_allclose(got, expected, atol=1e-12, err_msg=str((rpy1, s)))
    # the ends, without trigonometry: the start and the end themselves
    np.testing.assert_allclose(ts._slerp_scalars(list(_wxyz(q0)), list(_wxyz(q1)), 0.0),
                               _wxyz(q0), atol=1e-15)
    np.testing.assert_allclose(ts._slerp_scalars(list(_wxyz(q0)), list(_wxyz(q1)), 1.0),
                               _wxyz(q1), atol=1e-15)


def test_the_setpoints_rotation_is_the_slerp_of_the_plans_ends():
    R0, R1 = RotationMatrix(RollPitchYaw(0.1, 0.2, 0.3)), RotationMatrix(RollPitchYaw(0.4, -0.1, 0.5))
    s, ctx = _substepper()
    ctx.SetDiscreteState(_plan_state(P0, P0, 4, 1, R0, R1))        # 2 of 4 sub-steps
    expected = RotationMatrix(R0.ToQuaternion().slerp(0.5, R1.ToQuaternion()))
    R = s.GetOutputPort("X_WC_desired").Eval(ctx).rotation()
    np.testing.assert_allclose(R.matrix(), expected.matrix(), atol=1e-12)


@pytest.mark.parametrize("kw", [dict(substeps_per_degree=-1.0), dict(ramp_ticks=-1)])
def test_a_negative_rate_per_degree_or_ramp_is_refused_alone(kw):
    message = "substeps_per_degree >= 0 (0: substeps_per_mm), ramp_ticks >= 0"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        TrajectorySubstepper(**LIMITS, **kw)


def test_the_poses_are_rigid_transforms_in_a_diagram():
    # X_WC from a RigidTransform source; X_WC_desired and X_WC_goal read by systems
    # that take a RigidTransform (two more sub-steppers' X_WC)
    builder = DiagramBuilder()
    X = RigidTransform(P0)
    src = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X)))
    s = builder.AddSystem(TrajectorySubstepper(**LIMITS, X_WC_initial=X))
    a, b = (builder.AddSystem(TrajectorySubstepper(**LIMITS)) for _ in range(2))
    builder.Connect(src.get_output_port(), s.GetInputPort("X_WC"))
    builder.Connect(s.GetOutputPort("X_WC_desired"), a.GetInputPort("X_WC"))
    builder.Connect(s.GetOutputPort("X_WC_goal"), b.GetInputPort("X_WC"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    for sink in (a, b):
        got = sink.GetInputPort("X_WC").Eval(sink.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(got.translation(), P0, atol=0)
