"""Gymnasium environments over task diagrams.

:class:`TaskEnv` serves any registered task (diagrams.tasks.TASKS): its
observation is what the task declares a residual observes
(``TaskSpec.observation_port``; empty when it declares none), its action the
residual ``a_l`` (6, in [-1, 1]) of a diagram that takes one (empty
otherwise: the task's policies inside the diagram act alone), its reward,
termination and info those of diagrams.episode.TaskEpisode. The peg-in-hole
training environment, with its stacked observations, action dimensions and
shaping, is diagrams.peg_in_hole_env.PegInHoleEnv (also importable from
here).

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
from diagrams.peg_in_hole_env import PegInHoleEnv  # noqa: F401  (its old home)

#: Size of the residual action a_l.
RESIDUAL_SIZE = 6


class TaskEnv(gym.Env):
    """One registered task as a gymnasium environment. ``config``: the
    task's config (its default when None); ``builder_options`` go to its
    builder. ``reset(seed=s)`` is deterministic in s; reset ``options`` go to
    the task's reset."""

    metadata = {"render_modes": []}

    def __init__(self, task: str, config=None, **builder_options):
        super().__init__()
        self.episode = TaskEpisode(task, config, **builder_options)
        n = self.episode.observation().size
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), np.float64)
        m = RESIDUAL_SIZE if self.episode.takes_residual else 0
        self.action_space = gym.spaces.Box(-1.0, 1.0, (m,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(0, 2**31 - 1)) if seed is None else int(seed)
        obs = self.episode.reset(episode_seed, **(options or {}))
        return obs, {"episode_seed": episode_seed}

    def step(self, action):
        a_l = np.asarray(action, float) if self.episode.takes_residual else None
        obs, reward, terminated, truncated, info = self.episode.step(a_l)
        return obs, float(reward), bool(terminated), bool(truncated), info
