"""A gym wrapper that records how its environment's current episode was drawn, so that a
resumed training run starts that episode again with the same draw.

``PegInHoleEnv.reset(seed=None)`` draws the episode's seed from the env's generator
(``np_random``, gymnasium's seed sequence); ``reset(seed=s)`` takes ``s``. The wrapper
keeps, for the episode under way, either ``{"seed": s}`` or ``{"rng": state}`` (the
generator's PCG64 state *before* the draw): JSON data that
:mod:`training.checkpoint` stores with the run. :meth:`ResumableReset.resume_from` arms
the next reset to replay that record, whatever seed the vector env passes then.

A checkpoint taken where an episode has just ended (the vector env has already reset
into the next one) thus resumes exactly; one taken mid-episode resumes with that episode
started again from its beginning (the transitions of its first part stay in the replay
buffer), which is the one thing an exact resume would need a simulator snapshot for.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class ResumeRecordError(ValueError):
    """A reset record that is not ``{"seed": int}`` or ``{"rng": PCG64 state}``."""


def check_record(record) -> dict:
    """``record`` if it is a reset record (ResumeRecordError otherwise)."""
    if isinstance(record, dict) and set(record) == {"seed"}:
        s = record["seed"]
        if isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63:
            return record
    elif isinstance(record, dict) and set(record) == {"rng"}:
        try:
            np.random.PCG64().state = record["rng"]          # a scratch generator takes it
        except (TypeError, ValueError, KeyError):
            pass
        else:
            return record
    raise ResumeRecordError(f"not a reset record (a seed or a PCG64 state): {str(record)[:80]!r}")


class ResumableReset(gym.Wrapper):
    """Passes everything through; records each reset (:meth:`reset_record`) and replays an
    armed one (:meth:`resume_from`)."""

    def __init__(self, env):
        super().__init__(env)
        self._record = None
        self._armed = None

    def reset(self, *, seed=None, options=None):
        if self._armed is not None:
            record, self._armed = self._armed, None
            seed = record.get("seed")
            if seed is None:
                self.unwrapped.np_random.bit_generator.state = record["rng"]
        self._record = ({"seed": int(seed)} if seed is not None
                        else {"rng": self.unwrapped.np_random.bit_generator.state})
        return self.env.reset(seed=seed, options=options)

    def reset_record(self):
        """How the episode under way was drawn (JSON data; None before the first reset)."""
        return self._record

    def resume_from(self, record) -> None:
        """Make the next reset draw the episode ``record`` describes."""
        self._armed = check_record(record)
