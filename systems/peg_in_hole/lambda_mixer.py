"""The residual mix of eq. 4.2: a_t = lambda a_n + (1 - lambda) a_l, clipped."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.peg_in_hole.nominal_region_policy import REGION_III
from systems.control.trajectory_substepper import clip_action

MODES = ("constant", "region", "decayed")


class LambdaMixer(LeafSystem):
    """Inputs: ``a_n`` (6; m, rad), ``a_l`` (6, normalised to [-1, 1] and scaled
    here to ``max_translation`` m and ``max_rotation`` rad: the sub-stepper's
    limits, SubstepperConfig), ``region`` (1), ``p_HP`` (3, m).
    Outputs: ``a_t`` (6; m, rad, clipped to the same limits; outside region
    III, in free space, its translation to ``free_translation`` m instead,
    default ``max_translation``), ``lambda``.

    Modes: ``constant`` (lambda everywhere), ``region`` (lambda_outside in
    regions I and II, lambda in III; thesis: 0.99 outside), ``decayed`` (in III,
    lambda = clip(||p_HP|| / decay_scale, lambda_min, 1)). With
    ``inserted_below`` (m, height in H), lambda is 1 in every mode once the peg
    is below it, down in the hole: the nominal descent alone drives there."""

    def __init__(self, mode: str = "region", lam: float = 0.5, *, max_translation: float,
                 max_rotation: float, lambda_outside: float = 0.99, decay_scale: float = 0.13,
                 lambda_min: float = 0.01, inserted_below: float | None = None,
                 free_translation: float | None = None):
        super().__init__()
        if mode not in MODES:
            raise ValueError(f"mode = {mode!r}: choose one of {MODES}")
        for name, value in (("lam", lam), ("lambda_outside", lambda_outside),
                            ("lambda_min", lambda_min)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} = {value}: must be in [0, 1]")
        if decay_scale <= 0:
            raise ValueError("decay_scale must be positive (m)")
        self._mode, self._lam = mode, float(lam)
        self._outside, self._scale, self._min = lambda_outside, decay_scale, lambda_min
        self._inserted = -np.inf if inserted_below is None else float(inserted_below)
        if not (max_translation > 0 and max_rotation > 0):
            raise ValueError("max_translation (m) and max_rotation (rad) must be positive")
        self._max_t, self._max_r = float(max_translation), float(max_rotation)
        self._free_t = self._max_t if free_translation is None else float(free_translation)
        if not self._free_t >= self._max_t:
            raise ValueError(f"free_translation = {free_translation}: must be at least "
                             f"max_translation ({max_translation} m)")
        self._scale_l = np.array([self._max_t] * 3 + [self._max_r] * 3)
        self._a_n = self.DeclareVectorInputPort("a_n", 6)
        self._a_l = self.DeclareVectorInputPort("a_l", 6)
        self._region = self.DeclareVectorInputPort("region", 1)
        self._p = self.DeclareVectorInputPort("p_HP", 3)
        self.DeclareVectorOutputPort("a_t", 6, self._CalcMix)
        self.DeclareVectorOutputPort("lambda", 1, self._CalcLambda)

    def lam(self, region: int, p_HP) -> float:
        if p_HP[2] < self._inserted:
            return 1.0
        if self._mode == "constant":
            return self._lam
        if region != REGION_III:
            return self._outside
        if self._mode == "region":
            return self._lam
        return float(np.clip(np.linalg.norm(p_HP) / self._scale, self._min, 1.0))

    def mix(self, a_n, a_l, region, p_HP) -> np.ndarray:
        lam = self.lam(region, p_HP)
        a_l = np.clip(np.asarray(a_l, float), -1.0, 1.0) * self._scale_l
        limit = self._max_t if region == REGION_III else self._free_t
        return clip_action(lam * np.asarray(a_n, float) + (1.0 - lam) * a_l, limit, self._max_r)

    def _inputs(self, context):
        return (self._a_n.Eval(context), self._a_l.Eval(context),
                int(round(self._region.Eval(context)[0])), self._p.Eval(context))

    def _CalcMix(self, context, output: BasicVector):
        output.SetFromVector(self.mix(*self._inputs(context)))

    def _CalcLambda(self, context, output: BasicVector):
        a_n, a_l, region, p = self._inputs(context)
        output.SetFromVector([self.lam(region, p)])
