import json

import numpy as np
import pytest
import torch

from diagrams.peg_in_hole import PegInHoleConfig
from models.residual_actor import (PolicyFileError, ResidualActor, load_actor,
                                   save_actor)
from systems.peg_in_hole.residual_policy import ResidualPolicy


def test_env_passes_check_env_and_seeded_reset_is_deterministic():
    from gymnasium.utils.env_checker import check_env
    from diagrams.gym_env import PegInHoleEnv
    env = PegInHoleEnv(PegInHoleConfig(horizon=5, hole_xy_error=0.008))
    check_env(env, skip_render_check=True)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_training_env_ends_a_successful_episode_once_inserted():
    from training.config import above_hole_start
    from diagrams.gym_env import PegInHoleEnv
    config = above_hole_start(PegInHoleConfig(hole_xy_error=0.0, horizon=12))
    env = PegInHoleEnv(config, action_dims=2, end_depth=0.015)
    env.reset(seed=0)
    for _ in range(12):
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert terminated and info["success"]
    z = env.episode.task.observer.p_HP_true(env.episode.task.observer.GetMyContextFromRoot(env.episode.context))[2]
    assert 0.13 - 0.025 < z < 0.13 - 0.015       # one 10 mm step past the end depth at most


def test_zero_initialised_actor_outputs_exactly_zero():
    actor = ResidualActor([40]).zero_last_layer()
    x = torch.randn(16, 10)
    assert torch.count_nonzero(actor(x)) == 0


def test_policy_system_matches_the_torch_actor():
    torch.manual_seed(0)
    actor = ResidualActor([40])
    system = ResidualPolicy(actor)
    ctx = system.CreateDefaultContext()
    obs = np.array([0.001, -0.002, -0.004, 0.999, 0.01, 0.0, 0.02, 0.01, -0.02, 0.13])
    system.GetInputPort("observations").FixValue(ctx, obs)
    with torch.no_grad():
        expected = actor(torch.tensor(obs, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(system.GetOutputPort("a_l").Eval(ctx), expected, rtol=1e-6)


def test_residual_plus_nominal_equals_nominal_with_a_zero_actor():
    from diagrams.baselines import NominalPolicy
    from diagrams.episode import TaskEpisode
    config = PegInHoleConfig(hole_xy_error=0.008, horizon=6)
    nominal = TaskEpisode("peg_in_hole", config)
    residual = TaskEpisode("peg_in_hole", config,
                           residual_actor=ResidualActor([40]).zero_last_layer())
    obs_n, obs_r = [nominal.reset(11)], [residual.reset(11)]
    for _ in range(6):
        obs_n.append(nominal.step(NominalPolicy()(obs_n[-1]))[0])
        obs_r.append(residual.step(None)[0])
    np.testing.assert_array_equal(np.array(obs_n), np.array(obs_r))


def test_weight_files_round_trip_and_bad_files_are_refused(tmp_path):
    actor = ResidualActor([40])
    save_actor(actor, tmp_path / "p.pt")
    loaded = load_actor(tmp_path / "p.pt")
    x = torch.randn(4, 10)
    torch.testing.assert_close(loaded(x), actor(x))
    (tmp_path / "corrupt.pt").write_bytes(b"\x00not a torch file")
    for bad in ("missing.pt", "corrupt.pt"):
        with pytest.raises(PolicyFileError, match=bad):
            load_actor(tmp_path / bad)
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(PolicyFileError, match="not a d2a-residual-actor"):
        load_actor(tmp_path / "other.pt")
    data = torch.load(tmp_path / "p.pt", weights_only=True)
    data["hidden"] = [7]
    torch.save(data, tmp_path / "mismatch.pt")
    with pytest.raises(PolicyFileError, match="do not match"):
        load_actor(tmp_path / "mismatch.pt")
    data = torch.load(tmp_path / "p.pt", weights_only=True)
    data["version"] = 9
    torch.save(data, tmp_path / "future.pt")
    with pytest.raises(PolicyFileError, match="version 9"):
        load_actor(tmp_path / "future.pt")


def test_weight_files_carry_the_observation_normalisation(tmp_path):
    from models import residual_actor as ra
    actor = ResidualActor([8], obs_offset=np.arange(10), obs_scale=np.full(10, 3.0))
    save_actor(actor, tmp_path / "p.pt")
    loaded = load_actor(tmp_path / "p.pt")
    np.testing.assert_allclose(loaded.normalize.offset.numpy(), np.arange(10))
    np.testing.assert_allclose(loaded.normalize.scale.numpy(), 3.0)
    # A version-1 file (no normalisation stored) gets the version-1 constants.
    data = torch.load(tmp_path / "p.pt", weights_only=True)
    data["version"] = 1
    del data["obs_offset"], data["obs_scale"]
    torch.save(data, tmp_path / "v1.pt")
    v1 = load_actor(tmp_path / "v1.pt")
    np.testing.assert_allclose(v1.normalize.scale.numpy(), ra.OBS_SCALE_V1)


def test_insert_refuses_a_corrupt_policy_with_exit_status_2(tmp_path, capsys):
    from apps import insert
    (tmp_path / "bad.pt").write_bytes(b"garbage")
    out = tmp_path / "r.json"
    assert insert.main(["--policy", f"residual:{tmp_path / 'bad.pt'}", "--episodes", "1",
                        "--json", str(out)]) == 2
    assert "not a readable policy file" in capsys.readouterr().err
    assert not out.exists()


def test_training_smoke_run_checkpoints_resumes_and_loads(tmp_path):
    from apps import insert, train_residual
    run = tmp_path / "run"
    assert train_residual.main(["--out", str(run), "--test"]) == 0
    state = json.loads((run / "checkpoints" / "state.json").read_text())
    assert state["num_timesteps"] == 100
    assert (run / "checkpoints" / "replay_buffer.npz").is_file()
    assert not list(run.rglob("*.pkl")) and not list(run.rglob("*.zip"))   # data only
    assert train_residual.main(["--out", str(run), "--resume", "--steps", "140"]) == 0
    state = json.loads((run / "checkpoints" / "state.json").read_text())
    assert state["num_timesteps"] == 140
    # The actor of every checkpoint, in the weight format, for checkpoint selection.
    snapshots = sorted(p.name for p in (run / "checkpoints").glob("policy_*.pt"))
    assert snapshots == ["policy_000050.pt", "policy_000100.pt", "policy_000140.pt"]
    assert load_actor(run / "checkpoints" / "policy_000140.pt").action_dims == 2
    rows = (run / "progress.csv").read_text().splitlines()
    assert rows[0].startswith("timesteps") and len(rows) >= 1 + 140 // 20
    assert insert.main(["--policy", f"residual:{run / 'policy.pt'}", "--episodes", "1",
                        "--horizon", "5", "--json", str(tmp_path / "e.json")]) == 0
    assert json.loads((tmp_path / "e.json").read_text())["n_episodes"] == 1
    # The training curve of the run, as PNG and JSON.
    from apps import experiments
    assert experiments.main(["curve", "--run", str(run), "--bin", "50",
                             "--out", str(tmp_path / "curve.png")]) == 0
    curve = json.loads((tmp_path / "curve.json").read_text(),     # strict JSON: no bare NaN
                       parse_constant=lambda c: pytest.fail(f"bare {c} in curve.json"))
    assert (tmp_path / "curve.png").stat().st_size > 0 and curve["bins"] == [0, 50, 100, 150]
    assert all(0 <= v <= 1 for v in curve["success"] if v is not None)
    assert experiments.main(["curve", "--run", str(run), "--bin", "10",     # bins without episodes
                             "--out", str(tmp_path / "fine.png")]) == 0
    fine = json.loads((tmp_path / "fine.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert None in fine["success"] and any(r["value"] == "nan" for r in fine["null_reasons"])
    assert experiments.main(["curve", "--run", str(tmp_path / "nothing"), "--out",
                             str(tmp_path / "x.png")]) == 2


@pytest.mark.parametrize("dims", [2, 3])
def test_partial_actor_gives_zero_for_the_components_it_does_not_drive(dims):
    torch.manual_seed(1)
    actor = ResidualActor([40], action_dims=dims)
    system = ResidualPolicy(actor)
    ctx = system.CreateDefaultContext()
    obs = np.array([0.001, 0.0, -0.004, 1.0, 0.0, 0.0, 0.0, 0.004, -0.003, 0.13])
    system.GetInputPort("observations").FixValue(ctx, obs)
    a = system.GetOutputPort("a_l").Eval(ctx)
    with torch.no_grad():
        expected = actor(torch.tensor(obs, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(a[:dims], expected, rtol=1e-6)
    np.testing.assert_array_equal(a[dims:], 0.0)


def test_configs_load_from_yaml(tmp_path):
    from pydrake.common.yaml import yaml_load_typed
    from training.config import load_train_config
    (tmp_path / "c.yaml").write_text("td3:\n  checkpoint_every: 1000\n  hidden: [32]\n"
                                     "task:\n  scenario:\n    scene: !PegHoleScene\n      friction: 1.0\n")
    c = load_train_config(tmp_path / "c.yaml")
    assert c.td3.checkpoint_every == 1000 and c.td3.hidden == [32] and c.td3.batch_size == 128
    assert c.task.scene.friction == 1.0 and c.task.scene.hole_diameter == 0.06
    t = yaml_load_typed(schema=PegInHoleConfig, data="horizon: 50\nscenario:\n"
                        "  scene: !PegHoleScene\n    hole_diameter: 0.051\n",
                        defaults=PegInHoleConfig())
    assert t.horizon == 50 and t.scenario.scene.hole_diameter == 0.051
