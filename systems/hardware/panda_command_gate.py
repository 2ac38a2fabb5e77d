"""The command side's safety: what reaches the robot's LCM channel, and when
nothing does."""

import time
from dataclasses import dataclass

import numpy as np
from drake import lcmt_panda_command
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from models.panda import (ARM_EFFORT_LIMITS, ARM_POSITION_LOWER, ARM_POSITION_UPPER,
                          ARM_TORQUE_RATE_LIMIT, ARM_VELOCITY_LIMITS)
from systems.control.arm_plant_context import DeclareArmPlantContext
from systems.hardware.lcm_codec import PANDA_COMMAND_SERIALIZER

#: Fault codes of the ``fault`` output and what each one means.
FAULTS = {
    1: "status older than the limit",
    2: "status with the wrong joint count refused",
    3: "joint position outside the datasheet limits",
    4: "joint velocity above the datasheet limits",
    5: "commanded torque above the datasheet limits",
    6: "commanded torque rate above the datasheet limit",
    7: "controlled frame outside the workspace box",
    8: "non-finite status or command",
}


@dataclass(frozen=True)
class PandaLimits:
    """The Panda's datasheet limits (models.panda: one place): joint angles
    (rad), velocities (rad/s), torques (Nm) and the torque rate (Nm/s)."""
    q_lower: tuple = tuple(ARM_POSITION_LOWER)
    q_upper: tuple = tuple(ARM_POSITION_UPPER)
    v_max: tuple = tuple(ARM_VELOCITY_LIMITS)
    tau_max: tuple = tuple(ARM_EFFORT_LIMITS)
    tau_rate_max: float = ARM_TORQUE_RATE_LIMIT


class PandaCommandGate(LeafSystem):
    """Publishes Drake's ``lcmt_panda_command`` on ``channel`` every
    ``period`` (s) while everything is safe, and nothing once anything is not.

    Inputs: ``lcmt_panda_command`` (Drake's C++ message, from
    PandaCommandSender), ``tau`` (7 Nm, the torque in it), ``panda_state``
    (q, v: 7 + 7, rad and rad/s, from the status), ``status_valid`` (1) and
    ``status_utime`` (1, us), from PandaStatusCheck. The controlled frame's
    position p_WC (m) comes from q through ``tool_plant`` (the controller's
    7-DoF plant) and its frame ``tool_frame``.

    Checks: the newest status (a change of its utime, timed on this system's
    clock, so that any driver clock works) at most ``status_timeout`` (s) old;
    no status with the wrong joint count; q within the datasheet's joint
    limits, |v| and |tau| within theirs, |tau - tau_previous| within
    ``tau_rate_max * period``; the controlled frame within the workspace box
    (m, world). The first failed check latches its code in the discrete state;
    output ``fault`` (1: 0 while safe, else a key of FAULTS) is the latched
    code or the check's now, so a publish event never sends after a fault.

    ``dry_run``: never publishes (the app prints what would be sent).
    ``clock``: ``simulation`` keeps PandaCommandSender's utime (the context
    time); ``wall`` restamps it with the wall clock's microseconds, what
    drake-franka-driver compares against ``--expire_sec``."""

    def __init__(self, lcm, channel: str, tool_plant, tool_frame: str = "C", *,
                 period: float = 0.001,
                 status_timeout: float = 0.02, workspace_min=(-np.inf,) * 3,
                 workspace_max=(np.inf,) * 3, limits: PandaLimits = PandaLimits(),
                 dry_run: bool = False, clock: str = "simulation"):
        super().__init__()
        if not (period > 0 and status_timeout > 0):
            raise ValueError("period and status_timeout must be positive (s)")
        if clock not in ("simulation", "wall"):
            raise ValueError(f"clock = {clock!r}: must be simulation or wall")
        self._lcm, self._channel, self._period = lcm, channel, float(period)
        self._timeout = float(status_timeout)
        self._box = (np.asarray(workspace_min, float), np.asarray(workspace_max, float))
        self._limits = limits
        self._dry_run, self._wall = bool(dry_run), clock == "wall"
        self._serializer = PANDA_COMMAND_SERIALIZER()
        self._msg = self.DeclareAbstractInputPort("lcmt_panda_command",
                                                  self._serializer.CreateDefaultValue())
        self._tau = self.DeclareVectorInputPort("tau", 7)
        self._state = self.DeclareVectorInputPort("panda_state", 14)
        self._tool_plant = tool_plant
        self._tool_frame = tool_plant.GetFrameByName(tool_frame)
        self._p_WC = DeclareArmPlantContext(self, tool_plant, self._state, "p_WC from q")
        self._valid = self.DeclareVectorInputPort("status_valid", 1)
        self._utime = self.DeclareVectorInputPort("status_utime", 1)
        # last status utime (-1: none yet), time it changed (s), latched fault,
        # whether tau_previous is set, tau_previous (7).
        self._memory = self.DeclareDiscreteState(np.concatenate([[-1.0, 0.0, 0.0, 0.0],
                                                                 np.zeros(7)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0,
                                                update=self._Update)
        self.DeclarePeriodicPublishEvent(period_sec=period, offset_sec=0.0,
                                         publish=self._Publish)
        self.DeclareVectorOutputPort("fault", 1, self._CalcFault)

    # -- checks ---------------------------------------------------------------
    def _received(self, context, memory):
        """(last utime, time of its change) with the input's status counted."""
        last, t_change = memory[0], memory[1]
        if self._valid.Eval(context)[0] > 0 and self._utime.Eval(context)[0] != last:
            return self._utime.Eval(context)[0], context.get_time()
        return last, t_change

    def check(self, context, memory=None) -> int:
        """0 when the inputs are safe now, else the first failing FAULTS code."""
        memory = context.get_discrete_state(self._memory).get_value() \
            if memory is None else memory
        _, t_change = self._received(context, memory)
        valid, utime = self._valid.Eval(context)[0], self._utime.Eval(context)[0]
        if valid == 0 and utime != 0:
            return 2
        if context.get_time() - t_change > self._timeout + 1e-9:
            return 1
        x, tau = self._state.Eval(context), self._tau.Eval(context)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(tau))):
            return 8
        if valid == 0:                       # no status yet, within the timeout
            return 0
        L = self._limits
        q, v = x[:7], x[7:]
        if np.any(q < L.q_lower) or np.any(q > L.q_upper):
            return 3
        if np.any(np.abs(v) > L.v_max):
            return 4
        if np.any(np.abs(tau) > np.asarray(L.tau_max) + 1e-9):
            return 5
        if memory[3] > 0 and np.any(np.abs(tau - memory[4:]) >
                                    L.tau_rate_max * self._period + 1e-6):
            return 6
        p = self._tool_frame.CalcPoseInWorld(self._p_WC.Eval(context)).translation()
        if np.any(p < self._box[0]) or np.any(p > self._box[1]):
            return 7
        return 0

    def fault(self, context) -> int:
        latched = int(context.get_discrete_state(self._memory).get_value()[2])
        return latched or self.check(context)

    def _Update(self, context, discrete_state):
        memory = context.get_discrete_state(self._memory).get_value().copy()
        code = int(memory[2]) or self.check(context, memory)
        memory[0], memory[1] = self._received(context, memory)
        memory[2] = code
        if self._valid.Eval(context)[0] > 0:
            memory[3], memory[4:] = 1.0, self._tau.Eval(context)
        discrete_state.set_value(self._memory, memory)

    def _CalcFault(self, context, output: BasicVector):
        output.SetFromVector([float(self.fault(context))])

    # -- sending ----------------------------------------------------------------
    def encoded(self, context) -> bytes:
        """The command's wire bytes (restamped with the wall clock if asked)."""
        data = self._serializer.Serialize(self._msg.EvalAbstract(context))
        if not self._wall:
            return data
        msg = lcmt_panda_command.decode(data)
        msg.utime = int(time.time() * 1e6)
        return msg.encode()

    def _Publish(self, context):
        if self._dry_run or self._valid.Eval(context)[0] == 0 or self.fault(context):
            return
        self._lcm.Publish(self._channel, self.encoded(context))
