"""The external wrench at the tool frame, estimated from the joint torques.

A real Panda estimates the external joint torque tau_ext (libfranka's
``tau_ext_hat_filtered``: the measured joint torques less its model's
gravity, with the configured load, and dynamics). Through the tool frame's
Jacobian J (6 x 7, spatial velocity of C in the world),

    F_C_W = (J^T)^+ (tau_ext - tau_load),

the least-squares wrench at C that explains tau_ext (exact: J^T has full
column rank away from singularities). In simulation tau_ext is the plant's
generalized contact force on the arm joints. Where the grasp carries the load
through contact (the peg held by friction between the fingers), that force
includes the load's weight, which the robot's model compensates: tau_load =
J_cm^T m g is subtracted; with a welded load it is not a contact force and
nothing is subtracted.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.control.arm_plant_context import DeclareArmPlantContext


class ExternalWrenchEstimator(LeafSystem):
    """Inputs: ``panda_state`` (q, v: 7 + 7; rad, rad/s), ``tau_external``
    (7, N m: the external torque on the arm joints).
    Output: ``F_C_W`` (6: torque about C (N m), then force (N), both in the
    world frame W: the wrench the environment applies at C, Drake's
    SpatialForce order). A pure function of the inputs (direct feedthrough);
    the controller plant's context is per-context scratch (a cache entry).

    ``controller_plant``: the robot's 7-DoF model (with the load welded where
    it has one); ``frame_name``: C; ``load_body``: the load's body in that
    plant, whose weight is subtracted when ``load_weight_in_contact``."""

    def __init__(self, controller_plant, frame_name: str = "C", *,
                 load_body: str | None = None, load_weight_in_contact: bool = False):
        super().__init__()
        if controller_plant.num_velocities() != 7:
            raise ValueError("controller_plant must have the 7 arm DoFs only")
        if load_weight_in_contact and load_body is None:
            raise ValueError("load_weight_in_contact needs load_body")
        self._plant = controller_plant
        self._frame = controller_plant.GetFrameByName(frame_name)
        self._world = controller_plant.world_frame()
        self._load = None
        if load_weight_in_contact:
            body = controller_plant.GetBodyByName(load_body)
            inertia = body.default_spatial_inertia()
            g_W = controller_plant.gravity_field().gravity_vector()
            self._load = (body.body_frame(), inertia.get_com(), inertia.get_mass() * g_W)
        self._state = self.DeclareVectorInputPort("panda_state", 14)
        self._tau = self.DeclareVectorInputPort("tau_external", 7)
        self._scratch = DeclareArmPlantContext(self, controller_plant, self._state,
                                               "controller plant context")
        self.DeclareVectorOutputPort(
            "F_C_W", 6, self._CalcWrench,
            prerequisites_of_calc={self._scratch.ticket(), self._tau.ticket()})

    def load_torque(self, plant_context) -> np.ndarray:
        """tau_load = J_cm^T m g (N m): the load's weight on the arm joints."""
        if self._load is None:
            return np.zeros(7)
        frame, p_BoBcm_B, w_W = self._load
        J_cm = self._plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, p_BoBcm_B, self._world, self._world)
        return J_cm.T @ w_W

    def estimate(self, plant_context, tau_external) -> np.ndarray:
        J = self._plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, self._frame, [0, 0, 0],
            self._world, self._world)
        tau = np.asarray(tau_external, float) - self.load_torque(plant_context)
        return np.linalg.lstsq(J.T, tau, rcond=None)[0]

    def _CalcWrench(self, context, output: BasicVector):
        output.SetFromVector(self.estimate(self._scratch.Eval(context), self._tau.Eval(context)))
