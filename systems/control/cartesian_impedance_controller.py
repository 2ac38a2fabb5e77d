"""Cartesian impedance controller (thesis eq. 3.5) with what a real Panda needs.

    tau = J^T M_x [S e + D (V_des - V)] + g(q) [+ C(q, v) v] + N^T tau_null,
    M_x = (J M^-1 J^T)^-1,  D = 2 xi sqrt(S),

with e = (rotation error, position error) of the controlled frame (default the
peg frame P) in the world frame, S the acceleration-level stiffness (s^-2),
tau_null a joint posture PD projected by the dynamically consistent nullspace
projector N^T = I - J^T Jbar^T, Jbar = M^-1 J^T M_x, torques saturated to the
effort limits and slewed at most ``torque_rate_limit`` (Nm/s) per tick, as
libfranka does. The commanded torque is held in discrete state: the only
memory is the previous command that the rate limit needs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from models.panda import ARM_EFFORT_LIMITS

DIAGNOSTICS_SIZE = 6 + 7 + 7 + 1   # pose error, tau_desired, saturated, |tau| max
_ORIGIN = np.zeros(3)              # p_CoC: the Jacobian's point, C's origin


def solve_spd(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A^-1 b for a symmetric positive definite A, by LAPACK's Cholesky solve
    (a tenth of numpy.linalg.solve's call overhead on these small matrices);
    numpy's LU solve where the factorization fails (A not positive definite)."""
    _, x, info = lapack.dposv(A, b)
    return x if info == 0 else np.linalg.solve(A, b)


def rotation_vector(R_err: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of the rotation matrix ``R_err`` (3 x 3), angle
    in [0, pi], from its unit quaternion (Shepperd's branch choice).

    The scalar arithmetic runs on Python floats (one ``tolist`` instead of a
    numpy scalar per element: a third of the cost per tick); the operations
    and their order are numpy's (IEEE double, sqrt correctly rounded), so the
    result is the same to the bit; the dot product and arctan2 stay numpy's."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_err.tolist()
    t = r00 + r11 + r22
    diag = (r00, r11, r22)
    if t > max(diag):
        w = 0.5 * math.sqrt(1.0 + t)
        d = 4.0 * w
        v = np.array([(r21 - r12) / d, (r02 - r20) / d, (r10 - r01) / d])
    else:
        R = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
        i = diag.index(max(diag))                 # the first largest, as np.argmax
        j, k = (i + 1) % 3, (i + 2) % 3
        vi = 0.5 * math.sqrt(1.0 + R[i][i] - R[j][j] - R[k][k])
        d = 4.0 * vi
        v = np.empty(3)
        v[i] = vi
        v[j] = (R[j][i] + R[i][j]) / d
        v[k] = (R[k][i] + R[i][k]) / d
        w = (R[k][j] - R[j][k]) / d
    if w < 0:                                  # the shortest path
        w, v = -w, -v
    s = math.sqrt(v @ v)
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * np.arctan2(s, w) / s) * v


def rotation_error(R_des, R) -> np.ndarray:
    """Rotation vector (rad, world frame) of R_des R^T along the shortest path
    (RotationMatrix arguments)."""
    return rotation_vector(R_des.matrix() @ R.matrix().T)


def pose_error(X_des: RigidTransform, X: RigidTransform) -> np.ndarray:
    """(rotation error, position error) in the world frame: rad, m."""
    return np.concatenate([rotation_error(X_des.rotation(), X.rotation()),
                           X_des.translation() - X.translation()])


class _Scratch:
    """Per-context controller-plant context and the kinematics computed in it:
    X_WC, its rotation R_WC (3 x 3) and position p_WC, the spatial Jacobian J
    (6 x 7, world frame), M^-1 J^T (7 x 6), the operational-space inverse
    inertia J M^-1 J^T (6 x 6), the generalized gravity force tau_g (7) and,
    with Coriolis compensation, the bias term C(q, v) v (7); ``x``, the
    measured state (q, v) they were computed at (the law reads it from here:
    one input Eval a tick instead of two)."""
    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.x = None
        self.X_WC = None
        self.R_WC = None
        self.p_WC = None
        self.J = None
        self.M_inv_JT = None
        self.Lambda_inv = None
        self.tau_g = None
        self.bias = None


class CartesianImpedanceController(LeafSystem):
    """Inputs: ``panda_state`` (q, v: 7 + 7; rad, rad/s), ``X_WC_desired``
    (RigidTransform of the controlled frame C, the plant's frame ``frame_name``, in
    the world; abstract),
    ``V_WC_desired`` (spatial velocity (w, v) in the world, rad/s and m/s;
    optional, zero when not connected).
    Outputs: ``tau`` (7 Nm, the held command), ``diagnostics`` (pose error 6,
    unsaturated torque 7, saturation flags 7, max |tau| / limit), ``X_WC``
    (the controlled frame's pose from the measured joints and the grasp model).

    ``gravity=False`` omits the g(q) term, where the robot compensates gravity
    itself (a Panda in torque mode: the hardware station says so)."""

    def __init__(self, controller_plant, frame_name: str, *,
                 stiffness=(600, 600, 600, 1600, 1600, 1600),
                 damping_ratio: float = 1.0,
                 nullspace_stiffness: float = 10.0,
                 q_nominal=None,
                 coriolis: bool = False,
                 torque_limits=ARM_EFFORT_LIMITS,
                 torque_rate_limit: float = 1000.0,
                 time_step: float = 0.001,
                 initial_torque=None,
                 gravity: bool = True):
        super().__init__()
        S = np.asarray(stiffness, dtype=float)
        if S.ndim == 1:
            S = np.diag(S)
        if S.shape != (6, 6) or not np.allclose(S, S.T) or np.linalg.eigvalsh(S).min() <= 0:
            raise ValueError("stiffness must be 6 values or a 6x6 symmetric positive definite matrix (s^-2)")
        if not 0.0 <= damping_ratio <= 1.0:
            raise ValueError(f"damping_ratio = {damping_ratio}: must be in [0, 1]")
        if damping_ratio == 0.0:
            raise ValueError("damping_ratio = 0 gives D = 0, not positive definite: use (0, 1]")
        if nullspace_stiffness < 0:
            raise ValueError("nullspace_stiffness must be >= 0")
        if torque_rate_limit <= 0 or time_step <= 0:
            raise ValueError("torque_rate_limit and time_step must be positive")
        w, V = np.linalg.eigh(S)
        self._S = S
        self._D = damping_ratio * 2.0 * (V @ np.diag(np.sqrt(w)) @ V.T)
        self._k_null = float(nullspace_stiffness)
        self._d_null = 2.0 * np.sqrt(self._k_null)
        self._plant = controller_plant
        self._frame = controller_plant.GetFrameByName(frame_name)
        self._world = controller_plant.world_frame()
        n = controller_plant.num_velocities()
        if n != 7:
            raise ValueError("controller_plant must have the 7 arm DoFs only")
        self._q_nominal = (np.asarray(q_nominal, float) if q_nominal is not None
                           else controller_plant.GetPositions(controller_plant.CreateDefaultContext()))
        self._coriolis = bool(coriolis)
        # False where the robot compensates gravity itself (a Panda in torque
        # mode): the command then omits g(q), or the arm would get it twice.
        self._gravity = bool(gravity)
        self._tau_max = np.asarray(torque_limits, dtype=float)
        self._tau_min = -self._tau_max
        self._dtau_max = float(torque_rate_limit) * time_step

        self._state_port = self.DeclareVectorInputPort("panda_state", 14)
        self._X_des_port = self.DeclareAbstractInputPort(
            "X_WC_desired", AbstractValue.Make(RigidTransform()))
        self._V_des_port = self.DeclareVectorInputPort("V_WC_desired", 6)
        self._scratch = self.DeclareCacheEntry(
            description="controller plant kinematics",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    _Scratch(controller_plant.CreateDefaultContext())),
                calc=self._CalcScratch),
            prerequisites_of_calc={self._state_port.ticket()})
        tau0 = np.zeros(7) if initial_torque is None else np.asarray(initial_torque, float)
        self._tau_state = self.DeclareDiscreteState(tau0)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=time_step, offset_sec=0.0, update=self._UpdateTorque)
        self.DeclareStateOutputPort("tau", self._tau_state)
        self.DeclareVectorOutputPort("diagnostics", DIAGNOSTICS_SIZE, self._CalcDiagnostics)
        self.DeclareAbstractOutputPort(
            "X_WC", lambda: AbstractValue.Make(RigidTransform()),
            lambda c, out: out.set_value(self._scratch.Eval(c).X_WC),
            prerequisites_of_calc={self._scratch.ticket()})

    # -- kinematics ---------------------------------------------------------
    def _CalcScratch(self, context, value):
        s = value.get_mutable_value()
        s.x = x = self._state_port.Eval(context)
        pc = s.plant_context
        self._plant.SetPositionsAndVelocities(pc, x)
        s.X_WC = self._frame.CalcPoseInWorld(pc)
        s.R_WC, s.p_WC = s.X_WC.rotation().matrix(), s.X_WC.translation()
        s.J = self._plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._frame, _ORIGIN, self._world, self._world)
        s.M_inv_JT = solve_spd(self._plant.CalcMassMatrix(pc), s.J.T)
        s.Lambda_inv = s.J @ s.M_inv_JT
        s.tau_g = self._plant.CalcGravityGeneralizedForces(pc)
        s.bias = self._plant.CalcBiasTerm(pc) if self._coriolis else None

    def desired_torque(self, context) -> np.ndarray:
        """The control law before saturation and rate limiting (Nm)."""
        s = self._scratch.Eval(context)
        x = s.x
        q, v = x[:7], x[7:]
        X_des = self._X_des_port.Eval(context)
        J = s.J
        V_err = -(J @ v)
        if self._V_des_port.HasValue(context):
            V_err += self._V_des_port.Eval(context)
        e = np.empty(6)
        e[:3] = rotation_vector(X_des.rotation().matrix() @ s.R_WC.T)
        e[3:] = X_des.translation() - s.p_WC
        xdd = self._S @ e + self._D @ V_err
        tau = -s.tau_g if self._gravity else np.zeros(7)
        if self._coriolis:
            tau = tau + s.bias
        if self._k_null > 0:
            # N^T tau0 = tau0 - J^T Jbar^T tau0, Jbar^T = M_x J M^-1: so
            # J^T M_x xdd + N^T tau0 = J^T M_x (xdd - J M^-1 tau0) + tau0.
            tau0 = self._k_null * (self._q_nominal - q) - self._d_null * v
            xdd = xdd - s.M_inv_JT.T @ tau0
            tau = tau + tau0
        return tau + J.T @ solve_spd(s.Lambda_inv, xdd)

    def limit(self, tau_desired, tau_previous) -> np.ndarray:
        """Saturate to the effort limits, then slew-limit from the previous
        (np.clip's min(max(x, lo), hi), without its wrapper's cost)."""
        tau = np.minimum(np.maximum(tau_desired, self._tau_min), self._tau_max)
        return np.minimum(np.maximum(tau, tau_previous - self._dtau_max),
                          tau_previous + self._dtau_max)

    def _UpdateTorque(self, context, discrete_state):
        previous = context.get_discrete_state(self._tau_state).get_value()
        discrete_state.set_value(self._tau_state, self.limit(self.desired_torque(context), previous))

    def _CalcDiagnostics(self, context, output: BasicVector):
        s = self._scratch.Eval(context)
        tau_d = self.desired_torque(context)
        tau = context.get_discrete_state(self._tau_state).get_value()
        output.SetFromVector(np.concatenate([
            pose_error(self._X_des_port.Eval(context), s.X_WC), tau_d,
            (np.abs(tau_d) > self._tau_max).astype(float),
            [np.max(np.abs(tau) / self._tau_max)]]))

    def torque_limits(self) -> np.ndarray:
        """The joint torque limits (Nm) the command is saturated to."""
        return self._tau_max.copy()

    def compensates_gravity(self) -> bool:
        """Whether the command includes the gravity term -g(q)."""
        return self._gravity

    def controller_plant(self):
        return self._plant

    def SetInitialTorque(self, context, tau):
        context.SetDiscreteState(self._tau_state, np.asarray(tau, float))
