"""Observation, reward and termination of the peg-in-hole task (thesis 4.2)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

OBSERVATION_SIZE = 10
WRENCH_SIZE = 6
TILT_SIZE = 2
SLIP_REWARD = -2.0


def observation_size(wrench: bool = False, tilt: bool = False) -> int:
    """Size of one observation: the thesis's 10, + 6 with the wrench, + 2 with the tilt."""
    return OBSERVATION_SIZE + WRENCH_SIZE * bool(wrench) + TILT_SIZE * bool(tilt)


def quaternion_error(R_des: RotationMatrix, R: RotationMatrix) -> np.ndarray:
    """(w, x, y, z) of R_des R^T, with w >= 0."""
    q = (R_des @ R.inverse()).ToQuaternion()
    v = np.array([q.w(), q.x(), q.y(), q.z()])
    return -v if v[0] < 0 else v


class PegHoleObserver(LeafSystem):
    """Inputs: ``X_WP_goal`` (the step's final set-point), ``X_WP`` (peg pose from
    the joints and the grasp model), ``X_WP_true`` (the peg's actual pose).
    Numeric parameter ``hole_estimate_error`` (dx, dy, dz in m, dyaw in rad):
    the estimated hole frame is the true one displaced by it; drawn at reset.

    With ``wrench``, input ``F_C_W`` (6: torque N m about the peg bottom C,
    force N, in the world: the external wrench estimate,
    systems.control.external_wrench_estimator).

    Outputs: ``observations`` (P_t 3, Q_t 4, P_g 3: the step's position and
    quaternion error and the peg position, all in the estimated hole frame;
    with ``wrench`` then f 3 (N) and the torque about C 3 (N m) in the
    estimated hole frame; with ``tilt`` then the horizontal components (x, y
    in the estimated hole frame, about sin of the angle) of the peg axis
    measured (X_WP_true, a motion-capture measurement) minus the axis the
    grasp model puts it at (X_WP): the peg's tilt in the hand),
    ``p_HP_estimated`` (3), ``reward`` (-||p_HP|| in the true frame, -2 once the
    peg has slipped), ``success`` (1 when the peg bottom is within
    ``success_tolerance`` of the hole bottom in height and within
    ``lateral_tolerance`` of the hole axis: a peg down in the hole may rest
    against its wall, as far off the axis as the radial clearance), ``done``
    (1 once the episode is over, as every task's observer reports it; a
    peg-in-hole episode ends on success alone, so it equals ``success``),
    ``slipped`` (1 when the peg is more than ``slip_tolerance`` from where the
    grasp model puts it)."""

    def __init__(self, X_WH: RigidTransform, *, success_tolerance: float = 0.005,
                 lateral_tolerance: float = 0.0055, slip_tolerance: float = 0.01,
                 wrench: bool = False, tilt: bool = False):
        super().__init__()
        if min(success_tolerance, lateral_tolerance, slip_tolerance) <= 0:
            raise ValueError("success_tolerance, lateral_tolerance and slip_tolerance "
                             "must be positive (m)")
        self._X_WH = RigidTransform(X_WH)
        self._tol, self._lateral, self._slip = success_tolerance, lateral_tolerance, slip_tolerance
        self._goal = self.DeclareAbstractInputPort("X_WP_goal", AbstractValue.Make(RigidTransform()))
        self._X_WP = self.DeclareAbstractInputPort("X_WP", AbstractValue.Make(RigidTransform()))
        self._X_true = self.DeclareAbstractInputPort("X_WP_true", AbstractValue.Make(RigidTransform()))
        self._wrench = self.DeclareVectorInputPort("F_C_W", 6) if wrench else None
        self._tilt = bool(tilt)
        self._error = self.DeclareNumericParameter(BasicVector(np.zeros(4)))
        #: The numeric parameter of the hole estimate's error (dx, dy, dz m, dyaw rad).
        self.estimate_parameter = self._error
        self.DeclareVectorOutputPort("observations", observation_size(wrench, tilt),
                                     self._CalcObservations)
        self.DeclareVectorOutputPort("p_HP_estimated", 3, self._CalcEstimated)
        self.DeclareVectorOutputPort("reward", 1, self._CalcReward)
        self.DeclareVectorOutputPort("success", 1, self._CalcSuccess)
        self.DeclareVectorOutputPort("slipped", 1, self._CalcSlipped)
        self.DeclareVectorOutputPort("done", 1, self._CalcSuccess)

    def X_WH_estimated(self, context) -> RigidTransform:
        e = context.get_numeric_parameter(self._error).get_value()
        return RigidTransform(self._X_WH.rotation() @ RotationMatrix.MakeZRotation(e[3]),
                              self._X_WH.translation() + e[:3])

    def SetHoleEstimateError(self, context, dx, dy, dz=0.0, dyaw=0.0):
        context.get_mutable_numeric_parameter(self._error).SetFromVector([dx, dy, dz, dyaw])

    def observation(self, context) -> np.ndarray:
        X_HW = self.X_WH_estimated(context).inverse()
        goal, X = X_HW @ self._goal.Eval(context), X_HW @ self._X_WP.Eval(context)
        parts = [goal.translation() - X.translation(),
                 quaternion_error(goal.rotation(), X.rotation()), X.translation()]
        R_HW = X_HW.rotation().matrix()
        if self._wrench is not None:
            F = self._wrench.Eval(context)
            parts += [R_HW @ F[3:], R_HW @ F[:3]]
        if self._tilt:
            z_true = self._X_true.Eval(context).rotation().matrix()[:, 2]
            z_model = self._X_WP.Eval(context).rotation().matrix()[:, 2]
            parts.append((R_HW @ (z_true - z_model))[:2])
        return np.concatenate(parts)

    def p_HP_true(self, context) -> np.ndarray:
        return (self._X_WH.inverse() @ self._X_true.Eval(context)).translation()

    def slipped(self, context) -> bool:
        d = self._X_true.Eval(context).translation() - self._X_WP.Eval(context).translation()
        return bool(np.linalg.norm(d) > self._slip)

    def _CalcObservations(self, context, output):
        output.SetFromVector(self.observation(context))

    def _CalcEstimated(self, context, output):
        X = self.X_WH_estimated(context).inverse() @ self._X_WP.Eval(context)
        output.SetFromVector(X.translation())

    def _CalcReward(self, context, output):
        r = SLIP_REWARD if self.slipped(context) else -np.linalg.norm(self.p_HP_true(context))
        output.SetFromVector([r])

    def down_in_hole(self, context, height: float) -> bool:
        """The peg bottom at most ``height`` (m) above the hole bottom and within
        ``lateral_tolerance`` of the hole axis (true frame)."""
        p = self.p_HP_true(context)
        return bool(p[2] <= height and np.hypot(p[0], p[1]) <= self._lateral)

    def _CalcSuccess(self, context, output):
        output.SetFromVector([float(self.down_in_hole(context, self._tol))])

    def _CalcSlipped(self, context, output):
        output.SetFromVector([float(self.slipped(context))])
