"""A learned residual on top of the force-guided search (issue 22, part 2): the
mixer's a_l is the search's command plus ``mixer.residual_scale`` times the
residual, clipped to [-1, 1]; a zero residual leaves the search exactly as it
is; an actor file records the base it was trained on, and a diagram of the
other base refuses it."""

import dataclasses

import numpy as np
import pytest
import torch

from diagrams.episode import TaskEpisode
from diagrams.peg_force_search import searching
from diagrams.peg_in_hole import MakePegInHole
from diagrams.tasks import load_task_config
from models.residual_actor import PolicyFileError, ResidualActor, load_actor, save_actor
from training.config import TrainConfig, above_hole_start, check_config, replace

TIGHT = "models/scenarios/peg_in_hole_tight.yaml"


def tight(horizon=6, scale=0.6):
    """The shipped tight task, started above the estimated hole (the search acts
    within a few steps), observing what the search reads."""
    config = load_task_config("peg_in_hole", TIGHT)
    config = dataclasses.replace(config, horizon=horizon,
                                 mixer=dataclasses.replace(config.mixer, residual_scale=scale))
    return searching(above_hole_start(config))


def record(episode, residual, seed=100007, steps=6):
    """Per step: the search's own a_l, the a_l the mixer receives, and the
    sub-stepper's action (a_t), with the residual ``residual(step)`` (6)
    given at the diagram's input, or None where the diagram computes it."""
    mixer = episode.task.mixer
    rows = []
    episode.reset(seed)
    for k in range(steps):
        a_r = None if residual is None else np.asarray(residual(k), float)
        if a_r is not None:
            episode.diagram.GetInputPort("a_l").FixValue(episode.context, a_r)
        m_ctx = mixer.GetMyContextFromRoot(episode.context)
        search = "a_search" if episode.has_output("a_search") else "a_l"
        rows.append(dict(search=np.array(episode.port(search)),
                         mixer=np.array(mixer.GetInputPort("a_l").Eval(m_ctx)),
                         a_t=np.array(episode.port("a_t"))))
        episode.step(a_r)
    return rows


@pytest.fixture(scope="module")
def search_alone():
    return record(TaskEpisode("peg_in_hole", tight(), force_search=True), None)


def test_a_zero_residual_over_the_search_is_the_search(search_alone):
    over = TaskEpisode("peg_in_hole", tight(), force_search=True, residual_input=True)
    assert over.takes_residual and not over.task.computes_residual
    rows = record(over, lambda k: np.zeros(6))
    assert any(np.abs(r["search"]).max() > 0.05 for r in search_alone)   # the search acts
    for alone, zero in zip(search_alone, rows):
        np.testing.assert_array_equal(zero["search"], alone["search"])
        np.testing.assert_array_equal(zero["a_t"], alone["a_t"])


def test_the_mixer_receives_the_search_plus_the_scaled_residual_clipped():
    over = TaskEpisode("peg_in_hole", tight(scale=0.6), force_search=True, residual_input=True)
    a_r = np.array([1.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    rows = record(over, lambda k: a_r * (1 if k % 2 == 0 else -1))
    clipped = 0
    for k, row in enumerate(rows):
        total = row["search"] + 0.6 * a_r * (1 if k % 2 == 0 else -1)
        clipped += int(np.abs(total).max() > 1)
        np.testing.assert_allclose(row["mixer"], np.clip(total, -1, 1), atol=1e-12)
    assert clipped >= 1                                  # the clip was exercised


def _actor(base, seed=3, residual_scale=0.6):
    torch.manual_seed(seed)
    actor = ResidualActor([16], action_dims=3, wrench=True, tilt=True, base=base,
                          residual_scale=residual_scale,
                          obs_offset=np.zeros(18), obs_scale=np.ones(18)).eval()
    with torch.no_grad():
        for p in actor.mu.parameters():
            p.mul_(3.0)
    return actor


def test_an_actor_over_the_search_acts_inside_the_diagram_on_its_observation():
    actor = _actor("force_search", residual_scale=0.3)
    over = TaskEpisode("peg_in_hole", tight(scale=0.3), force_search=True, residual_actor=actor)
    assert over.task.computes_residual and not over.takes_residual
    mixer = over.task.mixer
    over.reset(100007)
    for _ in range(4):
        with torch.no_grad():
            a_r = actor(torch.tensor(over.observation(), dtype=torch.float32)[None])[0].numpy()
        expected = np.clip(np.array(over.port("a_search")) + 0.3 * np.r_[a_r, 0, 0, 0], -1, 1)
        got = mixer.GetInputPort("a_l").Eval(mixer.GetMyContextFromRoot(over.context))
        assert np.abs(a_r).max() > 0.1
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)
        over.step()


def test_an_actor_is_refused_by_a_diagram_of_another_base_or_scale():
    config = tight(scale=0.6)
    with pytest.raises(ValueError, match="trained on the nominal base"):
        MakePegInHole(config, residual_actor=_actor("nominal"), force_search=True)
    with pytest.raises(ValueError, match="trained on the force_search base"):
        MakePegInHole(config, residual_actor=_actor("force_search"))
    with pytest.raises(ValueError, match="residual_input takes a residual over the force"):
        MakePegInHole(config, residual_input=True)
    with pytest.raises(ValueError, match="trained at mixer.residual_scale 0.3"):
        MakePegInHole(config, residual_actor=_actor("force_search", residual_scale=0.3),
                      force_search=True)


def test_the_actor_file_records_its_base_and_older_files_are_over_the_nominal(tmp_path):
    save_actor(_actor("force_search", residual_scale=0.3), tmp_path / "a.pt")
    loaded = load_actor(tmp_path / "a.pt")
    assert (loaded.base, loaded.residual_scale) == ("force_search", 0.3)
    data = torch.load(tmp_path / "a.pt", weights_only=True)
    data["version"] = 3
    del data["base"], data["residual_scale"]
    torch.save(data, tmp_path / "v3.pt")
    v3 = load_actor(tmp_path / "v3.pt")
    assert (v3.base, v3.residual_scale) == ("nominal", 1.0)
    data = torch.load(tmp_path / "a.pt", weights_only=True)
    data["residual_scale"] = 0.0
    torch.save(data, tmp_path / "scale0.pt")
    with pytest.raises(PolicyFileError, match="residual_scale"):
        load_actor(tmp_path / "scale0.pt")
    data = torch.load(tmp_path / "a.pt", weights_only=True)
    data["base"] = "spiral"
    torch.save(data, tmp_path / "spiral.pt")
    with pytest.raises(PolicyFileError, match="base 'spiral'"):
        load_actor(tmp_path / "spiral.pt")
    with pytest.raises(ValueError, match="base"):
        ResidualActor([4], base="spiral")


def test_insert_runs_an_actor_over_the_search_inside_the_diagram(tmp_path):
    from diagrams.peg_in_hole_baselines import MakePolicy
    save_actor(_actor("force_search", residual_scale=0.3), tmp_path / "a.pt")
    config = load_task_config("peg_in_hole", TIGHT)
    policy, observed, options = MakePolicy(f"residual:{tmp_path / 'a.pt'}", config)
    assert policy is None and options["force_search"]
    assert options["residual_actor"].base == "force_search"
    assert observed.observation.wrench and observed.observation.tilt


def test_training_over_the_search_needs_what_the_search_reads():
    c = replace(TrainConfig(), **{"env.base": "force_search"})
    with pytest.raises(ValueError, match="wrench and tilt"):
        check_config(c)
    c = replace(c, **{"task.observation.wrench": True, "task.observation.tilt": True})
    assert check_config(c).env.base == "force_search"
    with pytest.raises(ValueError, match="env.base"):
        check_config(replace(c, **{"env.base": "spiral"}))
