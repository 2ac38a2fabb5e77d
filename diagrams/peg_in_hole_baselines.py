"""Residual policies run from outside the diagram: the baselines ``nominal``
(a_l = 0) and ``spiral`` search, and ``ActorPolicy`` (a trained actor over a
stack of past observations)."""

from __future__ import annotations

import math

import numpy as np



class NominalPolicy:
    """The residual is zero: the nominal region policy alone."""
    def reset(self, seed=None):
        pass

    def __call__(self, observation):
        return np.zeros(6)


class SpiralSearchPolicy:
    """Nominal plus an Archimedean spiral around the estimated hole once the
    descending peg is stopped on the surface (the tracking error P_t shows a
    blocked descent); stops searching once the peg has dropped into the hole.

    r = pitch * theta / (2 pi); consecutive targets ``arc_step`` apart (m),
    restarting from the centre beyond ``max_radius`` (m). The search stops
    once the peg's modelled bottom is ``inside_depth`` (m) below the block top,
    and ``lift`` (in [-1, 1], the residual's height component) sets the press.
    ``max_translation`` (m): the sub-stepper's limit, to which the mixer scales a_l.
    Defaults: the values tuned at the thesis geometry (docs/results.md)."""

    def __init__(self, *, lam: float, hole_depth: float, max_translation: float,
                 pitch: float = 0.006,
                 arc_step: float = 0.004, max_radius: float = 0.014,
                 blocked_threshold: float = 0.002, lift: float = 0.0,
                 inside_depth: float = 0.005):
        if not 0 <= lam < 1:
            raise ValueError("lam must be in [0, 1) for the residual to act")
        for name, v in (("pitch", pitch), ("arc_step", arc_step), ("max_radius", max_radius),
                        ("blocked_threshold", blocked_threshold), ("inside_depth", inside_depth)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v}: must be positive (m)")
        if not -1 <= lift <= 1:
            raise ValueError(f"lift = {lift}: must be in [-1, 1]")
        if not max_translation > 0:
            raise ValueError(f"max_translation = {max_translation}: must be positive (m)")
        self._gain = 1.0 / ((1.0 - lam) * max_translation)
        self._top = hole_depth
        self._pitch, self._arc, self._rmax = pitch, arc_step, max_radius
        self._blocked = blocked_threshold
        self._lift = float(lift)
        self._inside = float(inside_depth)
        self.reset()

    def reset(self, seed=None):
        self._searching = False
        self._theta = 0.0

    def target(self, theta):
        r = self._pitch * theta / (2 * math.pi)
        return np.array([r * math.cos(theta), r * math.sin(theta)])

    def __call__(self, observation):
        P_t, P_g = observation[:3], observation[7:10]
        a = np.zeros(6)
        inside = P_g[2] < self._top - self._inside
        if inside:
            self._searching = False
            return a
        if not self._searching and P_t[2] < -self._blocked and P_g[2] < self._top + 0.01:
            self._searching = True
        if self._searching:
            r = max(self._pitch * self._theta / (2 * math.pi), self._pitch / 2)
            self._theta += self._arc / r
            if self._pitch * self._theta / (2 * math.pi) > self._rmax:
                self._theta = 0.0
            a[:2] = np.clip((self.target(self._theta) - P_g[:2]) * self._gain, -1, 1)
            a[2] = self._lift          # 0: the nominal's light press at the surface
        return a


class ActorPolicy:
    """A trained residual actor (models.residual_actor.ResidualActor) acting on
    the last ``actor.history`` observations of the episode, newest first; the
    stack restarts at each episode (``reset``), as the gym environment's does."""

    def __init__(self, actor):
        from models.residual_actor import ObservationStack
        self.actor = actor.eval()
        self._stack = ObservationStack(actor.observation_size, actor.history)
        self._fresh = True

    def reset(self, seed=None):
        self._fresh = True

    def stacked(self, observation) -> np.ndarray:
        """The actor's input after this observation."""
        if self._fresh:
            self._fresh = False
            return self._stack.reset(observation)
        return self._stack.push(observation)

    def __call__(self, observation):
        return self.actor.act(self.stacked(observation))


def LoadResidual(name: str):
    """The actor of a policy name ``residual:PATH``, or None for the scripted
    policies; models.residual_actor.PolicyFileError for a bad file."""
    if not name.startswith("residual:"):
        return None
    from models.residual_actor import load_actor
    return load_actor(name.split(":", 1)[1])


def MakePolicy(name: str, config):
    """A peg-in-hole policy by name: ``nominal`` (a_l = 0), ``spiral`` (the
    config's SpiralConfig), ``force_search`` (the force-guided search inside the
    diagram, the config's ForceSearchConfig) or ``residual:PATH`` (a trained actor: inside the
    diagram, or from outside it over a stack of observations; one trained on the
    force search's base, or on its probes, sits on top of the search inside the diagram). Returns
    (policy run from outside the diagram, the config observing what the actor
    was trained on, builder options); ValueError for an unknown name or a bad
    spiral, PolicyFileError for a bad actor file."""
    import dataclasses

    from diagrams.peg_in_hole import Observing
    actor = LoadResidual(name)
    if actor is not None:
        config = Observing(config, actor)
        if actor.base != "nominal":     # on the force-guided search or its probes
            from diagrams.peg_force_search import searching
            if actor.history > 1 or config.mixer.mode != "region":
                raise ValueError(f"{name}: a residual over the force search acts inside the "
                                 "diagram (history 1) through the region mixer")
            return None, searching(config, actor.search), {"force_search": True,
                                                           "residual_actor": actor}
        if actor.history > 1:        # a stacked actor acts from outside the diagram
            return ActorPolicy(actor), config, {}
        return NominalPolicy(), config, {"residual_actor": actor}
    if name == "nominal":
        return NominalPolicy(), config, {}
    if name == "spiral":
        return SpiralSearchPolicy(
            lam=config.mixer.lam, hole_depth=config.scene.hole_depth,
            max_translation=config.scenario.substepper.max_translation,
            **dataclasses.asdict(config.spiral)), config, {}
    if name == "force_search":          # computed inside the diagram (diagrams.peg_force_search)
        if config.mixer.mode != "region":
            raise ValueError("--policy force_search acts through the region mixer: --mixer region")
        from diagrams.peg_force_search import searching
        return None, searching(config), {"force_search": True}
    raise ValueError(f"unknown policy {name!r}: use nominal, spiral, force_search or residual:PATH")
