"""ResidualPolicy's refusal of an actor with a history, and the one torch thread it
sets (so that parallel workers do not oversubscribe the cores): docs/testing.md,
"Mutation testing"."""

import pytest
import torch

from models.residual_actor import ResidualActor
from systems.peg_in_hole.residual_policy import ResidualPolicy


def test_an_actor_with_a_history_is_refused():
    with pytest.raises(ValueError, match=r"^ResidualPolicy takes a memoryless actor \(history = 1\)$"):
        ResidualPolicy(ResidualActor([8], history=2))


def test_it_runs_torch_on_one_thread():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        ResidualPolicy(ResidualActor([8]))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
