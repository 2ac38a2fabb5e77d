"""What drake-franka-driver does with a torque command, for the simulated driver."""

import time

import numpy as np
from drake import lcmt_panda_command
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.control.arm_plant_context import DeclareArmPlantContext
from systems.hardware.lcm_codec import command_is_valid

#: drake-franka-driver's damping gains (Nm s/rad) when no command is fresh
#: (SetGainsForJointStiffnessErrorToTorque's kd).
EXPIRED_DAMPING = (37.5, 50.0, 37.5, 25.0, 5.0, 3.75, 2.5)


class FrankaTorqueDriver(LeafSystem):
    """drake-franka-driver's torque mode on a simulated arm.

    Inputs: ``lcmt_panda_command`` (the Python message, from an
    LcmSubscriberSystem with the Python serializer), ``panda_state`` (q, v:
    7 + 7; rad, rad/s).
    Outputs: ``actuation`` (7 Nm, into the plant): the command's joint torques
    plus the robot's own gravity compensation -g(q) of ``gravity_plant``
    (the 7-DoF model with the configured load, as the robot's controller holds
    it); when the command is older than ``expire_sec`` (|now - utime|) or
    none has come, gravity compensation and damping -kd v (the driver's
    "Engaging gravity compensation and damping controller"), so the arm
    comes to rest where it is. ``command_ok`` (1: a fresh torque command of
    7 joints is applied; a command of the wrong joint count or mode is
    refused, where the driver throws), ``torque_commanded`` (7 Nm: the
    applied command without gravity, the status's joint_torque_desired).

    ``clock``: ``simulation`` (now = the context time) or ``wall`` (the wall
    clock, as the real driver; for a rehearsal against another process)."""

    def __init__(self, gravity_plant, *, expire_sec: float = 0.1, clock: str = "simulation",
                 damping=EXPIRED_DAMPING):
        super().__init__()
        if gravity_plant.num_velocities() != 7:
            raise ValueError("gravity_plant must have the 7 arm DoFs only")
        if not expire_sec > 0 or clock not in ("simulation", "wall"):
            raise ValueError("expire_sec must be positive (s); clock simulation or wall")
        self._plant = gravity_plant
        self._expire_us = float(expire_sec) * 1e6
        self._wall = clock == "wall"
        self._kd = np.asarray(damping, float)
        self._msg = self.DeclareAbstractInputPort("lcmt_panda_command",
                                                  AbstractValue.Make(lcmt_panda_command()))
        self._state = self.DeclareVectorInputPort("panda_state", 14)
        self._plant_context = DeclareArmPlantContext(self, gravity_plant, self._state,
                                                     "gravity plant context")
        self.DeclareVectorOutputPort("actuation", 7, self._CalcActuation)
        self.DeclareVectorOutputPort("command_ok", 1, self._CalcOk)
        self.DeclareVectorOutputPort("torque_commanded", 7, self._CalcCommanded)

    def now_us(self, context) -> float:
        return time.time() * 1e6 if self._wall else context.get_time() * 1e6

    def fresh_command(self, context):
        """The command's torques (7) when fresh and valid, else None."""
        msg = self._msg.Eval(context)
        if not command_is_valid(msg) or abs(self.now_us(context) - msg.utime) > self._expire_us:
            return None
        return np.asarray(msg.joint_torque, float)

    def gravity_compensation(self, context) -> np.ndarray:
        return -self._plant.CalcGravityGeneralizedForces(self._plant_context.Eval(context))

    def _CalcActuation(self, context, output: BasicVector):
        tau = self.fresh_command(context)
        if tau is None:
            tau = -self._kd * self._state.Eval(context)[7:]
        output.SetFromVector(tau + self.gravity_compensation(context))

    def _CalcOk(self, context, output: BasicVector):
        output.SetFromVector([float(self.fresh_command(context) is not None)])

    def _CalcCommanded(self, context, output: BasicVector):
        tau = self.fresh_command(context)
        output.SetFromVector(np.zeros(7) if tau is None else tau)
