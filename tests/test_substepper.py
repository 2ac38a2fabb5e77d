import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from systems.control.trajectory_substepper import TrajectorySubstepper, clip_action

# The thesis's limits (SubstepperConfig's defaults): 10 mm and pi/50 rad a learning step.
MAX_TRANSLATION, MAX_ROTATION = 0.010, np.pi / 50
LIMITS = dict(max_translation=MAX_TRANSLATION, max_rotation=MAX_ROTATION)


def _run(action, ticks, X0=RigidTransform([0.4, 0.0, 0.3]), **kw):
    sys = TrajectorySubstepper(**{**LIMITS, **kw})
    ctx = sys.CreateDefaultContext()
    sys.Hold(ctx, X0)
    sys.GetInputPort("action").FixValue(ctx, action)
    sys.GetInputPort("X_WC").FixValue(ctx, X0)
    from pydrake.systems.analysis import Simulator
    sim = Simulator(sys, ctx)
    setpoints, done = [], []
    for k in range(ticks):          # sample k follows the updates at 0 .. k ms
        sim.AdvanceTo((k + 0.5) * 1e-3)
        sys.GetInputPort("action").FixValue(ctx, np.zeros(6))   # only the first is taken
        setpoints.append(RigidTransform(sys.GetOutputPort("X_WC_desired").Eval(ctx)))
        done.append(sys.GetOutputPort("step_done").Eval(ctx)[0])
    return sys, setpoints, np.array(done)


def test_three_millimetres_in_thirty_subsetpoints():
    sys, sp, done = _run([0.003, 0, 0, 0, 0, 0], 40, settle_ticks=5)
    assert sys.num_substeps([0.003, 0, 0, 0, 0, 0]) == 30
    x = np.array([X.translation()[0] - 0.4 for X in sp])
    np.testing.assert_allclose(x[:30], 0.0001 * np.arange(1, 31), atol=1e-12)
    # done exactly after 30 sub-steps + 5 settle ticks
    assert done[:35].sum() == 0 and done[35] == 1     # 35 ticks after its start


def test_a_25_mm_request_is_clipped_to_10_mm():
    np.testing.assert_allclose(clip_action([0.025, 0, 0, 0, 0, 0], **LIMITS)[:3], [0.01, 0, 0])
    sys, sp, _ = _run([0.0, 0.025, 0, 0, 0, 0], 120, settle_ticks=0)
    np.testing.assert_allclose(sp[99].translation() - [0.4, 0, 0.3], [0, 0.01, 0], atol=1e-12)
    a = clip_action([0, 0, 0, 1.0, 0, 0], **LIMITS)
    assert np.linalg.norm(a[3:]) == pytest.approx(MAX_ROTATION)


def test_rotation_is_slerped():
    yaw = MAX_ROTATION
    sys, sp, _ = _run([0, 0, 0, 0, 0, yaw], 60, settle_ticks=0, substeps_per_mm=10)
    n = 36           # pi/50 rad = 3.6 degrees, one degree counting as 1 mm, 10 per mm
    angles = [RollPitchYaw(X.rotation()).yaw_angle() for X in sp[:n]]
    np.testing.assert_allclose(angles, yaw * np.arange(1, n + 1) / n, atol=1e-12)


def test_action_is_expressed_in_the_action_frame():
    R_WA = RotationMatrix.MakeZRotation(np.pi / 2)
    sys, sp, _ = _run([0.001, 0, 0, 0, 0, 0], 12, R_WA=R_WA, settle_ticks=0)
    np.testing.assert_allclose(sp[9].translation() - [0.4, 0, 0.3], [0, 0.001, 0], atol=1e-12)


def test_ticks_per_substep_hold_each_setpoint():
    sys, sp, done = _run([0.001, 0, 0, 0, 0, 0], 25, ticks_per_substep=2, settle_ticks=3)
    x = np.array([X.translation()[0] - 0.4 for X in sp])
    np.testing.assert_allclose(x[:4], [1e-4, 1e-4, 2e-4, 2e-4], atol=1e-12)
    assert sys.step_ticks([0.001, 0, 0, 0, 0, 0]) == 23
    assert done[22] == 0 and done[23] == 1
