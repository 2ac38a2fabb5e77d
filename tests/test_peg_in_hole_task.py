import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from diagrams.peg_in_hole import MakePegInHole, PegInHoleConfig
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import (REGION_I, REGION_II, REGION_III,
                                           NominalRegionPolicy)
from systems.peg_in_hole.peg_hole_observer import PegHoleObserver

# The thesis's sub-stepper limits (SubstepperConfig's defaults): 10 mm, pi/50 rad a step.
LIMITS = dict(max_translation=0.010, max_rotation=np.pi / 50)


def policy():
    return NominalRegionPolicy(hole_depth=0.13, plane_height=0.01, align_radius=0.002,
                               search_radius=0.015, step=0.01, descend_step=0.008)


@pytest.mark.parametrize("p, region", [
    ([0.1, 0.0, 0.05], REGION_I), ([0.1, 0.0, 0.1399], REGION_I),
    ([0.1, 0.0, 0.14], REGION_II), ([0.0021, 0.0, 0.2], REGION_II),
    ([0.002, 0.0, 0.2], REGION_III), ([0.014, 0.0, 0.139], REGION_III),
    ([0.016, 0.0, 0.139], REGION_I)])
def test_region_boundaries_at_the_planes(p, region):
    sys = policy()
    ctx = sys.CreateDefaultContext()
    sys.GetInputPort("p_HP").FixValue(ctx, p)
    assert sys.GetOutputPort("region").Eval(ctx)[0] == region


def test_region_actions():
    sys = policy()
    np.testing.assert_allclose(sys.action([0.1, 0, 0.05]), [0, 0, 0.01, 0, 0, 0])
    np.testing.assert_allclose(sys.action([0.1, 0, 0.139]), [0, 0, 0.006, 0, 0, 0])
    np.testing.assert_allclose(sys.action([0.03, 0.04, 0.2]), [-0.006, -0.008, 0, 0, 0, 0])
    np.testing.assert_allclose(sys.action([0.003, 0.004, 0.2]), [-0.003, -0.004, 0, 0, 0, 0])
    np.testing.assert_allclose(sys.action([0.001, 0, 0.05]), [0, 0, -0.008, 0, 0, 0])


def test_touch_step_near_the_block_top():
    sys = NominalRegionPolicy(hole_depth=0.13, descend_step=0.02, touch_step=0.01,
                              touch_band=(0.003, 0.005))
    for z, step in ((0.1351, 0.02), (0.135, 0.01), (0.131, 0.01), (0.1271, 0.01), (0.127, 0.02),
                    (0.05, 0.02)):
        np.testing.assert_allclose(sys.action([0.001, 0, z])[2], -step, err_msg=f"z = {z}")


def _mix(mixer, a_n, a_l, region, p):
    ctx = mixer.CreateDefaultContext()
    for name, v in (("a_n", a_n), ("a_l", a_l), ("region", [region]), ("p_HP", p)):
        mixer.GetInputPort(name).FixValue(ctx, v)
    return mixer.GetOutputPort("a_t").Eval(ctx), mixer.GetOutputPort("lambda").Eval(ctx)[0]


def test_mixer_constant_mode_arithmetic():
    a_n = np.array([0.004, 0, -0.002, 0, 0, 0.01])
    a_l = np.array([0.5, -0.5, 0, 0, 0, -1.0])
    a, lam = _mix(LambdaMixer("constant", 0.25, **LIMITS), a_n, a_l, REGION_II, [0, 0, 0.1])
    expected = 0.25 * a_n + 0.75 * a_l * np.array([0.01] * 3 + [np.pi / 50] * 3)
    np.testing.assert_allclose(a, expected)
    assert lam == 0.25


def test_mixer_region_mode():
    m = LambdaMixer("region", 0.6, lambda_outside=0.99, **LIMITS)
    _, lam = _mix(m, np.zeros(6), np.zeros(6), REGION_I, [0, 0, 0.2])
    assert lam == 0.99
    _, lam = _mix(m, np.zeros(6), np.zeros(6), REGION_III, [0, 0, 0.2])
    assert lam == 0.6


def test_mixer_gives_the_nominal_alone_down_in_the_hole():
    m = LambdaMixer("region", 0.5, inserted_below=0.12, **LIMITS)
    a_l = [0.5, 0, 1, 0, 0, 0]
    a, lam = _mix(m, [0, 0, -0.02, 0, 0, 0], a_l, REGION_III, [0, 0, 0.1199])
    assert lam == 1.0
    np.testing.assert_allclose(a, [0, 0, -0.01, 0, 0, 0])      # nominal, clipped to 10 mm
    a, lam = _mix(m, [0, 0, -0.02, 0, 0, 0], a_l, REGION_III, [0, 0, 0.1201])
    assert lam == 0.5
    np.testing.assert_allclose(a, [0.0025, 0, -0.005, 0, 0, 0])


def test_mixer_decayed_mode_and_clipping():
    m = LambdaMixer("decayed", decay_scale=0.13, **LIMITS)
    _, lam = _mix(m, np.zeros(6), np.zeros(6), REGION_III, [0, 0, 0.065])
    assert lam == pytest.approx(0.5)
    _, lam = _mix(m, np.zeros(6), np.zeros(6), REGION_III, [0, 0, 0.5])
    assert lam == 1.0
    a, _ = _mix(LambdaMixer("constant", 0.0, **LIMITS), np.zeros(6), [1, 1, 1, 1, 1, 1], REGION_III, [0, 0, 0])
    assert np.linalg.norm(a[:3]) == pytest.approx(0.01)
    assert np.linalg.norm(a[3:]) == pytest.approx(np.pi / 50)


@pytest.mark.parametrize("kw", [dict(mode="random"), dict(mode="constant", lam=1.5)])
def test_mixer_rejects_bad_config(kw):
    with pytest.raises(ValueError, match="mode|lam"):
        LambdaMixer(**LIMITS, **kw)


def test_observation_reward_success_on_hand_built_poses():
    X_WH = RigidTransform([0.5, 0.0, 0.0])
    obs = PegHoleObserver(X_WH)
    ctx = obs.CreateDefaultContext()
    goal = RigidTransform(RollPitchYaw(0, 0, 0.1), [0.5, 0.0, 0.10])
    actual = RigidTransform([0.5, 0.003, 0.12])
    obs.GetInputPort("X_WP_goal").FixValue(ctx, goal)
    obs.GetInputPort("X_WP").FixValue(ctx, actual)
    obs.GetInputPort("X_WP_true").FixValue(ctx, actual)
    o = obs.GetOutputPort("observations").Eval(ctx)
    np.testing.assert_allclose(o[:3], [0, -0.003, -0.02], atol=1e-12)
    np.testing.assert_allclose(o[3:7], [np.cos(0.05), 0, 0, np.sin(0.05)], atol=1e-12)
    np.testing.assert_allclose(o[7:], [0, 0.003, 0.12], atol=1e-12)
    assert obs.GetOutputPort("reward").Eval(ctx)[0] == pytest.approx(-np.hypot(0.003, 0.12))
    assert obs.GetOutputPort("success").Eval(ctx)[0] == 0
    # An estimate error moves the observation but not the reward.
    obs.SetHoleEstimateError(ctx, 0.008, 0.0)
    o = obs.GetOutputPort("observations").Eval(ctx)
    np.testing.assert_allclose(o[7:], [-0.008, 0.003, 0.12], atol=1e-12)
    assert obs.GetOutputPort("reward").Eval(ctx)[0] == pytest.approx(-np.hypot(0.003, 0.12))
    obs.GetInputPort("X_WP_true").FixValue(ctx, RigidTransform([0.5, 0.002, 0.003]))
    assert obs.GetOutputPort("success").Eval(ctx)[0] == 1
    assert obs.GetOutputPort("slipped").Eval(ctx)[0] == 1       # 12 cm from the grasp model
    assert obs.GetOutputPort("reward").Eval(ctx)[0] == -2.0
    # Down in the hole against its wall (5 mm off the axis) is a success; down
    # on the table beside the block is not, nor is hanging 6 mm above the bottom.
    for p_HP, expected in (([0.005, 0.0, 0.002], 1), ([0.0, 0.04, 0.0], 0), ([0.0, 0.0, 0.006], 0)):
        obs.GetInputPort("X_WP_true").FixValue(ctx, RigidTransform(np.add([0.5, 0.0, 0.0], p_HP)))
        assert obs.GetOutputPort("success").Eval(ctx)[0] == expected, p_HP


@pytest.fixture(scope="module")
def task_diagram():
    return MakePegInHole(PegInHoleConfig()).diagram


def test_no_feedthrough_from_a_l_to_observations(task_diagram):
    a_l = task_diagram.GetInputPort("a_l").get_index()
    obs = task_diagram.GetOutputPort("observations").get_index()
    assert not task_diagram.HasDirectFeedthrough(a_l, obs)
    task_diagram.CreateDefaultContext()     # builds: no algebraic loop


@pytest.mark.parametrize("field, value", [("horizon", 0), ("hole_xy_error", -0.001),
                                          ("success_tolerance", 0.0)])
def test_invalid_task_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        MakePegInHole(PegInHoleConfig(**{field: value}))


def test_seeded_episode_is_deterministic():
    from diagrams.baselines import NominalPolicy
    from diagrams.episode import TaskEpisode
    ep = TaskEpisode("peg_in_hole", PegInHoleConfig(hole_xy_error=0.008))
    runs = []
    for _ in range(2):
        obs = [ep.reset(7)]
        for _ in range(4):
            obs.append(ep.step(NominalPolicy()(obs[-1]))[0])
        runs.append(np.array(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.linalg.norm(runs[0][-1][7:] - runs[0][0][7:]) > 0.02     # it moved


def test_the_nominal_policy_defaults_are_the_shipped_config():
    """A NominalRegionPolicy built with its own defaults is the one that ships
    (diagrams.peg_in_hole.NominalConfig), so its tests test what runs."""
    import dataclasses
    import inspect
    from diagrams.peg_in_hole import NominalConfig
    defaults = {k: p.default for k, p in inspect.signature(NominalRegionPolicy).parameters.items()}
    for f in dataclasses.fields(NominalConfig):
        if f.name == "diagonal_approach":       # the block's half width, from the scene
            continue
        shipped = getattr(NominalConfig(), f.name)
        assert (list(defaults[f.name]) if f.name == "touch_band" else defaults[f.name]) == shipped, f.name
