"""A learned residual on the force-guided search's probes (issue 22, part 2,
variant C): its dx, dy move each probe the search chooses by up to
``force_search.probe_shift``, nowhere else; it observes the search's state
(search_state); a zero residual is the search; the actor file records the
base and the observation, and a diagram of another base refuses it."""

import dataclasses

import numpy as np
import pytest
import torch

from diagrams.episode import TaskEpisode
from diagrams.peg_force_search import searching
from diagrams.peg_in_hole import MakePegInHole, ObservationConfig
from diagrams.tasks import load_task_config
from models.residual_actor import PolicyFileError, ResidualActor, load_actor, save_actor
from systems.peg_in_hole.force_guided_search import (LANDING, MOVED, PHASE_NAMES, PRESSED,
                                                     SEARCH_STATE_SIZE, ForceGuidedSearch)
from tests.test_force_search import GEOMETRY, TOP, TOUCH, _landed, obs, rim_wrench
from training.config import TrainConfig, above_hole_start, check_config, replace

TIGHT = "models/scenarios/peg_in_hole_tight.yaml"


def test_the_shift_moves_the_chosen_probe_and_the_move_that_goes_there():
    plain = ForceGuidedSearch(GEOMETRY, lift=0.001)
    shifted = ForceGuidedSearch(GEOMETRY, lift=0.001, probe_shift=0.002)
    _, x = plain.decide(plain.initial_state(), obs([0.0, 0.0, TOP + 0.004]),
                        np.array([0, 0, -0.02, 0, 0, 0]), 3)
    f, tau = rim_wrench((-0.024, 0.0))
    o = obs([0.0, 0.0, TOP - 0.0001], P_t=(0, 0, -0.0014), f=f, tau=tau)
    a0, x0 = plain.decide(x, o, TOUCH, 3)
    a1, x1 = shifted.decide(x, o, TOUCH, 3, probe_shift=(0.5, -2.0))   # clipped to -1
    assert x0[0] == x1[0] == MOVED
    # The probe moves by 2 mm x (0.5, -1): (1, -2) mm.
    np.testing.assert_allclose(x1[1:3] - x0[1:3], [0.001, -0.002], atol=1e-15)
    np.testing.assert_array_equal(x1[3:], x0[3:])
    # The step's goal moves as far: a_l = (d - lambda a_n) / ((1 - lambda) 10 mm),
    # so its x, y change by the shift over 5 mm: (0.2, -0.4).
    np.testing.assert_allclose(a1[:2] - a0[:2], [0.2, -0.4], atol=1e-12)
    np.testing.assert_array_equal(a1[2:], a0[2:])


def test_the_shift_acts_only_where_a_probe_is_chosen():
    s = ForceGuidedSearch(GEOMETRY, probe_shift=0.002)
    _, x = _landed(s)                          # MOVED: the next step presses in place
    o = obs([x[1], x[2], x[3] + 0.001])
    a0, x0 = s.decide(x, o, TOUCH, 3)
    a1, x1 = s.decide(x, o, TOUCH, 3, probe_shift=(1.0, 1.0))
    assert x0[0] == PRESSED
    np.testing.assert_array_equal(a1, a0)
    np.testing.assert_array_equal(x1, x0)


def test_the_shift_port_exists_only_with_a_shift_and_a_negative_one_is_refused():
    assert not ForceGuidedSearch(GEOMETRY).HasInputPort("probe_shift")
    assert ForceGuidedSearch(GEOMETRY, probe_shift=0.001).HasInputPort("probe_shift")
    with pytest.raises(ValueError, match="probe_shift"):
        ForceGuidedSearch(GEOMETRY, probe_shift=-0.001)


def test_the_search_state_before_any_press_by_hand():
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.0085, grid=0.0003)
    x = s.initial_state()
    _, landing = s.decide(x, obs([0.0017, 0.0, TOP + 0.004]), np.array([0, 0, -0.02, 0, 0, 0]), 3)
    state = s.search_state(x, landing, P_g=[0.0017, 0.0, TOP + 0.004], tilt=[0.0, 0.0])
    assert len(state) == SEARCH_STATE_SIZE
    np.testing.assert_array_equal(state[:5], np.eye(len(PHASE_NAMES))[LANDING])
    assert state[5] == 0                       # landing chooses no probe
    # The probe is the estimate (0, 0): 1.7 mm from the bottom, over 8.5 mm.
    np.testing.assert_allclose(state[6:8], [-0.2, 0.0], atol=1e-12)
    assert state[8] == 0
    # No press read: every candidate is in the band; the root mean square
    # distance of a uniform disk of radius R from its centre is R / sqrt 2.
    assert state[9] == pytest.approx(2 ** -0.5, abs=0.01)
    assert state[10] == 1.0


def test_the_search_state_at_a_press_says_a_probe_is_chosen_and_where():
    s = ForceGuidedSearch(GEOMETRY, probe_band=1.0)
    _, x = s.decide(s.initial_state(), obs([0.0, 0.0, TOP + 0.004]),
                    np.array([0, 0, -0.02, 0, 0, 0]), 3)
    f, tau = rim_wrench((-0.024, 0.0))
    P_g = [0.0, 0.0, TOP - 0.0001]
    _, chosen = s.decide(x, obs(P_g, P_t=(0, 0, -0.0014), f=f, tau=tau), TOUCH, 3)
    state = s.search_state(x, chosen, P_g=P_g, tilt=[0.0, 0.0])
    np.testing.assert_array_equal(state[:6], [0, 0, 1, 0, 0, 1])    # moved; chosen
    np.testing.assert_allclose(state[6:8], chosen[1:3] / 0.0085)
    assert state[6] > 0 and state[8] == 0.1    # toward +x, the reading; one press
    assert 0 < state[10] < 1                   # the press ruled candidates out


def tight(horizon=8):
    config = load_task_config("peg_in_hole", TIGHT)
    return searching(above_hole_start(dataclasses.replace(config, horizon=horizon)), probes=True)


def _run(episode, residual, seed=100007, steps=8):
    """Per step: the observation and the sub-stepper's action."""
    out = [episode.reset(seed)]
    a_t = []
    for k in range(steps):
        a_r = None if residual is None else np.asarray(residual(k), float)
        if a_r is not None:
            episode.diagram.GetInputPort("a_l").FixValue(episode.context, a_r)
        a_t.append(np.array(episode.port("a_t")))
        o, *_ = episode.step(a_r)
        out.append(o)
    return out, a_t


def test_a_zero_residual_on_the_probes_is_the_search():
    alone = TaskEpisode("peg_in_hole", searching(tight()), force_search=True)
    on = TaskEpisode("peg_in_hole", tight(), force_search=True, residual_input=True,
                     probe_residual=True)
    assert on.takes_residual and len(on.observation()) == 18 + SEARCH_STATE_SIZE
    obs_alone, a_alone = _run(alone, None)
    obs_on, a_on = _run(on, lambda k: np.zeros(6))
    for a, b in zip(obs_alone, obs_on):
        np.testing.assert_array_equal(b[:18], a)
    for a, b in zip(a_alone, a_on):
        np.testing.assert_array_equal(a, b)
    chose = [o[18 + 5] for o in obs_on]
    assert max(chose) == 1                     # a probe was chosen within the steps


def test_a_residual_on_the_probes_moves_them():
    on = TaskEpisode("peg_in_hole", tight(), force_search=True, residual_input=True,
                     probe_residual=True)
    obs_zero, _ = _run(on, lambda k: np.zeros(6))
    obs_push, _ = _run(on, lambda k: np.r_[1.0, 1.0, np.zeros(4)])
    k = next(i for i, o in enumerate(obs_zero) if o[18 + 5] == 1)
    # Up to that step the two runs are the same; the probe chosen there moves by
    # 2 mm in x and y (the search_state shows the proposal before the shift),
    # so the run after differs.
    for a, b in zip(obs_zero[:k + 1], obs_push[:k + 1]):
        np.testing.assert_array_equal(a, b)
    assert any(not np.array_equal(a, b) for a, b in zip(obs_zero[k + 1:], obs_push[k + 1:]))


def _actor(base="search_probes", scale=0.002, size=18 + SEARCH_STATE_SIZE, seed=3):
    torch.manual_seed(seed)
    return ResidualActor([8], action_dims=2, wrench=True, tilt=True, base=base,
                         residual_scale=scale, search=base == "search_probes",
                         obs_offset=np.zeros(size), obs_scale=np.ones(size)).eval()


def test_an_actor_on_the_probes_is_refused_by_another_base_or_shift():
    config = load_task_config("peg_in_hole", TIGHT)
    with pytest.raises(ValueError, match="trained at force_search.probe_shift 0.001"):
        MakePegInHole(config, residual_actor=_actor(scale=0.001), force_search=True)
    with pytest.raises(ValueError, match="needs force_search"):
        MakePegInHole(config, residual_actor=_actor())
    with pytest.raises(ValueError, match="probe_residual takes"):
        MakePegInHole(config, force_search=True, probe_residual=True)
    with pytest.raises(ValueError, match="exactly when"):
        ResidualActor([4], base="search_probes", search=False)


def test_an_actor_on_the_probes_acts_inside_the_diagram(tmp_path):
    from diagrams.peg_in_hole_baselines import MakePolicy
    save_actor(_actor(), tmp_path / "c.pt")
    config = dataclasses.replace(load_task_config("peg_in_hole", TIGHT), horizon=8)
    policy, observed, options = MakePolicy(f"residual:{tmp_path / 'c.pt'}",
                                           above_hole_start(config))
    assert policy is None and observed.observation.search
    episode = TaskEpisode("peg_in_hole", observed, **options)
    assert episode.task.computes_residual
    search = episode.task.search
    episode.reset(100007)
    for _ in range(4):
        o = episode.observation()
        with torch.no_grad():
            a_r = options["residual_actor"](torch.tensor(o, dtype=torch.float32)[None])[0]
        got = search.GetInputPort("probe_shift").Eval(search.GetMyContextFromRoot(episode.context))
        np.testing.assert_allclose(got, a_r.numpy(), rtol=1e-5, atol=1e-6)
        episode.step()


def test_the_actor_file_records_the_search_observation(tmp_path):
    save_actor(_actor(), tmp_path / "c.pt")
    loaded = load_actor(tmp_path / "c.pt", ObservationConfig(True, True, 1, search=True))
    assert (loaded.base, loaded.search, loaded.residual_scale) == ("search_probes", True, 0.002)
    with pytest.raises(PolicyFileError, match="search True"):
        load_actor(tmp_path / "c.pt", ObservationConfig(True, True, 1))
    data = torch.load(tmp_path / "c.pt", weights_only=True)
    data["version"] = 4
    torch.save(data, tmp_path / "v4.pt")
    with pytest.raises(PolicyFileError, match="base 'search_probes'"):
        load_actor(tmp_path / "v4.pt")
    data["version"], data["search"] = 5, "yes"
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(PolicyFileError, match="'search'"):
        load_actor(tmp_path / "bad.pt")


def test_training_on_the_probes_needs_the_search_state_and_two_actions():
    c = replace(TrainConfig(), **{"env.base": "search_probes", "task.observation.wrench": True,
                                  "task.observation.tilt": True})
    with pytest.raises(ValueError, match="observation.search"):
        check_config(c)
    c = replace(c, **{"task.observation.search": True})
    assert check_config(c).env.action_dims == 2
    with pytest.raises(ValueError, match="action_dims must be 2"):
        check_config(replace(c, **{"env.action_dims": 3}))
    with pytest.raises(ValueError, match="observation.search"):
        check_config(replace(c, **{"env.base": "force_search"}))
    with pytest.raises(ValueError, match="wrench and tilt"):
        ObservationConfig(search=True).validate()
