"""The residual actor (an MLP with tanh output) and its weight-file format.

The file is a ``torch.save`` of plain tensors and numbers only, loaded with
``torch.load(..., weights_only=True)``: nothing is unpickled but data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from d2a_io.inputs import InputFileError, check_input_file

FORMAT = "d2a-residual-actor"
VERSION = 5                  # 3: records the observation (size, wrench, tilt, history); 4: the
#                              base; 5: whether it observes the search's state
#: The scripted policies a residual can sit on (the file's ``base``): the
#: nominal region policy (diagrams.peg_in_hole's mixer adds a_l to it), the
#: force-guided search (diagrams.peg_force_search: a_l is added to the
#: search's) or the search's probes (the residual moves each probe the search
#: chooses; it observes the search's state).
BASES = ("nominal", "force_search", "search_probes")
OBSERVATION_SIZE = 10
ACTION_SIZE = 6
ACTION_DIMS = (2, 3, 6)      # the leading components of the 6-D a_l that an actor drives
# Affine normalisation of the thesis's observation (P_t m, Q_t, P_g m):
# x_n = (x - offset) * scale, so that typical values are of order one: P_t and
# P_g in cm, P_g's height from the block top (0.13 m), where the search happens.
OBS_OFFSET = np.array([0, 0, 0, 1, 0, 0, 0, 0, 0, 0.13], dtype=np.float32)
OBS_SCALE = np.full(OBSERVATION_SIZE, 100, dtype=np.float32)
# Version 1 files (no normalisation stored) used the height in dm from the hole bottom.
OBS_OFFSET_V1 = np.array([0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=np.float32)
OBS_SCALE_V1 = np.array([100, 100, 100, 100, 100, 100, 100, 100, 100, 10], dtype=np.float32)
# The extra observations: the wrench estimate (force N, torque N m) and the
# tilt (about rad): a 10 N press, 0.5 N m about the peg bottom and 10 mrad of
# tilt are of order one.
WRENCH_SCALE = np.array([0.1, 0.1, 0.1, 2, 2, 2], dtype=np.float32)
TILT_SCALE = np.array([100, 100], dtype=np.float32)


def observation_normalization(wrench: bool = False, tilt: bool = False, search: bool = False):
    """(offset, scale) of one observation of the given kind (the search's
    state is of order one already)."""
    offset, scale = [OBS_OFFSET], [OBS_SCALE]
    if wrench:
        offset.append(np.zeros(6, np.float32))
        scale.append(WRENCH_SCALE)
    if tilt:
        offset.append(np.zeros(2, np.float32))
        scale.append(TILT_SCALE)
    if search:
        from systems.peg_in_hole.force_guided_search import SEARCH_STATE_SIZE
        offset.append(np.zeros(SEARCH_STATE_SIZE, np.float32))
        scale.append(np.ones(SEARCH_STATE_SIZE, np.float32))
    return np.concatenate(offset), np.concatenate(scale)


class ObservationStack:
    """The last ``history`` observations, newest first, as one vector. At an
    episode's start ``reset(first)`` fills every slot with the first
    observation (nothing of the previous episode remains) in a new array: a
    stack sent to a Ray worker arrives with read-only frames (zero-copy
    unpickling of its buffer), which an episode must not write into."""

    def __init__(self, size: int, history: int = 1):
        if size < 1 or history < 1:
            raise ValueError("size and history must be >= 1")
        self.size, self.history = int(size), int(history)
        self._frames = np.zeros((self.history, self.size), np.float32)

    def reset(self, first) -> np.ndarray:
        self._frames = np.repeat(self._check(first)[None], self.history, axis=0)
        return self.vector()

    def push(self, observation) -> np.ndarray:
        self._frames[1:] = self._frames[:-1].copy()
        self._frames[0] = self._check(observation)
        return self.vector()

    def vector(self) -> np.ndarray:
        return self._frames.reshape(-1).copy()

    def _check(self, observation):
        o = np.asarray(observation, np.float32).reshape(-1)
        if o.size != self.size:
            raise ValueError(f"observation of size {o.size}, expected {self.size}")
        return o


class PolicyFileError(ValueError):
    """A weight file that is missing, corrupt, not ours, or does not match."""


class ObservationNormalizer(nn.Module):
    def __init__(self, history: int = 1, offset=OBS_OFFSET, scale=OBS_SCALE):
        super().__init__()
        self.register_buffer("offset", torch.tensor(np.tile(np.float32(offset), history)))
        self.register_buffer("scale", torch.tensor(np.tile(np.float32(scale), history)))

    def forward(self, x):
        return (x - self.offset) * self.scale


def make_mlp(in_dim: int, hidden: list[int], out_dim: int) -> nn.Sequential:
    layers, d = [], in_dim
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU()]
        d = h
    layers += [nn.Linear(d, out_dim), nn.Tanh()]
    return nn.Sequential(*layers)


class ResidualActor(nn.Module):
    """a_l = tanh(MLP(normalise(observation history))) in [-1, 1]^6. One
    observation has len(obs_offset) components (10: the thesis's); ``wrench``
    ``tilt`` and ``search`` record which extras those are
    (diagrams.peg_in_hole.ObservationConfig); ``base`` the scripted policy it
    was trained on (one of BASES) and ``residual_scale`` the scale its a_r was
    given in training: over the force search the share of the search's a_l
    (diagrams.peg_in_hole.MixerConfig.residual_scale), on its probes the
    largest probe shift (m, ForceSearchConfig.probe_shift)."""

    def __init__(self, hidden=(40,), history: int = 1, action_dims: int = ACTION_SIZE,
                 obs_offset=OBS_OFFSET, obs_scale=OBS_SCALE, wrench: bool = False,
                 tilt: bool = False, base: str = "nominal", residual_scale: float = 1.0,
                 search: bool = False):
        super().__init__()
        if base not in BASES:
            raise ValueError(f"base = {base!r}: must be one of {', '.join(BASES)}")
        if not 0 < residual_scale <= 1:
            raise ValueError(f"residual_scale = {residual_scale!r}: must be in (0, 1]")
        self.base, self.residual_scale = base, float(residual_scale)
        if len(obs_offset) != len(obs_scale):
            raise ValueError("obs_offset and obs_scale must have the same size")
        self.observation_size = len(obs_offset)
        self.wrench, self.tilt, self.search = bool(wrench), bool(tilt), bool(search)
        if self.search != (base == "search_probes"):
            raise ValueError("an actor observes the search's state exactly when it sits on the "
                             "search's probes (base search_probes)")
        if action_dims not in ACTION_DIMS:
            raise ValueError("action_dims must be 2 (horizontal translation), 3 (translation) "
                             "or 6 (translation, rotation)")
        self.hidden, self.history = [int(h) for h in hidden], int(history)
        self.action_dims = int(action_dims)
        self.normalize = ObservationNormalizer(self.history, obs_offset, obs_scale)
        self.mu = make_mlp(self.observation_size * self.history, self.hidden, self.action_dims)

    def zero_last_layer(self):
        """Silver et al.: the residual starts at exactly zero."""
        last = self.mu[-2]
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)
        return self

    def forward(self, x):
        return self.mu(self.normalize(x))

    def act(self, observation) -> np.ndarray:
        """The 6-D residual a_l; the components the actor does not drive are zero."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(observation, dtype=np.float32)).reshape(1, -1)
            a = self.forward(x).numpy()[0].astype(float)
        return np.concatenate([a, np.zeros(ACTION_SIZE - len(a))])


def save_actor(actor: ResidualActor, path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = actor.observation_size
    data = {"format": FORMAT, "version": VERSION, "hidden": list(actor.hidden),
            "history": actor.history, "action_dims": actor.action_dims,
            "observation_size": n, "wrench": actor.wrench, "tilt": actor.tilt, "base": actor.base,
            "search": actor.search,
            "residual_scale": actor.residual_scale,
            "obs_offset": actor.normalize.offset[:n].tolist(),
            "obs_scale": actor.normalize.scale[:n].tolist(),
            "state_dict": {k: v.detach().clone() for k, v in actor.mu.state_dict().items()}}
    import io

    from d2a_io import write_bytes
    buf = io.BytesIO()
    torch.save(data, buf)
    write_bytes(path, buf.getvalue())       # atomic, the user's umask


def load_actor(path, observation=None) -> ResidualActor:
    """Load our weight file; PolicyFileError with a plain message otherwise.
    With ``observation`` (a diagrams.peg_in_hole.ObservationConfig: the
    task's), a file made for another observation (size, kind or history) is
    refused."""
    path = Path(path)
    if not path.is_file():
        raise PolicyFileError(f"{path}: no such policy file")
    try:
        check_input_file(path, "model")         # a regular file within the size limit
    except InputFileError as e:
        raise PolicyFileError(str(e)) from None
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:      # corrupt, truncated, or not a torch file
        raise PolicyFileError(f"{path}: not a readable policy file ({type(e).__name__})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise PolicyFileError(f"{path}: not a {FORMAT} file")
    version = data.get("version")
    if version not in (1, 2, 3, 4, VERSION):
        raise PolicyFileError(f"{path}: version {version} is not 1, 2, 3, 4 or {VERSION}")
    offset, scale = ((OBS_OFFSET_V1, OBS_SCALE_V1) if version == 1 else
                     (data.get("obs_offset"), data.get("obs_scale")))
    size = data.get("observation_size", OBSERVATION_SIZE) if version >= 3 else OBSERVATION_SIZE
    wrench, tilt = (data.get("wrench", False), data.get("tilt", False)) if version >= 3 \
        else (False, False)
    base, residual_scale = (data.get("base"), data.get("residual_scale")) if version >= 4 \
        else ("nominal", 1.0)
    search = data.get("search") if version >= 5 else False
    if base not in BASES or (version < 5 and base == "search_probes"):
        raise PolicyFileError(f"{path}: base {base!r} is not one of {', '.join(BASES)}")
    if not isinstance(search, bool) or search != (base == "search_probes"):
        raise PolicyFileError(f"{path}: no valid 'search' (whether it observes the search's "
                              f"state: exactly with base search_probes): {search!r}")
    if isinstance(residual_scale, bool) or not isinstance(residual_scale, (int, float)) or \
            not 0 < residual_scale <= 1:
        raise PolicyFileError(f"{path}: no valid residual_scale (in (0, 1]): {residual_scale!r}")
    if isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= 4096 or \
            not isinstance(wrench, bool) or not isinstance(tilt, bool):
        raise PolicyFileError(f"{path}: no valid observation size and kind")
    if not all(isinstance(v, (list, tuple, np.ndarray)) and len(v) == size and
               all(isinstance(x, (int, float, np.floating)) and np.isfinite(x) for x in v) for v in (offset, scale)):
        raise PolicyFileError(f"{path}: no valid observation normalisation")
    hidden, history = data.get("hidden"), data.get("history", 1)
    action_dims = data.get("action_dims", ACTION_SIZE)
    if not isinstance(hidden, (list, tuple)) or not hidden or \
            not all(isinstance(h, int) and not isinstance(h, bool) and 1 <= h <= 4096 for h in hidden):
        raise PolicyFileError(f"{path}: no valid 'hidden' (layer widths): {hidden!r}")
    if isinstance(history, bool) or not isinstance(history, int) or not 1 <= history <= 1000:
        raise PolicyFileError(f"{path}: no valid 'history': {history!r}")
    if action_dims not in ACTION_DIMS:
        raise PolicyFileError(f"{path}: action_dims {action_dims!r} is not one of {ACTION_DIMS}")
    if observation is not None:
        want = (observation.size, bool(observation.wrench), bool(observation.tilt),
                bool(observation.search), observation.history)
        if (size, wrench, tilt, search, history) != want:
            raise PolicyFileError(
                f"{path}: made for observations of size {size} (wrench {wrench}, tilt {tilt}, "
                f"search {search}) x history {history}; the task observes size {want[0]} "
                f"(wrench {want[1]}, tilt {want[2]}, search {want[3]}) x history {want[4]}")
    if not isinstance(data.get("state_dict"), dict):
        raise PolicyFileError(f"{path}: no weights ('state_dict')")
    try:
        actor = ResidualActor(hidden, history, action_dims, obs_offset=offset, obs_scale=scale,
                              wrench=wrench, tilt=tilt, base=base,
                              residual_scale=residual_scale, search=search)
    except (TypeError, ValueError) as e:
        raise PolicyFileError(f"{path}: {e}") from None
    try:
        actor.mu.load_state_dict(data["state_dict"])
    except (RuntimeError, KeyError, TypeError) as e:
        raise PolicyFileError(f"{path}: weights do not match the actor ({e})") from None
    for name, w in actor.mu.state_dict().items():      # a NaN would surface mid-episode
        if not torch.isfinite(w).all():
            raise PolicyFileError(f"{path}: weight {name} holds NaN or infinite values")
    actor.eval()
    return actor
