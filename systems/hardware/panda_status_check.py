"""Refuse Panda status messages with the wrong joint count before Drake's
``PandaStatusReceiver``, which aborts the process on one."""

import numpy as np
from drake import lcmt_panda_status
from pydrake.systems.framework import LeafSystem

from systems.hardware.lcm_codec import PANDA_STATUS_SERIALIZER, status_is_valid


class PandaStatusCheck(LeafSystem):
    """Input ``lcmt_panda_status`` (Drake's C++ message, from an
    LcmSubscriberSystem with the C++ serializer).
    Outputs: ``lcmt_panda_status`` (the message when it is valid, else an
    empty one: PandaStatusReceiver reads zeros from it), ``valid`` (1: the
    message has ``num_joints`` joints in every array; 0 also before the
    first message), ``utime`` (1: the message's utime, us). Stateless: pure
    functions of the input (direct feedthrough)."""

    def __init__(self, num_joints: int = 7):
        super().__init__()
        self._n = int(num_joints)
        self._serializer = PANDA_STATUS_SERIALIZER()
        model = self._serializer.CreateDefaultValue()
        self._empty = model.Clone()
        self._in = self.DeclareAbstractInputPort("lcmt_panda_status", model)
        self.DeclareAbstractOutputPort("lcmt_panda_status", lambda: model.Clone(),
                                       self._CalcMessage)
        self.DeclareVectorOutputPort("valid", 1, self._CalcValid)
        self.DeclareVectorOutputPort("utime", 1, self._CalcUtime)

    def decode(self, context) -> lcmt_panda_status:
        """The input as a Python message."""
        return lcmt_panda_status.decode(self._serializer.Serialize(self._in.EvalAbstract(context)))

    def _CalcMessage(self, context, output):
        value = self._in.EvalAbstract(context) if status_is_valid(self.decode(context), self._n) \
            else self._empty
        output.SetFrom(value)

    def _CalcValid(self, context, output):
        output.SetFromVector([float(status_is_valid(self.decode(context), self._n))])

    def _CalcUtime(self, context, output):
        output.SetFromVector([float(self.decode(context).utime)])
