"""The peg-in-hole task diagram's wiring (diagrams/peg_in_hole.py), by hand and without
episodes (docs/testing.md, "Eighth pass"): each connection of thesis figure 4.7 as the
module's docstrings describe it, the exported ports, the parameters each system is built
with (a config whose numbers all differ from the defaults, so that a dropped argument shows),
the refusals, the seeded reset and one learning step's first tick, and the config helpers.

Each test builds its own diagrams (about 0.4 s each: a module fixture would be set up in the
first test only, and mutmut, which maps each function to the tests that call it, would not
run the others against its mutants); the whole file runs in about 10 s unloaded.
Expected values come from the docstrings and the geometry, written out here."""

import dataclasses
import math
import re

import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform, RotationMatrix

from diagram_wiring import assert_refused, edges, exported_inputs, exported_outputs
from diagrams import peg_in_hole as pih
from diagrams.peg_force_search import ForceSearchConfig
from diagrams.peg_in_hole import (MakePegInHole, MixerConfig, NominalConfig, ObservationConfig,
                                  PegInHoleConfig, PegInHoleEstimate, SpiralConfig)
from diagrams.scenario import FingerGrasp, Scenario, WeldGrasp
from diagrams.task_diagram import GetEstimate
from models.residual_actor import ResidualActor, observation_normalization
from models.scenes.peg_hole import PegHoleScene, peg_hole_preset
from systems.control.external_wrench_estimator import ExternalWrenchEstimator
from systems.peg_in_hole.lambda_mixer import LambdaMixer
from systems.peg_in_hole.nominal_region_policy import NominalRegionPolicy

# The connections of every task diagram's compliant stack (diagrams.compliant), which the
# peg diagram keeps: the arm's state to the controller, its torque to the arm, the
# controlled frame's pose to the sub-stepper and the sub-stepper's set-point back.
STACK = {
    "controller.panda_state <- station.panda_state",
    "station.panda_actuation <- controller.tau",
    "substepper.X_WC <- controller.X_WC",
    "controller.X_WC_desired <- substepper.X_WC_desired",
}
# Thesis figure 4.7 as MakePegInHole's docstring and the observer's describe it: the true
# peg pose from the plant's body poses (P on the peg), the estimated pose from the
# controller (the grasp model), the step's goal from the sub-stepper; the nominal policy
# and the mixer read the estimated p_HP; the mixer mixes the nominal's a_n (and region)
# with a_l and its a_t is the sub-stepper's action.
LOOP = {
    "peg_true_pose.body_poses <- station.body_poses",
    "observer.X_WP_true <- peg_true_pose.X_WF",
    "observer.X_WP <- controller.X_WC",
    "observer.X_WP_goal <- substepper.X_WC_goal",
    "nominal_policy.p_HP <- observer.p_HP_estimated",
    "mixer.p_HP <- observer.p_HP_estimated",
    "mixer.a_n <- nominal_policy.a_n",
    "mixer.region <- nominal_policy.region",
    "substepper.action <- mixer.a_t",
}
# What every variant exports (the docstring's list; step_done, contact_results and
# panda_state through FinishTaskDiagram).
OUTPUTS = {
    "observations": "observer.observations", "reward": "observer.reward",
    "success": "observer.success", "slipped": "observer.slipped", "done": "observer.done",
    "lambda": "mixer.lambda", "a_t": "mixer.a_t", "a_n": "nominal_policy.a_n",
    "region": "nominal_policy.region", "step_count": "substepper.step_count",
    "tau": "controller.tau", "step_done": "substepper.step_done",
    "contact_results": "station.contact_results", "panda_state": "station.panda_state",
}


def outputs(system, **inputs) -> dict:
    """Every vector output of ``system`` in a fresh context with these inputs fixed."""
    c = system.CreateDefaultContext()
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(c, value)
    return {system.get_output_port(k).get_name(): np.array(system.get_output_port(k).Eval(c))
            for k in range(system.num_output_ports())}


def actor(**kwargs):
    torch.manual_seed(3)
    return ResidualActor([8], **kwargs).eval()


def search_actor(base, residual_scale):
    search = base == "search_probes"
    offset, scale = observation_normalization(True, True, search)
    return actor(obs_offset=offset, obs_scale=scale, wrench=True, tilt=True, base=base,
                 residual_scale=residual_scale, search=search)


# --- the default (residual) diagram -------------------------------------------------

@pytest.fixture   # per test: mutmut maps a function to the tests that run it (docs/testing.md)
def default_task():
    return MakePegInHole(PegInHoleConfig())


def test_the_residual_diagram_is_the_thesis_loop_with_a_l_an_input(default_task):
    d = default_task.diagram
    assert d.get_name() == "peg_in_hole"
    assert edges(d) == STACK | LOOP
    assert exported_inputs(d) == {"a_l": ["mixer.a_l"]}
    assert exported_outputs(d) == OUTPUTS
    assert d.GetInputPort("a_l").size() == 6
    assert d.GetOutputPort("observations").size() == 10        # P_t 3, Q_t 4, P_g 3
    t = default_task
    assert t.observer is d.GetSubsystemByName("observer")
    assert t.nominal is d.GetSubsystemByName("nominal_policy")
    assert t.mixer is d.GetSubsystemByName("mixer")
    assert t.residual is None and t.search is None and t.visualizer is None
    assert t.estimate_system is t.observer
    assert t.estimate_parameter == t.observer.estimate_parameter
    assert t.takes_residual is True and t.computes_residual is False


def test_the_residual_diagram_holds_the_thesis_systems_and_no_others(default_task):
    names = {default_task.diagram.GetSystems()[k].get_name()
             for k in range(len(default_task.diagram.GetSystems()))}
    assert names == {"station", "controller", "substepper", "peg_true_pose", "observer",
                     "nominal_policy", "mixer"}                  # weld: no squeeze, no estimator


# --- the parameters each system is built with ----------------------------------------

# A scene, nominal policy, mixer and tolerance whose numbers all differ from the defaults
# (and from each other), so that an argument dropped or swapped changes what the systems do.
SCENE = dataclasses.replace(peg_hole_preset("tight"), block_xy=[0.6, 0.05], block_height=0.14,
                            hole_depth=0.12, peg_diameter=0.04, hole_diameter=0.041)
NOMINAL = NominalConfig(plane_height=0.013, align_radius=0.004, search_radius=0.024, step=0.007,
                        descend_step=0.016, touch_step=0.0025, touch_band=[0.0035, 0.0015],
                        diagonal_approach=True)
MIXER = MixerConfig(mode="region", lam=0.4, lambda_outside=0.95, decay_scale=0.11,
                    inserted_depth=0.012)
SUBSTEP = dict(max_translation=0.008, max_rotation=0.05)


def custom_config(**kwargs):
    from diagrams.scenario import SubstepperConfig
    scenario = Scenario(scene=SCENE, grasp=FingerGrasp(),
                        substepper=dataclasses.replace(SubstepperConfig(), **SUBSTEP))
    return PegInHoleConfig(scenario=scenario, nominal=NOMINAL, mixer=MIXER,
                           success_tolerance=0.004, squeeze_force=45.0,
                           observation=ObservationConfig(wrench=True, tilt=True), **kwargs)


@pytest.fixture   # per test: mutmut maps a function to the tests that run it (docs/testing.md)
def custom_task():
    return MakePegInHole(custom_config())


# The hole bottom H of SCENE: at the block's xy, block height less hole depth up (0.02 m).
X_WH = RigidTransform([0.6, 0.05, 0.02])
# Points p_HP (m, in H) in each of the nominal policy's regions and the mixer's zones: far
# beside the block, above it, over the hole, at the top, just inside, deep in the hole.
POINTS = [np.array(p) for p in (
    [-0.13, 0.04, 0.03], [-0.06, -0.02, 0.05], [0.015, 0.01, 0.14], [0.003, -0.002, 0.13],
    [0.0015, 0.001, 0.1205], [0.001, 0.0, 0.117], [0.0, 0.0005, 0.105], [0.02, 0.0, 0.1235],
    [0.03, 0.03, 0.122], [0.0, 0.0, 0.05],
    # each tells one of the config's numbers from its default: just above Pi1 at 0.12 +
    # 0.01 m but below 0.12 + 0.013 m; 3.5 mm off the axis (aligned within 3 mm, not 4);
    # 20 mm off the axis below Pi1 (in the search zone of 24 mm, not 20); in the touch band
    # (3.5 mm below, 1.5 mm above the top) but not in (3, 2) and the other way round;
    # between the block's keep-out squares for a 20 and a 25 mm peg (80 mm + r + 10 mm)
    [-0.11, 0.0, 0.131], [0.0035, 0.0, 0.14], [0.02, 0.002, 0.05], [0.0, 0.0, 0.1168],
    [0.0, 0.0, 0.1218], [-0.112, 0.0, 0.05], [-0.117, 0.0, 0.05])]


def test_the_nominal_policy_takes_the_configs_numbers(custom_task):
    # NominalRegionPolicy from NominalConfig and the scene: the hole depth 0.12 m, the
    # peg's radius 20 mm, the block's half width 80 mm (diagonal approach)
    expected = NominalRegionPolicy(hole_depth=0.12, plane_height=0.013, align_radius=0.004,
                                   search_radius=0.024, step=0.007, descend_step=0.016,
                                   touch_step=0.0025, touch_band=(0.0035, 0.0015),
                                   peg_radius=0.02, block_half_width=0.08)
    for p in POINTS:
        got, want = outputs(custom_task.nominal, p_HP=p), outputs(expected, p_HP=p)
        for name in ("a_n", "region"):
            np.testing.assert_array_equal(got[name], want[name], err_msg=f"{name} at {p}")


def test_without_the_diagonal_approach_the_nominal_ignores_the_block():
    config = custom_config()
    config = dataclasses.replace(config, nominal=dataclasses.replace(NOMINAL, diagonal_approach=False))
    task = MakePegInHole(config)
    expected = NominalRegionPolicy(hole_depth=0.12, plane_height=0.013, align_radius=0.004,
                                   search_radius=0.024, step=0.007, descend_step=0.016,
                                   touch_step=0.0025, touch_band=(0.0035, 0.0015),
                                   peg_radius=0.02, block_half_width=None)
    differs = False
    for p in POINTS:
        got, want = outputs(task.nominal, p_HP=p), outputs(expected, p_HP=p)
        np.testing.assert_array_equal(got["a_n"], want["a_n"], err_msg=f"at {p}")
        with_block = outputs(MakeNominalWithBlock(), p_HP=p)["a_n"]
        differs |= not np.array_equal(with_block, want["a_n"])
    assert differs                 # the points tell the two approaches apart


def MakeNominalWithBlock():
    return NominalRegionPolicy(hole_depth=0.12, plane_height=0.013, align_radius=0.004,
                               search_radius=0.024, step=0.007, descend_step=0.016,
                               touch_step=0.0025, touch_band=(0.0035, 0.0015),
                               peg_radius=0.02, block_half_width=0.08)


def test_the_mixer_takes_the_configs_numbers_and_the_substeppers_limits(custom_task):
    # LambdaMixer from MixerConfig: the inserted height is the hole depth less
    # inserted_depth (0.12 - 0.012 m); the clip is the scenario sub-stepper's 8 mm, 0.05 rad
    expected = LambdaMixer("region", 0.4, max_translation=0.008, max_rotation=0.05,
                           lambda_outside=0.95, decay_scale=0.11, inserted_below=0.108)
    rng = np.random.default_rng(4)
    for p in POINTS + [np.array([0.0, 0.0, 0.1079]), np.array([0.0, 0.0, 0.1081])]:
        for region in (1.0, 2.0, 3.0):
            a_n = rng.uniform(-0.02, 0.02, 6)
            a_l = rng.uniform(-1, 1, 6)
            kw = dict(p_HP=p, a_n=a_n, a_l=a_l, region=[region])
            got, want = outputs(custom_task.mixer, **kw), outputs(expected, **kw)
            for name in ("a_t", "lambda"):
                np.testing.assert_array_equal(got[name], want[name], err_msg=f"{name}: {kw}")


def test_a_mixer_without_an_inserted_depth_never_hands_over_to_the_nominal():
    # inserted_depth 0: the residual acts everywhere (no inserted height): deep in the
    # hole lambda is still below 1
    config = dataclasses.replace(custom_config(), mixer=dataclasses.replace(MIXER, inserted_depth=0.0))
    mixer = MakePegInHole(config).mixer
    expected = LambdaMixer("region", 0.4, max_translation=0.008, max_rotation=0.05,
                           lambda_outside=0.95, decay_scale=0.11, inserted_below=None)
    kw = dict(p_HP=[0.0, 0.0, 0.02], a_n=np.full(6, 0.001), a_l=np.full(6, 0.5), region=[3.0])
    got = outputs(mixer, **kw)
    np.testing.assert_array_equal(got["lambda"], outputs(expected, **kw)["lambda"])
    assert got["lambda"][0] < 1.0


def test_the_observer_is_in_the_scenes_hole_frame_with_the_configs_tolerances(custom_task):
    obs = custom_task.observer
    R = RotationMatrix.MakeXRotation(math.pi)
    goal = RigidTransform(R, [0.602, 0.051, 0.15])

    def at(p_HP_true, p_HP_model=None):
        X_true = RigidTransform(R, X_WH @ np.asarray(p_HP_true, float))
        X_model = RigidTransform(R, X_WH @ np.asarray(p_HP_model if p_HP_model is not None else p_HP_true, float))
        return outputs(obs, X_WP_goal=goal, X_WP=X_model, X_WP_true=X_true, F_C_W=np.zeros(6))

    # in H: the peg 1 mm off the axis, 3 mm up
    o = at([0.001, 0.0, 0.003])
    np.testing.assert_allclose(o["p_HP_estimated"], [0.001, 0.0, 0.003], atol=1e-12)
    np.testing.assert_allclose(o["reward"], [-math.hypot(0.001, 0.003)], atol=1e-12)
    assert o["observations"].size == 18                           # 10 + wrench 6 + tilt 2
    # success within 4 mm of the bottom and the radial clearance (0.5 mm) + 0.5 mm of the axis
    assert at([0.00099, 0.0, 0.0039])["success"][0] == 1.0
    assert at([0.00101, 0.0, 0.0039])["success"][0] == 0.0
    assert at([0.0, 0.0, 0.0041])["success"][0] == 0.0
    assert at([0.0, 0.0, 0.0041])["done"][0] == 0.0 and at([0.0, 0.0, 0.0])["done"][0] == 1.0
    # slipped: the observer's own default 10 mm between the true and the modelled pose
    assert at([0.0, 0.0, 0.02], [0.0, 0.0, 0.0299])["slipped"][0] == 0.0
    assert at([0.0, 0.0, 0.02], [0.0, 0.0, 0.0301])["slipped"][0] == 1.0


def test_the_wrench_estimator_and_the_squeeze_of_a_friction_grasp(custom_task):
    d = custom_task.diagram
    wrench = {"wrench_estimator.panda_state <- station.panda_state",
              "wrench_estimator.tau_external <- station.panda_contact_forces",
              "observer.F_C_W <- wrench_estimator.F_C_W",
              "station.gripper_command <- gripper_squeeze.y0"}
    assert edges(d) == STACK | LOOP | wrench
    assert exported_outputs(d) == {**OUTPUTS, "F_C_W": "wrench_estimator.F_C_W"}
    assert exported_inputs(d) == {"a_l": ["mixer.a_l"]}
    assert d.GetOutputPort("observations").size() == 18
    # the squeeze: target width 0, force 45 N per finger, throughout
    squeeze = d.GetSubsystemByName("gripper_squeeze")
    np.testing.assert_array_equal(outputs(squeeze)["y0"], [0.0, 45.0])
    # the estimator at the tool frame with the payload's weight in contact (fingers)
    cplant = custom_task.stack.controller.controller_plant()
    expected = ExternalWrenchEstimator(cplant, "C", load_body="payload",
                                       load_weight_in_contact=True)
    mine = d.GetSubsystemByName("wrench_estimator")
    rng = np.random.default_rng(2)
    for _ in range(3):
        kw = dict(panda_state=np.concatenate([rng.uniform(-1, 1, 7), np.zeros(7)]),
                  tau_external=rng.uniform(-5, 5, 7))
        np.testing.assert_allclose(outputs(mine, **kw)["F_C_W"], outputs(expected, **kw)["F_C_W"],
                                   rtol=0, atol=1e-12)
    # and its payload weight differs from the no-weight estimate (the flag matters)
    unloaded = ExternalWrenchEstimator(cplant, "C", load_body="payload", load_weight_in_contact=False)
    assert np.abs(outputs(mine, **kw)["F_C_W"] - outputs(unloaded, **kw)["F_C_W"]).max() > 1e-3


def test_a_weld_grasp_with_the_wrench_observation_has_the_estimator_but_no_squeeze():
    config = dataclasses.replace(custom_config(), scenario=dataclasses.replace(
        custom_config().scenario, grasp=WeldGrasp()))
    task = MakePegInHole(config)
    e = edges(task.diagram)
    assert "observer.F_C_W <- wrench_estimator.F_C_W" in e
    assert not any("gripper" in x for x in e)
    cplant = task.stack.controller.controller_plant()
    expected = ExternalWrenchEstimator(cplant, "C", load_body="payload", load_weight_in_contact=False)
    kw = dict(panda_state=np.concatenate([np.full(7, 0.2), np.zeros(7)]), tau_external=np.full(7, 1.0))
    np.testing.assert_allclose(outputs(task.diagram.GetSubsystemByName("wrench_estimator"), **kw)["F_C_W"],
                               outputs(expected, **kw)["F_C_W"], rtol=0, atol=1e-12)


# --- a residual actor inside, and the force search ---------------------------------------

def test_a_residual_actor_inside_feeds_the_mixer_from_the_observations():
    a = actor()
    task = MakePegInHole(PegInHoleConfig(), residual_actor=a)
    d = task.diagram
    assert edges(d) == STACK | LOOP | {"residual_policy.observations <- observer.observations",
                                       "mixer.a_l <- residual_policy.a_l"}
    assert exported_inputs(d) == {}
    assert exported_outputs(d) == {**OUTPUTS, "a_l": "residual_policy.a_l"}
    assert task.residual is d.GetSubsystemByName("residual_policy")
    assert task.takes_residual is False and task.computes_residual is True
    obs = np.linspace(-0.05, 0.05, 10)
    with torch.no_grad():
        want = a(torch.tensor(obs, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(outputs(task.residual, observations=obs)["a_l"], want, rtol=1e-6)


def test_the_force_search_alone_computes_a_l_and_exports_its_phase():
    task = MakePegInHole(PegInHoleConfig(), force_search=True)
    d = task.diagram
    e = edges(d)
    assert "mixer.a_l <- force_search.a_l" in e and "force_search.observations <- observer.observations" in e
    assert "observer.F_C_W <- wrench_estimator.F_C_W" in e    # it observes the wrench and tilt
    assert exported_inputs(d) == {}
    out = exported_outputs(d)
    assert out["a_l"] == "force_search.a_l" and out["phase"] == "force_search.phase"
    assert out["F_C_W"] == "wrench_estimator.F_C_W"
    assert d.GetOutputPort("observations").size() == 18
    assert task.search is d.GetSubsystemByName("force_search") and task.residual is None
    assert task.takes_residual is False and task.computes_residual is True


def test_a_residual_input_over_the_search_is_added_to_its_a_l():
    task = MakePegInHole(PegInHoleConfig(), force_search=True, residual_input=True)
    d = task.diagram
    out = exported_outputs(d)
    assert out["a_search"] == "force_search.a_l" and "a_l" not in out
    assert exported_inputs(d) == {"a_l": ["residual_scale.u0"]}
    assert "mixer.a_l <- force_search.a_l" not in edges(d)
    assert task.takes_residual is True and task.computes_residual is False


def test_a_residual_on_the_probes_observes_the_search_state_too():
    task = MakePegInHole(PegInHoleConfig(), force_search=True, residual_input=True,
                         probe_residual=True)
    d = task.diagram
    assert d.GetOutputPort("observations").size() == 18 + 11     # + the search's state
    assert exported_outputs(d)["observations"] == "search_observations.y0"
    assert exported_inputs(d) == {"a_l": ["probe_shift_select.u0"]}   # into the probe shift
    assert "mixer.a_l <- force_search.a_l" in edges(d)
    assert task.takes_residual is True and task.computes_residual is False


def test_an_actor_on_the_probes_inside_the_diagram():
    config = PegInHoleConfig()
    a = search_actor("search_probes", config.force_search.probe_shift)
    task = MakePegInHole(config, residual_actor=a, force_search=True)
    d = task.diagram
    assert "residual_policy.observations <- search_observations.y0" in edges(d)
    assert exported_outputs(d)["a_l"] == "residual_policy.a_l"
    assert exported_outputs(d)["a_search"] == "force_search.a_l"
    assert task.takes_residual is False and task.computes_residual is True


def test_an_actor_over_the_search_inside_the_diagram():
    config = dataclasses.replace(PegInHoleConfig(), mixer=MixerConfig(residual_scale=0.3))
    task = MakePegInHole(config, residual_actor=search_actor("force_search", 0.3), force_search=True)
    d = task.diagram
    assert "residual_policy.observations <- observer.observations" in edges(d)
    assert exported_inputs(d) == {}
    assert exported_outputs(d)["a_search"] == "force_search.a_l"
    assert task.computes_residual is True and task.takes_residual is False


@pytest.mark.parametrize("kwargs, message", [
    (dict(probe_residual=True, residual_input=True),
     "a residual on the search's probes needs force_search"),
    (dict(force_search=True, probe_residual=True),
     "probe_residual takes the residual as the input a_l (residual_input)"),
    (dict(residual_input=True),
     "residual_input takes a residual over the force search (force_search, no residual_actor)"),
])
def test_the_builders_refusals(kwargs, message):
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        MakePegInHole(PegInHoleConfig(), **kwargs)


def test_an_actor_with_a_residual_input_or_on_another_base_or_scale_is_refused():
    config = PegInHoleConfig()
    with pytest.raises(ValueError, match="^" + re.escape(
            "residual_input takes a residual over the force search (force_search, no residual_actor)") + "$"):
        MakePegInHole(config, residual_actor=search_actor("force_search", 1.0), force_search=True,
                      residual_input=True)
    with pytest.raises(ValueError, match="^" + re.escape(
            "the residual actor was trained on the nominal base; this diagram's is force_search") + "$"):
        MakePegInHole(config, residual_actor=actor(), force_search=True)
    with pytest.raises(ValueError, match="^" + re.escape(
            "the residual actor was trained on the force_search base; this diagram's is nominal") + "$"):
        MakePegInHole(config, residual_actor=search_actor("force_search", 1.0))
    with pytest.raises(ValueError, match="^" + re.escape(
            "the residual actor was trained at mixer.residual_scale 0.5; this task's is 1.0") + "$"):
        MakePegInHole(config, residual_actor=search_actor("force_search", 0.5), force_search=True)
    with pytest.raises(ValueError, match="^" + re.escape(
            "the residual actor was trained at force_search.probe_shift 0.5; this task's is 0.002") + "$"):
        MakePegInHole(config, residual_actor=search_actor("search_probes", 0.5), force_search=True)
    wrench_actor = actor(obs_offset=np.zeros(16), obs_scale=np.ones(16), wrench=True)
    with pytest.raises(ValueError, match="^" + re.escape(
            "the residual actor takes 1 x 16 observations; inside the diagram it must take this "
            "task's 1 x 10 (run a stacked actor with diagrams.baselines.ActorPolicy)") + "$"):
        MakePegInHole(config, residual_actor=wrench_actor)
    stacked = actor(history=2)
    with pytest.raises(ValueError, match=re.escape("the residual actor takes 2 x 10 observations")):
        MakePegInHole(config, residual_actor=stacked)


def test_the_config_is_validated_before_anything_is_built():
    with pytest.raises(ValueError, match=re.escape("PegInHoleConfig.horizon = 0")):
        MakePegInHole(PegInHoleConfig(horizon=0))


# --- the reset and the first tick --------------------------------------------------------

def test_the_seeded_reset_puts_the_peg_in_the_box_and_tells_the_drawn_estimate():
    # thesis geometry at block_xy (0.55, 0): H at (0.55, 0, 0). The reset draws, in this
    # order, the start (uniform in the box, in H), then the estimate error: radius
    # 4 mm x sqrt(u), angle uniform in [0, 2 pi), yaw uniform in [-0.1, 0.1] rad
    config = PegInHoleConfig(hole_xy_error=0.004, hole_yaw_error=0.1)
    task = MakePegInHole(config)
    ctx = task.diagram.CreateDefaultContext()
    drawn = pih.ResetPegInHole(task, config, ctx, np.random.default_rng(11))
    assert drawn == {}
    rng = np.random.default_rng(11)
    u = rng.uniform([-0.14, -0.05, 0.005], [-0.11, 0.05, 0.03])
    r, th = 0.004 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    dyaw = rng.uniform(-0.1, 0.1)
    est = GetEstimate(task, ctx, PegInHoleEstimate)
    np.testing.assert_allclose(est.vector(), [r * math.cos(th), r * math.sin(th), 0.0, dyaw],
                               atol=1e-15)
    # the peg's bottom P where it was drawn (IK to 1e-6 m), the hand at the home posture's
    # orientation (C pointing down, as at the default posture)
    obs_ctx = task.observer.GetMyContextFromRoot(ctx)
    np.testing.assert_allclose(task.observer.p_HP_true(obs_ctx), u, atol=2e-6)
    X_WC = task.stack.controller.GetOutputPort("X_WC").Eval(
        task.stack.controller.GetMyContextFromRoot(ctx))
    cplant = task.stack.controller.controller_plant()
    R_home = cplant.GetFrameByName("C").CalcPoseInWorld(cplant.CreateDefaultContext()).rotation()
    np.testing.assert_allclose(RigidTransform(X_WC).rotation().matrix(), R_home.matrix(), atol=1e-6)
    np.testing.assert_allclose(RigidTransform(X_WC).translation(), [0.55, 0.0, 0.0] + u, atol=2e-6)
    # the record: the distance from the hole bottom
    assert pih.PegInHoleRecord(task, ctx)["final_distance_m"] == pytest.approx(
        np.linalg.norm(u), abs=2e-6)


@pytest.fixture   # per test: mutmut maps a function to the tests that run it (docs/testing.md)
def constant_task():
    # the mixer in constant mode at lambda 0.5 (the residual weighs as much as the
    # nominal); the start over the block, 8 to 10 mm off the hole axis, above Pi1 (the
    # block top 0.13 m + 0.01 m): region II, above the inserted height (0.12 m)
    config = PegInHoleConfig(mixer=MixerConfig(mode="constant", lam=0.5),
                             initial_min=[0.008, 0.008, 0.145], initial_max=[0.01, 0.01, 0.15])
    return config, MakePegInHole(config)


def test_a_given_estimate_is_the_one_told_and_the_first_tick_mixes_a_l_in(constant_task):
    # no error drawn (0 m, 0 rad); the given estimate 3 mm, -2 mm
    config, task = constant_task
    ctx = task.diagram.CreateDefaultContext()
    pih.ResetPegInHole(task, config, ctx, np.random.default_rng(5),
                       estimate=PegInHoleEstimate(0.003, -0.002))
    u = np.random.default_rng(5).uniform([0.008, 0.008, 0.145], [0.01, 0.01, 0.15])
    np.testing.assert_allclose(GetEstimate(task, ctx, PegInHoleEstimate).vector(),
                               [0.003, -0.002, 0.0, 0.0], atol=0)
    d = task.diagram
    a_l = np.array([0.5, -0.5, 0.25, 0.0, 0.0, 0.0])
    d.GetInputPort("a_l").FixValue(ctx, a_l)
    p_est = u - [0.003, -0.002, 0.0]             # in the estimated hole frame
    obs = d.GetOutputPort("observations").Eval(ctx)
    np.testing.assert_allclose(obs[7:10], p_est, atol=2e-6)          # P_g
    np.testing.assert_allclose(obs[0:3], [0, 0, 0], atol=2e-6)        # held: the goal is here
    np.testing.assert_allclose(abs(obs[3]), 1.0, atol=1e-6)           # no rotation error
    assert d.GetOutputPort("region").Eval(ctx)[0] == 2.0
    assert d.GetOutputPort("lambda").Eval(ctx)[0] == 0.5
    # region II: a horizontal move toward the estimated axis
    a_n = np.array(d.GetOutputPort("a_n").Eval(ctx))
    assert a_n[2] == 0.0 and np.all(a_n[3:] == 0.0)
    np.testing.assert_allclose(a_n[:2] / np.linalg.norm(a_n[:2]),
                               -p_est[:2] / np.linalg.norm(p_est[:2]), atol=1e-5)
    # eq. 4.2 with a_l scaled to the sub-stepper's 10 mm and pi/50 rad, then clipped to 10 mm
    mixed = 0.5 * a_n + 0.5 * a_l * np.array([0.01] * 3 + [math.pi / 50] * 3)
    n = np.linalg.norm(mixed[:3])
    if n > 0.01:
        mixed[:3] *= 0.01 / n
    a_t = np.array(d.GetOutputPort("a_t").Eval(ctx))
    np.testing.assert_allclose(a_t, mixed, atol=1e-15)
    assert d.GetOutputPort("step_count").Eval(ctx)[0] == 0.0
    # the first tick (t = 0) starts the step: its goal is the start plus a_t (the peg
    # scene's action frame is H's, aligned with W), the step counted
    from pydrake.systems.analysis import Simulator
    X0 = RigidTransform(task.stack.controller.GetOutputPort("X_WC").Eval(
        task.stack.controller.GetMyContextFromRoot(ctx)))
    sim = Simulator(d, ctx)
    sim.AdvanceTo(0.0015)
    goal = RigidTransform(task.stack.substepper.GetOutputPort("X_WC_goal").Eval(
        task.stack.substepper.GetMyContextFromRoot(ctx)))
    np.testing.assert_allclose(goal.translation(), X0.translation() + a_t[:3], atol=1e-9)
    assert d.GetOutputPort("step_count").Eval(ctx)[0] == 1.0
    obs = d.GetOutputPort("observations").Eval(ctx)
    np.testing.assert_allclose(obs[0:3], a_t[:3], atol=5e-4)        # P_t: the step ahead


# --- the config and its helpers ------------------------------------------------------------

@pytest.mark.parametrize("wrench, tilt, search, size", [
    (False, False, False, 10), (True, False, False, 16), (False, True, False, 12),
    (True, True, False, 18), (True, True, True, 29)])      # + the search's state, 11
def test_the_observation_size_is_the_thesiss_10_and_its_extras(wrench, tilt, search, size):
    o = ObservationConfig(wrench=wrench, tilt=tilt, search=search)
    assert o.size == size and o.stacked_size == size
    assert ObservationConfig(wrench=wrench, tilt=tilt, history=3).stacked_size == 3 * (size - 11 * search)
    assert o.validate() is o


@pytest.mark.parametrize("history", [0, 65, 1.5, True, -1])
def test_the_history_is_an_integer_from_1_to_64(history):
    with pytest.raises(ValueError, match="^" + re.escape(
            f"ObservationConfig.history = {history!r}: must be an integer in [1, 64]") + "$"):
        ObservationConfig(history=history).validate()


def test_the_history_bounds_themselves_are_valid():
    assert ObservationConfig(history=1).validate().history == 1
    assert ObservationConfig(history=64).validate().history == 64
    assert ObservationConfig(history=2.0).validate().stacked_size == 20


@pytest.mark.parametrize("kwargs", [dict(search=True), dict(search=True, wrench=True),
                                    dict(search=True, tilt=True),
                                    dict(search=True, wrench=True, tilt=True, history=2)])
def test_observing_the_search_needs_the_wrench_the_tilt_and_one_observation(kwargs):
    with pytest.raises(ValueError, match="^" + re.escape(
            "ObservationConfig.search observes the force search, which reads the wrench and "
            "the tilt: it needs wrench and tilt true, history 1") + "$"):
        ObservationConfig(**kwargs).validate()


@pytest.mark.parametrize("changes, message", [
    (dict(policy="spiral"), "PegInHoleConfig.policy = 'spiral': must be one of residual, force_search"),
    (dict(mixer=MixerConfig(residual_scale=0.0)),
     "PegInHoleConfig.mixer = " + repr(MixerConfig(residual_scale=0.0)) + ": residual_scale must be in (0, 1]"),
    (dict(mixer=MixerConfig(residual_scale=1.01)),
     "PegInHoleConfig.mixer = " + repr(MixerConfig(residual_scale=1.01)) + ": residual_scale must be in (0, 1]"),
    *[(dict(spiral=SpiralConfig(**{k: 0.0})), "PegInHoleConfig.spiral = " + repr(SpiralConfig(**{k: 0.0}))
       + ": pitch, arc_step, max_radius and inside_depth must be positive (m)")
      for k in ("pitch", "arc_step", "max_radius", "inside_depth")],
    (dict(spiral=SpiralConfig(lift=1.01)), "PegInHoleConfig.spiral = " + repr(SpiralConfig(lift=1.01))
     + ": lift must be in [-1, 1]"),
    (dict(spiral=SpiralConfig(lift=-1.01)), "PegInHoleConfig.spiral = " + repr(SpiralConfig(lift=-1.01))
     + ": lift must be in [-1, 1]"),
    (dict(success_tolerance=0.0), "PegInHoleConfig.success_tolerance = 0.0: must be in (0, 0.1] m "
     "(a success tolerance larger than 10 cm accepts anything)"),
    (dict(success_tolerance=0.1001), "PegInHoleConfig.success_tolerance = 0.1001: must be in (0, 0.1] m "
     "(a success tolerance larger than 10 cm accepts anything)"),
    (dict(horizon=2.5), "PegInHoleConfig.horizon = 2.5: must be a positive integer"),
    (dict(hole_xy_error=-1e-6), "PegInHoleConfig.hole_xy_error = -1e-06: must be in [0, 0.05] m"),
    (dict(hole_xy_error=0.0501), "PegInHoleConfig.hole_xy_error = 0.0501: must be in [0, 0.05] m"),
    (dict(hole_yaw_error=-1e-6), "PegInHoleConfig.hole_yaw_error = -1e-06: must be in [0, pi] rad"),
    (dict(hole_yaw_error=3.1416), "PegInHoleConfig.hole_yaw_error = 3.1416: must be in [0, pi] rad"),
    (dict(initial_min=[0.0, 0.0]), "PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)"),
    (dict(initial_max=[0.0, 0.0, 0.0, 0.0]), "PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)"),
    (dict(initial_min=[-0.1, 0.06, 0.0]), "PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)"),
    # two values, each below the box's top: refused for the count alone
    (dict(initial_min=[-0.2, -0.2]), "PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)"),
    (dict(initial_max=[0.2, 0.2]), "PegInHoleConfig.initial_min must be <= initial_max, 3 values each (m)"),
])
def test_each_refusal_of_the_task_config(changes, message):
    # a non-integer horizon is refused by the scenario check first (models.limits)
    assert_refused(PegInHoleConfig(), changes, None if "horizon" in changes else message)


def test_the_bounds_of_the_task_config_themselves_are_valid():
    c = dataclasses.replace(PegInHoleConfig(), success_tolerance=0.1, hole_xy_error=0.05,
                            hole_yaw_error=math.pi, mixer=MixerConfig(residual_scale=1.0),
                            spiral=SpiralConfig(lift=-1.0), initial_min=[0.0, 0.0, 0.0],
                            initial_max=[0.0, 0.0, 0.0], policy="force_search", horizon=1)
    assert c.validate() is c
    assert dataclasses.replace(c, spiral=SpiralConfig(lift=1.0), hole_xy_error=0.0,
                               hole_yaw_error=0.0).validate()
    config = PegInHoleConfig()
    assert config.scene is config.scenario.scene


def test_the_observation_config_is_validated_with_the_task():
    with pytest.raises(ValueError, match="^" + re.escape(
            "ObservationConfig.history = 0: must be an integer in [1, 64]") + "$"):
        PegInHoleConfig(observation=ObservationConfig(history=0)).validate()


def test_the_force_search_config_is_validated_with_the_task():
    with pytest.raises(ValueError, match="^" + re.escape("ForceSearchConfig.grid = 0.0: must be positive") + "$"):
        dataclasses.replace(PegInHoleConfig(), force_search=ForceSearchConfig(grid=0.0)).validate()


def test_the_squeeze_of_a_friction_grasp_is_at_most_its_force_limit():
    scenario = Scenario(scene=PegHoleScene(), grasp=FingerGrasp(max_force=50.0))
    assert PegInHoleConfig(scenario=scenario, squeeze_force=50.0).validate()
    assert PegInHoleConfig(scenario=scenario, squeeze_force=0.5).validate()    # any positive
    for bad in (0.0, 50.01):
        with pytest.raises(ValueError, match="^" + re.escape(
                f"PegInHoleConfig.squeeze_force = {bad!r}: must be in (0, FingerGrasp.max_force] N") + "$"):
            PegInHoleConfig(scenario=scenario, squeeze_force=bad).validate()
    # a weld grasp does not squeeze: any value passes
    assert PegInHoleConfig(squeeze_force=500.0).validate()


def test_the_estimate_is_a_vector_of_four():
    e = PegInHoleEstimate(0.001, -0.002, 0.003, 0.4)
    v = e.vector()
    assert v.dtype == np.float64 and list(v) == [0.001, -0.002, 0.003, 0.4]
    assert PegInHoleEstimate.from_vector(np.array([1, 2, 3, 4])) == PegInHoleEstimate(1.0, 2.0, 3.0, 4.0)
    assert type(PegInHoleEstimate.from_vector([1, 2, 3, 4]).dx) is float
    assert PegInHoleEstimate().vector().tolist() == [0.0, 0.0, 0.0, 0.0]
    assert PegInHoleEstimate(1, 2, 3, 4).vector().dtype == np.float64      # ints given


def test_the_initial_position_is_drawn_in_the_true_hole_frame():
    # H at (0.6, 0.05, 0.14 - 0.12): the box drawn in H, then moved there
    config = PegInHoleConfig(scenario=Scenario(scene=SCENE), initial_min=[-0.1, 0.0, 0.01],
                             initial_max=[-0.09, 0.02, 0.02])
    u = np.random.default_rng(9).uniform([-0.1, 0.0, 0.01], [-0.09, 0.02, 0.02])
    np.testing.assert_allclose(pih.initial_peg_position(config, np.random.default_rng(9)),
                               [0.6 + u[0], 0.05 + u[1], 0.02 + u[2]], atol=1e-15)


def test_a_demonstrations_hole_moves_the_block_and_its_error_is_the_estimate():
    from types import SimpleNamespace
    hole = lambda x, y: SimpleNamespace(hole=SimpleNamespace(position=np.array([x, y, 0.13])))
    config = PegInHoleConfig()
    c, options = pih.FromDemonstration(config, hole(0.52, 0.03), hole(0.5, 0.04))
    assert c.scene.block_xy == [0.5, 0.04]
    assert type(c.scene.block_xy[0]) is float
    assert options == {"estimate": PegInHoleEstimate(pytest.approx(0.02), pytest.approx(-0.01))}
    assert type(options["estimate"].dx) is float
    assert config.scene.block_xy == [0.55, 0.0]             # a copy
    # a recording: the estimate is the truth, no error
    c, options = pih.FromDemonstration(config, hole(0.52, 0.03))
    assert c.scene.block_xy == [0.52, 0.03]
    assert options["estimate"] == PegInHoleEstimate(0.0, 0.0)
    with pytest.raises(ValueError):                    # validated: off the table's reach
        pih.FromDemonstration(config, hole(float("nan"), 0.0))


def test_the_options_that_perform_each_policy():
    assert pih.PerformOptions(dataclasses.replace(PegInHoleConfig(), policy="force_search")) == \
        {"force_search": True}
    with pytest.raises(ValueError, match="^" + re.escape(
            "PegInHoleConfig.policy = 'force_search' acts through the region mixer "
            "(mixer.mode is 'constant')") + "$"):
        pih.PerformOptions(dataclasses.replace(PegInHoleConfig(), policy="force_search",
                                               mixer=MixerConfig(mode="constant")))
    with pytest.raises(ValueError, match="PegInHoleConfig.policy"):
        pih.PerformOptions(dataclasses.replace(PegInHoleConfig(), policy="nope"))
    options = pih.PerformOptions(PegInHoleConfig())
    assert list(options) == ["residual_actor"]
    shipped = options["residual_actor"]
    assert isinstance(shipped, ResidualActor) and shipped.base == "nominal"
    assert pih.SHIPPED_RESIDUAL.name == "residual.pt" and pih.SHIPPED_RESIDUAL.parent.name == "policies"
    assert pih.SHIPPED_RESIDUAL.is_file()
    assert np.all(pih.ZeroResidual()(np.ones(10)) == np.zeros(6))


def test_configure_replaces_only_what_it_is_given():
    base = PegInHoleConfig()
    assert pih.Configure(base) == base
    c = pih.Configure(base, preset="tight", grasp="friction", friction="big",
                      wall_contact="hydroelastic", top_contact="hydroelastic", mixer="constant",
                      lam=0.3, hole_xy_error=0.006, horizon=40)
    assert c.scene.hole_diameter == pytest.approx(0.051)          # 0.5 mm radial clearance
    assert c.scene.friction == 1.0
    assert c.scene.wall_contact == "hydroelastic" and c.scene.top_contact == "hydroelastic"
    assert isinstance(c.scenario.grasp, FingerGrasp)
    assert c.mixer.mode == "constant" and c.mixer.lam == 0.3
    assert c.mixer.lambda_outside == base.mixer.lambda_outside
    assert c.hole_xy_error == 0.006 and c.horizon == 40
    assert base.mixer.mode == "region" and base.horizon == 60     # a copy
    # a preset keeps the friction and contact models it is given with
    t = pih.Configure(dataclasses.replace(base, scenario=dataclasses.replace(
        base.scenario, scene=dataclasses.replace(base.scene, friction=1.0, top_contact="hydroelastic"))),
        preset="thesis")
    assert t.scene.friction == 1.0 and t.scene.top_contact == "hydroelastic"
    assert t.scene.wall_contact == "point" and t.scene.hole_diameter == 0.06
    w = pih.Configure(dataclasses.replace(base, scenario=dataclasses.replace(
        base.scenario, scene=dataclasses.replace(base.scene, wall_contact="hydroelastic"))),
        preset="tight")
    assert w.scene.wall_contact == "hydroelastic" and w.scene.hole_diameter == pytest.approx(0.051)
    # the friction grasp of a friction config is kept (its own settings), weld replaces it
    f = dataclasses.replace(base, scenario=dataclasses.replace(base.scenario, grasp=FingerGrasp(stiffness=2500.0)))
    assert pih.Configure(f, grasp="friction").scenario.grasp.stiffness == 2500.0
    assert isinstance(pih.Configure(f, grasp="weld").scenario.grasp, WeldGrasp)
    assert pih.Configure(base, friction="small").scene.friction == 0.3
    assert pih.Configure(base, lam=0.7).mixer.mode == "region"
    with pytest.raises(ValueError, match="horizon"):
        pih.Configure(base, horizon=0)


def test_the_names_of_the_grasp_and_the_preset():
    base = PegInHoleConfig()
    assert pih.GraspName(base) == "weld"
    assert pih.GraspName(pih.Configure(base, grasp="friction")) == "friction"
    assert pih.PresetName(PegHoleScene()) == "thesis"
    assert pih.PresetName(peg_hole_preset("tight")) == "tight"
    assert pih.PresetName(dataclasses.replace(peg_hole_preset("tight"), friction=1.0,
                                              top_contact="hydroelastic")) == "tight"
    assert pih.PresetName(dataclasses.replace(PegHoleScene(), hole_diameter=0.055)) == "custom"
    assert pih.PresetName(dataclasses.replace(PegHoleScene(), wall_contact="hydroelastic")) == "thesis"


def test_observing_takes_the_actors_observation():
    config = PegInHoleConfig()
    assert pih.Observing(config, None) is config
    a = actor(obs_offset=np.zeros(18), obs_scale=np.ones(18), wrench=True, tilt=True, history=1)
    o = pih.Observing(config, a).observation
    assert o == ObservationConfig(wrench=True, tilt=True, history=1, search=False)
    a = actor(obs_offset=np.zeros(10), obs_scale=np.ones(10), history=3)
    assert pih.Observing(config, a).observation == ObservationConfig(history=3)
    s = search_actor("search_probes", 0.002)
    assert pih.Observing(config, s).observation == ObservationConfig(wrench=True, tilt=True, search=True)
    with pytest.raises(ValueError, match="history"):
        pih.Observing(config, actor(history=70))
    assert config.observation == ObservationConfig()               # a copy


def test_the_decayed_mixer_takes_the_configs_decay_scale():
    # decayed mode: in region III lambda = clip(||p_HP|| / decay_scale, lambda_min, 1):
    # at 22 mm from H with 0.11 m, 0.2; with the default 0.13 m it would be 0.169
    config = dataclasses.replace(custom_config(), mixer=dataclasses.replace(MIXER, mode="decayed"))
    mixer = MakePegInHole(config).mixer
    got = outputs(mixer, p_HP=[0.0, 0.0, 0.022], a_n=np.zeros(6), a_l=np.zeros(6), region=[3.0])
    # below the inserted height (0.108 m): the nominal alone
    assert got["lambda"][0] == 1.0
    got = outputs(mixer, p_HP=[0.0, 0.0, 0.11], a_n=np.zeros(6), a_l=np.zeros(6), region=[3.0])
    assert got["lambda"][0] == 1.0                                  # 0.11 / 0.11
    config = dataclasses.replace(config, mixer=dataclasses.replace(config.mixer, inserted_depth=0.0))
    mixer = MakePegInHole(config).mixer
    got = outputs(mixer, p_HP=[0.0, 0.0, 0.022], a_n=np.zeros(6), a_l=np.zeros(6), region=[3.0])
    assert got["lambda"][0] == pytest.approx(0.2, abs=1e-15)


def test_with_meshcat_the_diagram_draws_the_scene_and_its_contacts():
    from pydrake.geometry import Meshcat
    meshcat = Meshcat()
    task = MakePegInHole(PegInHoleConfig(), meshcat=meshcat)
    assert task.visualizer is not None
    names = {s.get_name() for s in task.diagram.GetSystems()}
    assert any("meshcat" in n.lower() or "visualizer" in n.lower() for n in names - {
        "station", "controller", "substepper", "peg_true_pose", "observer", "nominal_policy", "mixer"})
    assert edges(task.diagram) >= STACK | LOOP
