"""The learned residual policy inside the Drake diagram (the deploy path)."""

from __future__ import annotations

import torch
from pydrake.systems.framework import BasicVector, LeafSystem

from models.residual_actor import ResidualActor


class ResidualPolicy(LeafSystem):
    """Input ``observations`` (the actor's observation size: 10 = P_t m, Q_t,
    P_g m, then the extras of diagrams.peg_in_hole.ObservationConfig); output ``a_l`` (6, in
    [-1, 1]; zero in the components the actor does not drive), a pure function of
    the input through the torch actor: stateless, direct feedthrough."""

    def __init__(self, actor: ResidualActor):
        super().__init__()
        if actor.history != 1:
            raise ValueError("ResidualPolicy takes a memoryless actor (history = 1)")
        torch.set_num_threads(1)
        self._actor = actor.eval()
        self._obs = self.DeclareVectorInputPort("observations", actor.observation_size)
        self.DeclareVectorOutputPort("a_l", 6, self._CalcAction,
                                     prerequisites_of_calc={self._obs.ticket()})

    def _CalcAction(self, context, output: BasicVector):
        output.SetFromVector(self._actor.act(self._obs.Eval(context)))
