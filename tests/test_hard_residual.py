"""The hard peg-in-hole condition (issue 15): the friction grasp slips and the
observer flags it, the external wrench estimate, the extended and stacked
observations, and the policy file's observation record."""

import dataclasses

import numpy as np
import pytest
import torch
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource
from pydrake.common.value import AbstractValue

from diagrams.peg_in_hole import ObservationConfig, PegInHoleConfig
from diagrams.scenario import FingerGrasp, Scenario
from diagrams.station import TOOL_FRAME, MakeStation
from diagrams.compliant import MakeController
from diagrams.kinematics import SolvePoseIK
from models.panda import FINGERTIP_Z
from models.residual_actor import (ObservationStack, PolicyFileError, ResidualActor,
                                   load_actor, observation_normalization, save_actor)
from models.scenes.peg_hole import PEG_TOP_IN_HAND_Z, X_WH, peg_hole_preset
from systems.control.external_wrench_estimator import ExternalWrenchEstimator
from systems.peg_in_hole.peg_hole_observer import SLIP_REWARD, PegHoleObserver


def tight_friction_config(**changes) -> PegInHoleConfig:
    scenario = Scenario(scene=peg_hole_preset("tight"), grasp=FingerGrasp())
    return dataclasses.replace(PegInHoleConfig(scenario=scenario, hole_xy_error=0.008),
                               **changes).validate()


def grasp_holding_bound(grasp: FingerGrasp, scene) -> float:
    """An upper bound (N) on the horizontal force along the pads' plane that
    the fingers can hold on the round peg, derived by hand: each pad touches
    the peg at points x = +-h (the pad face's corners, station._AddPadContacts)
    where the peg's surface normal leans theta = asin(h / r) off the squeeze
    axis; a finger's actuator holds at most max_force along that axis, so the
    normal forces sum to at most max_force / cos(theta), and each contact
    resists along x with at most (sin(theta) + mu) times its normal force
    (Drake's combined mu = 2 mu1 mu2 / (mu1 + mu2)). Quasi-static."""
    from models.panda import FINGER_PAD_SIZE
    h = 0.5 * FINGER_PAD_SIZE[0] - grasp.pad_point_radius
    theta = np.arcsin(h / (0.5 * scene.peg_diameter))
    mu = 2 * grasp.pad_friction * scene.friction / (grasp.pad_friction + scene.friction)
    return 2 * grasp.max_force * (np.sin(theta) + mu) / np.cos(theta)


def _push_peg(force_x: float, duration: float = 0.4):
    """The peg-in-hole task (friction grasp) at rest in the air with a
    horizontal force along the pads' plane applied to the peg at the pads'
    height; returns (slipped, reward) after ``duration`` s."""
    from diagrams.episode import TaskEpisode
    config = tight_friction_config(hole_xy_error=0.0, initial_min=[-0.14, 0.0, 0.1],
                                   initial_max=[-0.14, 0.0, 0.1])
    episode = TaskEpisode("peg_in_hole", config)
    episode.reset(3)
    episode.diagram.GetInputPort("a_l").FixValue(episode.context, np.zeros(6))
    station = episode.task.stack.station
    peg = station.scene.object_body
    # The pads' centre on the peg's axis, in the peg frame (z toward its top,
    # the peg's centre PEG_TOP_IN_HAND_Z + L/2 along the hand's z).
    z_pads_in_hand = FINGERTIP_Z
    z_peg_in_hand = PEG_TOP_IN_HAND_Z + 0.5 * config.scene.peg_length
    push = ExternallyAppliedSpatialForce()
    push.body_index = peg.index()
    push.p_BoBq_B = [0.0, 0.0, z_peg_in_hand - z_pads_in_hand]
    X_WHand = station.plant.GetFrameByName("panda_hand", station.panda).CalcPoseInWorld(
        station.plant.GetMyContextFromRoot(episode.context))
    # The hand's x axis lies in the pads' plane (the fingers close along y).
    f_W = force_x * X_WHand.rotation().matrix()[:, 0]
    push.F_Bq_W = SpatialForce(np.zeros(3), f_W)
    station_context = episode.task.stack.station_system.GetMyMutableContextFromRoot(episode.context)
    episode.task.stack.station_system.GetInputPort("applied_spatial_force").FixValue(
        station_context, [push])
    episode.simulator.AdvanceTo(episode.context.get_time() + duration)
    return bool(episode.port("slipped")[0]), float(episode.port("reward")[0])


def test_friction_grasp_holds_below_its_friction_and_slips_beyond_it():
    config = tight_friction_config()
    bound = grasp_holding_bound(config.scenario.grasp, config.scene)
    assert 90 < bound < 100            # 2 x 60 N x (0.31 + 0.46) / 0.95
    slipped, reward = _push_peg(5.0)   # the peg's weight's order: held
    assert not slipped and reward > SLIP_REWARD
    slipped, reward = _push_peg(1.2 * bound)
    assert slipped and reward == SLIP_REWARD


def _press_diagram(depth: float):
    """Station (tight, friction grasp) and impedance controller holding the
    peg bottom ``depth`` (m) below the block top, 50 mm beside the hole, and
    the wrench estimator; returns the pieces."""
    scenario = Scenario(scene=peg_hole_preset("tight"), grasp=FingerGrasp())
    builder = DiagramBuilder()
    station = MakeStation(scenario)
    station_system = builder.AddSystem(station.diagram)
    controller = builder.AddSystem(MakeController(scenario, station))
    cplant = controller.controller_plant()
    estimator = builder.AddSystem(ExternalWrenchEstimator(
        cplant, TOOL_FRAME, load_body="payload", load_weight_in_contact=True))
    R = cplant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(cplant.CreateDefaultContext()).rotation()
    X_WC_above = RigidTransform(R, X_WH(scenario.scene) @ np.array(
        [0.05, 0.0, scenario.scene.hole_depth + 0.001]))
    X_WC_press = RigidTransform(R, X_WC_above.translation() - [0, 0, depth + 0.001])
    target = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WC_press)))
    squeeze = builder.AddSystem(ConstantVectorSource([0.0, scenario.grasp.max_force]))
    builder.Connect(squeeze.get_output_port(), station_system.GetInputPort("gripper_command"))
    builder.Connect(station_system.GetOutputPort("panda_state"), controller.GetInputPort("panda_state"))
    builder.Connect(controller.GetOutputPort("tau"), station_system.GetInputPort("panda_actuation"))
    builder.Connect(target.get_output_port(), controller.GetInputPort("X_WC_desired"))
    builder.Connect(station_system.GetOutputPort("panda_state"), estimator.GetInputPort("panda_state"))
    builder.Connect(station_system.GetOutputPort("panda_contact_forces"),
                    estimator.GetInputPort("tau_external"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    q = SolvePoseIK(cplant, TOOL_FRAME, X_WC_above, scenario.robot.q0)
    plant = station.plant
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, station.panda, np.concatenate([q, plant.GetPositions(pc, station.panda)[7:]]))
    X_WHand = plant.GetFrameByName("panda_hand", station.panda).CalcPoseInWorld(pc)
    plant.SetFreeBodyPose(pc, station.scene.object_body, X_WHand @ station.scene.X_HandObject)
    cpc = cplant.CreateDefaultContext()
    cplant.SetPositions(cpc, q)
    controller.SetInitialTorque(controller.GetMyMutableContextFromRoot(context),
                                -cplant.CalcGravityGeneralizedForces(cpc))
    return diagram, context, station, station_system, controller, estimator


def _block_wrench_on_peg(station, station_context, p_WC):
    """Sum of the contact forces the block (and anything but the Panda) applies
    to the peg, and their moment about p_WC (N, N m; world frame)."""
    plant, peg = station.plant, station.scene.object_body
    results = station.diagram.GetOutputPort("contact_results").Eval(station_context)
    inspector = station.scene_graph.model_inspector()
    panda_bodies = set(plant.GetBodyIndices(station.panda))
    f, m = np.zeros(3), np.zeros(3)
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if peg.index() not in (a, b) or {a, b} & panda_bodies:
            continue
        f_peg = info.contact_force() if b == peg.index() else -info.contact_force()
        f += f_peg
        m += np.cross(info.contact_point() - p_WC, f_peg)
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        bodies = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)).index()
                  for g in (surface.id_M(), surface.id_N())]
        if peg.index() not in bodies or set(bodies) & panda_bodies:
            continue
        F = info.F_Ac_W()                         # on the body of id_M, at the centroid
        sign = 1.0 if bodies[0] == peg.index() else -1.0
        f += sign * F.translational()
        m += sign * (F.rotational() + np.cross(surface.centroid() - p_WC, F.translational()))
    return f, m


def test_wrench_estimate_equals_the_contact_force_on_the_peg_in_a_static_press():
    diagram, context, station, station_system, controller, estimator = _press_diagram(0.003)
    Simulator(diagram, context).AdvanceTo(1.5)
    estimate = estimator.GetOutputPort("F_C_W").Eval(estimator.GetMyContextFromRoot(context))
    p_WC = controller.GetOutputPort("X_WC").Eval(
        controller.GetMyContextFromRoot(context)).translation()
    f, m = _block_wrench_on_peg(station, station_system.GetMyContextFromRoot(context), p_WC)
    assert f[2] > 5.0                  # a real press, upward on the peg
    np.testing.assert_allclose(estimate[3:], f, atol=0.02 * np.linalg.norm(f))
    np.testing.assert_allclose(estimate[:3], m, atol=0.01)


def test_wrench_estimator_inverts_the_jacobian_transpose_and_removes_the_load_weight():
    from tests.test_conformance import PLANT, Q
    est = ExternalWrenchEstimator(PLANT, TOOL_FRAME, load_body="payload",
                                  load_weight_in_contact=True)
    ctx = est.CreateDefaultContext()
    pc = PLANT.CreateDefaultContext()
    PLANT.SetPositions(pc, Q)
    J = PLANT.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, PLANT.GetFrameByName(TOOL_FRAME),
                                          [0, 0, 0], PLANT.world_frame(), PLANT.world_frame())
    payload = PLANT.GetBodyByName("payload")
    p_cm = payload.default_spatial_inertia().get_com()
    J_cm = PLANT.CalcJacobianTranslationalVelocity(pc, JacobianWrtVariable.kV, payload.body_frame(),
                                                   p_cm, PLANT.world_frame(), PLANT.world_frame())
    weight = payload.default_mass() * np.array([0, 0, -9.81])
    F = np.array([0.1, -0.2, 0.05, 3.0, -4.0, 12.0])
    est.GetInputPort("panda_state").FixValue(ctx, np.concatenate([Q, np.zeros(7)]))
    est.GetInputPort("tau_external").FixValue(ctx, J.T @ F + J_cm.T @ weight)
    np.testing.assert_allclose(est.GetOutputPort("F_C_W").Eval(ctx), F, atol=1e-3)


def test_extended_observation_is_the_wrench_and_tilt_in_the_estimated_hole_frame():
    obs = PegHoleObserver(RigidTransform([0.5, 0.0, 0.0]), wrench=True, tilt=True)
    ctx = obs.CreateDefaultContext()
    obs.SetHoleEstimateError(ctx, 0.001, 0.0, 0.0, np.pi / 2)        # H yawed by 90 degrees
    X_model = RigidTransform([0.5, 0.0, 0.13])
    tilt = 0.02
    X_true = RigidTransform(RotationMatrix(RollPitchYaw(0.0, tilt, 0.0)), [0.5, 0.0, 0.13])
    obs.GetInputPort("X_WP_goal").FixValue(ctx, X_model)
    obs.GetInputPort("X_WP").FixValue(ctx, X_model)
    obs.GetInputPort("X_WP_true").FixValue(ctx, X_true)
    obs.GetInputPort("F_C_W").FixValue(ctx, [0.3, 0.0, 0.0, 2.0, 0.0, 10.0])
    o = obs.GetOutputPort("observations").Eval(ctx)
    assert o.size == 18
    # World x is the estimated frame's -y (H is yawed +90 degrees about z).
    np.testing.assert_allclose(o[10:13], [0.0, -2.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(o[13:16], [0.0, -0.3, 0.0], atol=1e-12)
    # Pitching by +tilt about y moves the peg axis toward +x in W: -y in H.
    np.testing.assert_allclose(o[16:], [0.0, -np.sin(tilt)], atol=1e-12)


def test_observation_stack_restarts_at_each_episode():
    stack = ObservationStack(2, 3)
    stack.reset([1, 1])
    stack.push([2, 2])
    np.testing.assert_array_equal(stack.push([3, 3]), [3, 3, 2, 2, 1, 1])
    np.testing.assert_array_equal(stack.reset([7, 8]), [7, 8] * 3)


def test_a_stack_unpickled_with_read_only_buffers_still_runs_episodes():
    """What a Ray worker receives (its object store unpickles arrays zero-copy,
    read-only): the stack restarts and stacks as before. Main crashed here
    (`apps.insert --policy residual:models/policies/residual_tight.pt --workers 2`)."""
    import pickle
    stack = ObservationStack(2, 3)
    stack.reset([1, 1])
    buffers = []
    data = pickle.dumps(stack, protocol=5, buffer_callback=buffers.append)
    sent = pickle.loads(data, buffers=[bytes(b.raw()) for b in buffers])
    assert not sent._frames.flags.writeable         # as a worker gets it
    np.testing.assert_array_equal(sent.reset([4, 5]), [4, 5] * 3)
    np.testing.assert_array_equal(sent.push([6, 7]), [6, 7, 4, 5, 4, 5])


def test_stacked_env_and_actor_policy_restart_their_stack_at_reset():
    from diagrams.baselines import ActorPolicy
    from diagrams.gym_env import PegInHoleEnv
    config = tight_friction_config(horizon=3, observation=ObservationConfig(
        wrench=True, tilt=True, history=3))
    env = PegInHoleEnv(config, action_dims=2)
    first, _ = env.reset(seed=5)
    assert first.shape == (54,)
    np.testing.assert_array_equal(first, np.tile(first[:18], 3))
    obs = first
    for _ in range(2):
        previous = obs
        obs = env.step(np.zeros(2))[0]
        np.testing.assert_array_equal(obs[18:36], previous[:18])
    again, _ = env.reset(seed=5)
    np.testing.assert_array_equal(again, first)         # nothing of the last episode left
    policy = ActorPolicy(ResidualActor([8], history=3, action_dims=2,
                                       **_normalization(True, True)))
    policy.reset(5)
    np.testing.assert_array_equal(policy.stacked(first[:18]), first)
    policy.stacked(obs[:18])
    policy.reset(6)
    np.testing.assert_array_equal(policy.stacked(first[:18]), first)


def _normalization(wrench, tilt):
    offset, scale = observation_normalization(wrench, tilt)
    return dict(obs_offset=offset, obs_scale=scale, wrench=wrench, tilt=tilt)


def test_policy_file_records_its_observation_and_load_refuses_a_mismatch(tmp_path):
    actor = ResidualActor([16], history=2, action_dims=2, **_normalization(True, False))
    save_actor(actor, tmp_path / "p.pt")
    data = torch.load(tmp_path / "p.pt", weights_only=True)        # data only
    assert data["observation_size"] == 16 and data["history"] == 2 and data["wrench"]
    loaded = load_actor(tmp_path / "p.pt", ObservationConfig(wrench=True, history=2))
    x = torch.randn(3, 32)
    torch.testing.assert_close(loaded(x), actor(x))
    for wrong in (ObservationConfig(), ObservationConfig(wrench=True),
                  ObservationConfig(wrench=True, tilt=True, history=2),
                  ObservationConfig(tilt=True, history=2)):
        with pytest.raises(PolicyFileError, match="made for observations of size 16"):
            load_actor(tmp_path / "p.pt", wrong)


def test_shipped_thesis_policy_still_loads_as_a_10_d_memoryless_actor():
    from diagrams.peg_in_hole import SHIPPED_RESIDUAL
    actor = load_actor(SHIPPED_RESIDUAL, ObservationConfig())
    assert (actor.observation_size, actor.history, actor.wrench, actor.tilt) == (10, 1, False, False)


def test_the_diagram_refuses_an_actor_of_another_observation():
    from diagrams.peg_in_hole import MakePegInHole
    actor = ResidualActor([8], action_dims=2, **_normalization(True, True))
    with pytest.raises(ValueError, match="1 x 10"):
        MakePegInHole(PegInHoleConfig(), residual_actor=actor)


def test_insert_runs_a_stacked_wrench_policy_with_the_observation_its_file_records(tmp_path):
    import json
    from apps import insert
    actor = ResidualActor([8], history=2, action_dims=2, **_normalization(True, True))
    save_actor(actor, tmp_path / "stacked.pt")
    assert insert.main(["--policy", f"residual:{tmp_path / 'stacked.pt'}", "--episodes", "1",
                        "--horizon", "2", "--preset", "tight", "--grasp", "friction",
                        "--json", str(tmp_path / "r.json")]) == 0
    summary = json.loads((tmp_path / "r.json").read_text())
    assert summary["observation"] == {"wrench": True, "tilt": True, "history": 2,
                                      "search": False}
    assert summary["grasp"] == "friction" and summary["preset"] == "tight"
    assert summary["records"][0]["steps"] == 2


def test_the_tight_scenario_file_is_the_hard_condition_of_the_command_line():
    from apps.insert import build_parser, make_task_config
    from diagrams.tasks import SCENARIOS
    a = make_task_config(build_parser().parse_args(
        ["--scenario", str(SCENARIOS / "peg_in_hole_tight.yaml")]))
    b = make_task_config(build_parser().parse_args(
        "--preset tight --grasp friction --hole-xy-error 0.008 --top-contact hydroelastic".split()))
    assert isinstance(a.scenario.grasp, FingerGrasp) and isinstance(b.scenario.grasp, FingerGrasp)
    assert a.scene.radial_clearance == pytest.approx(0.0005) and a.scene.chamfer == 0
    for name, value in dataclasses.asdict(a.scene).items():      # 0.051 and 0.05 + 2 x 0.0005
        assert getattr(b.scene, name) == (pytest.approx(value, rel=1e-12)
                                          if isinstance(value, float) else value), name
    assert (a.hole_xy_error, a.horizon) == (b.hole_xy_error, b.horizon) == (0.008, 60)


def test_training_library_learns_on_the_task_observation_and_exports_it():
    from training.config import EnvConfig, TD3Config, TrainConfig
    from training.train import export_actor, make_model, make_vec_env
    config = TrainConfig(td3=TD3Config(n_envs=1, hidden=[8], learning_starts=10),
                         env=EnvConfig(action_dims=3, lateral_penalty=10.0),
                         task=tight_friction_config(horizon=2, observation=ObservationConfig(
                             wrench=True, tilt=True, history=2)))
    env = make_vec_env(config)
    try:
        model = make_model(config, env)
        obs = env.reset()
        assert obs.shape == (1, 36)
        actor = export_actor(model, config)
        assert (actor.observation_size, actor.history, actor.wrench, actor.tilt) == (18, 2, True, True)
        x = torch.randn(4, 36) * 0.01 + torch.as_tensor(obs)
        with torch.no_grad():
            model.actor.mu[-2].weight.normal_()           # a non-zero actor
            torch.testing.assert_close(export_actor(model, config)(x), model.actor(x))
    finally:
        env.close()
