"""The sub-stepper's continue_threshold, pinned on a goal the measured pose cannot reach
(a resisting contact: no windup) and on one it tracks with a small lag (the lag is not
lost), with the goals of each learning step worked out by hand."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from systems.control.trajectory_substepper import TrajectorySubstepper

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
        goal = sys.GetOutputPort("X_WP_goal").Eval(ctx).translation()
        sys.GetInputPort("X_WP").FixValue(ctx, RigidTransform(X0 + [measured(goal[0] - X0[0]), 0, 0]))
        tick += 1
        sim.AdvanceTo((tick - 0.5) * 1e-3)
        new = int(sys.GetOutputPort("step_count").Eval(ctx)[0])
        if new != count:
            count = new
            goals.append(sys.GetOutputPort("X_WP_goal").Eval(ctx).translation()[0] - X0[0])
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
