"""The residual actor inside the peg-in-hole diagram is the one that acts: with a
non-zero actor, the a_l the mixer receives at each step is the torch actor's output on
the observation recorded at that step (computed here with torch, outside the diagram),
and the action the sub-stepper takes is the mix of eq. 4.2 of it, worked out by hand."""

import numpy as np
import pytest
import torch

from diagrams.episode import TaskEpisode
from diagrams.peg_in_hole import PegInHoleConfig
from models.residual_actor import ResidualActor
from systems.control.trajectory_substepper import clip_action as _clip_action
from training.config import above_hole_start

# The shipped sub-stepper's limits (SubstepperConfig: 10 mm and pi/50 rad a learning step),
# which the systems now take from the scenario.
LIMITS = dict(max_translation=0.010, max_rotation=np.pi / 50)


def clip_action(*args, **kwargs):
    return _clip_action(*args, **{**LIMITS, **kwargs})


SCALE = np.array([0.01] * 3 + [np.pi / 50] * 3)


@pytest.fixture(scope="module")
def recorded():
    torch.manual_seed(7)
    actor = ResidualActor([16]).eval()
    with torch.no_grad():                  # large enough weights that a_l is far from 0
        for p in actor.mu.parameters():
            p.mul_(3.0)
    # Started above the block (the training start), where lambda < 1: beside the block, at
    # table height, the peg is below the mixer's inserted height and the residual is off.
    config = above_hole_start(PegInHoleConfig(hole_xy_error=0.004, horizon=4))
    episode = TaskEpisode("peg_in_hole", config, residual_actor=actor)
    mixer, sub = episode.task.mixer, episode.task.stack.substepper
    rows = []
    obs = episode.reset(3)
    for _ in range(4):
        m_ctx = mixer.GetMyContextFromRoot(episode.context)
        rows.append(dict(obs=obs, a_l=np.array(mixer.GetInputPort("a_l").Eval(m_ctx)),
                         a_n=np.array(mixer.GetInputPort("a_n").Eval(m_ctx)),
                         lam=float(mixer.GetOutputPort("lambda").Eval(m_ctx)[0]),
                         a_t=np.array(sub.GetInputPort("action").Eval(sub.GetMyContextFromRoot(episode.context)))))
        obs = episode.step(None)[0]
    return actor, rows


def test_the_mixer_receives_the_torch_actors_output_on_the_recorded_observation(recorded):
    actor, rows = recorded
    for row in rows:
        with torch.no_grad():
            expected = actor(torch.tensor(row["obs"], dtype=torch.float32)[None])[0].numpy()
        assert np.abs(expected).max() > 0.1            # a residual that matters
        np.testing.assert_allclose(row["a_l"], expected, rtol=1e-5, atol=1e-6)


def test_the_substepper_takes_the_mix_of_nominal_and_residual(recorded):
    _, rows = recorded
    for row in rows:
        lam = row["lam"]
        assert 0.0 <= lam < 1.0
        np.testing.assert_allclose(
            row["a_t"], clip_action(lam * row["a_n"] + (1 - lam) * np.clip(row["a_l"], -1, 1) * SCALE),
            atol=1e-12)
    # and the residual moved it: a_t is not the nominal alone at some step
    assert max(np.abs(r["a_t"] - clip_action(r["a_n"])).max() for r in rows) > 1e-4
