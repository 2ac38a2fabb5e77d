"""The screw task through the registry: a seeded episode seats the nut by
turning it through contact, deterministically, within joint 7's range."""

import dataclasses

import numpy as np
import pytest

from arm_monitor import track_peak_arm_speed
from diagrams.episode import TaskEpisode, run_episode
from diagrams.screw import ScrewConfig
from diagrams.scenario import WeldGrasp
from models.scenes.nut_bolt import GetNutAngle, NutBoltScene
from systems.screw.screw_policy import TURN

Q7_LIMIT = 2.8973       # panda_joint7 (rad)


def _config():
    c = ScrewConfig()
    # One turn of thread: the nut starts within a turn of its seat (fast).
    scenario = dataclasses.replace(c.scenario, scene=NutBoltScene(thread_turns=1.0))
    return dataclasses.replace(c, scenario=scenario, pose_error=0.002, yaw_error=0.1745)


@pytest.fixture(scope="module")
def runs():
    episode = TaskEpisode("screw", _config())
    peak_speed = track_peak_arm_speed(episode)
    arm_speed = episode.simulator.get_monitor()
    plant = episode.task.stack.station.plant
    ticks = []         # (time s, the policy's phase, the nut's true joint angle rad)

    def monitor(root_context):
        ticks.append((root_context.get_time(), episode.port("phase")[0],
                      GetNutAngle(plant, plant.GetMyContextFromRoot(root_context))))
        return arm_speed(root_context)
    episode.simulator.set_monitor(monitor)
    q7, gaps = [], []

    def on_step(e, o, a, i):
        q7.append(e.port("panda_state")[6])
        # At the end of each step: how far the goal is ahead of the measured hand pose.
        sub, ctrl = e.task.stack.substepper, e.task.stack.controller
        X_goal = sub.GetOutputPort("X_WC_goal").Eval(sub.GetMyContextFromRoot(e.context))
        X = ctrl.GetOutputPort("X_WC").Eval(ctrl.GetMyContextFromRoot(e.context))
        gaps.append((X_goal.rotation().multiply(X.rotation().inverse()).ToAngleAxis().angle(),
                     np.linalg.norm(X_goal.translation() - X.translation())))
    first = run_episode(episode, None, 3, on_step=on_step)
    speeds, seat = peak_speed.copy(), np.array(ticks)
    second = run_episode(episode, None, 3)
    return first, second, np.array(q7), np.array(gaps), speeds, seat


def test_a_seeded_episode_seats_the_nut(runs):
    r = runs[0]
    assert r["success"] and abs(r["final_angle_rad"]) < 0.02
    assert r["turns"] == pytest.approx(r["start_turns_above_seat"], abs=0.01)
    # Seated: the nut's bottom face rests on the washer's top face (the scene's geometry;
    # the pitch x turns relation itself is the ScrewJoint's, not checked here).
    seat = NutBoltScene(thread_turns=1.0).washer_thickness
    assert r["start_height_m"] - r["advance_m"] == pytest.approx(seat, abs=1e-4)


def test_joint7_stays_within_its_limits(runs):
    q7 = runs[2]
    assert np.all(np.abs(q7) < Q7_LIMIT - 0.05), (q7.min(), q7.max())


def test_joint_speeds_stay_within_the_datasheet(runs):
    # Franka's datasheet: 2.175 rad/s for joints 1-4, 2.61 rad/s for 5-7. The
    # fast turns (2.33 rad/s set-point) must not whip joint 7 past its limit
    # where the nut meets its seat (3.2-3.5 rad/s before the seat zone).
    limits = np.array([2.175] * 4 + [2.61] * 3)
    assert np.all(runs[4] <= limits), runs[4] / limits
    assert runs[4][6] > 1.5          # and the wrist did turn fast (the monitor saw it)


def test_a_seeded_episode_repeats_exactly(runs):
    a, b = (dict(r) for r in runs[:2])
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b


def test_a_weld_to_the_jointed_nut_is_refused():
    config = _config()
    bad = dataclasses.replace(config, scenario=dataclasses.replace(config.scenario,
                                                                   grasp=WeldGrasp()))
    with pytest.raises(ValueError, match="FingerGrasp"):
        bad.validate()


def test_a_seat_torque_the_running_thread_reaches_is_refused():
    # The scene's running torque is 0.3 N m: a detector at or below it would
    # read the running thread as the seat.
    config = _config()
    for value in (0.3, 0.2):
        bad = dataclasses.replace(config, policy=dataclasses.replace(config.policy,
                                                                     seat_torque=value))
        with pytest.raises(ValueError, match="seat_torque"):
            bad.validate()
    dataclasses.replace(config, policy=dataclasses.replace(config.policy,
                                                           seat_torque=None)).validate()


def test_each_step_starts_from_the_measured_pose(runs):
    # The policy's actions are displacements from the measured pose: a step
    # continued from the last goal would add the hand's lag to it while the nut
    # resists (docs/screw.md: the yaw goal ran 1.5 rad ahead at the seat). So at the
    # end of every step the goal is at most one clipped step ahead of the hand
    # (0.02 rad, 1 mm of drift during the step allowed), also at the seat.
    from diagrams.tasks import load_task_config
    s = _config().scenario.substepper
    gaps = runs[3]
    assert len(gaps) == runs[0]["steps"]
    assert gaps[:, 0].max() <= s.max_rotation + 0.02, gaps[:, 0].max()
    assert gaps[:, 1].max() <= s.max_translation + 0.001, gaps[:, 1].max()
    # The clip (150 degrees, 0.4 m since the cycle-time change) no longer bounds
    # the windup, so pin the position gap too: steps started from the measured
    # pose leave the goal at most 3.2 mm ahead on this seed, where steps
    # continued from the last goal (continue_threshold 1 m) left it 14.4 mm ahead.
    assert gaps[:, 1].max() <= 0.005, gaps[:, 1].max()
    assert ScrewConfig().scenario.substepper.continue_threshold == 0.0
    assert load_task_config("screw").scenario.substepper.continue_threshold == 0.0


def test_the_pads_land_on_the_flats_softly():
    # The first grasp, aimed at two flats (no estimate error): with the touch
    # (ScrewTuning.touch_time) each pad stops on its flat, 15 mm from the axis
    # (30 mm across flats / 2) less the contact's give under the ~30 N squeeze
    # (4 points a pad, 1e5 and 1e6 N/m in series: 0.08 mm), and lands slowly:
    # the fingers' PD (k 2000 N/m, d 10 N s/m, 15 g: omega = 365 rad/s, zeta
    # 0.91) approaching the touch target 14.75 mm from rest moves at most
    # omega x (distance left) per second, 0.27 mm a tick at 0.75 mm from it
    # (q = 15.5 mm). Commanded to 0 at once the pads struck at 3.3 mm a tick,
    # and on seed 0 of the shipped scene stopped 2.9 mm inside the flat's box.
    from systems.screw.screw_policy import TURN
    config = dataclasses.replace(_config(), pose_error=0.0, yaw_error=0.0)
    episode = TaskEpisode("screw", config)
    station, policy = episode.task.stack.station, episode.task.policy
    trace = []

    def monitor(root):
        q = station.plant.GetPositions(station.plant.GetMyContextFromRoot(root), station.panda)
        trace.append((policy.phase(policy.GetMyContextFromRoot(root)), q[7], q[8]))
    episode.simulator.set_monitor(monitor)
    episode.reset(3)
    pc = policy.GetMyContextFromRoot(episode.context)
    while policy.phase(pc) != TURN:
        episode.step()
        assert episode.steps < 30
    phase, left, right = (np.array(v) for v in zip(*trace))
    from systems.screw.screw_policy import CLOSE
    close = np.flatnonzero(phase == CLOSE)
    for q in (left[close[0]:close[-1] + 2], right[close[0]:close[-1] + 2]):
        assert q.min() > 0.0146, q.min()                     # on the flat, not inside it
        assert abs(q[-1] - 0.015) < 0.0003, q[-1]
        near = q[:-1] < 0.0155
        assert np.all(q[:-1][near] - q[1:][near] < 0.0003), (q[:-1] - q[1:])[near].max()


def test_the_turn_ends_where_the_nut_seats(runs):
    # The seat detector (issue 23): the last turn ends within 20 ms of the
    # nut reaching its seat (its true joint angle within 1 mrad of 0, from the
    # plant), not while the pads grind on over the seated nut (2.3 s on, in seed
    # 0 of the shipped scenario, before the detector); the nut is then seated
    # within the task's 0.02 rad.
    t, phase, angle = runs[5].T
    seated = np.flatnonzero(angle <= 1e-3)[0]
    turning = np.flatnonzero(phase == TURN)
    assert turning[0] < seated, "the nut seated before any turn"
    last_turn_end = t[turning[-1]]
    # (The stop pushes back a few ticks early: the joint limit is a compliant constraint.)
    assert abs(last_turn_end - t[seated]) <= 0.020, (t[seated], last_turn_end)
    assert abs(angle[turning[-1]]) < 0.02
