"""Resume pinned: a run continued from its checkpoint is the uninterrupted run, bit for
bit, where the checkpoint falls between episodes; what a mid-episode checkpoint replays;
and a checkpoint trained under another config than config.yaml's is refused."""

import csv
import json

import gymnasium as gym
import numpy as np
import pytest

from training.config import above_hole_start, dump_train_config, load_train_config, replace
from training.resumable_env import ResumableReset, ResumeRecordError, check_record

N = 12          # steps of the whole run; episodes of 3 steps end at 6 (the split) and 12


def _config(**changes):
    c = replace(load_train_config(data="seed: 5\n"), **{
        "td3.total_steps": N, "td3.n_envs": 1, "td3.learning_starts": 3,
        "td3.checkpoint_every": 2, "td3.buffer_size": 100, "td3.batch_size": 4,
        "td3.hidden": [8], "td3.critic_hidden": [8], "task.horizon": 3})
    c.task = above_hole_start(c.task)
    return replace(c, **changes)


def _episode_ends(run):
    with open(run / "progress.csv") as f:
        return [int(r["timesteps"]) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from training.train import train
    root = tmp_path_factory.mktemp("resume")
    whole, split = root / "whole", root / "split"
    train(_config(), whole, progress=False)
    train(_config(**{"td3.total_steps": N // 2}), split, progress=False)
    half = (split / "policy.pt").read_bytes()
    train(_config(), split, progress=False)
    return whole, split, half


def test_a_run_resumed_between_episodes_is_the_uninterrupted_run_bit_for_bit(runs):
    whole, split, half = runs
    # The premise: an episode ended exactly at the split, and learning ran before and after it.
    assert N // 2 in _episode_ends(whole) and _config().td3.learning_starts < N // 2
    assert half != (whole / "policy.pt").read_bytes()        # the second half trained
    assert (split / "policy.pt").read_bytes() == (whole / "policy.pt").read_bytes()
    for name in ("policy.pt", "optimizers.pt", "replay_buffer.npz"):
        assert (split / "checkpoints" / name).read_bytes() == (whole / "checkpoints" / name).read_bytes(), name
    strip = [",".join(r.split(",")[:-1]) for r in (whole / "progress.csv").read_text().splitlines()]
    assert strip == [",".join(r.split(",")[:-1]) for r in (split / "progress.csv").read_text().splitlines()]


def test_the_checkpoint_holds_every_generator_and_the_episode_draw(runs):
    whole, _, _ = runs
    state = json.loads((whole / "checkpoints" / "state.json").read_text())
    assert set(state["rng"]) == {"python", "numpy", "torch", "action_space"}
    assert state["run"]["config"] == dump_train_config(_config())
    (record,) = state["run"]["envs"]
    assert set(record) == {"rng"} and record["rng"]["bit_generator"] == "PCG64"
    assert not list(whole.rglob("*.pkl")) and not list(whole.rglob("*.zip"))     # still data only


def test_a_checkpoint_trained_under_another_seed_is_refused_naming_the_field(runs, capsys):
    from apps import train_residual
    from training.train import RunFolderError, read_run_config, train
    _, split, _ = runs
    text = (split / "config.yaml").read_text()
    assert text.startswith("seed: 5\n")
    (split / "config.yaml").write_text(text.replace("seed: 5\n", "seed: 6\n", 1))   # edited by hand
    before = (split / "checkpoints" / "state.json").read_bytes()
    with pytest.raises(RunFolderError, match=r"trained with seed = 5, .*config.yaml says 6"):
        train(replace(read_run_config(split), **{"td3.total_steps": N + 3}), split, progress=False)
    assert train_residual.main(["--out", str(split), "--resume", "--steps", str(N + 3)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "seed = 5" in err[0]
    # A field deeper in the task config is named by its dotted path.
    (split / "config.yaml").write_text(text.replace("friction: 0.3", "friction: 0.4"))
    assert "friction: 0.3" in text
    with pytest.raises(RunFolderError, match=r"task\.scenario\.scene\.friction = 0\.3"):
        train(replace(read_run_config(split), **{"td3.total_steps": N + 3}), split, progress=False)
    assert (split / "checkpoints" / "state.json").read_bytes() == before       # nothing written
    (split / "config.yaml").write_text(text)


def test_the_wrapper_replays_the_recorded_draw_whatever_seed_it_is_given():
    """A mid-episode checkpoint resumes with the episode under way drawn again: the
    recorded generator state before its reset gives the same first observation."""
    env = ResumableReset(gym.make("CartPole-v1"))
    env.reset(seed=3)
    assert env.reset_record() == {"seed": 3}
    env.step(0)
    first, _ = env.reset()                       # drawn from the env's generator
    record = json.loads(json.dumps(env.reset_record()))      # through JSON, as checkpointed
    env.reset(), env.reset()
    env.resume_from(record)
    again, _ = env.reset(seed=123)               # the vector env's seed is overridden once
    np.testing.assert_array_equal(again, first)
    other, _ = env.reset(seed=123)               # and only once
    assert not np.array_equal(other, first)
    env.resume_from({"seed": 3})
    np.testing.assert_array_equal(env.reset(seed=9)[0], ResumableReset(gym.make("CartPole-v1")).reset(seed=3)[0])


@pytest.mark.parametrize("record", [None, {}, {"seed": -1}, {"seed": True}, {"seed": 1.5},
                                    {"rng": {"bit_generator": "MT19937"}}, {"seed": 1, "rng": 2}])
def test_a_bad_reset_record_is_refused(record):
    with pytest.raises(ResumeRecordError):
        check_record(record)
