"""The finger controller's law f_i = clip(k (w/2 - q_i) - d v_i, -f_max, f_max),
f_max = min(force, max_force), where mutation testing found it unchecked
(docs/testing.md, "Mutation testing"): its defaults, its refusals, the clipping of the
commanded width and force, and each finger's own velocity. By hand."""

import re

import numpy as np
import pytest

from diagrams.scenario import FingerGrasp
from systems.control.finger_controller import FingerController


def test_the_defaults_are_the_grasp_gains_and_the_hands_continuous_force():
    """k and d as FingerGrasp ships them; the force cap 70 N per finger, the Panda
    hand's continuous force (FingerGrasp itself asks for less, 60 N)."""
    g = FingerGrasp()
    fc = FingerController()
    # Width 40 mm, fingers at 10 and 12 mm moving at 0.1 and -0.2 m/s, 50 N allowed:
    # k (0.02 - q) - d v, under the cap.
    state = [0.010, 0.012, 0.1, -0.2]
    expected = g.stiffness * (0.02 - np.array(state[:2])) - g.damping * np.array(state[2:])
    assert np.all(np.abs(expected) < 50)
    np.testing.assert_allclose(fc.force([0.04, 50.0], state), expected, rtol=1e-12)
    np.testing.assert_allclose(fc.force([0.0, 100.0], [0.04, 0.04, 0, 0]), [-70.0, -70.0])


@pytest.mark.parametrize("kw", [dict(stiffness=0.0), dict(damping=0.0), dict(max_force=0.0),
                                dict(stiffness=-1.0), dict(damping=-1.0), dict(max_force=-1.0)])
def test_each_gain_must_be_positive(kw):
    message = "stiffness (N/m), damping (N s/m) and max_force (N) must be positive"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        FingerController(**kw)


def test_small_positive_gains_are_accepted():
    fc = FingerController(stiffness=0.5, damping=0.5, max_force=0.5)
    np.testing.assert_allclose(fc.force([0.08, 0.5], [0.0, 0.0, 0.0, 0.0]), [0.02, 0.02])


def test_the_commanded_width_and_force_are_clipped_to_what_the_hand_can_do():
    fc = FingerController(stiffness=1000.0, damping=10.0, max_force=20.0)
    # A negative width is a closed hand: k (0 - 0.01) = -10 N each, not -15 N.
    np.testing.assert_allclose(fc.force([-0.01, 20.0], [0.01, 0.01, 0, 0]), [-10.0, -10.0])
    # A negative force limit is no force at all.
    np.testing.assert_array_equal(fc.force([0.0, -5.0], [0.01, 0.01, 0, 0]), [0.0, 0.0])
    # A force limit below 1 N is honoured: 0.5 N, not 1 N.
    np.testing.assert_allclose(fc.force([0.0, 0.5], [0.01, 0.01, 0, 0]), [-0.5, -0.5])


def test_each_finger_is_damped_by_its_own_velocity():
    fc = FingerController(stiffness=1000.0, damping=10.0, max_force=20.0)
    # At the commanded half width (20 mm), moving at +0.3 and -0.5 m/s: -d v.
    np.testing.assert_allclose(fc.force([0.04, 20.0], [0.02, 0.02, 0.3, -0.5]), [-3.0, 5.0])
