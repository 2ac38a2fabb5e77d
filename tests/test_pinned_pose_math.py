"""systems/control/pose_math.py by hand: the wrap's range and period, the yaw of a
frame's x axis, and the hand-down rotation as a matrix written out."""

import math

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from systems.control.pose_math import R_down, hand_yaw, wrap


@pytest.mark.parametrize("angle, wrapped", [
    (0.3, 0.3), (-0.3, -0.3), (0.0, 0.0),
    (math.pi, -math.pi),                      # [-pi, pi): pi itself maps to -pi
    (-math.pi, -math.pi),
    (1.5 * math.pi, -0.5 * math.pi), (-1.5 * math.pi, 0.5 * math.pi),
    (0.25 + 4 * math.pi, 0.25), (-0.25 - 6 * math.pi, -0.25),
])
def test_wrap_is_the_angle_modulo_two_pi_in_minus_pi_to_pi(angle, wrapped):
    assert wrap(angle) == pytest.approx(wrapped, abs=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0, 3.0])
def test_r_down_is_rotz_yaw_times_rotx_pi_written_out(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    # RotZ(yaw) diag(1, -1, -1): x_C = (c, s, 0), y_C = (s, -c, 0), z_C = -z_W.
    expected = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(R_down(yaw).matrix(), expected, atol=1e-15)
    assert hand_yaw(RotationMatrix(expected)) == pytest.approx(yaw, abs=1e-12)


@pytest.mark.parametrize("yaw", [0.4, -1.1, 2.5])
def test_hand_yaw_is_the_heading_of_the_x_axis_even_when_tilted(yaw):
    """RotZ(yaw) RotY(0.3): x_C = (cos yaw cos 0.3, sin yaw cos 0.3, -sin 0.3); its
    heading about z_W is yaw (the y column's first entry is -sin yaw here)."""
    c, s, ct, st = math.cos(yaw), math.sin(yaw), math.cos(0.3), math.sin(0.3)
    R = np.array([[c * ct, -s, c * st], [s * ct, c, s * st], [-st, 0.0, ct]])
    assert hand_yaw(RotationMatrix(R)) == pytest.approx(yaw, abs=1e-12)
