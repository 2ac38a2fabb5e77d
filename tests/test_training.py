"""training: the nested config, train(config, out_dir) and its idempotent run folder,
the sweep's trials and derived seeds."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from training.config import (TrainConfig, above_hole_start, check_config, dump_train_config,
                             load_train_config, replace)

ROOT = Path(__file__).resolve().parents[1]


def tiny(**changes) -> TrainConfig:
    """A config that trains in seconds: one env, 60 steps, short episodes."""
    c = replace(TrainConfig(), **{"td3.total_steps": 60, "td3.n_envs": 1, "td3.learning_starts": 30,
                                  "td3.checkpoint_every": 30, "td3.buffer_size": 1000,
                                  "td3.batch_size": 16, "task.horizon": 6})
    c.task = above_hole_start(c.task)
    return replace(c, **changes)


def progress_without_wall(run: Path) -> list[str]:
    return [",".join(line.split(",")[:-1]) for line in (run / "progress.csv").read_text().splitlines()]


def test_the_shipped_run_config_is_the_recorded_one():
    """models/training/residual_r5.yaml says what models/policies/residual.json records (the
    former flat TrainConfig fields), field by field."""
    c = load_train_config(ROOT / "models" / "training" / "residual_r5.yaml")
    old = json.loads((ROOT / "models" / "policies" / "residual.json").read_text())["training"]["config"]
    where = {"total_steps": c.td3.total_steps, "n_envs": c.td3.n_envs, "seed": c.seed,
             "action_penalty": c.env.action_penalty, "action_dims": c.env.action_dims,
             "end_depth": c.env.end_depth, "friction": c.task.scene.friction,
             "wall_contact": c.task.scene.wall_contact, "hole_xy_error": c.task.hole_xy_error,
             "horizon": c.task.horizon, "mixer_mode": c.task.mixer.mode, "mixer_lambda": c.task.mixer.lam}
    for name in ("batch_size", "hidden", "critic_hidden", "learning_rate", "gamma", "tau", "buffer_size",
                 "learning_starts", "action_noise", "rotation_noise", "policy_delay", "gradient_steps",
                 "target_policy_noise", "target_noise_clip", "checkpoint_every"):
        where[name] = getattr(c.td3, name)
    assert set(where) | {"preset", "start"} == set(old)
    for name, value in where.items():
        assert value == old[name], name
    assert old["preset"] == "thesis" and c.task.scene.hole_diameter == 0.06
    assert old["start"] == "above_hole"
    expected = above_hole_start(TrainConfig().task)
    assert c.task.initial_min == expected.initial_min and c.task.initial_max == expected.initial_max


def test_config_round_trips_through_yaml_and_refuses_bad_values():
    c = tiny(seed=5, **{"task.scenario.scene.friction": 1.0})
    text = dump_train_config(c)
    assert dump_train_config(load_train_config(data=text)) == text
    with pytest.raises(ValueError, match="td3.batch_size"):
        check_config(replace(c, **{"td3.batch_size": 5000}))
    with pytest.raises(ValueError, match="end_depth"):
        check_config(replace(c, **{"env.end_depth": 0.2}))
    with pytest.raises(ValueError, match="friction"):
        check_config(replace(c, **{"task.scenario.scene.friction": -1.0}))
    with pytest.raises(KeyError):
        replace(c, **{"td3.nonsense": 1})


def test_replace_never_changes_the_callers_config():
    c = TrainConfig()
    d = replace(c, **{"task.mixer.mode": "constant", "td3.hidden": [8]})
    assert c.task.mixer.mode == "region" and c.td3.hidden == [40]
    assert d.task.mixer.mode == "constant" and d.td3.hidden == [8]


def test_whatever_the_task_config_says_reaches_the_env():
    from training.train import make_env
    c = tiny(**{"task.hole_xy_error": 0.003, "task.scenario.scene.friction": 0.7, "env.end_depth": 0.02})
    env = make_env(c, 0).unwrapped
    assert dump_train_config(replace(TrainConfig(), task=env.config)) == dump_train_config(
        replace(TrainConfig(), task=c.task))
    assert env._end_height == pytest.approx(c.task.scene.hole_depth - 0.02)


def test_train_is_deterministic_idempotent_and_resumes(tmp_path):
    from training.train import RunFolderError, run_status, train
    c = tiny(seed=11)
    a, b = tmp_path / "a", tmp_path / "b"
    ra = train(c, a, progress=False)
    assert ra["finished"] and not ra["skipped"] and ra["num_timesteps"] == 60
    assert {p.name for p in a.iterdir()} == {"config.yaml", "checkpoints", "progress.csv", "policy.pt",
                                             "result.json"}
    assert (a / "config.yaml").read_text() == dump_train_config(c)
    assert run_status(a, c) == "finished"
    before = {p: p.stat().st_mtime_ns for p in a.rglob("*") if p.is_file()}
    again = train(c, a, progress=False)                  # a rerun: nothing trained, nothing written
    assert again["skipped"] and {p: p.stat().st_mtime_ns for p in a.rglob("*") if p.is_file()} == before
    # The same seed in another folder: the same episodes (wall time aside) and weights.
    train(c, b, progress=False)
    assert progress_without_wall(a) == progress_without_wall(b)
    assert (a / "policy.pt").read_bytes() == (b / "policy.pt").read_bytes()
    # More steps: the run continues from its checkpoint (no new header, later timesteps).
    longer = replace(c, **{"td3.total_steps": 90})
    assert run_status(a, longer) == "started"
    rows = progress_without_wall(a)
    r = train(longer, a, progress=False)
    assert r["num_timesteps"] == 90 and not r["skipped"]
    grown = progress_without_wall(a)
    assert grown[:len(rows)] == rows and grown.count(grown[0]) == 1
    assert (a / "checkpoints" / "policy_000090.pt").is_file()
    # Another config in the same folder is refused, naming the difference, before any work.
    with pytest.raises(RunFolderError, match="another config.*seed"):
        train(replace(c, seed=12), a, progress=False)


def test_an_interrupted_run_checkpoints_and_resumes(tmp_path, monkeypatch):
    """KeyboardInterrupt inside learning (Ctrl-C, or a cancelled Ray task): a checkpoint,
    result.json unfinished, no policy.pt; the next call resumes from the checkpoint."""
    from training import train as train_module
    c = tiny(seed=3)
    calls = {"n": 0}
    real = train_module.make_progress_callback

    def interrupting(out, config, wall0, progress):
        cb = real(out, config, wall0, progress)
        step = cb._on_step

        def on_step():
            calls["n"] += 1
            if calls["n"] == 40:
                raise KeyboardInterrupt
            return step()
        cb._on_step = on_step
        return cb
    monkeypatch.setattr(train_module, "make_progress_callback", interrupting)
    with pytest.raises(KeyboardInterrupt):
        train_module.train(c, tmp_path / "run", progress=False)
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["interrupted"] and not result["finished"] and result["num_timesteps"] == 40
    assert not (tmp_path / "run" / "policy.pt").exists()
    assert train_module.run_status(tmp_path / "run", c) == "started"
    monkeypatch.setattr(train_module, "make_progress_callback", real)
    r = train_module.train(c, tmp_path / "run", progress=False)
    assert r["finished"] and r["num_timesteps"] == 60
    state = json.loads((tmp_path / "run" / "checkpoints" / "state.json").read_text())
    assert state["num_timesteps"] == 60


def test_sweep_seeds_derive_from_the_sweep_seed():
    from training.sweep import SweepSpec, trial_seeds, trials
    s3, s5 = trial_seeds(7, 3), trial_seeds(7, 5)
    assert s5[:3] == s3 and len(set(s5)) == 5            # more seeds keep the earlier ones
    assert s3 == [int(x.generate_state(1, dtype=np.uint32)[0]) for x in np.random.SeedSequence(7).spawn(3)]
    assert trial_seeds(8, 3) != s3
    spec = SweepSpec(seed=7, seeds=2, base=tiny(),
                     conditions={"big": {"task.scenario.scene.friction": 1.0, "task.mixer.mode": "constant"},
                                 "small": {"task.scenario.scene.friction": 0.3}},
                     grid={"td3.hidden": ["[8]", "[8, 8]"]})
    ts = trials(spec)
    names = [t.name for t in ts][:3]     # readable values, then 8 hex digits of the exact ones
    assert [re.sub(r"~[0-9a-f]{8}/", "~#/", n) for n in names] == [
        "big/td3.hidden=[8]~#/seed0", "big/td3.hidden=[8]~#/seed1", "big/td3.hidden=[8,8]~#/seed0"]
    assert names[0].rsplit("/", 1)[0] == names[1].rsplit("/", 1)[0] != names[2].rsplit("/", 1)[0]
    assert len(ts) == 8 and [t.config.seed for t in ts] == s3[:2] * 4   # same seeds in every condition
    assert ts[0].config.task.scene.friction == 1.0 and ts[0].config.task.mixer.mode == "constant"
    assert ts[-1].config.task.scene.friction == 0.3 and ts[-1].config.td3.hidden == [8, 8]
    assert spec.base.td3.hidden == [40] and spec.base.task.mixer.mode == "region"   # spec unchanged


@pytest.mark.parametrize("overrides, match", [
    ({"td3.nonsense": 1.0}, "no such field"), ({"td3.batch_size": 1.5}, "td3.batch_size"),
    ({"task.mixer.mode": 1.0}, "task.mixer.mode"), ({"td3.hidden": "[x]"}, "td3.hidden"),
    ({"td3.learning_rate": "fast"}, "td3.learning_rate"), ({"task.scenario.scene.friction": -1.0}, "friction")])
def test_sweep_refuses_bad_overrides_naming_them(overrides, match):
    from training.sweep import SweepSpec, trials
    with pytest.raises(ValueError, match=match):
        trials(SweepSpec(base=tiny(), conditions={"c": overrides}))


def test_sweep_spec_loads_from_yaml(tmp_path):
    from training.sweep import load_spec, trials
    (tmp_path / "s.yaml").write_text(
        "seed: 3\nseeds: 2\nbase:\n  td3: {total_steps: 40}\n  task:\n    scenario:\n"
        "      scene: !PegHoleScene {friction: 0.5}\n"
        "conditions:\n  const: {task.mixer.mode: constant}\ngrid:\n  td3.learning_rate: [0.001, 0.01]\n")
    spec = load_spec(tmp_path / "s.yaml")
    ts = trials(spec)
    assert len(ts) == 4 and ts[0].config.td3.total_steps == 40 and ts[0].config.task.scene.friction == 0.5
    assert re.fullmatch(r"const/td3\.learning_rate=0\.001~[0-9a-f]{8}/seed0", ts[0].name)
    assert ts[2].config.td3.learning_rate == 0.01
    (tmp_path / "bad.yaml").write_text("seeds: 0\n")
    with pytest.raises(ValueError, match="seeds"):
        load_spec(tmp_path / "bad.yaml")


def test_a_resume_drops_the_episodes_logged_after_its_checkpoint(tmp_path):
    """A session killed hard (no checkpoint at the end) logged episodes the resumed run
    trains again: they are dropped, so progress.csv has each step range once."""
    from training.train import train
    c = tiny(seed=4)
    run = tmp_path / "run"
    train(replace(c, **{"td3.total_steps": 30}), run, progress=False)
    rows = (run / "progress.csv").read_text().splitlines()
    with open(run / "progress.csv", "a") as f:         # what a killed session had appended
        f.write("45,-1.0,5,0,0.5,9.0\n")
    train(c, run, progress=False)
    grown = (run / "progress.csv").read_text().splitlines()
    assert grown[:len(rows)] == rows and "45,-1.0,5,0,0.5,9.0" not in grown
    steps = [int(r.split(",")[0]) for r in grown[1:]]
    assert steps == sorted(steps) and steps[-1] <= 60
