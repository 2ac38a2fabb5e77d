"""The sub-stepper's continue_threshold, pinned on a goal the measured pose cannot reach
(a resisting contact: no windup) and on one it tracks with a small lag (the lag is not
lost), with the goals of each learning step worked out by hand."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from systems.control.trajectory_substepper import TrajectorySubstepper as _TrajectorySubstepper

# The shipped sub-stepper's limits (SubstepperConfig: 10 mm and pi/50 rad a learning step),
# which the systems now take from the scenario.
LIMITS = dict(max_translation=0.010, max_rotation=np.pi / 50)


def TrajectorySubstepper(*args, **kwargs):
    return _TrajectorySubstepper(*args, **{**LIMITS, **kwargs})


X0 = np.array([0.4, 0.0, 0.3])
STEP = 0.001            # m per learning step, +x: 10 sub-steps at 10 per mm, no settle


def _goals(measured, steps, **kw):
    """The goal (x - x0, m) of each learning step, with the measured pose given by
    ``measured(goal_x)`` (the position the robot reaches while that goal is commanded)."""
    sys = TrajectorySubstepper(settle_ticks=0, substeps_per_mm=10.0, **kw)
    ctx = sys.CreateDefaultContext()
    sys.Hold(ctx, RigidTransform(X0))
    sys.GetInputPort("action").FixValue(ctx, [STEP, 0, 0, 0, 0, 0])
    sim = Simulator(sys, ctx)
    goals, count, tick = [], 0, 0
    while len(goals) < steps:
        assert count == len(goals)                     # one count per learning step
        goal = sys.GetOutputPort("X_WC_goal").Eval(ctx).translation()
        sys.GetInputPort("X_WC").FixValue(ctx, RigidTransform(X0 + [measured(goal[0] - X0[0]), 0, 0]))
        tick += 1
        sim.AdvanceTo((tick - 0.5) * 1e-3)
        new = int(sys.GetOutputPort("step_count").Eval(ctx)[0])
        if new != count:
            count = new
            goals.append(sys.GetOutputPort("X_WC_goal").Eval(ctx).translation()[0] - X0[0])
    return np.array(goals)


def test_a_blocked_pose_bounds_the_goal_no_windup():
    """The peg is held at x0 (a wall). Step 1: goal 1 mm. Step 2: the goal is 1 mm from the
    measured pose, < 2.5 mm: continue, 2 mm. Step 3: 2 mm < 2.5 mm: 3 mm. Step 4: 3 mm is
    not: restart from the measured pose, 1 mm; and so on, never beyond 3 mm."""
    goals = _goals(lambda goal: 0.0, 9, continue_threshold=0.0025)
    np.testing.assert_allclose(goals, [0.001, 0.002, 0.003] * 3, atol=1e-12)


def test_without_a_threshold_every_step_starts_from_the_measured_pose():
    goals = _goals(lambda goal: 0.0, 5, continue_threshold=0.0)
    np.testing.assert_allclose(goals, [0.001] * 5, atol=1e-12)


def test_a_lag_within_the_threshold_continues_from_the_goal():
    """The robot reaches 0.4 mm short of each goal: continued from the goal, the goals are
    1, 2, 3 ... mm (the lag is not added to every step); from the measured pose they would
    be 1, 1.6, 2.2 ... mm."""
    goals = _goals(lambda goal: max(0.0, goal - 0.0004), 6, continue_threshold=0.001)
    np.testing.assert_allclose(goals, STEP * np.arange(1, 7), atol=1e-12)
    goals = _goals(lambda goal: max(0.0, goal - 0.0004), 4, continue_threshold=0.0)
    np.testing.assert_allclose(goals, [0.001, 0.0016, 0.0022, 0.0028], atol=1e-12)


@pytest.mark.parametrize("x_mm, substeps", [(3.0, 30), (0.01, 1), (0.0, 1), (0.25, 3), (25.0, 100)])
def test_the_number_of_substeps_is_the_clipped_distance_times_the_rate(x_mm, substeps):
    """ceil(mm x substeps_per_mm), at least min_substeps, the request clipped to 10 mm
    first: 3 mm -> 30, 0.25 mm -> 2.5 -> 3, 25 mm -> 10 mm -> 100 (by hand)."""
    sys = TrajectorySubstepper(substeps_per_mm=10.0, min_substeps=1)
    assert sys.num_substeps([x_mm / 1000.0, 0, 0, 0, 0, 0]) == substeps


def test_the_defaults():
    """10 sub-steps per mm, 1 tick each, 30 settle ticks, at least 1 sub-step, never
    continued (continue_threshold 0), the 10 mm / pi/50 clip."""
    sys = TrajectorySubstepper()
    assert sys.step_ticks([0.001, 0, 0, 0, 0, 0]) == 10 + 30
    assert sys.step_ticks([0.0, 0, 0, 0, 0, 0]) == 1 + 30
    assert sys.num_substeps([0.02, 0, 0, 0, 0, 0]) == 100
    goals = _goals(lambda goal: max(0.0, goal - 0.0004), 3)     # never continued: the lag adds
    np.testing.assert_allclose(goals, [0.001, 0.0016, 0.0022], atol=1e-12)


def test_the_first_step_starts_from_the_measured_pose_not_the_held_one():
    """Held at x0, measured 0.5 mm short of it, threshold 1 mm: the first step is not a
    continuation (there is no previous goal), so its goal is 1 mm from the measured pose."""
    goals = _goals(lambda goal: goal - 0.0005 if goal == 0.0 else goal, 1, continue_threshold=0.001)
    np.testing.assert_allclose(goals, [0.0005], atol=1e-12)


def test_hold_resets_the_count_and_the_plan():
    sys = TrajectorySubstepper(settle_ticks=0)
    ctx = sys.CreateDefaultContext()
    sys.Hold(ctx, RigidTransform(X0))
    sys.GetInputPort("action").FixValue(ctx, [STEP, 0, 0, 0, 0, 0])
    sys.GetInputPort("X_WC").FixValue(ctx, RigidTransform(X0))
    sim = Simulator(sys, ctx)
    sim.AdvanceTo(0.0305)           # steps start at 0, 11 and 22 ms (10 sub-steps, then the check)
    assert sys.GetOutputPort("step_count").Eval(ctx)[0] == 3
    sys.Hold(ctx, RigidTransform(X0 + [0.01, 0, 0]))
    assert sys.GetOutputPort("step_count").Eval(ctx)[0] == 0
    assert sys.GetOutputPort("step_done").Eval(ctx)[0] == 1
    np.testing.assert_allclose(sys.GetOutputPort("X_WC_goal").Eval(ctx).translation(), X0 + [0.01, 0, 0])


def test_clip_action_takes_integers_and_clips_both_parts_separately():
    from systems.control.trajectory_substepper import clip_action as _clip
    clip_action = lambda a: _clip(a, **LIMITS)  # noqa: E731
    a = clip_action([0, 0, 0, 1, 0, 0])
    assert a.dtype == np.float64 and a[3] == pytest.approx(np.pi / 50)
    a = clip_action([0.025, 0, 0, 1.0, 0, 0])
    np.testing.assert_allclose(a, [0.01, 0, 0, np.pi / 50, 0, 0], atol=1e-15)


def test_translation_and_rotation_count_separately():
    """max(mm, degrees) x 10: 1 mm with 3 degrees of roll is 30 sub-steps, not
    |(1 mm, 3 deg)|; 2 mm with 1 degree of yaw is 20."""
    sys = TrajectorySubstepper()
    assert sys.num_substeps([0.001, 0, 0, np.radians(3.0), 0, 0]) == 30
    assert sys.num_substeps([0.002, 0, 0, 0, 0, np.radians(1.0)]) == 20
    assert sys.num_substeps([0, 0, 0, 0.1, 0, 0]) == 36       # clipped to pi/50 = 3.6 deg


@pytest.mark.parametrize("kw", [dict(substeps_per_mm=0.0), dict(ticks_per_substep=0),
                                dict(settle_ticks=-1), dict(min_substeps=0)])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError, match=r"^substeps_per_mm > 0, ticks_per_substep >= 1, settle_ticks >= 0, "
                                         r"min_substeps >= 1$"):
        TrajectorySubstepper(**kw)


def test_a_fraction_of_a_substep_per_mm_is_accepted():
    assert TrajectorySubstepper(substeps_per_mm=0.5).num_substeps([0.004, 0, 0, 0, 0, 0]) == 2


def test_a_held_pose_holds_until_the_first_action():
    """Before any action the output is the held pose; step_count 0, step done."""
    from pydrake.math import RollPitchYaw
    X = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.5, -0.1, 0.2])
    sys = TrajectorySubstepper(X_WC_initial=X)
    ctx = sys.CreateDefaultContext()
    for name in ("X_WC_desired", "X_WC_goal"):
        np.testing.assert_allclose(sys.GetOutputPort(name).Eval(ctx).GetAsMatrix4(), X.GetAsMatrix4(), atol=1e-12)
    assert sys.GetOutputPort("step_count").Eval(ctx)[0] == 0 and sys.GetOutputPort("step_done").Eval(ctx)[0] == 1


@pytest.mark.parametrize("yaw0, yaw1", [(0.0, 0.06), (3.1, -3.1), (1.0, 1.0 + 1e-9)])
def test_the_setpoints_slerp_along_the_shortest_path(yaw0, yaw1):
    """Yaw from yaw0 to yaw1 in n sub-steps: sub-step i at yaw0 + (i / n) * the shortest
    difference (across +-pi for 3.1 -> -3.1: +0.083 rad, not -6.2), by hand."""
    from pydrake.math import RollPitchYaw, RotationMatrix
    sys = TrajectorySubstepper(settle_ticks=0, max_rotation=1.0, substeps_per_mm=1.0)
    ctx = sys.CreateDefaultContext()
    X0 = RigidTransform(RotationMatrix.MakeZRotation(yaw0), X0_P)
    sys.Hold(ctx, X0)
    delta = np.angle(np.exp(1j * (yaw1 - yaw0)))
    sys.GetInputPort("action").FixValue(ctx, [0, 0, 0, 0, 0, delta])
    sys.GetInputPort("X_WC").FixValue(ctx, X0)
    n = int(np.ceil(np.degrees(abs(delta))))      # 1 sub-step per degree here, by hand
    sim = Simulator(sys, ctx)
    for i in range(1, n + 1):
        sim.AdvanceTo((i - 0.5) * 1e-3)
        yaw = RollPitchYaw(sys.GetOutputPort("X_WC_desired").Eval(ctx).rotation()).yaw_angle()
        assert np.angle(np.exp(1j * (yaw - yaw0 - delta * i / n))) == pytest.approx(0.0, abs=1e-9)


X0_P = [0.4, 0.0, 0.3]


def test_a_translation_keeps_the_orientation_exactly():
    """Equal start and goal orientations (a pure translation): every setpoint keeps it,
    finite (the near-parallel shortcut of the slerp, no 0 / 0)."""
    from pydrake.math import RollPitchYaw
    for R in (RollPitchYaw(0, 0, 0), RollPitchYaw(0.3, -0.2, 0.1)):
        X = RigidTransform(R, X0)
        sys = TrajectorySubstepper(settle_ticks=0)
        ctx = sys.CreateDefaultContext()
        sys.Hold(ctx, X)
        sys.GetInputPort("action").FixValue(ctx, [0.002, 0, 0, 0, 0, 0])
        sys.GetInputPort("X_WC").FixValue(ctx, X)
        sim = Simulator(sys, ctx)
        for k in range(20):
            sim.AdvanceTo((k + 0.5) * 1e-3)
            np.testing.assert_allclose(sys.GetOutputPort("X_WC_desired").Eval(ctx).rotation().matrix(),
                                       X.rotation().matrix(), atol=1e-12)
