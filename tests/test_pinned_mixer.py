"""The lambda mixer (eq. 4.2) pinned in every mode and every region, through its ports:
lambda by hand from the mode's definition (docs/peg_in_hole.md, the class docstring),
a_t = lambda a_n + (1 - lambda) a_l scaled to 10 mm and pi/50 rad, worked out by hand
with actions small enough that no clipping applies."""

import numpy as np
import pytest

from systems.peg_in_hole.lambda_mixer import LambdaMixer as _LambdaMixer

# The shipped sub-stepper's limits (SubstepperConfig: 10 mm and pi/50 rad a learning step),
# which the systems now take from the scenario.
LIMITS = dict(max_translation=0.010, max_rotation=np.pi / 50)


def LambdaMixer(*args, **kwargs):
    return _LambdaMixer(*args, **{**LIMITS, **kwargs})


I, II, III = 1, 2, 3
A_N = np.array([0.002, -0.001, -0.004, 0.0, 0.0, 0.0])          # m, rad
A_L = np.array([0.5, 0.2, -0.1, 0.3, 0.0, -0.2])                # normalised
SCALE = np.array([0.01] * 3 + [np.pi / 50] * 3)


def _eval(mixer, region, p_HP, a_n=A_N, a_l=A_L):
    ctx = mixer.CreateDefaultContext()
    for name, value in (("a_n", a_n), ("a_l", a_l), ("region", [region]), ("p_HP", p_HP)):
        mixer.GetInputPort(name).FixValue(ctx, np.asarray(value, float))
    return mixer.GetOutputPort("a_t").Eval(ctx), mixer.GetOutputPort("lambda").Eval(ctx)[0]


def _expected(lam):
    return lam * A_N + (1.0 - lam) * A_L * SCALE


# p_HP with |p_HP| = 0.052 m: decayed would give 0.052 / 0.13 = 0.4 wherever it applied.
P = [0.0, 0.048, 0.02]


@pytest.mark.parametrize("mode, region, lam", [
    ("constant", I, 0.3), ("constant", II, 0.3), ("constant", III, 0.3),
    ("region", I, 0.9), ("region", II, 0.9), ("region", III, 0.3),
    ("decayed", I, 0.9), ("decayed", II, 0.9),       # no decay outside region III
    ("decayed", III, 0.4),
])
def test_lambda_and_the_mix_in_each_mode_and_region(mode, region, lam):
    m = LambdaMixer(mode, 0.3, lambda_outside=0.9, decay_scale=0.13, lambda_min=0.05)
    a_t, got = _eval(m, region, P)
    assert got == pytest.approx(lam, abs=1e-12)
    np.testing.assert_allclose(a_t, _expected(lam), atol=1e-15)


@pytest.mark.parametrize("p_HP, lam", [
    ([0.0, 0.0, 0.0], 0.2),               # at the hole: the floor, not 0
    ([0.0, 0.0, 0.013], 0.2),             # 0.013 / 0.13 = 0.1 < lambda_min
    ([0.003, 0.0, 0.026], np.hypot(0.003, 0.026) / 0.13),    # 0.2013: just above the floor
    ([0.0, 0.0, 0.0455], 0.35),           # 0.0455 / 0.13
    ([0.1, 0.1, 0.1], 1.0),               # far: 1 at most
])
def test_the_decay_is_floored_at_lambda_min_and_capped_at_one(p_HP, lam):
    m = LambdaMixer("decayed", decay_scale=0.13, lambda_min=0.2)
    a_t, got = _eval(m, III, p_HP)
    assert got == pytest.approx(lam, abs=1e-12)
    np.testing.assert_allclose(a_t, _expected(lam), atol=1e-15)


@pytest.mark.parametrize("mode", ["constant", "region", "decayed"])
@pytest.mark.parametrize("region", [I, II, III])
def test_below_the_inserted_height_every_mode_gives_the_nominal_alone(mode, region):
    m = LambdaMixer(mode, 0.3, lambda_outside=0.9, inserted_below=0.05)
    a_t, lam = _eval(m, region, [0.001, 0.0, 0.0499])
    assert lam == 1.0
    np.testing.assert_allclose(a_t, A_N, atol=1e-15)
    _, lam = _eval(m, region, [0.001, 0.0, 0.0501])
    assert lam < 1.0


def test_the_residual_is_clipped_to_one_before_it_is_scaled():
    m = LambdaMixer("constant", 0.5)
    a_t, _ = _eval(m, III, P, a_n=np.zeros(6), a_l=[3.0, -0.2, 0, 0, 0, 0])
    np.testing.assert_allclose(a_t, [0.005, -0.001, 0, 0, 0, 0], atol=1e-15)


def test_the_defaults_are_the_thesis_mixer():
    """region mode, lambda 0.5 in III, 0.99 outside, decay over 0.13 m, floor 0.01, no
    inserted height (docs/peg_in_hole.md)."""
    m = LambdaMixer()
    assert _eval(m, III, P)[1] == 0.5 and _eval(m, II, P)[1] == 0.99
    assert _eval(m, III, [0, 0, -0.5])[1] == 0.5          # no inserted height by default
    d = LambdaMixer("decayed")
    assert _eval(d, III, [0, 0, 0.0455])[1] == pytest.approx(0.35)
    assert _eval(d, III, [0, 0, 0.0])[1] == 0.01


def test_a_residual_below_minus_one_is_clipped_too():
    a_t, _ = _eval(LambdaMixer("constant", 0.5), III, P, a_n=np.zeros(6), a_l=[-3.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(a_t, [-0.005, 0, 0, 0, 0, 0], atol=1e-15)


def test_integer_actions_are_mixed_as_floats():
    m = LambdaMixer("constant", 0.5)
    np.testing.assert_allclose(m.mix([0, 0, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0], III, P), [0.005, 0, 0, 0, 0, 0])
    assert m.mix([0] * 6, [1, 0, 0, 0, 0, 0], III, P).dtype == np.float64


@pytest.mark.parametrize("kw, match", [
    (dict(mode="random"), r"mode = 'random': choose one of \('constant', 'region', 'decayed'\)"),
    (dict(lam=1.5), r"^lam = 1.5: must be in \[0, 1\]$"),
    (dict(lam=-0.1), r"^lam = -0.1: must be in \[0, 1\]$"),
    (dict(lambda_outside=1.01), r"^lambda_outside = 1.01: must be in \[0, 1\]$"),
    (dict(lambda_min=-0.01), r"^lambda_min = -0.01: must be in \[0, 1\]$"),
    (dict(decay_scale=0.0), r"^decay_scale must be positive \(m\)$"),
])
def test_bad_settings_are_refused_naming_them(kw, match):
    with pytest.raises(ValueError, match=match):
        LambdaMixer(**kw)


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_the_bounds_of_lambda_are_accepted(value):
    LambdaMixer(lam=value, lambda_outside=value, lambda_min=value)


def test_at_the_inserted_height_itself_lambda_is_still_the_modes():
    """'once the peg is below it': z = inserted_below exactly is not below (the twelfth
    pass found the boundary unchecked, docs/testing.md)."""
    _, lam = _eval(LambdaMixer("constant", 0.3, inserted_below=0.05), III, [0.001, 0.0, 0.05])
    assert lam == 0.3


@pytest.mark.parametrize("limits", [dict(max_translation=0.0), dict(max_rotation=0.0),
                                    dict(max_translation=-0.01, max_rotation=-0.1)])
def test_the_step_limits_must_be_positive(limits):
    with pytest.raises(ValueError, match=r"^max_translation \(m\) and max_rotation \(rad\) "
                                         r"must be positive$"):
        LambdaMixer("region", 0.5, **limits)
