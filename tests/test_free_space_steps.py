"""Longer learning steps in free space (SubstepperConfig.free_space_translation): the
nominal policy's regions I and II step up to ``approach_step``, the mixer clips there to
``free_translation`` and in region III to ``max_translation`` as before (which stays the
scale of a_l), the scenario refuses a free-space step shorter than the contact one, and in
a task episode the goal moves 30 mm a step in the approach and at most 10 mm by the block.
Every expected number is worked out by hand from the class docstrings."""

import dataclasses

import numpy as np
import pytest

from diagram_wiring import assert_refused

from diagrams.peg_in_hole import PegInHoleConfig
from diagrams.scenario import Scenario, SubstepperConfig
from models.scenes.peg_hole import PegHoleScene
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import (REGION_I, REGION_II, REGION_III,
                                                       NominalRegionPolicy)

DEPTH = 0.13            # m: the block top above the hole bottom; Pi1 at 0.14 m


def _nominal(approach_step=0.03):
    return NominalRegionPolicy(hole_depth=DEPTH, plane_height=0.01, step=0.01,
                               block_half_width=0.05, peg_radius=0.025,
                               approach_step=approach_step)


def test_region_one_rises_and_approaches_by_the_approach_step():
    """p = (0.3, 0, 0): rise min(30 mm, 0.14 + 5 mm - 0) = 30 mm and 30 mm toward the
    axis (the keep-out square 0.085 m is far), together scaled to one 30 mm step."""
    a = _nominal().action([0.3, 0.0, 0.0])
    s = 0.03 / np.sqrt(2.0)
    np.testing.assert_allclose(a, [-s, 0.0, s, 0, 0, 0], rtol=1e-12, atol=1e-15)


def test_the_rise_still_ends_half_a_contact_step_above_pi1():
    """At z = 0.139 m, inside the keep-out square (no horizontal move), the rise is
    0.145 - 0.139 = 6 mm, not 30: the approach ends at the same height as with 10 mm
    steps (Pi1 + 5 mm)."""
    np.testing.assert_allclose(_nominal().action([0.06, 0.0, 0.139]), [0, 0, 0.006, 0, 0, 0],
                               atol=1e-12)


def test_region_two_moves_30_mm_then_lands_on_the_axis():
    p_far, p_near = [0.05, 0.0, 0.142], [0.02, 0.0, 0.142]
    nominal = _nominal()
    assert nominal.region(p_far) == nominal.region(p_near) == REGION_II
    np.testing.assert_allclose(nominal.action(p_far), [-0.03, 0, 0, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(nominal.action(p_near), [-0.02, 0, 0, 0, 0, 0], atol=1e-15)
    # With the default (no approach_step) the same point moves one 10 mm step.
    np.testing.assert_allclose(_nominal(None).action(p_far), [-0.01, 0, 0, 0, 0, 0], atol=1e-15)


def test_region_three_keeps_its_contact_steps():
    nominal = _nominal()
    for p, dz in (([0.0, 0.0, 0.2], -0.02), ([0.0, 0.0, DEPTH], -0.003)):
        assert nominal.region(p) == REGION_III
        np.testing.assert_allclose(nominal.action(p), [0, 0, dz, 0, 0, 0], atol=1e-15)


def test_the_approach_step_must_be_positive():
    with pytest.raises(ValueError, match=r"^approach_step = 0.0: must be positive \(m\)$"):
        _nominal(0.0)


def _mixer(**kw):
    return LambdaMixer("region", 0.5, max_translation=0.01, max_rotation=np.pi / 50,
                       lambda_outside=0.99, **kw)


def test_the_mixer_clips_free_space_steps_to_the_free_translation():
    """a_n = 30 mm along x, a_l = 0: outside region III 0.99 x 30 = 29.7 mm passes the
    30 mm clip; in region III 0.5 x 30 = 15 mm is clipped to 10 mm."""
    a_n, a_l, p = [0.03, 0, 0, 0, 0, 0], np.zeros(6), [0.05, 0.0, 0.142]
    mixer = _mixer(free_translation=0.03)
    for region in (REGION_I, REGION_II):
        np.testing.assert_allclose(mixer.mix(a_n, a_l, region, p), [0.0297, 0, 0, 0, 0, 0],
                                   rtol=1e-12)
    np.testing.assert_allclose(mixer.mix(a_n, a_l, REGION_III, p), [0.01, 0, 0, 0, 0, 0],
                               rtol=1e-12)
    # Without it the clip is 10 mm everywhere, as in the thesis.
    np.testing.assert_allclose(_mixer().mix(a_n, a_l, REGION_II, p), [0.01, 0, 0, 0, 0, 0],
                               rtol=1e-12)


def test_a_l_is_still_scaled_to_the_contact_limit():
    """constant lambda 0, a_l = 1 along x in region II: 1 x 10 mm, not 30."""
    mixer = LambdaMixer("constant", 0.0, max_translation=0.01, max_rotation=np.pi / 50,
                        free_translation=0.03)
    np.testing.assert_allclose(mixer.mix(np.zeros(6), [1, 0, 0, 0, 0, 0], REGION_II,
                                         [0.05, 0.0, 0.142]), [0.01, 0, 0, 0, 0, 0], rtol=1e-12)


def test_a_free_translation_below_the_contact_limit_is_refused():
    with pytest.raises(ValueError, match=r"^free_translation = 0.005: must be at least "
                                         r"max_translation \(0.01 m\)$"):
        _mixer(free_translation=0.005)


def _scenario(free):
    return Scenario(scene=PegHoleScene(),
                    substepper=dataclasses.replace(SubstepperConfig(), free_space_translation=free))


@pytest.mark.parametrize("free", [0.005, 1.5])
def test_the_scenario_refuses_a_free_space_step_outside_its_range(free):
    assert_refused(_scenario(0.0), {"substepper": _scenario(free).substepper},
                   f"Scenario.substepper.free_space_translation = {free}: 0 (off) or in "
                   "[max_translation 0.01, 1.0] m")


@pytest.mark.parametrize("free, largest", [(0.0, 0.01), (0.01, 0.01), (0.03, 0.03), (1.0, 1.0)])
def test_the_substeppers_clip_is_the_larger_limit(free, largest):
    assert _scenario(free).validate().substepper.largest_translation == largest


def test_in_an_episode_the_approach_steps_30_mm_and_the_contact_steps_10():
    """The thesis scene with 30 mm free-space steps and a zero a_l: the goal (observation
    P_g + P_t, in H) moves 30 mm a step in region I (beside the block, below the mixer's
    inserted height 0.13 - 0.01 m, where lambda is 1), 0.99 x 30 mm in region II (lambda
    0.99 outside region III), and never more than 10 mm once the nominal is in region III."""
    from diagrams.episode import TaskEpisode
    scene = PegHoleScene()
    episode = TaskEpisode("peg_in_hole", PegInHoleConfig(scenario=_scenario(0.03), horizon=30))
    nominal = NominalRegionPolicy(hole_depth=scene.hole_depth, approach_step=0.03,
                                  block_half_width=0.5 * scene.block_width)
    obs = episode.reset(3)
    goals, regions = [obs[7:10] + obs[:3]], []
    for _ in range(14):
        regions.append(nominal.region(obs[7:10]))
        obs = episode.step(np.zeros(6))[0]
        goals.append(obs[7:10] + obs[:3])
    steps = np.linalg.norm(np.diff(goals, axis=0), axis=1)
    regions = np.array(regions)
    assert {REGION_I, REGION_II, REGION_III} <= set(regions)
    assert max(steps[regions == REGION_I]) == pytest.approx(0.03, abs=1e-9)
    assert max(steps[regions == REGION_II]) == pytest.approx(0.0297, abs=1e-9)
    assert max(steps[regions == REGION_III]) <= 0.01 + 1e-9
