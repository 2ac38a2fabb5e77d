"""Task parameters from the object's motion-capture channels: hand-built and synthesized demonstrations."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from classification.schema import CHANNELS, Demonstration
from classification.validation import validate
from classification.synthesize import SynthesisConfig, synthesize_demonstration, synthesize_with_truth
from classification.task_parameters import (
    Calibration, ExtractionConfig, ObjectPose, PegInHoleParameters, PickAndPlaceParameters, ScrewParameters,
    TaskParameterError, extract_peg_in_hole, extract_pick_and_place, extract_screw, extract_task_parameters,
    load_calibration, object_track, resting_segments, to_world)

RATE = 30.0
NOISE_POS = 0.0003  # m, the synthesizer's motion-capture noise
NOISE_YAW = math.radians(0.1)
OBJ = CHANNELS.index("obj_x")


def _minjerk(tau):
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau * tau)


def _track(keys):
    """Piecewise minimum-jerk object track through ``keys`` = [(duration s, xyz, yaw rad), ...].

    The first key is the start (its duration: how long the object rests there); a key whose
    position and yaw equal the previous one is a pause. Returns t (s), p (n, 3) m, yaw (n,) rad.
    """
    times = np.cumsum([k[0] for k in keys])
    t = np.arange(0.0, times[-1] + 1e-9, 1 / RATE)
    p = np.empty((len(t), 3))
    yaw = np.empty(len(t))
    for i, ti in enumerate(t):
        j = min(int(np.searchsorted(times, ti, side="left")), len(keys) - 1)
        if j == 0:
            p[i], yaw[i] = keys[0][1], keys[0][2]
            continue
        s = _minjerk((ti - times[j - 1]) / (times[j] - times[j - 1]))
        p[i] = (1 - s) * np.asarray(keys[j - 1][1]) + s * np.asarray(keys[j][1])
        yaw[i] = (1 - s) * keys[j - 1][2] + s * keys[j][2]
    return t, p, yaw


def _demo(t, p, yaw, seed=0, noise=True, validated=True):
    """A demonstration whose object follows (p, yaw) with the synthesizer's noise; the hand at rest."""
    rng = np.random.default_rng(seed)
    rot = Rotation.from_euler("z", np.asarray(yaw)[:, None])
    if noise:  # as the synthesizer: position noise, orientation noise about all three axes
        p = p + rng.normal(0, NOISE_POS, p.shape)
        rot = Rotation.from_rotvec(rng.normal(0, NOISE_YAW, (len(t), 3))) * rot
    values = np.zeros((len(t), len(CHANNELS)))
    values[:, :27] = 0.1
    values[:, OBJ:OBJ + 3] = p
    values[:, OBJ + 3:OBJ + 7] = rot.as_quat(scalar_first=True)
    if validated:
        return validate(t, values)
    return Demonstration(t=t, values=values)


START = ([0.10, -0.05, 0.03], math.radians(40))
END = ([-0.12, 0.08, 0.055], math.radians(-150))
MID_AIR = ([0.0, 0.02, 0.12], math.radians(100))


def _pick_and_place_keys():
    """Rest 1.5 s at START, lift, a 0.8 s pause mid-air, set down at END, rest 1.2 s."""
    up = ([START[0][0], START[0][1], 0.10], START[1])
    return [(1.5, *START), (0.8, *up), (1.2, *MID_AIR), (0.8, *MID_AIR), (1.5, *END), (1.2, *END)]


def _assert_pose(pose, xyz, yaw, pos_tol=0.001, yaw_tol=math.radians(0.5)):
    np.testing.assert_allclose(pose.position, xyz, atol=pos_tol)
    assert abs(math.remainder(pose.yaw - yaw, 2 * math.pi)) < yaw_tol


# ---------------------------------------------------------------------------------------
# hand-built trajectories


def test_pick_and_place_poses_within_the_noise_and_a_pause_midway_is_ignored():
    t, p, yaw = _track(_pick_and_place_keys())
    params = extract_pick_and_place(_demo(t, p, yaw))
    # medians of >= 30 samples: within a few noise sigmas of the true poses
    _assert_pose(params.pick, *START, pos_tol=3 * NOISE_POS)
    _assert_pose(params.place, *END, pos_tol=3 * NOISE_POS)
    assert params.pick.frame == params.place.frame == "table"
    segments = resting_segments(object_track(_demo(t, p, yaw)))
    assert len(segments) == 3  # start, the pause mid-air, end


def test_a_dropout_at_the_end_after_the_object_came_to_rest():
    t, p, yaw = _track(_pick_and_place_keys())
    held = _demo(t, p, yaw)
    held.values[-12:, OBJ:] = held.values[-13, OBJ:]  # the tracker lost it: the recorder holds the last pose
    lost = _demo(t, p, yaw, validated=False)
    lost.values[-12:, OBJ:] = np.nan
    for d in (held, lost):
        params = extract_pick_and_place(d)
        _assert_pose(params.place, *END, pos_tol=3 * NOISE_POS)
    track = object_track(held)
    assert track.index[-1] == len(t) - 13  # the held samples are not data


def test_a_dropout_while_the_object_still_moves_is_an_error_not_a_stale_pose():
    keys = _pick_and_place_keys()
    keys[0], keys[-1] = (3.0, *START), (0.8, *END)
    t, p, yaw = _track(keys)
    cut = int(np.searchsorted(t, t[-1] - 0.8 - 0.5))  # lost 0.5 s before the object lands (16 % of the frames)
    d = _demo(t, p, yaw)
    d.values[cut:, OBJ:] = d.values[cut - 1, OBJ:]
    with pytest.raises(TaskParameterError, match="last seen moving"):
        extract_pick_and_place(d)
    # taking held values as data would have reported the stale mid-descent pose as the place pose
    stale = extract_pick_and_place(d, ExtractionConfig(held_repeats="data")).place
    assert np.linalg.norm(stale.position - END[0]) > 0.01


def test_a_recording_that_starts_while_the_object_moves_has_no_pick_pose():
    t, p, yaw = _track(_pick_and_place_keys())
    late = t >= 2.0  # the lift ends at 2.3 s
    d = _demo(t[late] - t[late][0], p[late], yaw[late])
    with pytest.raises(TaskParameterError, match="first seen moving"):
        extract_pick_and_place(d)


def test_peg_in_hole_hole_is_the_bottom_of_the_slow_descent_with_a_jam():
    hole = [0.05, 0.06, 0.02]
    above = [0.05, 0.06, 0.06]
    halfway = [0.05, 0.06, 0.04]
    keys = [(1.0, *START), (2.0, above, 0.3), (0.5, above, 0.3), (1.5, halfway, 0.3), (0.4, halfway, 0.3),
            (1.5, hole, 0.3), (1.0, hole, 0.3)]  # hover, descend 2 cm at ~1.3 cm/s, jam, descend, rest
    params = extract_peg_in_hole(_demo(*_track(keys), seed=3))
    _assert_pose(params.hole, hole, 0.3, pos_tol=3 * NOISE_POS)
    _assert_pose(params.pick, *START, pos_tol=3 * NOISE_POS)


def _screw_keys(twists, axis=(0.02, -0.03), z0=0.06, pitch=0.003):
    """Transport (yaw +30 deg on the way), then twists about the axis, each followed by a 0.5 s rest."""
    keys = [(1.0, *START), (2.0, [*axis, z0], START[1] + math.radians(30))]
    yaw, z = keys[-1][2], z0
    for tw in twists:
        z -= pitch * abs(tw) / (2 * math.pi)
        yaw += tw
        keys += [(0.8, [*axis, z], yaw), (0.5, [*axis, z], yaw)]
    keys.append((0.8, [*axis, z], yaw))
    return keys


def test_screw_turns_are_counted_and_the_transport_yaw_is_not():
    twists = [math.radians(-90)] * 4 + [math.radians(-100)]
    params = extract_screw(_demo(*_track(_screw_keys(twists)), seed=4))
    expected = sum(twists) / (2 * math.pi)  # -1.278 turns, clockwise seen from above
    assert params.turns == pytest.approx(expected, abs=0.003)
    np.testing.assert_allclose(params.axis_xy, [0.02, -0.03], atol=3 * NOISE_POS)
    _assert_pose(params.pick, *START, pos_tol=3 * NOISE_POS)


def test_screw_turns_when_a_dropout_hides_the_arrival_and_the_first_twist_starting():
    twists = [math.radians(-90)] * 3
    t, p, yaw = _track(_screw_keys(twists))  # the transport ends at 3.0 s and the first twist begins
    d = _demo(t, p, yaw, seed=6)
    # lost from 7 mm off the axis (2.6 deg of the transport's turn still to come) to a third into the twist
    lost = np.flatnonzero((t > 2.55) & (t < 3.3))
    d.values[lost, OBJ:] = d.values[lost[0] - 1, OBJ:]  # held
    # the twist's unseen start is counted; the transport's unseen 2.6 deg (0.007 turns) is the error left
    assert extract_screw(d).turns == pytest.approx(-0.75, abs=0.01)


def test_screw_turns_across_a_gap_longer_than_half_a_turn():
    # one steady twist of -2 turns over 4 s (-180 deg/s); 1.2 s of dropout inside it: -216 deg unseen
    axis = [0.0, 0.0, 0.05]
    t = np.arange(0.0, 6.0 + 1e-9, 1 / RATE)
    yaw = np.clip(t - 1.0, 0.0, 4.0) * -math.pi
    p = np.tile(axis, (len(t), 1))
    d = _demo(t, p, yaw, seed=5, validated=False)
    gap = (t > 2.0) & (t < 3.2)
    d.values[gap, OBJ:] = np.nan
    assert extract_screw(d).turns == pytest.approx(-2.0, abs=0.003)
    # the trap is real: plain unwrapping of the valid samples loses a turn
    q = d.values[~gap, OBJ + 3:OBJ + 7]
    naive = np.unwrap(2 * np.arctan2(q[:, 3], q[:, 0]))
    assert (naive[-1] - naive[0]) / (2 * math.pi) == pytest.approx(-1.0, abs=0.01)


def test_noise_free_data_keeps_its_repeats():
    t, p, yaw = _track(_pick_and_place_keys())
    d = _demo(t, p, yaw, noise=False)  # every rest is an exact repeat; so are x and y while lifting
    params = extract_pick_and_place(d)
    _assert_pose(params.pick, *START, pos_tol=1e-9, yaw_tol=1e-9)
    _assert_pose(params.place, *END, pos_tol=1e-9, yaw_tol=1e-9)
    assert len(object_track(d).t) == len(t)
    assert len(object_track(d, ExtractionConfig(held_repeats="dropouts")).t) < 0.8 * len(t)
    noisy = _demo(t, p, yaw)
    noisy.values[-12:, OBJ:] = noisy.values[-13, OBJ:]
    assert len(object_track(noisy).t) == len(t) - 12  # with noise, the same repeats are dropouts


def test_an_object_that_never_rests_is_an_error():
    t = np.arange(0.0, 3.0, 1 / RATE)
    p = np.stack([0.05 * t, np.zeros_like(t), np.full_like(t, 0.03)], axis=1)  # 5 cm/s throughout
    with pytest.raises(TaskParameterError, match="never at rest"):
        extract_pick_and_place(_demo(t, p, np.zeros_like(t)))


def test_dispatch_by_label():
    t, p, yaw = _track(_pick_and_place_keys())
    d = _demo(t, p, yaw)
    assert isinstance(extract_task_parameters(d, "pick_and_place"), PickAndPlaceParameters)
    assert isinstance(extract_task_parameters(d, "peg_in_hole"), PegInHoleParameters)
    with pytest.raises(ValueError, match="unknown task"):
        extract_task_parameters(d, "weld")


# ---------------------------------------------------------------------------------------
# calibration


def test_calibration_from_yaml_and_to_world_by_hand(tmp_path):
    f = tmp_path / "scenario.yaml"
    f.write_text("calibration:\n  xyz: [0.5, -0.2, 0.1]\n  rpy: [0.0, 0.0, 1.5707963267948966]\n")
    cal = load_calibration(f, child_name="calibration")
    assert cal.xyz == [0.5, -0.2, 0.1]
    params = PickAndPlaceParameters(pick=ObjectPose([0.1, 0.0, 0.02], 0.25), place=ObjectPose([0.0, 0.3, 0.0], 3.0))
    w = to_world(params, cal)
    # R_WT = Rz(90 deg): (x, y, z) -> (-y, x, z); then + p_WT
    _assert_pose(w.pick, [0.5, -0.1, 0.12], 0.25 + math.pi / 2, pos_tol=1e-12, yaw_tol=1e-12)
    _assert_pose(w.place, [0.2, -0.2, 0.1], 3.0 + math.pi / 2, pos_tol=1e-12, yaw_tol=1e-12)
    assert w.pick.frame == "world" and params.pick.frame == "table"  # the input is not changed
    with pytest.raises(ValueError, match="table frame"):
        to_world(w, cal)


def test_calibration_rotation_is_drakes_roll_pitch_yaw():
    from pydrake.math import RollPitchYaw

    rpy = [0.3, -0.2, 1.1]
    np.testing.assert_allclose(Calibration(xyz=[0, 0, 0], rpy=rpy).rotation(),
                               RollPitchYaw(rpy).ToRotationMatrix().matrix(), atol=1e-12)


def test_screw_in_a_world_upside_down_keeps_turns_about_the_flipped_axis():
    params = ScrewParameters(pick=ObjectPose([0, 0, 0], 0), end=ObjectPose([0.1, 0.2, 0.03], 0), turns=-1.5)
    w = to_world(params, Calibration(xyz=[0, 0, 1.0], rpy=[math.pi, 0, 0]))
    np.testing.assert_allclose(w.axis_direction, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(w.axis_xy, [0.1, -0.2], atol=1e-12)
    assert w.turns == -1.5


def test_bad_calibration_is_refused():
    with pytest.raises(ValueError, match="3 finite"):
        load_calibration(data="xyz: [0, 0]\nrpy: [0, 0, 0]\n")


# ---------------------------------------------------------------------------------------
# synthesized demonstrations against the synthesizer's truth


SEEDS = range(8)
POS_TOL = 0.001  # m
YAW_TOL = math.radians(0.5)
TURNS_TOL = 0.005  # turns (1.8 degrees)


@pytest.mark.parametrize("dropouts", [0.0, 2.0])
@pytest.mark.parametrize("task", ["pick_and_place", "peg_in_hole", "screw"])
def test_synthesized_demonstrations_within_tolerance_of_the_truth(task, dropouts):
    cfg = SynthesisConfig(mocap_dropout_rate=dropouts)
    for i in SEEDS:
        demo, truth = synthesize_with_truth(task, np.random.SeedSequence([777, i]), cfg)
        demo = validate(demo.t, demo.values)  # as a reader returns it
        got = extract_task_parameters(demo, task)
        assert type(got) is type(truth)
        _assert_pose(got.pick, truth.pick.position, truth.pick.yaw, POS_TOL, YAW_TOL)
        if task == "pick_and_place":
            assert np.linalg.norm(truth.place.position[:2] - truth.pick.position[:2]) > 0.05  # it did move
            _assert_pose(got.place, truth.place.position, truth.place.yaw, POS_TOL, YAW_TOL)
        elif task == "peg_in_hole":
            _assert_pose(got.hole, truth.hole.position, truth.hole.yaw, POS_TOL, YAW_TOL)
        else:
            assert truth.turns <= -0.5  # at least 3 twists of 60 degrees, clockwise
            assert got.turns == pytest.approx(truth.turns, abs=TURNS_TOL)
            np.testing.assert_allclose(got.axis_xy, truth.axis_xy, atol=POS_TOL)


def test_truth_comes_with_the_same_demonstration():
    for task in ("pick_and_place", "screw"):
        a = synthesize_demonstration(task, 11)
        b, _ = synthesize_with_truth(task, 11)
        np.testing.assert_array_equal(a.values, b.values)
        np.testing.assert_array_equal(a.t, b.t)


def test_mocap_dropouts_are_held_values_and_off_by_default():
    def repeats(d):
        obj = d.values[:, OBJ:]
        return int((obj[1:] == obj[:-1]).all(axis=1).sum())

    assert repeats(synthesize_demonstration("screw", 12)) == 0
    held = synthesize_demonstration("screw", 12, SynthesisConfig(mocap_dropout_rate=3.0))
    assert repeats(held) >= 2
    same_hand = synthesize_demonstration("screw", 12)
    np.testing.assert_array_equal(held.values[:, :OBJ], same_hand.values[:, :OBJ])  # drawn after everything else


def test_bench_app_smoke(tmp_path):
    import json

    from apps import bench_task_parameters
    from apps.common import run_main

    out = tmp_path / "tp.json"
    assert run_main(bench_task_parameters.main, ["--n", "2", "--mocap-dropout-rate", "1", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["tasks"]["screw"]["errors"]["turns"]["max"] < TURNS_TOL
    assert run_main(bench_task_parameters.main, ["--n", "0"]) == 2
