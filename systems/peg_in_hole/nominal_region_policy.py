"""The thesis's nominal policy (section 4.1.3, figure 4.6), by regions.

Heights are measured in the (estimated) hole frame H, whose origin is the hole
bottom; the block top is at ``hole_depth``. Regions:
  I   below plane Pi1 and outside the search zone: rise toward Pi1 (and, while
      the peg is clear of the block's footprint, approach it horizontally too:
      a diagonal move, when ``block_half_width`` is given);
  II  at or above Pi1 and not aligned with the opening: move horizontally to it;
      in both, free space, a step moves ``approach_step`` at most (default
      ``step``);
  III aligned with the opening (any height), or below Pi1 inside the search
      zone: descend by a constant small displacement, also after contact;
      within ``touch_band`` (m below, m above) of the block top the step is
      ``touch_step`` instead, so that the peg meets the surface with a light
      press under which it can still be slid (under a full step's press
      friction held it), then ``descend_step`` again inside the hole.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

REGION_I, REGION_II, REGION_III = 1, 2, 3


class NominalRegionPolicy(LeafSystem):
    """Input ``p_HP`` (peg bottom in the estimated hole frame, m).
    Outputs ``a_n`` (dx, dy, dz, droll, dpitch, dyaw in H; m, rad) and
    ``region`` (1, 2 or 3). The defaults are the shipped ones
    (diagrams.peg_in_hole.NominalConfig; a test keeps them equal); the
    geometry (hole depth, peg radius, block half width) is the scene's."""

    def __init__(self, *, hole_depth: float, plane_height: float = 0.01,
                 align_radius: float = 0.003, search_radius: float = 0.02,
                 step: float = 0.010, descend_step: float = 0.020,
                 touch_step: float | None = 0.003, touch_band=(0.003, 0.002),
                 block_half_width: float | None = None, peg_radius: float = 0.025,
                 approach_step: float | None = None):
        super().__init__()
        touch_step = descend_step if touch_step is None else touch_step
        approach_step = step if approach_step is None else approach_step
        for name, value in dict(hole_depth=hole_depth, plane_height=plane_height,
                                align_radius=align_radius, search_radius=search_radius,
                                step=step, descend_step=descend_step,
                                touch_step=touch_step, approach_step=approach_step).items():
            if not value > 0:
                raise ValueError(f"{name} = {value}: must be positive (m)")
        if search_radius < align_radius:
            raise ValueError("search_radius must be >= align_radius")
        self._z1 = hole_depth + plane_height
        self._align, self._search = align_radius, search_radius
        if len(touch_band) != 2 or min(touch_band) < 0:
            raise ValueError("touch_band must be (below, above) >= 0 (m)")
        self._step, self._down, self._touch = step, descend_step, touch_step
        self._approach = approach_step
        self._touch_lo, self._touch_hi = hole_depth - touch_band[0], hole_depth + touch_band[1]
        # Keep-out half-size (max-norm, m) of the block's footprint for the peg.
        self._keep_out = (None if block_half_width is None
                          else block_half_width + peg_radius + 0.01)
        self._p = self.DeclareVectorInputPort("p_HP", 3)
        self.DeclareVectorOutputPort("a_n", 6, self._CalcAction)
        self.DeclareVectorOutputPort("region", 1, self._CalcRegion)

    def region(self, p_HP) -> int:
        rho = float(np.hypot(p_HP[0], p_HP[1]))
        if rho <= self._align or (p_HP[2] < self._z1 and rho <= self._search):
            return REGION_III
        return REGION_II if p_HP[2] >= self._z1 else REGION_I

    def action(self, p_HP) -> np.ndarray:
        a = np.zeros(6)
        region = self.region(p_HP)
        if region == REGION_I:
            a[2] = min(self._approach, self._z1 + 0.5 * self._step - p_HP[2])
            if self._keep_out is not None:
                a[:2] = self._approach_outside_footprint(np.asarray(p_HP[:2], float))
                n = np.linalg.norm(a[:3])
                if n > self._approach:
                    a[:3] *= self._approach / n
        elif region == REGION_II:
            d = -np.asarray(p_HP[:2], float)
            n = np.linalg.norm(d)
            a[:2] = d if n <= self._approach else d * (self._approach / n)
        else:
            touching = self._touch_lo < p_HP[2] <= self._touch_hi
            a[2] = -(self._touch if touching else self._down)
        return a

    def _approach_outside_footprint(self, p_xy) -> np.ndarray:
        """Horizontal step toward the hole that keeps max(|x|, |y|) >= keep-out."""
        if np.max(np.abs(p_xy)) <= self._keep_out:
            return np.zeros(2)
        d = -p_xy / np.linalg.norm(p_xy) * self._approach
        lo, hi = 0.0, 1.0                  # largest fraction of d that stays outside
        if np.max(np.abs(p_xy + d)) >= self._keep_out:
            return d
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.max(np.abs(p_xy + mid * d)) >= self._keep_out else (lo, mid)
        return lo * d

    def _CalcAction(self, context, output: BasicVector):
        output.SetFromVector(self.action(self._p.Eval(context)))

    def _CalcRegion(self, context, output: BasicVector):
        output.SetFromVector([float(self.region(self._p.Eval(context)))])
