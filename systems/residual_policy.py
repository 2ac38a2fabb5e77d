"""The learned residual policy inside the Drake diagram (the deploy path)."""

from __future__ import annotations

import numpy as np
import torch
from pydrake.systems.framework import BasicVector, LeafSystem

from models.residual_actor import OBSERVATION_SIZE, ResidualActor


class ResidualPolicy(LeafSystem):
    """Input ``observations`` (10: P_t m, Q_t, P_g m); output ``a_l`` (6, in
    [-1, 1]), a pure function of the input through the torch actor. With an
    actor trained on a history of k observations, the last k-1 observations
    are kept in discrete state, updated every ``period`` s (one learning step:
    set ``period`` to None and call ``PushObservation`` from the runner)."""

    def __init__(self, actor: ResidualActor):
        super().__init__()
        torch.set_num_threads(1)
        self._actor = actor.eval()
        self._k = actor.history
        self._obs = self.DeclareVectorInputPort("observations", OBSERVATION_SIZE)
        if self._k > 1:
            self._history = self.DeclareDiscreteState(np.zeros(OBSERVATION_SIZE * (self._k - 1)))
            prereq = {self._obs.ticket(), self.discrete_state_ticket(self._history)}
        else:
            self._history = None
            prereq = {self._obs.ticket()}
        self.DeclareVectorOutputPort("a_l", 6, self._CalcAction, prerequisites_of_calc=prereq)

    def stacked(self, context) -> np.ndarray:
        x = np.asarray(self._obs.Eval(context), dtype=float)
        if self._history is None:
            return x
        past = context.get_discrete_state(self._history).get_value()
        return np.concatenate([past, x])

    def _CalcAction(self, context, output: BasicVector):
        output.SetFromVector(self._actor.act(self.stacked(context)))

    def PushObservation(self, context):
        """Shift the current observation into the history (after a step)."""
        if self._history is not None:
            full = self.stacked(context)
            context.SetDiscreteState(self._history, full[OBSERVATION_SIZE:])
