"""Peg-in-hole success as the robot can tell it by itself: no motion capture,
no contact results; the joints, the grasp model and the hand width."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem


class MeasuredInsertion(LeafSystem):
    """Inputs: ``X_WC`` (the controlled frame C, the peg bottom, from the
    measured joints and the grasp model: the controller's ``X_WC``) and, with
    ``held_width_min``, ``gripper_state`` (q_left, q_right m from the centre,
    their rates m/s).
    Output ``success`` (1): C at most ``tolerance`` (m) above the hole bottom
    ``z_bottom`` (m, world z of the hole estimate's bottom: the block stands
    on the table, its height is known), and, with fingers, the pads at least
    ``held_width_min`` (m) apart: the peg is still between them (closed on
    nothing they would meet). The block's solid top is ``hole_depth`` above
    the bottom, so a peg that deep below it is in the hole: no lateral check
    is needed, and the hole's true position is not. Stateless (pure in the
    inputs, direct feedthrough)."""

    def __init__(self, z_bottom: float, *, tolerance: float = 0.005,
                 held_width_min: float | None = None):
        super().__init__()
        if not tolerance > 0:
            raise ValueError("tolerance must be positive (m)")
        self._z, self._tol = float(z_bottom), float(tolerance)
        self._width_min = None if held_width_min is None else float(held_width_min)
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self._grip = (self.DeclareVectorInputPort("gripper_state", 4)
                      if self._width_min is not None else None)
        self.DeclareVectorOutputPort("success", 1, self._CalcSuccess)

    def success(self, X_WC: RigidTransform, gripper_state=None) -> bool:
        deep = X_WC.translation()[2] - self._z <= self._tol
        if self._width_min is None:
            return bool(deep)
        width = float(gripper_state[0] + gripper_state[1])
        return bool(deep and width >= self._width_min)

    def _CalcSuccess(self, context, output: BasicVector):
        grip = self._grip.Eval(context) if self._grip is not None else None
        output.SetFromVector([float(self.success(self._X_WC.Eval(context), grip))])
