"""TD3 training checkpoints in a data-only format: nothing in a run folder is executed.

stable-baselines3's own ``model.save`` zip holds a ``data`` JSON whose entries (policy
class, spaces, schedules, noise) are cloudpickled and unpickled again by ``TD3.load``,
and ``save_replay_buffer`` is a plain pickle: a crafted run folder would run code. Here
a checkpoint folder holds only

* ``state.json``: format marker, version, SB3's counters (``num_timesteps``,
  ``_n_updates``, ``_episode_num``), the state of every random generator that training
  draws from (``rng``: Python's ``random``, numpy's global generator, which SB3's action
  noise and replay-buffer sampling use, torch's CPU generator, which TD3's target-policy
  noise uses, and the action space's generator, which draws the random actions before
  ``learning_starts``), what the caller adds (``run``: JSON, e.g. the config and the
  environments' episode draws, :mod:`training.train`) and the SHA-256 of the three data
  files; written last, so a checkpoint torn by a crash while saving (new data, old
  state) is detected;
* ``policy.pt``: ``model.policy.state_dict()`` (actor, critic and their targets), and
  ``optimizers.pt``: the actor's and the critic's optimizer ``state_dict``; both
  ``torch.save`` of tensors and numbers, read with ``torch.load(weights_only=True)``;
* ``replay_buffer.npz``: the filled part of the replay buffer's arrays (observations,
  next observations, actions, rewards, dones, timeouts) plus ``pos`` and ``full``, read
  with ``numpy.load(allow_pickle=False)`` and checked against the model's buffer.

Resuming builds a fresh model from the run's configuration (no class or object comes
from the files) and restores these into it, the generators last: the model continues as
if it had never stopped (what the environments need for that is the caller's,
:mod:`training.train`). Every problem raises
:class:`CheckpointError` naming the file.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from d2a_io import save_npz, write_bytes, write_json

FORMAT = "d2a-td3-checkpoint"
VERSION = 2       # 2: the generators (rng) and the caller's run record
STATE = "state.json"
POLICY = "policy.pt"
OPTIMIZERS = "optimizers.pt"
REPLAY = "replay_buffer.npz"
#: files of the former format, which are never opened (SB3 zip with cloudpickle, pickle)
LEGACY = ("model.zip", "replay_buffer.pkl")
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


class CheckpointError(ValueError):
    """A checkpoint that is missing, damaged, foreign, or does not fit the model."""


def _torch_bytes(obj) -> bytes:
    import torch
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


def rng_state(model) -> dict:
    """The state of every generator that ``model``'s training draws from, as JSON data."""
    import random
    import torch
    version, internal, gauss_next = random.getstate()
    name, key, pos, has_gauss, cached = np.random.get_state()
    return {"python": {"version": int(version), "state": [int(k) for k in internal],
                       "gauss_next": gauss_next},
            "numpy": {"bit_generator": str(name), "key": [int(k) for k in key], "pos": int(pos),
                      "has_gauss": int(has_gauss), "cached_gaussian": float(cached)},
            "torch": [int(b) for b in torch.get_rng_state()],
            "action_space": model.action_space.np_random.bit_generator.state}


def _check_rng(rng, path) -> None:
    """The shapes and ranges of :func:`rng_state`'s record (CheckpointError naming ``path``)."""
    import torch

    def ints(x, n, hi):
        return (isinstance(x, list) and len(x) == n and all(
            isinstance(k, int) and not isinstance(k, bool) and 0 <= k < hi for k in x))
    bad = CheckpointError(f"{path}: rng is not the state of the training's generators")
    if not isinstance(rng, dict) or set(rng) != {"python", "numpy", "torch", "action_space"}:
        raise bad
    py, npy = rng["python"], rng["numpy"]
    if not isinstance(py, dict) or not isinstance(py.get("version"), int) \
            or not ints(py.get("state"), 625, 2**32) \
            or not (py.get("gauss_next") is None or isinstance(py.get("gauss_next"), float)):
        raise CheckpointError(f"{path}: rng.python is not a state of Python's random")
    if not isinstance(npy, dict) or npy.get("bit_generator") != "MT19937" \
            or not ints(npy.get("key"), 624, 2**32) or not ints([npy.get("pos")], 1, 625) \
            or npy.get("has_gauss") not in (0, 1) or not isinstance(npy.get("cached_gaussian"), float):
        raise CheckpointError(f"{path}: rng.numpy is not a state of numpy's MT19937")
    if not ints(rng["torch"], torch.get_rng_state().numel(), 256):
        raise CheckpointError(f"{path}: rng.torch is not a state of torch's CPU generator")
    try:
        np.random.PCG64().state = rng["action_space"]      # a scratch generator takes it
    except (TypeError, ValueError, KeyError) as e:
        raise CheckpointError(f"{path}: rng.action_space is not a PCG64 state ({type(e).__name__})") from None


def _set_rng(model, rng) -> None:
    import random
    import torch
    py, npy = rng["python"], rng["numpy"]
    random.setstate((py["version"], tuple(py["state"]), py["gauss_next"]))
    np.random.set_state((npy["bit_generator"], np.array(npy["key"], dtype=np.uint32), npy["pos"],
                         npy["has_gauss"], npy["cached_gaussian"]))
    torch.set_rng_state(torch.tensor(rng["torch"], dtype=torch.uint8))
    model.action_space.np_random.bit_generator.state = rng["action_space"]


def save(model, folder, run=None) -> Path:
    """Write ``model``'s checkpoint (an SB3 TD3 with a ``ReplayBuffer``) into ``folder``,
    with ``run`` (JSON data, or None) stored as the state's ``run`` for the caller."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_bytes(folder / POLICY, _torch_bytes(model.policy.state_dict()))
    write_bytes(folder / OPTIMIZERS, _torch_bytes({"actor": model.actor.optimizer.state_dict(),
                                                   "critic": model.critic.optimizer.state_dict()}))
    rb = model.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    arrays = {k: getattr(rb, k)[:n] for k in _BUFFER_ARRAYS}
    arrays.update(format=np.array(FORMAT), version=np.array(VERSION), pos=np.array(rb.pos, dtype=np.int64),
                  full=np.array(bool(rb.full)))
    save_npz(folder / REPLAY, arrays)
    write_json(folder / STATE, {"format": FORMAT, "version": VERSION, "num_timesteps": int(model.num_timesteps),
                                "n_updates": int(model._n_updates), "episode_num": int(model._episode_num),
                                "rng": rng_state(model), "run": run,
                                "sha256": {name: _sha256(folder / name) for name in (POLICY, OPTIMIZERS, REPLAY)}})
    return folder


def _sha256(path) -> str:
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def exists(folder) -> bool:
    """Whether ``folder`` holds a checkpoint of this format (its ``state.json``)."""
    return (Path(folder) / STATE).is_file()


def read_state(folder) -> dict:
    """The checkpoint's state, checked: non-negative integer counters, the generators'
    states, the data files' checksums (``run`` is the caller's to check)."""
    path = Path(folder) / STATE
    legacy = [name for name in LEGACY if (Path(folder) / name).exists()]
    former = CheckpointError(f"{Path(folder) / legacy[0]}: a checkpoint of the former format "
                             "(stable-baselines3 zip/pickle, which can run code), never loaded; "
                             "retrain, or resume only run folders written by this version") if legacy else None
    if not path.is_file():
        raise former or CheckpointError(f"{path}: no checkpoint here")
    try:
        state = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CheckpointError(f"{path}: not a checkpoint state (not JSON: {type(e).__name__})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise former or CheckpointError(f"{path}: not a {FORMAT} state file")
    if state.get("version") != VERSION:
        why = (" (written before the generators were saved: it cannot be resumed exactly; "
               "retrain it)") if state.get("version") == 1 else ""
        raise CheckpointError(f"{path}: version {state.get('version')!r}, this code reads {VERSION}{why}")
    for key in ("num_timesteps", "n_updates", "episode_num"):
        v = state.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise CheckpointError(f"{path}: {key} = {v!r} is not a non-negative integer")
    _check_rng(state.get("rng"), path)
    sums = state.get("sha256")
    if not isinstance(sums, dict) or set(sums) != {POLICY, OPTIMIZERS, REPLAY}:
        raise CheckpointError(f"{path}: no checksums of {POLICY}, {OPTIMIZERS}, {REPLAY}")
    for name, digest in sums.items():
        f = Path(folder) / name
        if not f.is_file():
            raise CheckpointError(f"{f}: missing")
        if _sha256(f) != digest:
            raise CheckpointError(f"{f}: does not match {STATE} (a checkpoint torn while saving, or edited)")
    return state


def _torch_load(path):
    import torch
    if not path.is_file():
        raise CheckpointError(f"{path}: missing")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - a pickle with code, a damaged or foreign file
        raise CheckpointError(f"{path}: not a data-only torch file ({type(e).__name__}); never unpickled") from None


def read_tensors(folder):
    """``(policy_state_dict, optimizer_state_dicts)``, loaded with ``weights_only=True``."""
    folder = Path(folder)
    policy = _torch_load(folder / POLICY)
    if not isinstance(policy, dict) or not policy:
        raise CheckpointError(f"{folder / POLICY}: not a state dict")
    opt = _torch_load(folder / OPTIMIZERS)
    if not isinstance(opt, dict) or set(opt) != {"actor", "critic"}:
        raise CheckpointError(f"{folder / OPTIMIZERS}: expected the actor's and the critic's optimizer states")
    return policy, opt


def read_replay(folder) -> dict:
    """The replay buffer's arrays, loaded with ``allow_pickle=False`` (shapes checked in
    :func:`restore`, against the model)."""
    path = Path(folder) / REPLAY
    if not path.is_file():
        raise CheckpointError(f"{path}: missing")
    try:
        with np.load(path, allow_pickle=False) as z:
            if "format" not in z.files or str(z["format"]) != FORMAT:
                raise CheckpointError(f"{path}: not a {FORMAT} replay buffer")
            missing = [k for k in _BUFFER_ARRAYS + ("pos", "full") if k not in z.files]
            if missing:
                raise CheckpointError(f"{path}: array {missing[0]!r} missing")
            return {k: z[k] for k in _BUFFER_ARRAYS + ("pos", "full")}
    except CheckpointError:
        raise
    except Exception as e:  # noqa: BLE001 - a pickle, a damaged or foreign file
        raise CheckpointError(f"{path}: not a replay buffer NPZ ({type(e).__name__}); never unpickled") from None


def load(folder):
    """Everything a resume needs, read and checked before any model is built."""
    return read_state(folder), read_tensors(folder), read_replay(folder)


def restore(model, folder, loaded) -> None:
    """Put a :func:`load` result into a freshly built ``model`` of the same configuration."""
    folder = Path(folder)
    state, (policy, opt), replay = loaded
    try:
        model.policy.load_state_dict(policy, strict=True)
    except (RuntimeError, KeyError, TypeError) as e:
        raise CheckpointError(f"{folder / POLICY}: does not fit this run's networks "
                              f"({' '.join(str(e).split())[:200]})") from None
    try:
        model.actor.optimizer.load_state_dict(opt["actor"])
        model.critic.optimizer.load_state_dict(opt["critic"])
    except (RuntimeError, KeyError, TypeError, ValueError, AttributeError) as e:
        raise CheckpointError(f"{folder / OPTIMIZERS}: does not fit this run's optimizers "
                              f"({' '.join(str(e).split())[:200]})") from None
    rb = model.replay_buffer
    path = folder / REPLAY
    pos, full = replay["pos"], replay["full"]
    if pos.shape != () or pos.dtype.kind not in "iu" or full.shape != () or full.dtype != np.bool_:
        raise CheckpointError(f"{path}: pos/full are not a scalar integer and a flag")
    pos, full = int(pos), bool(full)
    n = rb.buffer_size if full else pos
    if not 0 <= pos < rb.buffer_size + (0 if full else 1):
        raise CheckpointError(f"{path}: pos = {pos} outside this run's buffer of {rb.buffer_size}")
    for k in _BUFFER_ARRAYS:
        src, dst = replay[k], getattr(rb, k)
        if src.dtype != dst.dtype or src.shape != (n,) + dst.shape[1:]:
            raise CheckpointError(f"{path}: {k} has {src.dtype} {src.shape}, expected {dst.dtype} "
                                  f"{(n,) + dst.shape[1:]}")
        if src.dtype.kind == "f" and not np.isfinite(src).all():
            raise CheckpointError(f"{path}: {k} contains NaN or infinite values")
    for k in _BUFFER_ARRAYS:
        getattr(rb, k)[:n] = replay[k]
    rb.pos, rb.full = pos, full
    model.num_timesteps = state["num_timesteps"]
    model._n_updates = state["n_updates"]
    model._episode_num = state["episode_num"]
    _set_rng(model, state["rng"])      # last: building the model drew from them
