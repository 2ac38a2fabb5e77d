"""The external wrench estimator where mutation testing found it unchecked (docs/testing.md,
"Mutation testing"): its defaults (frame C, no load weight subtracted), its refusals, and
the estimate at a posture away from the plant's default one (the arm's plant context,
systems/control/arm_plant_context.py, must follow the measured joints). Expectations
from the plant's Jacobian by definition: tau_ext = J^T F for a wrench F at C."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia

from diagrams.scenario import Scenario
from diagrams.station import TOOL_FRAME, MakeControllerPlant, MakeStation
from systems.control.external_wrench_estimator import ExternalWrenchEstimator

Q0 = np.array(Scenario().robot.q0)
Q = Q0 + np.array([0.25, -0.30, 0.20, 0.35, -0.15, 0.30, -0.40])     # rad, away from q0
F = np.array([0.3, -0.1, 0.2, 4.0, -2.5, 9.0])                       # N m, N at C in W


@pytest.fixture(scope="module")
def plant():
    scenario = Scenario()
    return MakeControllerPlant(scenario, MakeStation(scenario).scene)


def _J(plant, q):
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    return plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, plant.GetFrameByName(TOOL_FRAME),
                                             [0, 0, 0], plant.world_frame(), plant.world_frame())


def _estimate(est, q, tau):
    ctx = est.CreateDefaultContext()
    est.GetInputPort("panda_state").FixValue(ctx, np.concatenate([q, np.zeros(7)]))
    est.GetInputPort("tau_external").FixValue(ctx, tau)
    return est.GetOutputPort("F_C_W").Eval(ctx)


def test_the_defaults_estimate_the_wrench_at_c_with_nothing_subtracted(plant):
    """Frame C by default; with a load body named but its weight not in contact (the
    default), tau_ext = J^T F gives back F at a posture away from q0 (not at q0's
    Jacobian, which differs there by far more than the tolerance)."""
    assert TOOL_FRAME == "C"
    J = _J(plant, Q)
    assert np.linalg.norm(J - _J(plant, Q0)) > 0.1
    for est in (ExternalWrenchEstimator(plant), ExternalWrenchEstimator(plant, load_body="payload")):
        np.testing.assert_allclose(_estimate(est, Q, J.T @ F), F, rtol=1e-9, atol=1e-9)


def test_with_the_load_in_contact_its_weight_is_removed_at_any_posture(plant):
    """tau_ext = J^T F + J_cm^T m g: the estimate is F (m g through the payload's centre
    of mass, at Q)."""
    est = ExternalWrenchEstimator(plant, TOOL_FRAME, load_body="payload", load_weight_in_contact=True)
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, Q)
    body = plant.GetBodyByName("payload")
    J_cm = plant.CalcJacobianTranslationalVelocity(pc, JacobianWrtVariable.kV, body.body_frame(),
                                                   body.default_spatial_inertia().get_com(),
                                                   plant.world_frame(), plant.world_frame())
    weight = body.default_mass() * np.array([0.0, 0.0, -9.81])
    np.testing.assert_allclose(_estimate(est, Q, _J(plant, Q).T @ F + J_cm.T @ weight), F,
                               rtol=1e-6, atol=1e-6)


def test_the_refusals_say_what_is_wrong(plant):
    with pytest.raises(ValueError, match=r"^load_weight_in_contact needs load_body$"):
        ExternalWrenchEstimator(plant, TOOL_FRAME, load_weight_in_contact=True)
    free = MultibodyPlant(0.0)
    free.AddRigidBody("C", SpatialInertia.SolidSphereWithMass(1.0, 0.1))   # 6 DoFs
    free.Finalize()
    with pytest.raises(ValueError, match=r"^controller_plant must have the 7 arm DoFs only$"):
        ExternalWrenchEstimator(free)
