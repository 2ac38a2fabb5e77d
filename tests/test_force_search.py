"""The force-guided search for tight fits (issue 22): its states on hand-built
inputs, that it never reads the true hole, and that a seeded tight episode
repeats exactly."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from systems.peg_in_hole.force_guided_search import (APPROACH, INSERT, LANDING, MOVED, PRESSED,
                                                     ForceGuidedSearch, SearchGeometry)
from systems.peg_in_hole.nominal_region_policy import REGION_II, REGION_III
from systems.peg_in_hole.peg_hole_observer import PegHoleObserver

TOP = 0.13
GEOMETRY = SearchGeometry(top=TOP, lam=0.5, inserted_below=0.12, max_translation=0.01,
                          continue_threshold=0.003, peg_radius=0.025, hole_radius=0.0255)
DESCEND = np.array([0, 0, -0.02, 0, 0, 0])     # the nominal's proposal above the touch band
TOUCH = np.array([0, 0, -0.003, 0, 0, 0])      # ... and within it


def obs(P_g, P_t=(0, 0, 0), f=(0, 0, 0), tau=(0, 0, 0), tilt=(0, 0)):
    """An 18-D observation (P_t, Q_t, P_g, force, moment, tilt; H frame)."""
    return np.r_[P_t, [1.0, 0, 0, 0], P_g, f, tau, tilt]


def rim_wrench(contact_xy, force=10.0):
    """An upward force (N) at a point of the block top (m from the peg bottom
    C), and its moment about C: tau = p x f, by hand for p = (x, y, 0) and
    f = (0, 0, F): (y F, -x F, 0)."""
    x, y = contact_xy
    return (0.0, 0.0, force), (y * force, -x * force, 0.0)


def test_hole_direction_is_opposite_the_rim_contact():
    # The block holds the peg up on the far side from the hole: a contact at
    # -x (24 mm out) means the hole lies toward +x; at -(1, 1)/sqrt 2, toward (1, 1)/sqrt 2.
    f, tau = rim_wrench((-0.024, 0.0))
    np.testing.assert_allclose(ForceGuidedSearch.hole_direction(tau, f), [1.0, 0.0])
    f, tau = rim_wrench((-0.017, -0.017), 25.0)
    np.testing.assert_allclose(ForceGuidedSearch.hole_direction(tau, f), [2 ** -0.5, 2 ** -0.5])
    assert ForceGuidedSearch.hole_direction((0.0, 0.0, 0.0), (0, 0, 0)) is None


def test_approach_leaves_the_nominal_alone_until_region_three():
    s = ForceGuidedSearch(GEOMETRY)
    x0 = s.initial_state()
    a, x = s.decide(x0, obs([0.05, 0.0, TOP + 0.02]), np.array([-0.01, 0, 0, 0, 0, 0]), REGION_II)
    np.testing.assert_array_equal(a, 0)
    assert x[0] == APPROACH


def test_landing_aims_just_below_the_block_top_over_the_estimate():
    s = ForceGuidedSearch(GEOMETRY, touch_depth=0.0015)
    # 4 mm above the top, 1 mm off the estimate: the goal (0, 0, top - 1.5 mm)
    # is d = (-1, 0, -5.5) mm away; the mixer adds 0.5 x (-20 mm) of descent,
    # so a_l = (d - (0, 0, -10 mm)) / (0.5 x 10 mm) = (-0.2, 0, 0.9).
    a, x = s.decide(s.initial_state(), obs([0.001, 0.0, TOP + 0.004]), DESCEND, REGION_III)
    assert x[0] == LANDING
    np.testing.assert_allclose(a, [-0.2, 0, 0.9, 0, 0, 0], atol=1e-12)


def _landed(s, contact_xy=(-0.024, 0.0), tilt=(0.0, 0.0)):
    """The search after its landing step, resting on the block at the estimate."""
    _, x = s.decide(s.initial_state(), obs([0.0, 0.0, TOP + 0.004]), DESCEND, REGION_III)
    f, tau = rim_wrench(contact_xy)
    P_g = [0.0, 0.0, TOP - 0.0001]
    return s.decide(x, obs(P_g, P_t=(0, 0, -0.0014), f=f, tau=tau, tilt=tilt), TOUCH, REGION_III)


def test_a_flat_peg_reads_the_direction_to_the_hole():
    # Flat in the hand, the whole crescent outside the hole carries the peg;
    # it is symmetric about the line to the hole, on the far side, so the
    # reading points at the hole, whatever the offset.
    s = ForceGuidedSearch(GEOMETRY)
    offsets = [[0.003, 0.0], [0.0, -0.006], [-0.002, 0.002]]
    expected = np.array(offsets) / np.linalg.norm(offsets, axis=1, keepdims=True)
    np.testing.assert_allclose(s.predicted_reading(offsets, (0.0, 0.0)), expected, atol=1e-9)


def test_a_tilted_peg_reads_from_its_lowest_rim_point_or_a_tip_of_the_crescent():
    s = ForceGuidedSearch(GEOMETRY, contact_spread=3e-6)   # R = 25 mm, hole radius 25.5 mm
    # Tilted toward +y (its bottom face lowest at +y), the hole 5 mm toward -y:
    # the lowest rim point is over the block and carries the peg; the reading
    # points from it through the axis, at -y.
    np.testing.assert_allclose(s.predicted_reading([[0.0, -0.005]], (0.0, 0.002)),
                               [[0.0, -1.0]], atol=1e-9)
    # Tilted toward (1, 1)/sqrt 2 by 20 mrad (so that the 3 um of spread load
    # a patch well under the rim's 2 degree points), the hole 3 mm toward +y:
    # the lowest rim point
    # is over the hole. The rim leaves the hole where |R u - e| = r_h:
    # u_y = (R^2 + |e|^2 - r_h^2) / (2 R |e|) = (625 + 9 - 650.25) / 150 = -0.1083,
    # u_x = +-0.9941; the +x tip is the lower (u . t = 0.626 against -0.780)
    # and carries the peg: the reading is (-0.9941, 0.1083), 84 degrees off the
    # direction to the hole.
    u_y = (25.0 ** 2 + 3.0 ** 2 - 25.5 ** 2) / (2 * 25.0 * 3.0)
    reading = s.predicted_reading([[0.0, 0.003]], (0.014, 0.014))[0]
    tip = np.array([-np.sqrt(1 - u_y ** 2), -u_y])
    assert np.degrees(np.arccos(reading @ tip)) < 2.5
    # A hole under the whole face (within the clearance) leaves no rim on the
    # block: no reading (the peg would drop).
    assert np.isnan(s.predicted_reading([[0.0002, 0.0]], (0.0, 0.0))).all()


def test_a_flat_press_sends_the_probe_toward_the_moment_direction_lifted():
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.0085, lift=0.001, probe_band=1.0)
    a, x = _landed(s)
    assert x[0] == MOVED and x[4] == 1
    # The reading +x, flat: the candidates that agree lie about the +x axis,
    # symmetric about it, out of the clearance of the press.
    assert 0.001 < x[1] < 0.0085 and abs(x[2]) < 1e-9
    # The move goes toward +x and up: to 1 mm above the contact height.
    assert a[0] > 0 and abs(a[1]) < 1e-9 and a[2] > 0


def test_press_after_the_move_and_a_reversed_reading_scores_the_way_back():
    s = ForceGuidedSearch(GEOMETRY, search_radius=0.0085, press_depth=0.001, probe_band=1.0)
    _, x = _landed(s)
    z_contact = x[3]
    target = x[1:3].copy()
    a, x = s.decide(x, obs([*target, z_contact + 0.001]), TOUCH, REGION_III)
    assert x[0] == PRESSED
    # Down to 1 mm below the contact height: from 1 mm above it, -2 mm, of
    # which the mixer's nominal half gives -1.5 mm: a_l z = -0.5 mm / 5 mm.
    np.testing.assert_allclose(a[:3], [0, 0, -0.1], atol=1e-9)
    # Flat again, the contact at +x: the hole is back toward the first press,
    # between the two: the next probe lies between them on the x axis.
    f, tau = rim_wrench((0.024, 0.0))
    a, x = s.decide(x, obs([*target, z_contact], f=f, tau=tau), TOUCH, REGION_III)
    assert x[0] == MOVED and x[4] == 2
    assert 0.0 < x[1] < target[0] and abs(x[2]) < 1e-9
    assert a[0] < 0                                      # moves back
    # The summed cost the state keeps is that of the two presses.
    np.testing.assert_allclose(s.candidate_cost(x), sum(s.press_cost(p) for p in s.presses(x)))


def test_a_press_that_sinks_below_the_contact_height_inserts_and_the_nominal_finishes():
    s = ForceGuidedSearch(GEOMETRY, drop_depth=0.0015, insert_step=0.006)
    _, x = _landed(s)
    z_contact = x[3]
    _, x = s.decide(x, obs([*x[1:3], z_contact + 0.001]), TOUCH, REGION_III)
    assert x[0] == PRESSED
    a, x = s.decide(x, obs([x[1], x[2], z_contact - 0.002]), TOUCH, REGION_III)
    assert x[0] == INSERT
    # 6 mm down from where it is: -6 mm = -1.5 mm (the nominal's half) + 5 mm a_l z.
    np.testing.assert_allclose(a[:3], [0, 0, -0.9], atol=1e-9)
    # Deeper than the mixer's inserted depth: the nominal alone.
    a, x = s.decide(x, obs([x[1], x[2], 0.11]), DESCEND, REGION_III)
    np.testing.assert_array_equal(a, 0)
    assert x[0] == INSERT


def test_a_press_without_support_presses_further_in_place():
    s = ForceGuidedSearch(GEOMETRY, press_depth=0.001, unsupported_depth=0.003)
    _, x = _landed(s)
    z_contact = x[3]
    target = x[1:3].copy()
    _, x = s.decide(x, obs([*target, z_contact + 0.001]), TOUCH, REGION_III)
    assert x[0] == PRESSED
    # Pressed and 0.2 mm down, no upward force (the peg's edge over the hole):
    # the next press aims 3 mm below where the plan starts (the measured pose,
    # P_t over the continue threshold): d = -3 mm, of which the nominal's
    # half gives -1.5 mm: a_l z = -1.5 mm / 5 mm; x, y stay on the target.
    a, x = s.decide(x, obs([*target, z_contact - 0.0002], P_t=(0, 0, -0.004)), TOUCH,
                    REGION_III)
    assert x[0] == PRESSED and x[4] == 1
    np.testing.assert_allclose(a[:3], [0, 0, -0.3], atol=1e-9)


def test_a_peg_stuck_in_the_hole_is_lifted_and_probed_again():
    s = ForceGuidedSearch(GEOMETRY)
    _, x = _landed(s)
    _, x = s.decide(x, obs([*x[1:3], x[3] + 0.001]), TOUCH, REGION_III)
    _, x = s.decide(x, obs([x[1], x[2], x[3] - 0.002]), TOUCH, REGION_III)
    assert x[0] == INSERT
    # Next step: no deeper, and the block pushes back: stuck on the rim.
    f, tau = rim_wrench((-0.02, 0.0), 40.0)
    a, x = s.decide(x, obs([x[1], x[2], x[5] - 0.0002], f=f, tau=tau), TOUCH, REGION_III)
    assert x[0] == MOVED and a[2] > 0                   # lifts


def test_the_tilt_puts_the_bottom_off_the_model_about_the_pads():
    # A peg that tilts by t about the pads, L above its bottom, has its bottom
    # at -L t from the model's: the press is recorded there, and the moment
    # is taken about it (tau_B = tau_C + (C - B) x f).
    # About C the direction would be 1.4 degrees off (tau_C x = -0.006 N m).
    L, t = 0.15, np.array([0.0, 0.004])
    s = ForceGuidedSearch(dataclasses.replace(GEOMETRY, pivot_length=L))
    bottom = -L * t                                     # (0, -0.6 mm)
    contact = bottom + [-0.024, 0.0]                    # the far side of the true bottom
    _, x = _landed(s, contact_xy=contact, tilt=t)       # moment about C (the model's)
    np.testing.assert_allclose(x[6:8], bottom, atol=1e-12)
    np.testing.assert_allclose(x[8:10], [1.0, 0.0], atol=1e-12)


def _observer_pair():
    """Two observers that disagree on the true hole (5 mm apart) and agree
    on its estimate."""
    truth_a = RigidTransform([0.5, 0.0, 0.0])
    truth_b = RigidTransform([0.505, 0.002, 0.0])
    estimate = np.array([0.503, -0.001, 0.0])
    pair = []
    for truth in (truth_a, truth_b):
        o = PegHoleObserver(truth, wrench=True, tilt=True)
        c = o.CreateDefaultContext()
        dx, dy, _ = estimate - truth.translation()
        o.SetHoleEstimateError(c, dx, dy)
        pair.append((o, c))
    return pair


def test_the_search_never_reads_the_true_hole():
    """A wrong truth and the same estimate: every command is the same."""
    rng = np.random.default_rng(0)
    pair = _observer_pair()
    search = ForceGuidedSearch(dataclasses.replace(GEOMETRY, pivot_length=0.148))
    states = [search.initial_state(), search.initial_state()]
    rewards = []
    commands = [[], []]
    heights = [TOP + 0.01, TOP + 0.003] + [TOP - 0.0002, TOP + 0.0008] * 4 + [TOP - 0.003]
    for z in heights:                                   # a landing, presses, a drop
        p = np.r_[0.503 + rng.uniform(-0.004, 0.004, 2), z]
        X_WP = RigidTransform(p)
        X_true = RigidTransform(RotationMatrix(RollPitchYaw(*rng.uniform(-0.003, 0.003, 2), 0)),
                                p + [0, 0, 0.0002])
        goal = RigidTransform(p - [0, 0, 0.001])
        F = np.r_[rng.uniform(-0.5, 0.5, 2), 0.0, rng.uniform(-2, 2, 2), rng.uniform(0, 20)]
        step = []
        for i, (o, c) in enumerate(pair):
            for name, v in (("X_WP_goal", goal), ("X_WP", X_WP), ("X_WP_true", X_true),
                            ("F_C_W", F)):
                o.GetInputPort(name).FixValue(c, v)
            a, states[i] = search.decide(states[i], o.GetOutputPort("observations").Eval(c),
                                         TOUCH, REGION_III)
            commands[i].append(a)
            step.append(o.GetOutputPort("reward").Eval(c)[0])
        rewards.append(step)
    np.testing.assert_array_equal(commands[0], commands[1])
    np.testing.assert_array_equal(states[0], states[1])
    assert len({round(float(np.abs(a).sum()), 9) for a in commands[0]}) > 3   # it acted
    assert all(abs(a - b) > 1e-3 for a, b in rewards)   # and the truths differ


def test_in_the_task_diagram_the_search_reads_only_the_estimate_side():
    from diagrams.peg_force_search import searching
    from diagrams.peg_in_hole import MakePegInHole
    from tests.test_hard_residual import tight_friction_config
    task = MakePegInHole(searching(tight_friction_config()), force_search=True)
    sources = {}
    for (dst, dst_port), (src, src_port) in task.diagram.connection_map().items():
        if dst is task.search:
            sources[task.search.get_input_port(dst_port).get_name()] = (
                src.get_name(), src.get_output_port(src_port).get_name())
    assert sources == {"observations": ("observer", "observations"),
                       "a_n": ("nominal_policy", "a_n"), "region": ("nominal_policy", "region"),
                       "step_done": ("substepper", "step_done")}


def test_the_builder_observes_what_the_search_reads_and_needs_the_region_mixer():
    """A config that observes the thesis's 10-D (no wrench, no tilt) builds a search
    diagram that observes 10 + 6 (the wrench) + 2 (the tilt) and estimates the wrench;
    the caller's config is left as it was. The constant mixer is refused."""
    from diagrams.peg_in_hole import MakePegInHole
    from tests.test_hard_residual import tight_friction_config
    config = tight_friction_config()
    assert not (config.observation.wrench or config.observation.tilt)
    task = MakePegInHole(config, force_search=True)
    assert task.diagram.GetOutputPort("observations").size() == 10 + 6 + 2
    assert task.search.GetInputPort("observations").size() == 10 + 6 + 2
    assert task.diagram.HasSubsystemNamed("wrench_estimator")
    assert not (config.observation.wrench or config.observation.tilt)
    constant = dataclasses.replace(config, mixer=dataclasses.replace(config.mixer, mode="constant"))
    with pytest.raises(ValueError, match="region mixer"):
        MakePegInHole(constant, force_search=True)


def test_a_seeded_tight_episode_repeats_exactly():
    from diagrams.episode import TaskEpisode, run_episode
    from diagrams.peg_force_search import searching
    from diagrams.tasks import SCENARIOS, load_task_config
    config = searching(load_task_config("peg_in_hole", SCENARIOS / "peg_in_hole_tight.yaml"))
    # Started 10 mm above the hole: landing and probing within 8 steps.
    config = dataclasses.replace(config, horizon=8, initial_min=[0.0, 0.0, 0.14],
                                 initial_max=[0.0, 0.0, 0.14]).validate()
    episode = TaskEpisode("peg_in_hole", config, force_search=True)
    runs = []
    for _ in range(2):
        trace = []
        record = run_episode(episode, None, 200000, on_step=lambda e, o, a, info: trace.append(
            np.r_[o, info["a_l"], e.port("phase")[0]]))
        record.pop("wall_s")
        runs.append((record, np.array(trace)))
    assert runs[0][0] == runs[1][0]
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert {LANDING, MOVED, PRESSED} <= set(runs[0][1][:, -1])     # it searched


def test_insert_and_run_task_select_the_search_by_name(tmp_path, capsys):
    import json
    from apps import insert, run_task
    from diagrams.tasks import SCENARIOS
    tight = str(SCENARIOS / "peg_in_hole_tight.yaml")
    assert insert.main(["--scenario", tight, "--policy", "force_search", "--episodes", "1",
                        "--horizon", "2", "--json", str(tmp_path / "r.json")]) == 0
    summary = json.loads((tmp_path / "r.json").read_text())
    assert summary["policy"] == "force_search" and summary["records"][0]["steps"] == 2
    assert summary["observation"] == {"wrench": True, "tilt": True, "history": 1,
                                      "search": False}
    assert insert.main(["--policy", "force_search", "--mixer", "constant"]) == 2
    assert run_task.main(["screw", "--policy", "force_search"]) == 2
    assert "peg_in_hole policy" in capsys.readouterr().err
