"""The pick-and-place task diagram's wiring and config (diagrams/pick_and_place.py), by hand
and without episodes (docs/testing.md, "Eighth pass"): the connections its docstring
describes (the policy drives the sub-stepper and the fingers from the controlled frame's
pose and the fingers' state; the observer reads the plant's body poses, the same pose, the
fingers and the policy's phase), the exports, each refusal of the config with its whole
message, the seeded layout and reset, and the helpers. Each test builds its own diagram
(mutmut maps a function to the tests that call it)."""

import dataclasses
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from pydrake.math import RotationMatrix

from diagram_wiring import assert_refused, edges, exported_inputs, exported_outputs
from diagrams import pick_and_place as pp
from diagrams.pick_and_place import MakePickAndPlace, PickAndPlaceConfig, PickAndPlaceEstimate
from diagrams.task_diagram import GetEstimate


STACK = {
    "controller.panda_state <- station.panda_state",
    "station.panda_actuation <- controller.tau",
    "substepper.X_WC <- controller.X_WC",
    "controller.X_WC_desired <- substepper.X_WC_desired",
}
TASK = {
    "pick_place_policy.X_WC <- controller.X_WC",
    "pick_place_policy.gripper_state <- station.gripper_state",
    "substepper.action <- pick_place_policy.action",
    "station.gripper_command <- pick_place_policy.gripper_command",
    "observer.body_poses <- station.body_poses",
    "observer.X_WC <- controller.X_WC",
    "observer.gripper_state <- station.gripper_state",
    "observer.phase <- pick_place_policy.phase",
    # the move's time planned from the arm's predicted joint speeds
    "joint_speed_planner.action <- pick_place_policy.action",
    "joint_speed_planner.panda_state <- station.panda_state",
    "substepper.move_time <- joint_speed_planner.move_time",
}


def test_the_policy_drives_the_arm_and_the_fingers_and_the_observer_reads_the_scene():
    task = MakePickAndPlace(PickAndPlaceConfig())
    d = task.diagram
    assert d.get_name() == "pick_and_place"
    assert edges(d) == STACK | TASK
    ins, outs = set(exported_inputs(d)), exported_outputs(d)
    assert ins == set()                                   # the policy is inside
    assert outs == {
        "success": "observer.success", "done": "observer.done", "dropped": "observer.dropped",
        "reward": "observer.reward", "place_error": "observer.place_error",
        "phase": "pick_place_policy.phase", "step_done": "substepper.step_done",
        "contact_results": "station.contact_results", "panda_state": "station.panda_state",
        "gripper_state": "station.gripper_state"}
    assert task.policy is d.GetSubsystemByName("pick_place_policy")
    assert task.observer is d.GetSubsystemByName("observer")
    assert task.estimate_system is task.policy
    assert task.estimate_parameter == task.policy.estimate_parameter
    assert task.visualizer is None
    assert task.takes_residual is False and task.computes_residual is False


def test_with_meshcat_the_diagram_has_its_visualizer():
    from pydrake.geometry import Meshcat
    task = MakePickAndPlace(PickAndPlaceConfig(), meshcat=Meshcat())
    assert task.visualizer is not None
    assert edges(task.diagram) >= STACK | TASK


def test_the_default_scenario_moves_each_step_within_the_datasheet():
    # the docstring's numbers: 1.5 sub-set-points per mm, 8.5 per degree, 150-tick ramps,
    # a whole move (up to 0.6 m, 150 degrees) in one step, continue within 10 mm; each
    # move's joints within 0.9 of their datasheet speeds
    s = PickAndPlaceConfig().scenario.substepper
    assert (s.substeps_per_mm, s.substeps_per_degree, s.ramp_ticks) == (1.5, 8.5, 150)
    assert PickAndPlaceConfig().joint_speed_margin == 0.9
    assert s.max_translation == 0.6 and s.max_rotation == pytest.approx(math.radians(150))
    assert s.continue_threshold == 0.01
    from diagrams.scenario import FingerGrasp
    from models.scenes.pick_place import PickPlaceScene
    c = PickAndPlaceConfig()
    assert isinstance(c.scenario.grasp, FingerGrasp) and isinstance(c.scene, PickPlaceScene)
    assert c.scene is c.scenario.scene
    assert c.validate() is c


W = "must be [low, high] (m)"


@pytest.mark.parametrize("changes, message", [
    (dict(horizon=2.5), None),
    (dict(workspace_x=[0.5]), "PickAndPlaceConfig.workspace_x = [0.5]: " + W),
    (dict(workspace_x=[0.5, 0.5]), "PickAndPlaceConfig.workspace_x = [0.5, 0.5]: " + W),
    (dict(workspace_y=[0.1, 0.0]), "PickAndPlaceConfig.workspace_y = [0.1, 0.0]: " + W),
    (dict(workspace_y=[0.1, 0.2, 0.3]), "PickAndPlaceConfig.workspace_y = [0.1, 0.2, 0.3]: " + W),
    (dict(workspace_x=[0.19, 0.5]), "PickAndPlaceConfig.workspace_x = [0.19, 0.5]: "
     "must lie within the Panda's reach, [0.2, 0.75] m"),
    (dict(workspace_x=[0.4, 0.76]), "PickAndPlaceConfig.workspace_x = [0.4, 0.76]: "
     "must lie within the Panda's reach, [0.2, 0.75] m"),
    (dict(workspace_y=[-0.41, 0.2]), "PickAndPlaceConfig.workspace_y = [-0.41, 0.2]: must lie within [-0.4, 0.4] m"),
    (dict(workspace_y=[-0.2, 0.41]), "PickAndPlaceConfig.workspace_y = [-0.2, 0.41]: must lie within [-0.4, 0.4] m"),
    (dict(min_separation=0.119), "PickAndPlaceConfig.min_separation = 0.119: must be >= 0.12 m (the supports)"),
    (dict(pose_error=-0.001), "PickAndPlaceConfig.pose_error = -0.001: must be in [0, 0.02] m"),
    (dict(pose_error=0.021), "PickAndPlaceConfig.pose_error = 0.021: must be in [0, 0.02] m"),
    (dict(yaw_error=-0.01), "PickAndPlaceConfig.yaw_error = -0.01: must be in [0, 30 deg] rad"),
    (dict(yaw_error=0.53), "PickAndPlaceConfig.yaw_error = 0.53: must be in [0, 30 deg] rad"),
    (dict(stacked_probability=-0.1), "PickAndPlaceConfig.stacked_probability = -0.1: must be in [0, 1]"),
    (dict(stacked_probability=1.1), "PickAndPlaceConfig.stacked_probability = 1.1: must be in [0, 1]"),
    (dict(approach_height=0.0), "PickAndPlaceConfig.approach_height = 0.0: must be positive (m)"),
    (dict(squeeze_force=0.0), "PickAndPlaceConfig.squeeze_force = 0.0: must be in (0, FingerGrasp.max_force] N"),
    (dict(squeeze_force=60.5), "PickAndPlaceConfig.squeeze_force = 60.5: must be in (0, FingerGrasp.max_force] N"),
    (dict(close_time=0.0), "PickAndPlaceConfig.close_time = 0.0: must be positive (s)"),
    (dict(release_time=0.0), "PickAndPlaceConfig.release_time = 0.0: must be positive (s)"),
])
def test_each_refusal_of_the_config(changes, message):
    assert_refused(PickAndPlaceConfig(), changes, message)   # None: a non-integer horizon


def test_the_bounds_of_the_config_are_valid():
    c = dataclasses.replace(PickAndPlaceConfig(), horizon=1, workspace_x=[0.2, 0.75],
                            workspace_y=[-0.4, 0.4], min_separation=0.12, pose_error=0.02,
                            yaw_error=math.radians(30), stacked_probability=1.0,
                            squeeze_force=60.0, close_time=0.001, release_time=0.001,
                            approach_height=0.001)
    assert c.validate() is c
    assert dataclasses.replace(c, pose_error=0.0, yaw_error=0.0, stacked_probability=0.0,
                               squeeze_force=0.5).validate()


def test_the_motion_limits_are_checked():
    from diagrams.scenario import SubstepperConfig
    c = PickAndPlaceConfig()
    fast = dataclasses.replace(c.scenario, substepper=dataclasses.replace(
        c.scenario.substepper, substeps_per_mm=0.2))          # 5 m/s
    with pytest.raises(ValueError, match="PickAndPlaceConfig"):
        dataclasses.replace(c, scenario=fast).validate()


def test_the_estimate_is_a_vector_of_eight():
    e = PickAndPlaceEstimate(np.array([0.5, 0.1, 0.025]), 0.3, np.array([0.4, -0.2, 0.055]), -1.0)
    np.testing.assert_array_equal(e.vector(), [0.5, 0.1, 0.025, 0.3, 0.4, -0.2, 0.055, -1.0])
    f = PickAndPlaceEstimate.from_vector([1, 2, 3, 4, 5, 6, 7, 8])
    assert f.p_WO.dtype == np.float64 and list(f.p_WO) == [1.0, 2.0, 3.0]
    assert f.yaw_O == 4.0 and type(f.yaw_O) is float
    assert list(f.p_WTarget) == [5.0, 6.0, 7.0] and f.yaw_Target == 8.0 and type(f.yaw_Target) is float
    v = np.arange(8.0)
    g = PickAndPlaceEstimate.from_vector(v)
    v[0] = v[4] = 99.0
    assert g.p_WO[0] == 0.0 and g.p_WTarget[0] == 4.0                     # copies
    assert PickAndPlaceEstimate().vector().tolist() == [0.0] * 8


def _layout_by_hand(config, seed):
    # the draws in the docstring's order: start and target uniform in the workspace until
    # min_separation apart; the supports' order; a support under the start, then under the
    # target, each with the stacked probability; four yaws uniform in [-pi, pi)
    rng = np.random.default_rng(seed)
    lo = np.array([config.workspace_x[0], config.workspace_y[0]])
    hi = np.array([config.workspace_x[1], config.workspace_y[1]])
    while True:
        start, target = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if math.dist(start, target) >= config.min_separation:
            break
    order = list(rng.permutation(2))
    on_start = order.pop() if rng.uniform() < config.stacked_probability else None
    on_target = order.pop() if rng.uniform() < config.stacked_probability else None
    return start, target, rng.uniform(-math.pi, math.pi, 4), on_start, on_target, rng


@pytest.mark.parametrize("p", [0.0, 0.5, 1.0])
def test_the_layout_is_drawn_in_the_workspace_apart_with_supports_by_chance(p):
    config = dataclasses.replace(PickAndPlaceConfig(), stacked_probability=p)
    for seed in range(4):
        start, target, yaws, on_start, on_target = pp.draw_layout(config, np.random.default_rng(seed))
        s, t, y, a, b, _ = _layout_by_hand(config, seed)
        np.testing.assert_array_equal(start, s)
        np.testing.assert_array_equal(target, t)
        np.testing.assert_array_equal(yaws, y)
        assert (on_start, on_target) == (a, b)
        assert math.dist(start, target) >= 0.15
        if p == 0.0:
            assert on_start is None and on_target is None
        if p == 1.0:
            assert {on_start, on_target} == {0, 1}


def test_without_supports_nothing_is_stacked():
    config = PickAndPlaceConfig()
    config = dataclasses.replace(config, stacked_probability=1.0, scenario=dataclasses.replace(
        config.scenario, scene=dataclasses.replace(config.scene, support_sizes=[])))
    _, _, yaws, on_start, on_target = pp.draw_layout(config, np.random.default_rng(0))
    assert on_start is None and on_target is None and yaws.shape == (4,)
    one = dataclasses.replace(config, scenario=dataclasses.replace(
        config.scenario, scene=dataclasses.replace(config.scene, support_sizes=[[0.09, 0.09, 0.03]])))
    _, _, _, on_start, on_target = pp.draw_layout(one, np.random.default_rng(0))
    assert on_start == 0 and on_target is None                 # one support, taken


def test_the_seeded_reset_lays_out_the_scene_and_tells_the_estimate():
    # stacked always, 10 mm and 0.1 rad of estimate error: the object's centre half its 50
    # mm above its support's top (30 or 60 mm), the target's likewise; the supports at the
    # start and the target yawed by the third and fourth yaw
    config = dataclasses.replace(PickAndPlaceConfig(), stacked_probability=1.0, pose_error=0.01,
                                 yaw_error=0.1)
    task = MakePickAndPlace(config)
    ctx = task.diagram.CreateDefaultContext()
    drawn = pp.ResetPickAndPlace(task, config, ctx, np.random.default_rng(3))
    start, target, yaws, a, b, rng = _layout_by_hand(config, 3)
    h = {0: 0.03, 1: 0.06}
    p_WO = [start[0], start[1], h[a] + 0.025]
    p_WT = [target[0], target[1], h[b] + 0.025]
    assert drawn["start"] == pytest.approx(p_WO + [yaws[0]], abs=1e-15)
    assert drawn["target"] == pytest.approx(p_WT + [yaws[1]], abs=1e-15)
    assert drawn["start_support"] == a and drawn["target_support"] == b
    assert type(drawn["start_support"]) is int
    # the errors: two disks of 10 mm and yaws within 0.1 rad, pick then place
    r1, th1, y1 = 0.01 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi), rng.uniform(-0.1, 0.1)
    r2, th2, y2 = 0.01 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi), rng.uniform(-0.1, 0.1)
    est = GetEstimate(task, ctx, PickAndPlaceEstimate)
    np.testing.assert_allclose(est.p_WO, np.add(p_WO, [r1 * math.cos(th1), r1 * math.sin(th1), 0]), atol=1e-15)
    np.testing.assert_allclose(est.p_WTarget, np.add(p_WT, [r2 * math.cos(th2), r2 * math.sin(th2), 0]), atol=1e-15)
    assert est.yaw_O == pytest.approx(yaws[0] + y1, abs=1e-15)
    assert est.yaw_Target == pytest.approx(yaws[1] + y2, abs=1e-15)
    assert drawn["pick_error_m"] == pytest.approx(r1, abs=1e-15)
    assert drawn["place_error_estimate_m"] == pytest.approx(r2, abs=1e-15)
    # the bodies where they were put
    plant = task.stack.station.plant
    pc = plant.GetMyContextFromRoot(ctx)
    X_O = plant.EvalBodyPoseInWorld(pc, task.stack.station.scene.object_body)
    np.testing.assert_allclose(X_O.translation(), p_WO, atol=1e-15)
    np.testing.assert_allclose(X_O.rotation().matrix(), RotationMatrix.MakeZRotation(yaws[0]).matrix(),
                               atol=1e-12)                       # upright, at the first yaw
    for i, xy, yaw in ((a, start, yaws[2 + a]), (b, target, yaws[2 + b])):
        X = plant.EvalBodyPoseInWorld(pc, task.stack.station.scene.fixtures[i])
        np.testing.assert_allclose(X.translation(), [xy[0], xy[1], 0.5 * h[i]], atol=1e-15)
        np.testing.assert_allclose(X.rotation().matrix(), RotationMatrix.MakeZRotation(yaw).matrix(),
                                   atol=1e-12)                   # upright, at its own yaw
    # the observer's truth: the target where it was drawn, so the object there is placed
    rec = pp.PickAndPlaceRecord(task, ctx)
    assert rec["final_phase"] == "approach"                       # the first phase (PHASES[0])
    assert rec["final_distance_m"] == pytest.approx(math.dist(p_WO, p_WT), abs=1e-9)
    assert type(rec["final_tilt_rad"]) is float and rec["final_tilt_rad"] == pytest.approx(0.0, abs=1e-9)
    # the observer's truth holds the target's yaw and the fixtures' positions at reset
    obs = task.observer
    oc = obs.GetMyContextFromRoot(ctx)
    values = [oc.get_numeric_parameter(k).get_value() for k in range(oc.num_numeric_parameter_groups())]
    assert any(np.allclose(v, p_WT + [yaws[1]], atol=1e-15) for v in values if v.size == 4)
    fixture_p = np.concatenate([[start[0], start[1], 0.5 * h[a]] if i == a else
                                [target[0], target[1], 0.5 * h[b]] for i in range(2)])
    assert any(v.size == 6 and np.allclose(v, fixture_p, atol=1e-15) for v in values)
    assert obs.fixtures_standing(oc)


def test_a_reset_on_the_table_parks_the_supports():
    from models.scenes.pick_place import X_WParking
    config = dataclasses.replace(PickAndPlaceConfig(), stacked_probability=0.0)
    task = MakePickAndPlace(config)
    ctx = task.diagram.CreateDefaultContext()
    drawn = pp.ResetPickAndPlace(task, config, ctx, np.random.default_rng(1))
    assert drawn["start"][2] == 0.025 and drawn["target"][2] == 0.025
    assert drawn["start_support"] is None and drawn["target_support"] is None
    assert drawn["pick_error_m"] == 0.0 and drawn["place_error_estimate_m"] == 0.0
    plant = task.stack.station.plant
    pc = plant.GetMyContextFromRoot(ctx)
    for i, body in enumerate(task.stack.station.scene.fixtures):
        np.testing.assert_allclose(plant.EvalBodyPoseInWorld(pc, body).translation(),
                                   X_WParking(config.scene, i).translation(), atol=1e-15)


def test_a_given_layout_and_estimate_are_the_truth_and_what_the_policy_sees():
    config = PickAndPlaceConfig()
    task = MakePickAndPlace(config)
    ctx = task.diagram.CreateDefaultContext()
    layout = (np.array([0.45, -0.1]), np.array([0.55, 0.15]), np.array([0.2, -0.4, 0.0, 0.0]), None, 1)
    given = PickAndPlaceEstimate(np.array([0.451, -0.1, 0.025]), 0.21, np.array([0.55, 0.149, 0.085]), -0.4)
    drawn = pp.ResetPickAndPlace(task, config, ctx, np.random.default_rng(0), estimate=given,
                                 layout=layout)
    assert drawn["start"] == pytest.approx([0.45, -0.1, 0.025, 0.2])
    assert drawn["target"] == pytest.approx([0.55, 0.15, 0.06 + 0.025, -0.4])
    np.testing.assert_allclose(GetEstimate(task, ctx, PickAndPlaceEstimate).vector(), given.vector())
    assert drawn["pick_error_m"] == pytest.approx(0.001) and drawn["place_error_estimate_m"] == pytest.approx(0.001)


def test_the_support_nearest_a_height():
    config = PickAndPlaceConfig()            # the object's centre at 25, 55 or 85 mm
    assert pp.support_for_height(config, 0.02) is None
    assert pp.support_for_height(config, 0.039) is None
    assert pp.support_for_height(config, 0.041) == 0
    assert pp.support_for_height(config, 0.071) == 1
    assert pp.support_for_height(config, 0.09) == 1
    assert pp.support_for_height(config, 0.09, taken=1) == 0
    assert pp.support_for_height(config, 0.05, taken=0) is None


def _demo(x, y, z, yaw, X, Y, Z, YAW):
    pose = lambda *p: SimpleNamespace(position=np.array(p[:3]), yaw=p[3])
    return SimpleNamespace(pick=pose(x, y, z, yaw), place=pose(X, Y, Z, YAW))


def test_a_demonstration_lays_out_the_truth_and_tells_its_estimate():
    config = PickAndPlaceConfig()
    truth = _demo(0.45, -0.1, 0.056, 0.3, 0.6, 0.15, 0.086, -0.2)     # on supports 0 and 1
    est = _demo(0.452, -0.1, 0.05, 0.31, 0.6, 0.148, 0.09, -0.21)
    c, options = pp.FromDemonstration(config, est, truth)
    assert c is config
    start, target, yaws, a, b = options["layout"]
    assert list(start) == [0.45, -0.1] and list(target) == [0.6, 0.15]
    assert list(yaws) == [0.3, -0.2, 0.0, 0.0] and (a, b) == (0, 1)
    e = options["estimate"]
    np.testing.assert_allclose(e.p_WO, [0.452, -0.1, 0.055], atol=1e-15)       # support 0's height
    np.testing.assert_allclose(e.p_WTarget, [0.6, 0.148, 0.085], atol=1e-15)
    assert e.yaw_O == 0.31 and e.yaw_Target == -0.21 and type(e.yaw_O) is float
    # a recording: the estimate is the truth
    _, options = pp.FromDemonstration(config, truth)
    assert options["estimate"].p_WO.tolist() == pytest.approx([0.45, -0.1, 0.055])
    # supports closer than min_separation would collide: both on the table
    close = _demo(0.45, -0.1, 0.056, 0.0, 0.5, -0.05, 0.086, 0.0)             # 71 mm apart
    _, options = pp.FromDemonstration(config, close)
    assert options["layout"][3:] == (None, None)
    assert options["estimate"].p_WO[2] == 0.025 and options["estimate"].p_WTarget[2] == 0.025
    # close on the table: kept on the table
    table = _demo(0.45, -0.1, 0.025, 0.0, 0.5, -0.05, 0.025, 0.0)
    assert pp.FromDemonstration(config, table)[1]["layout"][3:] == (None, None)


def test_a_weld_grasp_is_refused():
    from diagrams.scenario import WeldGrasp
    c = PickAndPlaceConfig()
    with pytest.raises(ValueError, match="^" + re.escape(
            "PickAndPlaceConfig.scenario.grasp must be a !FingerGrasp") + "$"):
        dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, grasp=WeldGrasp())).validate()


def _numbers(system):
    return {k: v for k, v in vars(system).items() if isinstance(v, (float, int, dict))}


def test_the_policy_takes_the_configs_numbers():
    # a config of other numbers, and a 2 ms plant step: the policy built with them written
    # out; its reference yaw is the home yaw plus joint 7's home angle (0.785398 rad: the
    # yaw at which joint 7 is mid-range, the hand yaw falling as joint 7 rises)
    from systems.control.pose_math import hand_yaw
    from systems.pick_and_place.pick_place_policy import PickPlacePolicy
    import copy
    c = PickAndPlaceConfig()
    plant_config = copy.deepcopy(c.scenario.plant_config)
    plant_config.time_step = 0.002
    c = dataclasses.replace(c, approach_height=0.07, squeeze_force=35.0, close_time=0.12,
                            release_time=0.06, scenario=dataclasses.replace(
                                c.scenario, plant_config=plant_config))
    task = MakePickAndPlace(c)
    cplant = task.stack.controller.controller_plant()
    home = hand_yaw(cplant.GetFrameByName("C").CalcPoseInWorld(cplant.CreateDefaultContext()).rotation())
    expected = PickPlacePolicy(reference_yaw=home + 0.785398, home_yaw=home, approach_height=0.07,
                               squeeze_force=35.0, close_time=0.12, release_time=0.06,
                               time_step=0.002)
    assert _numbers(task.policy) == _numbers(expected)
    assert task.policy.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.002
    assert abs(home - (home + 0.785398)) > 0.7         # the two yaws differ


def test_a_demonstrations_target_takes_the_other_support_and_close_supports_go():
    config = PickAndPlaceConfig()
    # both demonstrated on the higher support (object centre 85 mm): the target takes the
    # nearest other, support 0 (55 mm)
    both = _demo(0.45, -0.1, 0.086, 0.0, 0.6, 0.15, 0.086, 0.0)
    assert pp.FromDemonstration(config, both)[1]["layout"][3:] == (1, 0)
    # exactly min_separation apart (0.15 m in y): far enough, as draw_layout's rule
    apart = _demo(0.5, 0.0, 0.056, 0.0, 0.5, 0.15, 0.086, 0.0)
    assert pp.FromDemonstration(config, apart)[1]["layout"][3:] == (0, 1)
    # closer, with one support only (at the start, or at the target): both on the table
    for z0, z1 in ((0.056, 0.025), (0.025, 0.056)):
        one = _demo(0.45, -0.1, z0, 0.0, 0.5, -0.05, z1, 0.0)
        assert pp.FromDemonstration(config, one)[1]["layout"][3:] == (None, None)
