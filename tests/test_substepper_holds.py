"""A hold (a plan of zero action) cut short by a move with the sub-stepper's
``end_holds_on_move`` on, and run to its end with it off (the default): the
tick counts by hand from the plan's length, one sub-set-point plus the settle
ticks."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from systems.control.trajectory_substepper import TrajectorySubstepper

X0 = RigidTransform([0.4, 0.0, 0.3])
MOVE = [0.003, 0, 0, 0, 0, 0]          # 3 mm along x: 30 sub-set-points at 10 per mm
SETTLE = 30                            # a hold: 1 sub-set-point + 30 settle ticks = 31 ticks


def _run(first, later, switch_tick, ticks, **kw):
    """The action ``first`` until the update at ``switch_tick`` ms, ``later``
    from it on; per tick k (after the updates at 0 .. k ms): step_count,
    step_done and the set-point's x (m)."""
    sys = TrajectorySubstepper(max_translation=0.01, max_rotation=0.1, settle_ticks=SETTLE,
                               substeps_per_mm=10.0, **kw)
    ctx = sys.CreateDefaultContext()
    sys.Hold(ctx, X0)
    sys.GetInputPort("X_WC").FixValue(ctx, X0)
    sim = Simulator(sys, ctx)
    counts, done, x = [], [], []
    for k in range(ticks):
        sys.GetInputPort("action").FixValue(ctx, first if k < switch_tick else later)
        sim.AdvanceTo((k + 0.5) * 1e-3)
        counts.append(int(sys.GetOutputPort("step_count").Eval(ctx)[0]))
        done.append(sys.GetOutputPort("step_done").Eval(ctx)[0])
        x.append(sys.GetOutputPort("X_WC_desired").Eval(ctx).translation()[0])
    return sys, np.array(counts), np.array(done), np.array(x)


def test_a_hold_ends_on_the_tick_a_move_is_asked_for():
    sys, counts, done, x = _run(np.zeros(6), MOVE, 5, 70, end_holds_on_move=True)
    # The hold starts at 0 ms; the update at 5 ms reads the move and starts
    # it; the move is done after 30 sub-set-points and 30 settle ticks (the
    # update at 65 ms), and the update at 66 ms starts the next plan.
    assert list(counts[:5]) == [1] * 5 and list(counts[5:66]) == [2] * 61
    assert list(counts[66:]) == [3] * 4
    assert list(np.flatnonzero(done[:66])) == [65]     # the hold never reports done
    # The move's set-point: 0.1 mm a tick from its first sub-set-point at 5 ms.
    np.testing.assert_allclose(x[:5] - 0.4, 0.0, atol=1e-15)
    np.testing.assert_allclose(x[5:35] - 0.4, 1e-4 * np.arange(1, 31), atol=1e-12)


@pytest.mark.parametrize("kw", [{}, {"end_holds_on_move": False}])
def test_off_a_hold_runs_its_31_ticks_and_the_move_waits(kw):
    sys, counts, done, x = _run(np.zeros(6), MOVE, 5, 70, **kw)
    # The hold started at 0 ms is done after the update at 31 ms; the update
    # at 32 ms starts the move.
    assert list(counts[:32]) == [1] * 32 and list(counts[32:]) == [2] * 38
    assert list(np.flatnonzero(done[:32])) == [31]
    np.testing.assert_allclose(x[:32] - 0.4, 0.0, atol=1e-15)
    np.testing.assert_allclose(x[32:62] - 0.4, 1e-4 * np.arange(1, 31), atol=1e-12)


def test_a_move_is_not_cut_short_by_another_move():
    # Moves are not holds: a second move asked for at 5 ms waits for the
    # first's 30 sub-set-points and 30 settle ticks (done after 60 ms).
    sys, counts, done, _ = _run(MOVE, [0, 0.003, 0, 0, 0, 0], 5, 70, end_holds_on_move=True)
    assert list(counts[:61]) == [1] * 61 and list(counts[61:]) == [2] * 9
    assert list(np.flatnonzero(done[:61])) == [60]


def test_a_hold_is_not_cut_short_by_another_hold():
    sys, counts, done, _ = _run(np.zeros(6), np.zeros(6), 5, 40, end_holds_on_move=True)
    assert list(counts[:32]) == [1] * 32 and list(counts[32:]) == [2] * 8
    assert list(np.flatnonzero(done)) == [31]


def test_the_plan_says_whether_it_is_a_hold():
    sys = TrajectorySubstepper(max_translation=0.01, max_rotation=0.1)
    assert sys.end_holds_on_move is False                      # the default
    ctx = sys.CreateDefaultContext()
    assert sys.plan(ctx).hold is False                         # the initial, finished plan
    sys.GetInputPort("X_WC").FixValue(ctx, X0)
    for action, hold in ((np.zeros(6), True), (MOVE, False), ([0, 0, 0, 0, 0, 1e-3], False)):
        sys.Hold(ctx, X0)
        ctx.SetTime(0.0)
        sys.GetInputPort("action").FixValue(ctx, action)
        Simulator(sys, ctx).AdvanceTo(0.5e-3)
        assert sys.plan(ctx).count == 1                        # the plan started
        assert sys.plan(ctx).hold is hold


def test_pick_and_place_alone_ends_holds_on_a_move():
    from diagrams.pick_and_place import PickAndPlaceConfig
    from diagrams.tasks import load_task_config
    assert PickAndPlaceConfig().scenario.substepper.end_holds_on_move is True
    assert load_task_config("pick_and_place").scenario.substepper.end_holds_on_move is True
    for task in ("peg_in_hole", "screw"):
        assert load_task_config(task).scenario.substepper.end_holds_on_move is False


def test_an_episode_with_a_residual_refuses_cut_holds():
    # A residual given on the a_l input (the bare peg-in-hole diagram) acts at
    # a plan's start; a move started by a cut hold starts between two steps,
    # where none is given.
    import dataclasses
    from diagrams.episode import TaskEpisode
    from diagrams.tasks import load_task_config
    config = load_task_config("peg_in_hole")
    s = dataclasses.replace(config.scenario.substepper, end_holds_on_move=True)
    config = dataclasses.replace(config, scenario=dataclasses.replace(config.scenario, substepper=s))
    with pytest.raises(ValueError, match="end_holds_on_move"):
        TaskEpisode("peg_in_hole", config)
