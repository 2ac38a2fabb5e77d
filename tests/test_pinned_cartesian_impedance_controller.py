"""The impedance controller's remaining behaviour, pinned where mutation testing found
it unchecked (docs/testing.md, "Mutation testing"): the SPD solve's fallback, the
rotation vector near a half turn and near the identity (Shepperd's branch choice is
about accuracy there), the constructor's refusals and their messages, q_nominal,
initial_torque, V_WC_desired, gravity=False, a nullspace stiffness below 1 and the
diagnostics port. Every expectation is worked out by hand or from the definition
(explicit inverses of the plant's M and J), not from the controller's code path."""

import re

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia

from diagrams.scenario import ControllerConfig, Scenario
from diagrams.station import TOOL_FRAME
from models.panda import ARM_EFFORT_LIMITS
from systems.control.cartesian_impedance_controller import (CartesianImpedanceController,
                                                            rotation_vector, solve_spd)
# The posture away from q0, the velocity (rad, rad/s) and the controller's plant (a
# module fixture) of the nullspace and damping tests.
from test_pinned_controller import Q, V, plant  # noqa: F401

Q0 = np.array(Scenario().robot.q0)


def _context(plant, q, v, V_des=None, **kw):
    """A controller and its context with the set point at the frame's current pose."""
    kw.setdefault("q_nominal", Q0)
    ctrl = CartesianImpedanceController(plant, TOOL_FRAME, **kw)
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("panda_state").FixValue(ctx, np.concatenate([q, v]))
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    ctrl.GetInputPort("X_WC_desired").FixValue(ctx, plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc))
    if V_des is not None:
        ctrl.GetInputPort("V_WC_desired").FixValue(ctx, V_des)
    return ctrl, ctx


def _dynamics(plant, q):
    """M, J (the tool frame's spatial Jacobian in W), Lambda = (J M^-1 J^T)^-1, tau_g."""
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    M = plant.CalcMassMatrix(pc)
    J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, plant.GetFrameByName(TOOL_FRAME),
                                          [0, 0, 0], plant.world_frame(), plant.world_frame())
    M_inv = np.linalg.inv(M)
    return M_inv, J, np.linalg.inv(J @ M_inv @ J.T), plant.CalcGravityGeneralizedForces(pc)


# -- solve_spd ---------------------------------------------------------------

@pytest.mark.parametrize("A", [
    np.diag([4.0, 2.0, 1.0]),                                       # SPD: the Cholesky path
    np.array([[-2.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 1.0]]),  # first minor < 0 (LAPACK info 1)
    np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 5.0]]),   # indefinite from the 2nd minor
])
def test_solve_spd_solves_whether_or_not_the_matrix_is_positive_definite(A):
    b = np.array([[1.0, -2.0], [0.5, 3.0], [-1.0, 0.25]])
    x = solve_spd(A, b)
    np.testing.assert_allclose(A @ x, b, atol=1e-12)


# -- rotation_vector -----------------------------------------------------------

@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_rotation_a_hair_short_of_a_half_turn_is_exact(axis):
    """pi - 3e-8 rad about a coordinate axis: 1 + trace is 9e-16 there, so the
    quaternion's w from the trace is off by about 1 % and the angle by 2e-10 rad;
    from the largest diagonal entry it is exact to rounding (Shepperd's choice)."""
    delta = 3e-8
    make = (RotationMatrix.MakeXRotation, RotationMatrix.MakeYRotation, RotationMatrix.MakeZRotation)[axis]
    got = rotation_vector(make(np.pi - delta).matrix())
    np.testing.assert_allclose(got, (np.pi - delta) * np.eye(3)[axis], rtol=0, atol=1e-13)


def test_a_tiny_rotation_is_its_angle_times_its_axis():
    """1e-13 rad (below the 1e-12 where the arctan is dropped): theta u."""
    u = np.array([2.0, -3.0, 6.0]) / 7.0
    R = RotationMatrix(np.eye(3) + 1e-13 * np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]))
    np.testing.assert_allclose(rotation_vector(R.matrix()), 1e-13 * u, rtol=1e-6, atol=0)


# -- the constructor -------------------------------------------------------------

def _raises(plant, message, **kw):
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        CartesianImpedanceController(plant, TOOL_FRAME, **kw)


STIFFNESS_MESSAGE = "stiffness must be 6 values or a 6x6 symmetric positive definite matrix (s^-2)"


@pytest.mark.parametrize("stiffness", [[600.0] * 5,                      # 5 x 5, symmetric
                                       [600, 600, 0, 1600, 1600, 1600]])   # semidefinite
def test_a_stiffness_of_the_wrong_size_or_semidefinite_is_refused(plant, stiffness):
    _raises(plant, STIFFNESS_MESSAGE, stiffness=stiffness)


def test_the_refusals_say_what_is_wrong(plant):
    _raises(plant, "damping_ratio = 0 gives D = 0, not positive definite: use (0, 1]", damping_ratio=0.0)
    _raises(plant, "nullspace_stiffness must be >= 0", nullspace_stiffness=-1.0)
    for kw in (dict(torque_rate_limit=-1.0), dict(torque_rate_limit=0.0), dict(time_step=0.0)):
        _raises(plant, "torque_rate_limit and time_step must be positive", **kw)


def test_small_positive_gains_are_accepted(plant):
    CartesianImpedanceController(plant, TOOL_FRAME, stiffness=[0.5] * 6, torque_rate_limit=0.5)


def test_a_plant_that_is_not_the_seven_joint_arm_is_refused():
    free = MultibodyPlant(0.0)
    free.AddRigidBody("C", SpatialInertia.SolidSphereWithMass(1.0, 0.1))   # a free body: 6 DoFs
    free.Finalize()
    with pytest.raises(ValueError, match=r"^controller_plant must have the 7 arm DoFs only$"):
        CartesianImpedanceController(free, "C")


def test_the_defaults_are_the_shipped_scenarios(plant):
    """STYLE: a system's own default never disagrees with the shipped config. A
    controller built with its defaults acts as one given ControllerConfig()'s values
    (a moving arm away from q0 and the set point, where every one of them acts)."""
    c = ControllerConfig()
    shipped = dict(damping_ratio=c.damping_ratio, nullspace_stiffness=c.nullspace_stiffness,
                   coriolis=c.coriolis, torque_rate_limit=c.torque_rate_limit)
    torques = []
    for kw in (dict(), shipped):
        ctrl, ctx = _context(plant, Q, V, **kw)
        pc = plant.CreateDefaultContext()
        plant.SetPositions(pc, Q0)
        ctrl.GetInputPort("X_WC_desired").FixValue(ctx, plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc))
        torques.append(np.concatenate([ctrl.desired_torque(ctx), ctrl.limit(np.full(7, 50.0), np.zeros(7))]))
    np.testing.assert_array_equal(torques[0], torques[1])


# -- the control law -----------------------------------------------------------

def test_the_posture_pd_pulls_towards_the_given_q_nominal(plant):
    """At rest at the set point with q_nominal the current posture nothing acts but
    gravity compensation; with q_nominal = q0 (the plant's default) the PD acts."""
    _, _, _, tau_g = _dynamics(plant, Q)
    ctrl, ctx = _context(plant, Q, np.zeros(7), q_nominal=Q, nullspace_stiffness=10.0)
    np.testing.assert_allclose(ctrl.desired_torque(ctx), -tau_g, atol=1e-9)
    ctrl, ctx = _context(plant, Q, np.zeros(7), q_nominal=Q0, nullspace_stiffness=10.0)
    assert np.linalg.norm(ctrl.desired_torque(ctx) + tau_g) > 0.1


def test_a_nullspace_stiffness_below_one_acts(plant):
    k = 0.5
    M_inv, J, Lambda, tau_g = _dynamics(plant, Q)
    N_T = np.eye(7) - J.T @ (M_inv @ J.T @ Lambda).T
    tau0 = k * (Q0 - Q)                                   # at rest: no damping term
    ctrl, ctx = _context(plant, Q, np.zeros(7), nullspace_stiffness=k)
    np.testing.assert_allclose(ctrl.desired_torque(ctx) + tau_g, N_T @ tau0, rtol=1e-6, atol=1e-9)


def test_the_desired_velocity_is_what_the_damping_tracks(plant):
    """D (V_des - J v): zero when V_des is the frame's own velocity J v; with
    V_des = 2 J v it pushes along +J v as hard as V_des = 0 pushes against it."""
    zeta, S = 0.8, np.array([400.0, 600.0, 900.0, 1600.0, 2500.0, 100.0])
    M_inv, J, Lambda, tau_g = _dynamics(plant, Q)
    D = np.diag(2.0 * zeta * np.sqrt(S))
    kw = dict(stiffness=S, damping_ratio=zeta, nullspace_stiffness=0.0)
    ctrl, ctx = _context(plant, Q, V, V_des=J @ V, **kw)
    np.testing.assert_allclose(ctrl.desired_torque(ctx) + tau_g, 0.0, atol=1e-8)
    ctrl, ctx = _context(plant, Q, V, V_des=2.0 * J @ V, **kw)
    np.testing.assert_allclose(ctrl.desired_torque(ctx) + tau_g, J.T @ Lambda @ D @ (J @ V), rtol=1e-6, atol=1e-8)


def test_without_gravity_compensation_the_command_omits_g(plant):
    """A Panda in torque mode compensates gravity itself: at rest at the set point the
    command is zero; moving, it is the damping alone, J^T Lambda D (-J v)."""
    M_inv, J, Lambda, _ = _dynamics(plant, Q)
    ctrl, ctx = _context(plant, Q, np.zeros(7), nullspace_stiffness=0.0, gravity=False)
    np.testing.assert_array_equal(ctrl.desired_torque(ctx), np.zeros(7))
    S = np.array([600.0, 600.0, 600.0, 1600.0, 1600.0, 1600.0])
    ctrl, ctx = _context(plant, Q, V, nullspace_stiffness=0.0, gravity=False, stiffness=S)
    D = np.diag(2.0 * np.sqrt(S))
    np.testing.assert_allclose(ctrl.desired_torque(ctx), J.T @ Lambda @ D @ (-J @ V), rtol=1e-6, atol=1e-8)


def test_the_initial_torque_is_the_first_command_and_the_diagnostics_report_it(plant):
    """The held command starts at initial_torque; diagnostics: the pose error (0 at the
    set point), tau_desired (-tau_g at rest), the saturation flags (none), and
    max |tau| / limit of the held command: joint 5 at 9 of 12 Nm is 0.75."""
    tau_init = np.array([10.0, -20.0, 30.0, -40.0, 9.0, 3.0, -6.0])
    _, _, _, tau_g = _dynamics(plant, Q)
    ctrl, ctx = _context(plant, Q, np.zeros(7), nullspace_stiffness=0.0, initial_torque=tau_init)
    np.testing.assert_array_equal(ctrl.GetOutputPort("tau").Eval(ctx), tau_init)
    d = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    np.testing.assert_allclose(d[:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(d[6:13], -tau_g, atol=1e-9)
    np.testing.assert_array_equal(d[13:20], np.zeros(7))
    assert ARM_EFFORT_LIMITS[4] == 12.0 and d[20] == pytest.approx(9.0 / 12.0, rel=1e-12)


def test_the_diagnostics_flag_each_saturated_joint(plant):
    """A 0.5 m pose error asks more than the effort limit on some joints: those, and
    only those, are flagged; the held command (zero) gives 0 for max |tau| / limit."""
    ctrl = CartesianImpedanceController(plant, TOOL_FRAME, q_nominal=Q0, nullspace_stiffness=0.0)
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("panda_state").FixValue(ctx, np.concatenate([Q, np.zeros(7)]))
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, Q)
    X = plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc)
    ctrl.GetInputPort("X_WC_desired").FixValue(ctx, RigidTransform(X.rotation(), X.translation() + [0.5, 0.5, -0.5]))
    d = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    np.testing.assert_allclose(d[:6], [0, 0, 0, 0.5, 0.5, -0.5], atol=1e-12)
    tau_d = d[6:13]
    np.testing.assert_array_equal(d[13:20], (np.abs(tau_d) > ARM_EFFORT_LIMITS).astype(float))
    assert 0 < d[13:20].sum() < 7
    assert d[20] == 0.0


def test_a_joint_exactly_at_its_limit_is_not_flagged(plant):
    """Clipping leaves a torque equal to its limit unchanged: not saturated. The
    limits are set to the very values a first controller asks for."""
    ctrl, ctx = _context(plant, Q, V, nullspace_stiffness=0.0)
    tau_d = ctrl.desired_torque(ctx)
    limits = np.abs(tau_d)
    ctrl, ctx = _context(plant, Q, V, nullspace_stiffness=0.0, torque_limits=limits)
    d = ctrl.GetOutputPort("diagnostics").Eval(ctx)
    np.testing.assert_array_equal(np.abs(d[6:13]), limits)
    np.testing.assert_array_equal(d[13:20], np.zeros(7))
