"""training.checkpoint on a small real TD3 (gymnasium's Pendulum, a few steps): what is
saved comes back into a fresh model, all of it (networks, optimizers, buffer, counters,
generators), and every damaged part is refused naming its file and field. Fast: the
module's mutation tests run these (docs/testing.md)."""

import json
import random

import gymnasium as gym
import numpy as np
import pytest
import torch

from training import checkpoint
from training.checkpoint import CheckpointError


def _model(seed=0):
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise
    torch.set_num_threads(1)
    return TD3("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=50, learning_starts=5, batch_size=4,
               train_freq=1, gradient_steps=1, policy_kwargs=dict(net_arch=[8]), seed=seed, device="cpu",
               action_noise=NormalActionNoise(np.zeros(1), np.full(1, 0.3)))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ck")
    model = _model()
    model.learn(12)
    checkpoint.save(model, folder, run={"note": "the caller's"})
    # what each generator gives next, right after the save
    draws = dict(python=random.random(), numpy=np.random.random(), torch=torch.rand(1).item(),
                 space=model.action_space.sample().tolist())
    return folder, model, draws


def _state_dicts_equal(a, b, where="state"):
    """Equal nested state dicts (tensors bit for bit)."""
    assert type(a) is type(b), where
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _state_dicts_equal(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _state_dicts_equal(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_a_restored_model_is_the_saved_one(saved):
    folder, model, draws = saved
    fresh = _model(seed=99)                    # another seed: nothing matches until restored
    loaded = checkpoint.load(folder)
    assert loaded[0]["run"] == {"note": "the caller's"}
    checkpoint.restore(fresh, folder, loaded)
    _state_dicts_equal(fresh.policy.state_dict(), model.policy.state_dict())
    _state_dicts_equal(fresh.actor.optimizer.state_dict(), model.actor.optimizer.state_dict())
    _state_dicts_equal(fresh.critic.optimizer.state_dict(), model.critic.optimizer.state_dict())
    assert fresh.actor.optimizer.state_dict()["state"]       # Adam's moments, not empty
    rb, rb0 = fresh.replay_buffer, model.replay_buffer
    assert (rb.pos, rb.full) == (rb0.pos, rb0.full) == (12, False)
    for k in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(rb, k), getattr(rb0, k), err_msg=k)
    assert (fresh.num_timesteps, fresh._n_updates, fresh._episode_num) == \
        (model.num_timesteps, model._n_updates, model._episode_num) == (12, 7, 0)
    # The generators continue where the saved ones were.
    assert random.random() == draws["python"]
    assert np.random.random() == draws["numpy"]
    assert torch.rand(1).item() == draws["torch"]
    assert fresh.action_space.sample().tolist() == draws["space"]


def test_a_full_buffer_round_trips(tmp_path):
    model = _model()
    model.learn(60)                           # 60 > 50: wrapped around
    assert model.replay_buffer.full
    checkpoint.save(model, tmp_path)
    fresh = _model()
    checkpoint.restore(fresh, tmp_path, checkpoint.load(tmp_path))
    assert fresh.replay_buffer.full and fresh.replay_buffer.pos == model.replay_buffer.pos == 10
    np.testing.assert_array_equal(fresh.replay_buffer.observations, model.replay_buffer.observations)


def _copy(saved, tmp_path):
    import shutil
    folder = tmp_path / "ck"
    shutil.copytree(saved[0], folder)
    return folder


def _edit_state(folder, **changes):
    state = json.loads((folder / "state.json").read_text())
    for key, value in changes.items():
        node = state
        *path, last = key.split(".")
        for p in path:
            node = node[p]
        node[last] = value
    (folder / "state.json").write_text(json.dumps(state))


@pytest.mark.parametrize("key, value, match", [
    ("version", 1, r"version 1, this code reads 2 \(written before the generators"),
    ("version", 3, r"version 3, this code reads 2$"),
    ("format", "other", "not a d2a-td3-checkpoint state file"),
    ("num_timesteps", -1, "num_timesteps = -1 is not a non-negative integer"),
    ("n_updates", True, "n_updates = True"),
    ("episode_num", 1.5, "episode_num = 1.5"),
    ("rng.numpy.key", [1] * 623, "rng.numpy is not"),
    ("rng.numpy.bit_generator", "PCG64", "rng.numpy is not"),
    ("rng.numpy.pos", 625, "rng.numpy is not"),
    ("rng.numpy.has_gauss", 2, "rng.numpy is not"),
    ("rng.numpy.cached_gaussian", "x", "rng.numpy is not"),
    ("rng.python.state", [2**32] + [0] * 624, "rng.python is not"),
    ("rng.python.version", "3", "rng.python is not"),
    ("rng.python.gauss_next", "x", "rng.python is not"),
    ("rng.torch", [0] * 10, "rng.torch is not"),
    ("rng.torch", [256] * 5056, "rng.torch is not"),
    ("rng.action_space", {"bit_generator": "PCG64"}, "rng.action_space is not a PCG64 state"),
    ("rng.extra", 1, "rng is not the state"),
    ("sha256", {}, "no checksums of policy.pt, optimizers.pt, replay_buffer.npz"),
])
def test_a_damaged_state_is_refused_naming_the_field(saved, tmp_path, key, value, match):
    folder = _copy(saved, tmp_path)
    _edit_state(folder, **{key: value})
    with pytest.raises(CheckpointError, match=match) as e:
        checkpoint.load(folder)
    assert str(folder / "state.json") in str(e.value)


def test_a_torn_checkpoint_is_refused(saved, tmp_path):
    folder = _copy(saved, tmp_path)
    (folder / "policy.pt").write_bytes((folder / "policy.pt").read_bytes() + b"\0")
    with pytest.raises(CheckpointError, match=r"policy.pt: does not match state.json"):
        checkpoint.load(folder)
    (folder / "policy.pt").write_bytes((saved[0] / "policy.pt").read_bytes())
    checkpoint.load(folder)                                  # restored: loads again
    (folder / "optimizers.pt").unlink()
    with pytest.raises(CheckpointError, match=r"optimizers.pt: missing"):
        checkpoint.load(folder)


def test_no_checkpoint_and_the_former_format_are_told_apart(tmp_path):
    assert not checkpoint.exists(tmp_path)
    with pytest.raises(CheckpointError, match="no checkpoint here"):
        checkpoint.load(tmp_path)
    (tmp_path / "model.zip").write_bytes(b"PK")
    with pytest.raises(CheckpointError, match="model.zip: a checkpoint of the former format"):
        checkpoint.load(tmp_path)


def test_a_checkpoint_of_other_networks_or_another_buffer_is_refused(saved, tmp_path):
    from stable_baselines3 import TD3
    folder, _, _ = saved
    loaded = checkpoint.load(folder)
    wider = TD3("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=50, policy_kwargs=dict(net_arch=[9]),
                seed=0, device="cpu")
    with pytest.raises(CheckpointError, match="policy.pt: does not fit this run's networks"):
        checkpoint.restore(wider, folder, loaded)
    small = TD3("MlpPolicy", gym.make("Pendulum-v1"), buffer_size=10, policy_kwargs=dict(net_arch=[8]),
                seed=0, device="cpu")
    with pytest.raises(CheckpointError, match="replay_buffer.npz: pos = 12 outside this run's buffer of 10"):
        checkpoint.restore(small, folder, loaded)
    state, tensors, replay = loaded
    bad = dict(replay, rewards=np.full_like(replay["rewards"], np.nan))
    with pytest.raises(CheckpointError, match="rewards contains NaN"):
        checkpoint.restore(_model(), folder, (state, tensors, bad))
    bad = dict(replay, actions=replay["actions"][:-1])
    with pytest.raises(CheckpointError, match=r"actions has float32 \(11, 1, 1\), expected float32 \(12, 1, 1\)"):
        checkpoint.restore(_model(), folder, (state, tensors, bad))
    bad = dict(replay, pos=np.array([12]))
    with pytest.raises(CheckpointError, match="pos/full are not a scalar integer and a flag"):
        checkpoint.restore(_model(), folder, (state, tensors, bad))


def test_the_npz_key_range_is_a_32_bit_word(saved, tmp_path):
    # MT19937's key is 624 words of 32 bits: 2**32 does not fit one (numpy would overflow
    # only later, inside restore)
    folder = _copy(saved, tmp_path)
    _edit_state(folder, **{"rng.numpy.key": [2**32] + [0] * 623})
    with pytest.raises(CheckpointError, match=r"state.json: rng.numpy is not a state of numpy's MT19937$"):
        checkpoint.load(folder)


def test_a_foreign_action_space_state_names_numpys_error(saved, tmp_path):
    folder = _copy(saved, tmp_path)
    _edit_state(folder, **{"rng.action_space": {"bit_generator": "PCG64"}})   # no "state": a KeyError
    with pytest.raises(CheckpointError, match=r"rng.action_space is not a PCG64 state \(KeyError\)$"):
        checkpoint.load(folder)


def test_a_checkpoint_goes_into_a_folder_not_made_yet(saved, tmp_path):
    folder = tmp_path / "run" / "checkpoints"            # neither exists
    checkpoint.save(saved[1], folder)
    assert checkpoint.exists(folder)
    with np.load(folder / "replay_buffer.npz", allow_pickle=False) as z:
        # the NPZ says what it is on its own: the format's name and version 2 (the docs)
        assert str(z["format"]) == "d2a-td3-checkpoint" and int(z["version"]) == 2


def test_the_refusals_say_the_whole_reason(saved, tmp_path):
    folder = _copy(saved, tmp_path)
    _edit_state(folder, version=1)
    with pytest.raises(CheckpointError, match=r"version 1, this code reads 2 \(written before the generators "
                       r"were saved: it cannot be resumed exactly; retrain it\)$"):
        checkpoint.load(folder)
    (folder / "state.json").write_text("{not json")
    with pytest.raises(CheckpointError, match=r"state.json: not a checkpoint state \(not JSON: JSONDecodeError\)$"):
        checkpoint.load(folder)
    (folder / "state.json").unlink()                         # no state, a former format's file
    (folder / "replay_buffer.pkl").write_bytes(b"\x80")
    with pytest.raises(CheckpointError) as e:
        checkpoint.load(folder)
    assert str(e.value) == (f"{folder / 'replay_buffer.pkl'}: a checkpoint of the former format "
                            "(stable-baselines3 zip/pickle, which can run code), never loaded; "
                            "retrain, or resume only run folders written by this version")


_RAN = []


class _Payload:
    """An object whose unpickling runs code (appends to _RAN)."""

    def __reduce__(self):
        return (_RAN.append, ("ran",))


def test_the_tensor_files_are_read_as_data_only(saved, tmp_path):
    folder = _copy(saved, tmp_path)
    good = (folder / "policy.pt").read_bytes()
    (folder / "policy.pt").unlink()
    with pytest.raises(CheckpointError, match=r"policy.pt: missing$"):
        checkpoint.read_tensors(folder)
    torch.save({"x": _Payload()}, folder / "policy.pt")
    with pytest.raises(CheckpointError, match=r"policy.pt: not a data-only torch file \(UnpicklingError\); "
                       r"never unpickled$"):
        checkpoint.read_tensors(folder)
    assert _RAN == []                                      # the payload's code never ran
    torch.save({}, folder / "policy.pt")
    with pytest.raises(CheckpointError, match=r"policy.pt: not a state dict$"):
        checkpoint.read_tensors(folder)
    (folder / "policy.pt").write_bytes(good)
    torch.save({"actor": {}}, folder / "optimizers.pt")
    with pytest.raises(CheckpointError, match=r"optimizers.pt: expected the actor's and the critic's "
                       r"optimizer states$"):
        checkpoint.read_tensors(folder)


def _npz(path, **arrays):
    np.savez(path, **arrays)                 # numpy's own writer: object arrays are pickled


def test_the_buffer_file_is_read_as_data_only(saved, tmp_path):
    folder = _copy(saved, tmp_path)
    path = folder / "replay_buffer.npz"
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    path.unlink()
    with pytest.raises(CheckpointError, match=r"replay_buffer.npz: missing$"):
        checkpoint.read_replay(folder)
    _npz(path, **{k: v for k, v in arrays.items() if k != "format"})
    with pytest.raises(CheckpointError, match=r"replay_buffer.npz: not a d2a-td3-checkpoint replay buffer$"):
        checkpoint.read_replay(folder)
    _npz(path, **{k: v for k, v in arrays.items() if k != "dones"})
    with pytest.raises(CheckpointError, match=r"replay_buffer.npz: array 'dones' missing$"):
        checkpoint.read_replay(folder)
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload()
    _npz(path, **dict(arrays, rewards=payload))
    with pytest.raises(CheckpointError, match=r"replay_buffer.npz: not a replay buffer NPZ \(ValueError\); "
                       r"never unpickled$"):
        checkpoint.read_replay(folder)
    assert _RAN == []


def _one_line(e, n=200):
    """torch's own error text on one line, its first ``n`` characters."""
    return " ".join(str(e).split())[:n]


def test_networks_or_optimizers_that_do_not_fit_are_named_with_torchs_reason(saved):
    folder, model, _ = saved
    state, (policy, opt), replay = checkpoint.load(folder)
    short = dict(policy)
    del short["actor.mu.0.bias"]                            # one parameter missing: strict refuses it
    with pytest.raises(RuntimeError) as torch_error:
        _model().policy.load_state_dict(short)
    assert len(" ".join(str(torch_error.value).split())) < 200
    with pytest.raises(CheckpointError) as e:
        checkpoint.restore(_model(), folder, (state, (short, opt), replay))
    assert str(e.value) == (f"{folder / 'policy.pt'}: does not fit this run's networks "
                            f"({_one_line(torch_error.value)})")
    # a longer reason (every layer's size) is cut to 200 characters
    wide = {k: torch.zeros(tuple(s + 1 for s in v.shape)) for k, v in policy.items()}
    with pytest.raises(RuntimeError) as torch_error:
        _model().policy.load_state_dict(wide)
    assert len(" ".join(str(torch_error.value).split())) > 201
    with pytest.raises(CheckpointError) as e:
        checkpoint.restore(_model(), folder, (state, (wide, opt), replay))
    assert str(e.value) == (f"{folder / 'policy.pt'}: does not fit this run's networks "
                            f"({_one_line(torch_error.value)})")
    swapped = {"actor": opt["critic"], "critic": opt["actor"]}   # the critic's moments for the actor
    fresh = _model()
    with pytest.raises(ValueError) as torch_error:
        fresh.actor.optimizer.load_state_dict(swapped["actor"])
    with pytest.raises(CheckpointError) as e:
        checkpoint.restore(_model(), folder, (state, (policy, swapped), replay))
    assert str(e.value) == (f"{folder / 'optimizers.pt'}: does not fit this run's optimizers "
                            f"({_one_line(torch_error.value)})")
    # a state that is a list, not a mapping (torch raises AttributeError on it)
    listed = {"actor": dict(opt["actor"], state=[]), "critic": opt["critic"]}
    with pytest.raises(AttributeError):
        _model().actor.optimizer.load_state_dict(listed["actor"])
    with pytest.raises(CheckpointError, match="does not fit this run's optimizers"):
        checkpoint.restore(_model(), folder, (state, (policy, listed), replay))


def _buffer(model, n, pos, full):
    """A replay record of ``n`` rows (the fresh buffer's zeros) with ``pos`` and ``full``."""
    rb = model.replay_buffer
    return dict({k: getattr(rb, k)[:n].copy() for k in
                 ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")},
                pos=np.array(pos), full=np.array(full))


def test_the_buffers_position_is_checked_at_both_ends(saved):
    # SB3's ReplayBuffer of size 50: pos runs 0..49, wrapping to 0 as it becomes full;
    # with full False, pos rows are filled; with full True, all 50
    folder, _, _ = saved
    state, tensors, _ = checkpoint.load(folder)
    for n, pos, full in ((0, 0, False), (49, 49, False), (50, 0, True), (50, 49, True)):
        fresh = _model()
        checkpoint.restore(fresh, folder, (state, tensors, _buffer(fresh, n, pos, full)))
        assert (fresh.replay_buffer.pos, fresh.replay_buffer.full) == (pos, full)
    for n, pos, full in ((50, 51, False), (50, 50, True)):
        fresh = _model()
        with pytest.raises(CheckpointError, match=rf"replay_buffer.npz: pos = {pos} outside this run's "
                           r"buffer of 50$"):
            checkpoint.restore(fresh, folder, (state, tensors, _buffer(fresh, n, pos, full)))
    for pos, full in ((np.array(12.0), np.array(False)), (np.array(12), np.array(1))):
        fresh = _model()
        bad = dict(_buffer(fresh, 12, 12, False), pos=pos, full=full)
        with pytest.raises(CheckpointError, match="pos/full are not a scalar integer and a flag"):
            checkpoint.restore(fresh, folder, (state, tensors, bad))
