"""The screw task diagram's wiring and config (diagrams/screw.py), by hand and without
episodes (docs/testing.md, "Eighth pass"): the connections (the policy reads X_WC, the
estimate, the fingers' width (the sum of both finger positions) and joint 7 (entry 6 of the
arm's state); it drives the sub-stepper and the fingers; the observer reads the nut's joint
state and torque and the policy's done), the exports, the policy's and the observer's
numbers, each refusal of the config with its whole message, the seeded reset and the
helpers. Each test builds its own diagram (mutmut maps a function to the tests that call it)."""

import dataclasses
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from diagram_wiring import assert_refused, edges, exported_outputs
from diagrams import screw as sc
from diagrams.screw import MakeScrew, ScrewConfig, ScrewEstimate
from diagrams.task_diagram import GetEstimate
from systems.screw.screw_observer import ScrewObserver
from systems.screw.screw_policy import ScrewPolicy, ScrewTuning


STACK = {
    "controller.panda_state <- station.panda_state",
    "station.panda_actuation <- controller.tau",
    "substepper.X_WC <- controller.X_WC",
    "controller.X_WC_desired <- substepper.X_WC_desired",
}


def _numbers(system):
    return {k: v for k, v in vars(system).items()
            if isinstance(v, (float, int, dict, tuple)) or v is None}


def test_the_policy_turns_the_nut_and_the_observer_counts_it():
    task = MakeScrew(ScrewConfig())
    d = task.diagram
    assert d.get_name() == "screw"
    assert edges(d) == STACK | {
        "finger_width.u0 <- station.gripper_state", "joint7.u0 <- station.panda_state",
        "screw_policy.X_WC <- controller.X_WC", "screw_policy.nut_estimate <- nut_estimate.y0",
        "screw_policy.finger_width <- finger_width.y0", "screw_policy.q7 <- joint7.y0",
        "substepper.action <- screw_policy.action",
        "station.gripper_command <- screw_policy.gripper_command",
        "observer.nut_state <- station.object_state",
        "observer.nut_contact_torque <- station.object_contact_forces",
        "observer.done <- screw_policy.done",
        # the seat felt: the external wrench from the joints' external torques
        "wrench_estimator.panda_state <- station.panda_state",
        "wrench_estimator.tau_external <- station.panda_contact_forces",
        "screw_policy.F_C_W <- wrench_estimator.F_C_W"}
    assert d.num_input_ports() == 0
    assert exported_outputs(d) == {
        "success": "observer.success", "done": "observer.done", "reward": "observer.reward",
        "turns": "observer.turns", "peak_torque": "observer.peak_torque",
        "counts": "screw_policy.counts", "phase": "screw_policy.phase",
        "step_done": "substepper.step_done", "contact_results": "station.contact_results",
        "panda_state": "station.panda_state", "gripper_state": "station.gripper_state"}
    assert task.policy is d.GetSubsystemByName("screw_policy")
    assert task.observer is d.GetSubsystemByName("observer")
    assert task.nut_estimate is d.GetSubsystemByName("nut_estimate")
    assert task.estimate_system is task.nut_estimate and task.estimate_parameter == 0
    assert task.pitch == 0.0025 and task.visualizer is None
    # the width: the two finger positions summed (the gripper state's first two entries);
    # joint 7: the arm state's entry 6
    w = d.GetSubsystemByName("finger_width")
    c = w.CreateDefaultContext()
    w.get_input_port().FixValue(c, [0.011, 0.013, 0.5, -0.7])
    np.testing.assert_allclose(w.get_output_port().Eval(c), [0.024], atol=1e-15)
    j = d.GetSubsystemByName("joint7")
    c = j.CreateDefaultContext()
    j.get_input_port().FixValue(c, np.arange(14.0) * 0.1)
    np.testing.assert_allclose(j.get_output_port().Eval(c), [0.6], atol=1e-15)


def test_with_meshcat_the_diagram_has_its_visualizer():
    from pydrake.geometry import Meshcat
    assert MakeScrew(ScrewConfig(), meshcat=Meshcat()).visualizer is not None


def _other_config(**kwargs):
    import copy
    c = ScrewConfig()
    plant_config = copy.deepcopy(c.scenario.plant_config)
    plant_config.time_step = 0.002
    return dataclasses.replace(c, squeeze_force=35.0, seat_tolerance=0.03,
                               policy=ScrewTuning(close_time=0.15, open_width=0.045),
                               scenario=dataclasses.replace(c.scenario, plant_config=plant_config),
                               **kwargs)


@pytest.mark.parametrize("target", [None, 1.5])
def test_the_policy_and_the_observer_take_the_configs_numbers(target):
    # 30 mm across flats, 2.5 mm pitch; seated (no target): the seat is the washer (3 mm)
    # plus the nut's height (18 mm) above the bolt's base; joint 7's limits the plant's
    # (+-2.8973 rad); the period the plant's 2 ms step
    task = MakeScrew(_other_config(target_turns=target))
    expected = ScrewPolicy(across_flats=0.030, pitch=0.0025, grasp_force=35.0, target_turns=target,
                           seat_top_z=None if target else 0.021, q7_limits=(-2.8973, 2.8973),
                           period=0.002, tuning=ScrewTuning(close_time=0.15, open_width=0.045))
    assert set(_numbers(task.policy)) == set(_numbers(expected))
    for k, v in _numbers(expected).items():
        got = _numbers(task.policy)[k]
        assert got == (pytest.approx(v, abs=1e-9) if isinstance(v, float) else v), k
    assert task.policy.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.002
    obs = ScrewObserver(seat_tolerance=0.03, time_step=0.002)
    assert _numbers(task.observer) == _numbers(obs)
    np.testing.assert_array_equal(task.nut_estimate.get_output_port().Eval(
        task.nut_estimate.CreateDefaultContext()), np.zeros(4))


@pytest.mark.parametrize("changes, message", [
    (dict(pose_error=-0.001), "ScrewConfig.pose_error = -0.001: must be in [0, 0.01] m"),
    (dict(pose_error=0.0101), "ScrewConfig.pose_error = 0.0101: must be in [0, 0.01] m"),
    (dict(yaw_error=-0.01), "ScrewConfig.yaw_error = -0.01: must be in [0, 30 deg] rad"),
    (dict(yaw_error=0.53), "ScrewConfig.yaw_error = 0.53: must be in [0, 30 deg] rad"),
    (dict(target_turns=0.0), "ScrewConfig.target_turns = 0.0: must be in (0, 2.0] (the thread) or null"),
    (dict(target_turns=2.01), "ScrewConfig.target_turns = 2.01: must be in (0, 2.0] (the thread) or null"),
    (dict(squeeze_force=0.0), "ScrewConfig.squeeze_force = 0.0: must be in (0, FingerGrasp.max_force] N"),
    (dict(squeeze_force=60.5), "ScrewConfig.squeeze_force = 60.5: must be in (0, FingerGrasp.max_force] N"),
    (dict(seat_tolerance=0.0), "ScrewConfig.seat_tolerance = 0.0: must be positive (rad)"),
])
def test_each_refusal_of_the_config(changes, message):
    assert_refused(ScrewConfig(), changes, message)


def test_the_bounds_and_a_weld_grasp():
    from diagrams.scenario import WeldGrasp
    c = dataclasses.replace(ScrewConfig(), horizon=1, pose_error=0.01, yaw_error=math.radians(30),
                            target_turns=2.0, squeeze_force=60.0)
    assert c.validate() is c
    assert dataclasses.replace(c, pose_error=0.0, yaw_error=0.0, target_turns=None,
                               squeeze_force=0.5).validate()
    assert c.scene is c.scenario.scene
    with pytest.raises(ValueError, match="^" + re.escape(
            "ScrewConfig.scenario.grasp must be a !FingerGrasp (a weld to the jointed nut would "
            "close a kinematic loop)") + "$"):
        dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, grasp=WeldGrasp())).validate()


def test_the_default_scenario_turns_within_the_datasheet():
    s = ScrewConfig().scenario.substepper
    assert (s.substeps_per_mm, s.substeps_per_degree, s.ramp_ticks) == (2.5, 7.5, 150)
    assert s.max_translation == 0.4 and s.max_rotation == pytest.approx(math.radians(150))
    assert s.continue_threshold == 0.0


def test_the_estimate_is_a_vector_of_four():
    e = ScrewEstimate(np.array([0.5, 0.0, 0.05]), 0.3)
    np.testing.assert_array_equal(e.vector(), [0.5, 0.0, 0.05, 0.3])
    v = np.array([1, 2, 3, 4])
    f = ScrewEstimate.from_vector(v)
    assert f.p_WN.dtype == np.float64 and list(f.p_WN) == [1.0, 2.0, 3.0]
    assert f.yaw == 4.0 and type(f.yaw) is float
    w = np.arange(4.0)
    g = ScrewEstimate.from_vector(w)
    w[0] = 9.0
    assert g.p_WN[0] == 0.0
    assert ScrewEstimate().vector().tolist() == [0.0] * 4


@pytest.mark.parametrize("target", [None, 0.5])
def test_the_seeded_reset_engages_the_nut_and_tells_the_estimate(target):
    # the draws: the start offset below the thread's top uniform in [0, 2 pi), then the
    # bolt error (4 mm disk) and the yaw error (0.2 rad)
    config = dataclasses.replace(ScrewConfig(), pose_error=0.004, yaw_error=0.2, target_turns=target)
    task = MakeScrew(config)
    ctx = task.diagram.CreateDefaultContext()
    drawn = sc.ResetScrew(task, config, ctx, np.random.default_rng(6))
    rng = np.random.default_rng(6)
    angle = config.scene.start_angle(rng.uniform(0, 2 * math.pi))
    r, th, dyaw = 0.004 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi), rng.uniform(-0.2, 0.2)
    err = [r * math.cos(th), r * math.sin(th), 0.0, dyaw]
    assert drawn["start_angle_rad"] == angle and type(drawn["start_angle_rad"]) is float
    assert drawn["start_turns_above_seat"] == pytest.approx(angle / (2 * math.pi), abs=1e-15)
    np.testing.assert_allclose(drawn["estimate_error"], err, atol=1e-15)
    truth = config.scene.nut_estimate_truth(angle)
    np.testing.assert_allclose(GetEstimate(task, ctx, ScrewEstimate).vector(), truth + err, atol=1e-15)
    plant = task.stack.station.plant
    pc = plant.GetMyContextFromRoot(ctx)
    z = plant.EvalBodyPoseInWorld(pc, task.stack.station.scene.object_body).translation()[2]
    assert drawn["start_height_m"] == z
    assert sc.GetNutAngle(plant, pc) == pytest.approx(angle, abs=1e-15)
    # the observer's episode: the start angle and the target angle (0: the seat, or the
    # target's turns clockwise from the start)
    oc = task.observer.GetMyContextFromRoot(ctx)
    want = [angle, 0.0 if target is None else angle - 2 * math.pi * target]
    np.testing.assert_allclose(oc.get_numeric_parameter(0).get_value(), want, atol=1e-15)
    rec = sc.ScrewRecord(task, ctx, drawn)
    assert rec["turns"] == 0.0 and rec["final_angle_rad"] == pytest.approx(angle, abs=1e-15)
    assert rec["advance_m"] == 0.0 and rec["thread_relation_error_m"] == 0.0
    assert rec["regrasps"] == 0 and rec["slips"] == 0 and rec["wrist_count_turns"] == 0.0
    assert rec["peak_torque_nm"] == 0.0


def test_a_given_estimate_keeps_the_drawn_values_where_it_has_none():
    config = dataclasses.replace(ScrewConfig(), pose_error=0.0, yaw_error=0.0)
    task = MakeScrew(config)
    ctx = task.diagram.CreateDefaultContext()
    sc.ResetScrew(task, config, ctx, np.random.default_rng(2),
                  estimate=ScrewEstimate(np.array([0.501, 0.002, np.nan]), np.nan))
    angle = config.scene.start_angle(np.random.default_rng(2).uniform(0, 2 * math.pi))
    truth = config.scene.nut_estimate_truth(angle)
    np.testing.assert_allclose(GetEstimate(task, ctx, ScrewEstimate).vector(),
                               [0.501, 0.002, truth[2], truth[3]], atol=1e-15)


def test_a_demonstration_moves_the_bolt_and_sets_the_target():
    end = lambda x, y: SimpleNamespace(position=np.array([x, y, 0.05]))
    config = ScrewConfig()
    c, options = sc.FromDemonstration(config, SimpleNamespace(end=end(0.52, 0.01), turns=-0.75),
                                      SimpleNamespace(end=end(0.5, 0.02), turns=-0.7))
    assert c.scene.bolt_xy == [0.5, 0.02] and type(c.scene.bolt_xy[0]) is float
    assert c.target_turns == 0.75                           # the demonstrated turns, tightening
    e = options["estimate"]
    assert e.p_WN[:2].tolist() == [0.52, 0.01] and np.isnan(e.p_WN[2]) and np.isnan(e.yaw)
    assert config.scene.bolt_xy == [0.5, 0.0]               # a copy
    # the thread (2 turns) ends within a turn: the seat
    c, _ = sc.FromDemonstration(config, SimpleNamespace(end=end(0.5, 0.0), turns=1.0))
    assert c.target_turns is None
    c, _ = sc.FromDemonstration(config, SimpleNamespace(end=end(0.5, 0.0), turns=0.999))
    assert c.target_turns == 0.999


def test_the_observer_ticks_at_the_plant_step_and_the_limits_name_the_config():
    task = MakeScrew(_other_config())
    assert task.observer.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.002
    c = ScrewConfig()
    fast = dataclasses.replace(c.scenario, substepper=dataclasses.replace(
        c.scenario.substepper, substeps_per_mm=0.2))              # 5 m/s
    with pytest.raises(ValueError, match=r"^ScrewConfig\.scenario\.substepper\."):
        dataclasses.replace(c, scenario=fast).validate()


def test_the_policy_takes_the_scenes_flats_and_pitch():
    # a 32 mm nut on a 2 mm thread: the policy's touch width 32 - 0.5 mm, its follow-down
    # 2 mm a turn (the seat 21 mm up as before)
    c = ScrewConfig()
    scene = dataclasses.replace(c.scene, across_flats=0.032, pitch=0.002)
    task = MakeScrew(dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, scene=scene)))
    expected = ScrewPolicy(across_flats=0.032, pitch=0.002, seat_top_z=0.021)
    assert task.pitch == 0.002
    for k, v in _numbers(expected).items():
        got = _numbers(task.policy)[k]
        assert got == (pytest.approx(v, abs=1e-9) if isinstance(v, float) else v), k


def test_the_record_reads_the_counts_and_the_thread_relation():
    # after the reset, the policy's count set by hand to 1 turn, 3 regrasps, 2 slips (in
    # OPEN: no chunk under way), and the nut turned half a turn down: it advanced half a
    # pitch (1.25 mm), so the thread relation holds: |advance - pitch x turns| = 0
    config = ScrewConfig()
    task = MakeScrew(config)
    ctx = task.diagram.CreateDefaultContext()
    drawn = sc.ResetScrew(task, config, ctx, np.random.default_rng(4))
    from systems.screw import screw_policy as sp
    pcx = task.policy.GetMyMutableContextFromRoot(ctx)
    s = np.zeros(pcx.get_discrete_state_vector().size())
    s[sp._PHASE], s[sp._TURNED], s[sp._REGRASPS], s[sp._SLIPS] = sp.OPEN, 2 * math.pi, 3, 2
    pcx.SetDiscreteState(s)
    plant = task.stack.station.plant
    sc.SetNutAngle(plant, plant.GetMyMutableContextFromRoot(ctx), drawn["start_angle_rad"] - math.pi)
    rec = sc.ScrewRecord(task, ctx, drawn)
    assert rec["wrist_count_turns"] == 1.0 and rec["regrasps"] == 3 and rec["slips"] == 2
    assert rec["turns"] == pytest.approx(0.5, abs=1e-12)
    assert rec["advance_m"] == pytest.approx(0.00125, abs=1e-9)
    assert rec["thread_relation_error_m"] == pytest.approx(0.0, abs=1e-9)
