"""The impedance controller's nullspace and damping terms, pinned by a reference that
computes the control law from its definition (explicit inverses of the plant's mass
matrix and Jacobian, not the controller's Cholesky path), at a posture away from
q_nominal and with a non-zero velocity, where both terms act."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from scipy.linalg import sqrtm

from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from systems.control.cartesian_impedance_controller import CartesianImpedanceController

Q_NOMINAL = np.array(Scenario().robot.q0)
Q = Q_NOMINAL + np.array([0.10, -0.15, 0.08, 0.12, -0.05, 0.09, -0.20])     # rad, away from it
V = np.array([0.30, -0.20, 0.10, 0.40, -0.50, 0.20, 0.10])                  # rad/s


@pytest.fixture(scope="module")
def plant():
    scenario = Scenario()
    return MakeControllerPlant(scenario, MakeStation(scenario).scene)


def _torque(plant, q, v, **kw):
    """desired_torque with the set point at the frame's current pose (no pose error)."""
    ctrl = CartesianImpedanceController(plant, TOOL_FRAME, q_nominal=Q_NOMINAL, **kw)
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("panda_state").FixValue(ctx, np.concatenate([q, v]))
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    ctrl.GetInputPort("X_WC_desired").FixValue(ctx, plant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(pc))
    return ctrl.desired_torque(ctx)


def _dynamics(plant, q, v):
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, v)
    M = plant.CalcMassMatrix(pc)
    J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, plant.GetFrameByName(TOOL_FRAME),
                                          [0, 0, 0], plant.world_frame(), plant.world_frame())
    return M, J, plant.CalcGravityGeneralizedForces(pc)


@pytest.mark.parametrize("k_null", [4.0, 10.0])
def test_the_nullspace_torque_is_the_posture_pd_through_the_dynamically_consistent_projector(plant, k_null):
    M, J, _ = _dynamics(plant, Q, V)
    M_inv = np.linalg.inv(M)
    Lambda = np.linalg.inv(J @ M_inv @ J.T)                 # operational-space inertia
    J_bar = M_inv @ J.T @ Lambda                            # dynamically consistent inverse
    N_T = np.eye(7) - J.T @ J_bar.T
    tau0 = k_null * (Q_NOMINAL - Q) - 2.0 * np.sqrt(k_null) * V     # critically damped posture PD
    extra = _torque(plant, Q, V, nullspace_stiffness=k_null) - _torque(plant, Q, V, nullspace_stiffness=0.0)
    np.testing.assert_allclose(extra, N_T @ tau0, rtol=1e-6, atol=1e-8)
    # Its physics: it accelerates the joints but not the controlled frame (J M^-1 tau = 0),
    # and it is not a small term here (the unprojected PD would move the frame).
    np.testing.assert_allclose(J @ M_inv @ extra, 0.0, atol=1e-8)
    assert np.linalg.norm(extra) > 0.1 * np.linalg.norm(tau0) > 0
    assert np.linalg.norm(J @ M_inv @ tau0) > 1e3 * np.linalg.norm(J @ M_inv @ extra)


def test_the_damping_is_two_zeta_sqrt_s_against_the_frame_velocity(plant):
    """With no pose error and no nullspace term, tau + g = J^T Lambda D (-J v); D for a
    diagonal S is diag(2 zeta sqrt(s_i)), by hand."""
    S = np.array([400.0, 600.0, 900.0, 1600.0, 2500.0, 100.0])
    zeta = 0.7
    M, J, tau_g = _dynamics(plant, Q, V)
    Lambda = np.linalg.inv(J @ np.linalg.inv(M) @ J.T)
    D = np.diag(2.0 * zeta * np.sqrt(S))
    tau = _torque(plant, Q, V, stiffness=S, damping_ratio=zeta, nullspace_stiffness=0.0)
    np.testing.assert_allclose(tau + tau_g, J.T @ Lambda @ D @ (-J @ V), rtol=1e-6, atol=1e-8)


def test_a_full_stiffness_matrix_is_damped_by_its_matrix_square_root(plant):
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6))
    S = A @ A.T + 300.0 * np.eye(6)
    M, J, tau_g = _dynamics(plant, Q, V)
    Lambda = np.linalg.inv(J @ np.linalg.inv(M) @ J.T)
    D = 2.0 * 1.0 * np.real(sqrtm(S))
    tau = _torque(plant, Q, V, stiffness=S, nullspace_stiffness=0.0)
    np.testing.assert_allclose(tau + tau_g, J.T @ Lambda @ D @ (-J @ V), rtol=1e-6, atol=1e-8)
