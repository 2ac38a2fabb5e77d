"""The force-guided search pinned (issue 26's mutation pass): each refusal with
its message, each default by its behaviour, the goal of every phase with the
tilt's shift of the peg bottom, the rim moment about the true bottom with a
horizontal force, the forgetting of the oldest press, the candidate grid and
the press cost, each worked out by hand from the geometry (peg radius 25 mm,
hole radius 25.5 mm: 0.5 mm of clearance) and the mixer's definition
(a_t = lam a_n + (1 - lam) a_l s, lam = 0.5, s = 10 mm)."""

import dataclasses

import numpy as np
import pytest

from systems.peg_in_hole.force_guided_search import (APPROACH, INSERT, LANDING, MOVED, PRESSED,
                                                     ForceGuidedSearch, SearchGeometry)
from systems.peg_in_hole.nominal_region_policy import REGION_II, REGION_III

TOP = 0.13
GEOMETRY = SearchGeometry(top=TOP, lam=0.5, inserted_below=0.12, max_translation=0.01,
                          continue_threshold=0.003, peg_radius=0.025, hole_radius=0.0255)
# A peg that tilts in the hand about pads 0.1 m above its bottom, by t = (3, -2) mrad:
# its bottom is at -L t = (-0.3, +0.2) mm from the model's, so a goal for the bottom
# at (x, y) is a goal for the model at (x + 0.3 mm, y - 0.2 mm).
L, TILT = 0.1, (0.003, -0.002)
TILTED = dataclasses.replace(GEOMETRY, pivot_length=L)
TO_MODEL = np.array([0.0003, -0.0002])
ZERO = np.zeros(6)


def obs(P_g, P_t=(0, 0, 0), f=(0, 0, 0), tau=(0, 0, 0), tilt=(0, 0)):
    """An 18-D observation (P_t, Q_t, P_g, force, moment, tilt; H frame)."""
    return np.r_[P_t, [1.0, 0, 0, 0], P_g, f, tau, tilt]


def a_l_for(d, a_n=ZERO):
    """a_l (its translation) for a step d (m) from the plan's start, by the
    mixer's definition with lam = 0.5 and 10 mm per step: d = 0.5 a_n +
    0.5 a_l 10 mm, a_l clipped to [-1, 1] (d within 10 mm here)."""
    return np.clip((np.asarray(d, float) - 0.5 * np.asarray(a_n[:3])) / 0.005, -1.0, 1.0)


def state(s, phase, target=(0.002, -0.001), contact=TOP - 0.0001, presses=0, last=TOP):
    x = s.initial_state()
    x[0], x[1:3], x[3], x[4], x[5] = phase, target, contact, presses, last
    return x


# -- refusals -----------------------------------------------------------------

POSITIVE = ("touch_depth", "lift", "press_depth", "contact_force", "search_radius", "grid",
            "contact_spread", "reading_sigma", "reading_cap", "probe_band",
            "unsupported_depth", "drop_depth", "insert_step", "time_step")


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, np.nan])
def test_each_parameter_must_be_positive_and_finite(name, value):
    with pytest.raises(ValueError) as e:
        ForceGuidedSearch(GEOMETRY, **{name: value})
    assert str(e.value) == f"{name} = {value}: must be positive"


def test_max_presses_is_a_positive_integer_and_one_is_enough():
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError) as e:
            ForceGuidedSearch(GEOMETRY, max_presses=bad)
        assert str(e.value) == "max_presses must be a positive integer"
    s = ForceGuidedSearch(GEOMETRY, max_presses=1, search_radius=0.001, grid=0.001)
    assert s.initial_state().size == 6 + 6 + 5          # 5 candidates: the centre and 4 at 1 mm


def test_lambda_in_region_three_is_in_zero_to_one():
    ForceGuidedSearch(dataclasses.replace(GEOMETRY, lam=0.0))
    for lam in (1.0, 1.5, -0.1):
        with pytest.raises(ValueError) as e:
            ForceGuidedSearch(dataclasses.replace(GEOMETRY, lam=lam))
        assert str(e.value) == ("the mixer's lambda in region III must be in [0, 1) for the "
                                "search to act")


def test_the_peg_is_positive_and_thinner_than_the_hole():
    for peg, hole in ((0.0, 0.0255), (0.0255, 0.0255), (0.026, 0.0255)):
        with pytest.raises(ValueError) as e:
            ForceGuidedSearch(dataclasses.replace(GEOMETRY, peg_radius=peg, hole_radius=hole))
        assert str(e.value) == "the geometry needs 0 < peg_radius < hole_radius (m)"


# -- the candidate grid -------------------------------------------------------

def _disk_count(radius, grid):
    """Grid points (i, j) grid with |(i, j)| grid <= radius, counted by hand."""
    n = int(radius / grid) + 2
    return sum(np.hypot(i * grid, j * grid) <= radius
               for i in range(-n, n + 1) for j in range(-n, n + 1))


def test_the_candidates_fill_the_disk_about_the_estimate_its_rim_included():
    # 1 mm apart within 3 mm: i^2 + j^2 <= 9: 1 + 4 (at 1) + 4 (sqrt 2) + 4 (2) + 8 (sqrt 5)
    # + 4 (sqrt 8) + 4 (at 3, on the rim) = 29.
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.003, grid=0.001, max_presses=2)
    assert s.initial_state().size == 6 + 12 + 29
    np.testing.assert_allclose(s.next_probe(s.initial_state()), [0, 0], atol=1e-15)
    # The defaults: 0.3 mm apart within 8.5 mm, 30 presses kept.
    d = ForceGuidedSearch(GEOMETRY)
    assert d.initial_state().size == 6 + 6 * 30 + _disk_count(0.0085, 0.0003)
    x = d.initial_state()
    assert x[0] == APPROACH and np.isnan(x[3]) and not x[4]


# -- the hole direction ---------------------------------------------------------

def test_a_moment_without_an_upward_force_reads_nothing():
    tau = (0.1, -0.2, 0.0)
    assert ForceGuidedSearch.hole_direction(tau, (0, 0, -1.0)) is None
    assert ForceGuidedSearch.hole_direction(tau, (0, 0, 0.0)) is None
    # 0.5 N up is a force: (tau_y, -tau_x) = (-0.2, -0.1) / |.|.
    np.testing.assert_allclose(ForceGuidedSearch.hole_direction(tau, (0, 0, 0.5)),
                               np.array([-0.2, -0.1]) / np.hypot(0.2, 0.1))


# -- predicted readings ---------------------------------------------------------

def test_each_candidate_is_read_from_its_own_lowest_outside_point():
    # Tilted toward (1, 1)/sqrt 2 by 20 mrad, the hole 3 mm toward +y: the tip of
    # the crescent at u = (0.9941, -0.1083) carries the peg (see test_force_search);
    # the hole 5 mm toward -y: the lowest rim point itself. Asked together, each
    # row reads as it would alone: from its own lowest point outside the hole.
    s = ForceGuidedSearch(GEOMETRY, contact_spread=3e-6)
    u_y = (25.0 ** 2 + 3.0 ** 2 - 25.5 ** 2) / (2 * 25.0 * 3.0)
    tip = np.array([-np.sqrt(1 - u_y ** 2), -u_y])
    both = s.predicted_reading(np.array([[0.0, 0.003], [0.0, -0.005]]), (0.014, 0.014))
    assert np.degrees(np.arccos(both[0] @ tip)) < 2.5
    np.testing.assert_allclose(both[1], -np.array([1.0, 1.0]) / np.sqrt(2), atol=0.03)


def test_the_default_spread_loads_a_patch_at_the_tip_not_the_crescent():
    # 10 um of spread against the rim's 25 mm x 20 mrad = 0.5 mm of height: a patch
    # about 11 degrees wide at the tip; the whole crescent would read at the hole (0, 1),
    # 84 degrees from the tip.
    s = ForceGuidedSearch(GEOMETRY)
    u_y = (25.0 ** 2 + 3.0 ** 2 - 25.5 ** 2) / (2 * 25.0 * 3.0)
    tip = np.array([-np.sqrt(1 - u_y ** 2), -u_y])
    reading = s.predicted_reading([[0.0, 0.003]], (0.014, 0.014))[0]
    assert np.degrees(np.arccos(reading @ tip)) < 12


# -- the press cost --------------------------------------------------------------

def _index(s, xy):
    return int(np.argmin(np.linalg.norm(s._candidates - np.asarray(xy), axis=1)))


def test_the_press_cost_is_the_squared_angle_over_sigma_capped():
    # Flat, pressed at b = (1, -2) mm: a candidate c reads (c - b)/|c - b|. The
    # reading turned by 0.2 rad from the one to a candidate 2 mm toward +x costs
    # (0.2 / 0.35)^2 = 0.3265 there; the reversed one (pi) the cap, 2.25.
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.004, grid=0.001)
    b = np.array([0.001, -0.002])
    c = b + [0.002, 0.0]
    i = _index(s, c)
    u = [np.cos(0.2), np.sin(0.2)]
    np.testing.assert_allclose(s.press_cost(np.r_[b, u, 0, 0])[i], (0.2 / 0.35) ** 2, rtol=1e-9)
    np.testing.assert_allclose(s.press_cost(np.r_[b, -1.0, 0, 0, 0])[i], 2.25, rtol=1e-12)
    assert s.press_cost(np.r_[b, 1.0, 0, 0, 0])[i] == pytest.approx(0.0, abs=1e-12)


def test_a_candidate_within_the_clearance_costs_two_caps():
    # Flat at b = 0, reading +x: a candidate 0.3 mm toward +x is within the 0.5 mm
    # clearance: no rim outside the hole (no reading, the cap) and the peg would
    # have dropped (the cap again): 4.5. One at 0.6 mm agrees: 0.
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.001, grid=0.0003)
    cost = s.press_cost(np.r_[0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    assert cost[_index(s, (0.0003, 0.0))] == pytest.approx(4.5)
    assert cost[_index(s, (0.0006, 0.0))] == pytest.approx(0.0, abs=1e-12)
    assert cost[_index(s, (0.0, 0.0006))] == pytest.approx(min((np.pi / 2 / 0.35) ** 2, 2.25))


def test_the_next_probe_is_the_centroid_within_the_default_band():
    # Summed costs 0 at (3, 0) mm, 3 at (0, 3) mm, 100 elsewhere: the band of 2.5
    # holds (3, 0) alone.
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.003, grid=0.001)
    x = s.initial_state()
    n = len(s.candidate_cost(x))
    cost = np.full(n, 100.0)
    cost[_index(s, (0.003, 0.0))], cost[_index(s, (0.0, 0.003))] = 0.0, 3.0
    x[-n:] = cost
    np.testing.assert_allclose(s.next_probe(x), [0.003, 0.0], atol=1e-15)


# -- the goal of each phase, the tilt's shift included ---------------------------

def test_a_landing_aims_the_bottom_at_the_target_touch_depth_below_the_top_or_the_start():
    s = ForceGuidedSearch(TILTED)
    goal_xy = np.array([0.002, -0.001]) + TO_MODEL
    # 1 mm above the top, P_t = (0.5, 0, 0.5) mm (within the continue threshold: the
    # plan starts at P_g + P_t): the goal is top - 1.5 mm (below start - 1.5 mm).
    P_g, P_t = np.array([0.001, 0.0005, TOP + 0.001]), np.array([0.0005, 0.0, 0.0005])
    a, x = s.decide(state(s, LANDING), obs(P_g, P_t, tilt=TILT), ZERO, REGION_III)
    assert x[0] == LANDING
    np.testing.assert_allclose(a[:3], a_l_for(np.r_[goal_xy, TOP - 0.0015] - (P_g + P_t)),
                               atol=1e-12)
    # 0.5 mm below the top (not yet dropped 1.5 mm): start - 1.5 mm is the lower.
    P_g = np.array([0.001, 0.0005, TOP - 0.0005])
    a, x = s.decide(state(s, LANDING), obs(P_g, tilt=TILT), ZERO, REGION_III)
    assert x[0] == LANDING
    np.testing.assert_allclose(a[:3], a_l_for(np.r_[goal_xy, TOP - 0.002] - P_g), atol=1e-12)


def test_a_landing_that_goes_straight_in_inserts_from_where_it_is():
    # 2 mm below the top, no upward force: in the hole; 10 mm (the default insert
    # step) down from the measured pose, x and y kept.
    s = ForceGuidedSearch(GEOMETRY)
    P_g = np.array([0.0012, -0.0007, TOP - 0.002])
    a, x = s.decide(state(s, LANDING), obs(P_g, P_t=(0, 0, -0.004)), ZERO, REGION_III)
    assert x[0] == INSERT and x[5] == P_g[2]
    np.testing.assert_allclose(a[:3], a_l_for([0.0, 0.0, -0.01]), atol=1e-12)
    assert a.shape == (6,) and not a[3:].any()


def test_a_move_presses_the_bottom_at_the_target_press_depth_below_the_contact():
    s = ForceGuidedSearch(TILTED)
    x0 = state(s, MOVED)
    P_g = np.array([0.0025, -0.0012, x0[3] + 0.001])
    a, x = s.decide(x0, obs(P_g, tilt=TILT), ZERO, REGION_III)
    assert x[0] == PRESSED
    goal = np.r_[np.array([0.002, -0.001]) + TO_MODEL, x0[3] - 0.001]
    np.testing.assert_allclose(a[:3], a_l_for(goal - P_g), atol=1e-12)


def test_an_unsupported_press_aims_unsupported_depth_below_the_start():
    s = ForceGuidedSearch(TILTED)
    x0 = state(s, PRESSED)
    P_g = np.array([0.0025, -0.0012, x0[3] - 0.0005])       # above the drop, no force
    a, x = s.decide(x0, obs(P_g, f=(0, 0, 2.0), tilt=TILT), ZERO, REGION_III)
    assert x[0] == PRESSED and x[4] == 0
    goal = np.r_[np.array([0.002, -0.001]) + TO_MODEL, P_g[2] - 0.003]
    np.testing.assert_allclose(a[:3], a_l_for(goal - P_g), atol=1e-12)


def test_a_press_resting_on_3_5_newtons_is_read_and_lifted_lift_above_the_contact():
    # 3.5 N up is more than the default 3 N: resting. A flat peg (no tilt) with its
    # contact 24 mm toward -x: the reading +x is recorded at P_g; the move aims
    # 1 mm above the contact height at the next probe.
    s = ForceGuidedSearch(GEOMETRY)
    x0 = state(s, PRESSED)
    P_g = np.array([0.0025, -0.0012, x0[3]])
    a, x = s.decide(x0, obs(P_g, f=(0, 0, 3.5), tau=(0, 0.024 * 3.5, 0)), ZERO, REGION_III)
    assert x[0] == MOVED and x[4] == 1
    np.testing.assert_allclose(x[6:12], [0.0025, -0.0012, 1.0, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(a[:3], a_l_for(np.r_[x[1:3], x0[3] + 0.001] - P_g), atol=1e-12)


def test_the_move_after_a_tilted_press_aims_the_bottom_at_the_probe():
    s = ForceGuidedSearch(TILTED)
    x0 = state(s, PRESSED)
    P_g = np.array([0.0025, -0.0012, x0[3]])
    f = (0.0, 0.0, 10.0)
    # The contact 24 mm toward -x of the true bottom B = C + (-0.3, 0.2) mm: about C,
    # tau = (p_B - p_C + (-24 mm, 0)) x f.
    r = np.array([-0.0003 - 0.024, 0.0002, 0.0])
    a, x = s.decide(x0, obs(P_g, f=f, tau=np.cross(r, f), tilt=TILT), ZERO, REGION_III)
    assert x[0] == MOVED
    np.testing.assert_allclose(x[6:12], [0.0022, -0.001, 1.0, 0.0, *TILT], atol=1e-12)
    goal = np.r_[x[1:3] + TO_MODEL, x0[3] + 0.001]
    np.testing.assert_allclose(a[:3], a_l_for(goal - P_g), atol=1e-12)


def test_the_moment_is_taken_about_the_true_bottom_with_a_sideways_force():
    # f = (1, 0.5, 10) N at the rim point 24 mm toward -x of the true bottom B:
    # about B, tau_B = (-24 mm, 0, 0) x f = (0, 0.24, -0.012) N m: the reading is +x
    # exactly; about C the lever has the shift in it, and the reading turns.
    s = ForceGuidedSearch(TILTED)
    x0 = state(s, PRESSED)
    f = np.array([1.0, 0.5, 10.0])
    p_CB = np.array([-0.0003, 0.0002, 0.0])
    tau_C = np.cross(p_CB + [-0.024, 0.0, 0.0], f)
    _, x = s.decide(x0, obs([0.0, 0.0, x0[3]], f=f, tau=tau_C, tilt=TILT), ZERO, REGION_III)
    np.testing.assert_allclose(x[8:10], [1.0, 0.0], atol=1e-12)


def test_with_max_presses_three_the_oldest_press_is_forgotten():
    s = ForceGuidedSearch(GEOMETRY, max_presses=3)
    x = state(s, PRESSED)
    readings = [(0, 0.24, 0), (-0.24, 0, 0), (0, -0.24, 0), (0.24, 0, 0)]   # +x, +y, -x, -y
    where = [(0.001, 0.0), (0.0, 0.002), (-0.003, 0.001), (0.002, 0.003)]
    total = np.zeros(len(s.candidate_cost(x)))
    for (bx, by), tau in zip(where, readings):
        x[0] = PRESSED
        _, x = s.decide(x, obs([bx, by, x[3]], f=(0, 0, 10.0), tau=tau), ZERO, REGION_III)
        total += s.press_cost(np.r_[bx, by, s.hole_direction(tau, (0, 0, 10.0)), 0, 0])
    assert x[4] == 3
    np.testing.assert_allclose(s.presses(x), [[0.0, 0.002, 0.0, 1.0, 0, 0],
                                              [-0.003, 0.001, -1.0, 0.0, 0, 0],
                                              [0.002, 0.003, 0.0, -1.0, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(s.candidate_cost(x), total)   # the sum keeps all four


def test_in_the_hole_and_stuck_it_probes_again_from_lift_above_the_contact():
    s = ForceGuidedSearch(TILTED)
    x0 = state(s, INSERT, last=TOP - 0.003)
    P_g = np.array([0.0021, -0.0011, TOP - 0.0035])      # 0.5 mm deeper: not 1.5 mm
    a, x = s.decide(x0, obs(P_g, f=(0, 0, 20.0), tilt=TILT), ZERO, REGION_III)
    assert x[0] == MOVED
    goal = np.r_[np.array([0.002, -0.001]) + TO_MODEL, x0[3] + 0.001]
    np.testing.assert_allclose(a[:3], a_l_for(goal - P_g), atol=1e-12)
    # Not pushed back (no force): it keeps inserting, 10 mm down from where it is.
    a, x = s.decide(x0, obs(P_g, tilt=TILT), ZERO, REGION_III)
    assert x[0] == INSERT and x[5] == P_g[2]
    np.testing.assert_allclose(a[:3], a_l_for([0, 0, -0.01]), atol=1e-12)
    # Pushed back but 2 mm deeper than the last step (more than drop_depth): going in.
    P_g = np.array([0.0021, -0.0011, TOP - 0.005])
    a, x = s.decide(x0, obs(P_g, f=(0, 0, 20.0), tilt=TILT), ZERO, REGION_III)
    assert x[0] == INSERT and x[5] == P_g[2]
    np.testing.assert_allclose(a[:3], a_l_for([0, 0, -0.01]), atol=1e-12)


def test_the_default_insert_step_is_10_mm():
    # With 50 mm allowed a step the 10 mm is not cut: d = -10 mm = 0.5 a_l 50 mm.
    s = ForceGuidedSearch(dataclasses.replace(GEOMETRY, max_translation=0.05))
    P_g = np.array([0.0012, -0.0007, TOP - 0.002])
    a, x = s.decide(state(s, LANDING), obs(P_g), ZERO, REGION_III)
    assert x[0] == INSERT
    np.testing.assert_allclose(a[:3], [0, 0, -0.01 / 0.025], atol=1e-12)


def test_the_insert_step_keeps_x_and_y_of_the_start():
    s = ForceGuidedSearch(GEOMETRY)
    x0 = state(s, PRESSED, contact=TOP)
    P_g, P_t = np.array([0.0012, -0.0007, TOP - 0.002]), np.array([0.0004, 0.0003, -0.001])
    a, x = s.decide(x0, obs(P_g, P_t), ZERO, REGION_III)
    assert x[0] == INSERT
    # The plan starts at P_g + P_t (|P_t| < 3 mm): the goal is 10 mm below it.
    np.testing.assert_allclose(a[:3], a_l_for([0, 0, -0.01]), atol=1e-12)
    np.testing.assert_allclose(s.start(P_t, P_g), P_g + P_t, atol=1e-15)
    np.testing.assert_allclose(s.start(np.array([0.004, 0, 0]), P_g), P_g, atol=0)


def test_the_landing_step_aims_touch_depth_below_the_top_and_clips_a_l():
    # From 20 mm above the estimate, descending 20 mm a step by the nominal: the
    # goal top - 1.5 mm is 21.5 mm down, cut to 10 mm; the nominal's half gives
    # -10 mm already: a_l z = 0. A nominal that pulls up 20 mm asks a_l z = -4:
    # clipped to -1; one that pushes down 40 mm: +2 -> 1.
    s = ForceGuidedSearch(GEOMETRY)
    for a_n_z, expected in ((-0.02, 0.0), (0.02, -1.0), (-0.04, 1.0)):
        a, x = s.decide(s.initial_state(), obs([0.0, 0.0, TOP + 0.02]),
                        np.array([0, 0, a_n_z, 0, 0, 0]), REGION_III)
        assert x[0] == LANDING
        np.testing.assert_allclose(a[:3], [0, 0, expected], atol=1e-12)
    a, x = s.decide(s.initial_state(), obs([0.0, 0.0, TOP + 0.002]), ZERO, REGION_III)
    np.testing.assert_allclose(a[:3], a_l_for([0, 0, -0.0035]), atol=1e-12)
    a, _ = s.decide(s.initial_state(), obs([0.0, 0.0, TOP + 0.02]), ZERO, REGION_II)
    assert a.shape == (6,) and not a.any()


# -- Drake -----------------------------------------------------------------------

def test_the_probes_port_and_the_1_ms_update():
    s = ForceGuidedSearch(GEOMETRY)
    assert s.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == pytest.approx(0.001)
    c = s.CreateDefaultContext()
    x = state(s, MOVED, presses=3, last=7.0)
    c.SetDiscreteState(x)
    assert s.GetOutputPort("probes").Eval(c)[0] == 3
    assert s.GetOutputPort("phase").Eval(c)[0] == MOVED


def test_a_reading_straight_at_a_diagonal_candidate_costs_nothing_there():
    # Flat, pressed at the estimate: the candidate 19 grid steps along (1, -1) reads
    # its own direction c / |c| (the crescent is symmetric about it), an angle of 0:
    # cost 0, although the dot product of the two unit vectors rounds above 1.
    s = ForceGuidedSearch(GEOMETRY)
    c = np.array([19, -19]) * 0.0003
    u = c / np.linalg.norm(c)
    assert s.press_cost(np.r_[0.0, 0.0, u, 0.0, 0.0])[_index(s, c)] == pytest.approx(0.0, abs=1e-12)
