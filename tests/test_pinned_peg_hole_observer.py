"""The peg-in-hole observer where mutation testing found it unchecked (docs/testing.md,
"Mutation testing"): the observation sizes, the quaternion error's sign convention for
a rotation about -x, the refusals, the tilt with a tilted grasp model, and the success
and slip tests at their exact boundaries ("at most", "more than"). By hand."""

import re

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from systems.peg_in_hole.peg_hole_observer import PegHoleObserver, observation_size, quaternion_error


def test_the_observation_sizes():
    assert observation_size() == 10                      # P_t 3, Q_t 4, P_g 3
    assert observation_size(wrench=True) == 16           # + f 3, torque 3
    assert observation_size(tilt=True) == 12             # + the tilt's x, y
    assert observation_size(True, True) == 18


def test_the_quaternion_error_of_a_turn_about_minus_x_keeps_its_sign():
    """R_des R^T = RotX(-0.1): q = (cos 0.05, -sin 0.05, 0, 0), w already >= 0."""
    q = quaternion_error(RotationMatrix.MakeXRotation(-0.1), RotationMatrix())
    np.testing.assert_allclose(q, [np.cos(0.05), -np.sin(0.05), 0, 0], atol=1e-15)
    q = quaternion_error(RotationMatrix(), RotationMatrix.MakeYRotation(0.2))   # R^T: RotY(-0.2)
    np.testing.assert_allclose(q, [np.cos(0.1), 0, -np.sin(0.1), 0], atol=1e-15)


@pytest.mark.parametrize("kw", [dict(success_tolerance=0.0), dict(lateral_tolerance=0.0),
                                dict(slip_tolerance=0.0), dict(slip_tolerance=-0.01)])
def test_each_tolerance_must_be_positive(kw):
    message = "success_tolerance, lateral_tolerance and slip_tolerance must be positive (m)"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PegHoleObserver(RigidTransform(), **kw)


def test_the_tilt_is_measured_axis_minus_model_axis_with_a_tilted_model():
    """Model axis pitched by 0.03 rad, measured axis by 0.05 rad (about y, H = W):
    (sin 0.05 - sin 0.03, 0)."""
    obs = PegHoleObserver(RigidTransform(), tilt=True)
    ctx = obs.CreateDefaultContext()
    X_model = RigidTransform(RollPitchYaw(0.0, 0.03, 0.0), [0.0, 0.0, 0.2])
    obs.GetInputPort("X_WP_goal").FixValue(ctx, X_model)
    obs.GetInputPort("X_WP").FixValue(ctx, X_model)
    obs.GetInputPort("X_WP_true").FixValue(ctx, RigidTransform(RollPitchYaw(0.0, 0.05, 0.0), [0.0, 0.0, 0.2]))
    o = obs.GetOutputPort("observations").Eval(ctx)
    np.testing.assert_allclose(o[10:], [np.sin(0.05) - np.sin(0.03), 0.0], atol=1e-15)


def _outputs(p_true, p_model=(0.0, 0.0, 0.0)):
    """Hole frame at the world origin (so p_HP is the position itself, exactly)."""
    obs = PegHoleObserver(RigidTransform(), success_tolerance=0.005, lateral_tolerance=0.0055,
                          slip_tolerance=0.01)
    ctx = obs.CreateDefaultContext()
    for name, p in (("X_WP_goal", p_model), ("X_WP", p_model), ("X_WP_true", p_true)):
        obs.GetInputPort(name).FixValue(ctx, RigidTransform(list(p)))
    return {name: obs.GetOutputPort(name).Eval(ctx)[0] for name in ("success", "slipped")}


def test_success_at_exactly_the_tolerances_and_the_lateral_distance_is_the_radius():
    assert _outputs((0.0, 0.0, 0.005), (0.0, 0.0, 0.005))["success"] == 1      # 5 mm: "at most"
    assert _outputs((0.0055, 0.0, 0.001), (0.0055, 0.0, 0.001))["success"] == 1  # on the wall
    # 5 mm and 3 mm off: 5.83 mm from the axis, beyond 5.5 mm (each alone is within).
    assert _outputs((0.005, 0.003, 0.001), (0.005, 0.003, 0.001))["success"] == 0
    assert _outputs((0.003, 0.005, 0.001), (0.003, 0.005, 0.001))["success"] == 0


def test_slipped_means_more_than_the_slip_tolerance():
    assert _outputs((0.01, 0.0, 0.1), (0.0, 0.0, 0.1))["slipped"] == 0     # exactly 10 mm
    assert _outputs((0.0101, 0.0, 0.1), (0.0, 0.0, 0.1))["slipped"] == 1
