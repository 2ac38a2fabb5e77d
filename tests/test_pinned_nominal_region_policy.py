"""The nominal region policy where mutation testing found it unchecked (docs/testing.md,
"Mutation testing"): its defaults by behaviour, the refusals naming their field, the
region boundaries at exact equality, and the diagonal approach outside the block's
footprint (keep-out = block half width + peg radius + 10 mm, max-norm), each by hand."""

import re

import numpy as np
import pytest

from diagrams.peg_in_hole import NominalConfig
from models.scenes.peg_hole import PegHoleScene
from systems.peg_in_hole.nominal_region_policy import (REGION_I, REGION_II, REGION_III,
                                                       NominalRegionPolicy)

DEPTH = 0.13            # m, the block top above the hole bottom


def test_the_defaults_act_as_the_shipped_config():
    """Built with its defaults, the policy acts as one given NominalConfig's values and
    the scene's peg radius, at points where each value decides the action."""
    n, scene = NominalConfig(), PegHoleScene()
    shipped = NominalRegionPolicy(
        hole_depth=DEPTH, plane_height=n.plane_height, align_radius=n.align_radius,
        search_radius=n.search_radius, step=n.step, descend_step=n.descend_step,
        touch_step=n.touch_step, touch_band=tuple(n.touch_band), block_half_width=0.08,
        peg_radius=0.5 * scene.peg_diameter)
    default = NominalRegionPolicy(hole_depth=DEPTH, block_half_width=0.08)
    probes = [(0.3, 0.1, 0.0), (0.12, 0.0, 0.10), (0.05, 0.05, 0.2), (0.004, 0.0, 0.2),
              (0.0029, 0.0, 0.2), (0.019, 0.0, 0.139), (0.021, 0.0, 0.139), (0.0, 0.0, 0.05),
              (0.0, 0.0, 0.1285), (0.0, 0.0, 0.1315), (0.0, 0.0, 0.1325), (0.0, 0.0, 0.139),
              (0.0, 0.0, 0.1401), (0.12, 0.0, 0.139), (0.116, 0.0, 0.05)]
    for p in probes:
        np.testing.assert_array_equal(default.action(p), shipped.action(p), err_msg=str(p))
        assert default.region(p) == shipped.region(p), p


@pytest.mark.parametrize("name", ["hole_depth", "plane_height", "align_radius", "search_radius",
                                  "step", "descend_step", "touch_step"])
@pytest.mark.parametrize("value", [0.0, -0.001])
def test_each_length_must_be_positive_and_the_refusal_names_it(name, value):
    kw = dict(hole_depth=DEPTH)
    kw[name] = value
    with pytest.raises(ValueError, match=f"^{name} = {re.escape(str(value))}: must be positive \\(m\\)$"):
        NominalRegionPolicy(**kw)


def test_the_search_and_touch_band_refusals():
    with pytest.raises(ValueError, match=r"^search_radius must be >= align_radius$"):
        NominalRegionPolicy(hole_depth=DEPTH, align_radius=0.004, search_radius=0.003)
    for band in ((0.001, 0.002, 0.003), (0.001,), (-0.001, 0.002)):
        with pytest.raises(ValueError, match="^" + re.escape("touch_band must be (below, above) >= 0 (m)") + "$"):
            NominalRegionPolicy(hole_depth=DEPTH, touch_band=band)
    # The boundaries themselves are allowed: a search zone no wider than the opening,
    # a band of zero on one side.
    NominalRegionPolicy(hole_depth=DEPTH, align_radius=0.003, search_radius=0.003)
    NominalRegionPolicy(hole_depth=DEPTH, touch_band=(0.0, 0.002))


def test_touch_step_none_is_the_descend_step():
    sys = NominalRegionPolicy(hole_depth=DEPTH, descend_step=0.02, touch_step=None)
    np.testing.assert_array_equal(sys.action([0.0, 0.0, DEPTH]), [0, 0, -0.02, 0, 0, 0])


def test_the_region_boundaries_at_exact_equality():
    """II 'at or above Pi1' (z = hole_depth + plane_height itself), III 'below Pi1
    inside the search zone' (rho = search_radius itself)."""
    sys = NominalRegionPolicy(hole_depth=DEPTH, plane_height=0.01, align_radius=0.003,
                              search_radius=0.02)
    z1 = DEPTH + 0.01
    assert sys.region([0.01, 0.0, z1]) == REGION_II
    assert sys.region([0.02, 0.0, 0.05]) == REGION_III
    assert sys.region([0.0201, 0.0, 0.05]) == REGION_I


def _diagonal(block_half_width=0.05, peg_radius=0.025):
    return NominalRegionPolicy(hole_depth=DEPTH, plane_height=0.01, step=0.01,
                               block_half_width=block_half_width, peg_radius=peg_radius)


def test_far_from_the_block_region_one_moves_diagonally_by_one_step():
    """p = (0.3, 0.1, 0): rise min(10 mm, z1 + 5 mm - 0) = 10 mm, and 10 mm toward the
    hole axis; together scaled back to one 10 mm step."""
    p = np.array([0.3, 0.1, 0.0])
    horizontal = -p[:2] / np.hypot(0.3, 0.1) * 0.01
    a3 = np.array([horizontal[0], horizontal[1], 0.01])
    a3 *= 0.01 / np.linalg.norm(a3)
    np.testing.assert_allclose(_diagonal().action(p), [*a3, 0, 0, 0], rtol=1e-12, atol=1e-15)
    # Without the block's width the approach is vertical only.
    np.testing.assert_allclose(NominalRegionPolicy(hole_depth=DEPTH, step=0.01).action(p),
                               [0, 0, 0.01, 0, 0, 0], atol=1e-15)


def test_the_approach_stops_at_the_keep_out_square():
    """Keep-out half size 0.05 + 0.025 + 0.01 = 0.085 m. From x = 0.089 m on the x axis
    a full 10 mm step would enter it: the step is cut to the 4 mm that reach x = 0.085;
    on the square itself (or inside) there is no horizontal move."""
    sys = _diagonal()
    a = sys.action([0.089, 0.0, 0.139])          # rise 0.145 - 0.139 = 6 mm
    np.testing.assert_allclose(a[:2], [-0.004, 0.0], atol=1e-10)
    assert a[2] == pytest.approx(0.006, abs=1e-12)
    for x in (0.085, 0.06):
        np.testing.assert_array_equal(sys.action([x, 0.0, 0.139])[:2], [0.0, 0.0])
    # Another peg radius moves the square: 0.05 + 0.035 + 0.01 = 0.095 m.
    np.testing.assert_allclose(_diagonal(peg_radius=0.035).action([0.099, 0.0, 0.139])[:2],
                               [-0.004, 0.0], atol=1e-10)
