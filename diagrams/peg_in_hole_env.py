"""The peg-in-hole training environment: a gymnasium environment over its task diagram.

A thin ``gymnasium.Env`` around ``TaskEpisode`` rather than
``pydrake.gym.DrakeGymEnv``: our learning step is a variable span of simulated
time (one sub-stepper plan), and DrakeGymEnv's fixed time step, its
three-argument reset handler and its Initialize-before-reset order would all
need working around.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from diagrams.episode import TaskEpisode
from diagrams.peg_in_hole import PegInHoleConfig
from models.residual_actor import ACTION_DIMS, ACTION_SIZE, OBSERVATION_SIZE, ObservationStack
from systems.peg_in_hole.force_guided_search import SEARCH_STATE_SIZE


class PegInHoleEnv(gym.Env):
    """Observation (10): P_t (m), Q_t (w x y z), P_g (m) in the estimated hole
    frame, then what ``config.observation`` adds (the wrench estimate: force N
    and torque N m in the estimated hole frame; the peg's tilt in the hand),
    the last ``config.observation.history`` of those stacked newest first
    (the stack restarts at each reset, filled with the first observation); action (``action_dims``: 2 = dx, dy; 3 = translation; 6 = with
    rotation; the rest of the 6-D a_l is zero) in [-1, 1], scaled by
    the mixer to 10 mm / pi/50 rad.
    Reward -||P_g|| (true frame), -2 after a slip, minus ``action_penalty``
    times the mean square residual (0 by default: the thesis's reward);
    terminated on success, truncated at the horizon. ``reset(seed=s)`` is deterministic in s.

    ``end_depth`` > 0 (m) is for training: the episode also ends, counted a
    success, once the peg is that deep in the hole (true frame), where the
    mixer leaves the rest of the descent to the nominal policy; no samples are
    then spent on a descent the residual does not act on.

    ``lateral_penalty`` (per m, default 0) is training shaping: minus it times
    the peg bottom's horizontal distance from the hole axis (true frame). The
    thesis's reward hardly sees that distance on the block top: -||p_HP|| is
    0.1300 m at the axis and 0.1301 m 5 mm off it.

    ``base`` (models.residual_actor.BASES) is the scripted policy the residual
    sits on: the nominal region policy (the mixer adds a_l to it), or the
    force-guided search (the residual is added to the search's a_l, scaled by
    ``mixer.residual_scale``; the task must then observe the wrench and the
    tilt, which the search reads), or the search's probes (the residual's
    first two components move each probe the search chooses, by
    ``force_search.probe_shift``; the task must also observe the search's
    state)."""

    metadata = {"render_modes": []}

    def __init__(self, config: PegInHoleConfig | None = None, action_penalty: float = 0.0,
                 action_dims: int = ACTION_SIZE, end_depth: float = 0.0,
                 lateral_penalty: float = 0.0, base: str = "nominal"):
        super().__init__()
        from models.residual_actor import BASES
        if base not in BASES:
            raise ValueError(f"base must be one of {', '.join(BASES)}")
        if action_penalty < 0:
            raise ValueError("action_penalty must be >= 0")
        if lateral_penalty < 0:
            raise ValueError("lateral_penalty must be >= 0 (per m)")
        self.lateral_penalty = float(lateral_penalty)
        if end_depth < 0:
            raise ValueError("end_depth must be >= 0 (m)")
        if action_dims not in ACTION_DIMS:
            raise ValueError(f"action_dims must be one of {ACTION_DIMS}")
        self.config = config or PegInHoleConfig()
        self.action_penalty = float(action_penalty)
        o = self.config.observation
        if base != "nominal" and not (o.wrench and o.tilt):
            raise ValueError("a residual over the force search observes what the search reads: "
                             "the task's observation needs wrench and tilt")
        if (base == "search_probes") != o.search:
            raise ValueError("a residual on the search's probes, and only it, observes the "
                             "search's state (task observation.search)")
        self.base = base
        self.episode = TaskEpisode("peg_in_hole", self.config, **(
            {} if base == "nominal" else dict(force_search=True, residual_input=True,
                                              probe_residual=base == "search_probes")))
        hole_depth = self.config.scene.hole_depth
        self._end_height = hole_depth - end_depth if end_depth > 0 else None
        o = self.config.observation
        self._stack = ObservationStack(o.size, o.history)
        # Positions (m), quaternion components and tilts all lie well within +-2;
        # the wrench (N, N m) within +-1e4.
        bound = np.full(o.size, 2.0, np.float32)
        if o.wrench:
            bound[OBSERVATION_SIZE:OBSERVATION_SIZE + 6] = 1e4
        if o.search:        # the probe's offset is clipped to 3 search radii
            bound[o.size - SEARCH_STATE_SIZE:] = 3.0
        bound = np.tile(bound, o.history)
        self.observation_space = gym.spaces.Box(-bound, bound, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (action_dims,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(0, 2**31 - 1)) if seed is None else int(seed)
        obs = self._stack.reset(self.episode.reset(episode_seed))
        return obs, {"episode_seed": episode_seed}

    def step(self, action):
        a = np.clip(np.asarray(action, float), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.episode.step(
            np.concatenate([a, np.zeros(ACTION_SIZE - len(a))]))
        # Optional shaping: a residual costs what it moves (mean square, [-1, 1]).
        reward -= self.action_penalty * float(np.mean(a**2))
        if self.lateral_penalty > 0:
            observer = self.episode.task.observer
            p = observer.p_HP_true(observer.GetMyContextFromRoot(self.episode.context))
            reward -= self.lateral_penalty * float(np.hypot(p[0], p[1]))
        if (self._end_height is not None and not terminated
                and self._down_in_hole(self._end_height)):
            terminated, info["success"], truncated = True, True, False
        info = {k: v for k, v in info.items() if k in ("success", "slipped", "region", "lam")}
        return self._stack.push(obs), float(reward), bool(terminated), bool(truncated), info

    def _down_in_hole(self, height: float) -> bool:
        """The observer's test: peg bottom within ``height`` (m) of the hole bottom, in the hole."""
        observer = self.episode.task.observer
        return observer.down_in_hole(observer.GetMyContextFromRoot(self.episode.context), height)
