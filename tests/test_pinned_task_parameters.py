"""classification/task_parameters.py where mutation testing found it unchecked
(docs/testing.md, "Mutation testing"): the yaw at the arrival at the screw's axis (its
sample window, gaps before and after the arrival), the arrival itself, quaternions of
any norm, the samples that are dropped, the dispatch's config and message, the table
frame's refusals and the yaw on a tilted table. Hand-made tracks at 30 Hz; every
expectation worked out by hand."""

import math

import numpy as np
import pytest

from classification.schema import CHANNELS, Demonstration
from classification.task_parameters import (
    _unwrap_with_gaps, _valid_samples, resting_segments, _wrap,
    ExtractionConfig, ObjectPose, ObjectTrack, PickAndPlaceParameters, TableFrame, TaskParameterError,
    _arrival_at_axis, _yaw_at_arrival, _yaw_of_quaternions, extract_task_parameters, load_table_frame,
    object_track, to_world)

DT = 1 / 30
CONFIG = ExtractionConfig()                  # min_rest_samples 5, rest_yaw 2 deg (0.0349 rad)


def _track(t, yaw, position=None):
    n = len(t)
    p = np.zeros((n, 3)) if position is None else np.asarray(position, float)
    return ObjectTrack(t=np.asarray(t, float), position=p, yaw=np.asarray(yaw, float), index=np.arange(n))


# -- the yaw when the object reached the axis ------------------------------------------

def test_the_yaw_at_arrival_is_the_median_of_the_first_five_samples_or_up_to_the_rest():
    yaw = np.zeros(40)
    yaw[10:16] = [0.0, 0.01, 0.02, 0.03, 0.04, 5.0]        # the sixth sample is not in the window
    track = _track(np.arange(40) * DT, yaw)
    assert _yaw_at_arrival(track, 10, 30, CONFIG) == pytest.approx(0.02, abs=1e-15)
    # The end rest begins 4 samples after the arrival: only those 4 count.
    assert _yaw_at_arrival(track, 10, 14, CONFIG) == pytest.approx(0.015, abs=1e-15)


def test_a_gap_right_after_the_arrival_leaves_the_arrival_sample_alone():
    t = np.arange(40) * DT
    t[11:] += 2 * DT                                          # 3 frame intervals after sample 10
    yaw = np.zeros(40)
    yaw[10:16] = [0.0, 0.01, 0.015, 0.02, 0.025, 0.03]       # within rest_yaw: not turning
    assert _yaw_at_arrival(_track(t, yaw), 10, 30, CONFIG) == 0.0
    # A gap two samples on: the two before it.
    t = np.arange(40) * DT
    t[12:] += 2 * DT
    assert _yaw_at_arrival(_track(t, yaw), 10, 30, CONFIG) == pytest.approx(0.005, abs=1e-15)


def test_turning_right_after_a_gap_before_the_arrival_takes_the_last_yaw_before_the_gap():
    """One frame lost (2 frame intervals, more than 1.5) before sample 10, and the object
    already turning after it (0.4 rad over the window): the twist began unseen, so the
    yaw before the gap, sample 9's, is the start."""
    t = np.arange(40) * DT
    t[10:] += DT
    yaw = np.zeros(40)
    yaw[8:15] = [-0.05, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert _yaw_at_arrival(_track(t, yaw), 10, 30, CONFIG) == 0.0
    # The same with the arrival at sample 1, sample 0 before the gap.
    t = np.arange(40) * DT
    t[1:] += DT
    yaw = np.zeros(40)
    yaw[0:6] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert _yaw_at_arrival(_track(t, yaw), 1, 30, CONFIG) == 0.0


def test_turning_without_a_gap_is_the_median_of_the_window():
    yaw = np.zeros(40)
    yaw[9:15] = [-0.05, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert _yaw_at_arrival(_track(np.arange(40) * DT, yaw), 10, 30, CONFIG) == pytest.approx(0.3, abs=1e-15)


def test_the_arrival_is_after_the_last_sample_off_the_axis_before_the_end_rest():
    """Samples 0..9 20 mm off the axis, then on it; the end rest is samples 10..19.
    Samples off the axis inside the end rest (11 and 15) do not count."""
    p = np.zeros((20, 3))
    p[:10, 0] = 0.02
    p[[11, 15], 0] = 0.02
    track = _track(np.arange(20) * DT, np.zeros(20), p)
    assert _arrival_at_axis(track, np.zeros(2), (10, 20), 0.005) == 10
    p[:10, 0] = 0.0
    p[3, 0] = 0.02
    assert _arrival_at_axis(_track(np.arange(20) * DT, np.zeros(20), p), np.zeros(2), (10, 20), 0.005) == 4
    p[3, 0] = 0.0                                             # never off the axis: from the start
    assert _arrival_at_axis(_track(np.arange(20) * DT, np.zeros(20), p), np.zeros(2), (10, 20), 0.005) == 0


# -- samples -----------------------------------------------------------------------------

def test_the_yaw_of_a_quaternion_of_any_norm():
    a = 0.7
    q = np.array([[math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]])
    for scale in (1.0, 2.0, 0.3):
        assert _yaw_of_quaternions(scale * q)[0] == pytest.approx(a, abs=1e-12)


def _still_demo(n=30, quaternion=(1.0, 0.0, 0.0, 0.0)):
    """An object at rest at the origin of T with the given orientation, no noise."""
    obj = CHANNELS.index("obj_x")
    values = np.zeros((n, len(CHANNELS)))
    values[:, obj + 3:obj + 7] = quaternion
    return Demonstration(t=np.arange(n) * DT, values=values)


def test_the_identity_orientation_is_a_valid_sample_and_a_zero_quaternion_is_not():
    """(1, 0, 0, 0) has x = y = z = 0: it is the identity, a measurement; the all-zero
    quaternion is no orientation at all and is dropped."""
    d = _still_demo()
    keep = ExtractionConfig(held_repeats="data")
    assert len(object_track(d, keep).t) == 30
    obj = CHANNELS.index("obj_x")
    d.values[7, obj + 3:obj + 7] = 0.0
    track = object_track(d, keep)
    assert 7 not in track.index and len(track.t) == 29


# -- dispatch ------------------------------------------------------------------------------

def test_the_dispatch_passes_its_config_and_names_the_tasks():
    d = _still_demo(60)                                       # 2 s at rest
    assert isinstance(extract_task_parameters(d, "pick_and_place"), PickAndPlaceParameters)
    with pytest.raises(TaskParameterError, match="never at rest for 5.0 s"):
        extract_task_parameters(d, "pick_and_place", ExtractionConfig(min_rest_duration=5.0))
    with pytest.raises(ValueError, match=r"^unknown task 'weld'; choose from pick_and_place, peg_in_hole, screw$"):
        extract_task_parameters(d, "weld")


# -- the table frame -----------------------------------------------------------------------

@pytest.mark.parametrize("data", ["xyz: [0, 0, 0]\nrpy: [0, 0]\n", "xyz: [0, 0, 0]\nrpy: [0, .nan, 0]\n",
                                  "xyz: [0, .inf, 0]\nrpy: [0, 0, 0]\n"])
def test_a_table_frame_needs_three_finite_rpy_and_xyz(data):
    with pytest.raises(ValueError, match="3 finite xyz"):
        load_table_frame(data=data)


def test_the_yaw_on_a_tilted_table_is_the_heading_of_the_objects_x_axis():
    """T pitched by 0.3 rad about y: an object at yaw pi/2 in T has its x axis along
    T's y, which the pitch leaves along W's y: yaw pi/2 in W."""
    params = PickAndPlaceParameters(pick=ObjectPose([0, 0, 0], math.pi / 2), place=ObjectPose([0, 0, 0], 0.0))
    w = to_world(params, TableFrame(xyz=[0, 0, 0], rpy=[0.0, 0.3, 0.0]))
    assert w.pick.yaw == pytest.approx(math.pi / 2, abs=1e-12)
    assert w.place.yaw == pytest.approx(0.0, abs=1e-12)       # x_T -> (cos 0.3, 0, -sin 0.3)


# -- poses and angles ------------------------------------------------------------------------

def test_an_object_pose_is_a_float_3_vector_and_a_yaw_in_minus_pi_to_pi():
    pose = ObjectPose([[1, 2, 3]], 1.5 * math.pi)
    assert pose.position.shape == (3,) and pose.position.dtype == np.float64
    np.testing.assert_array_equal(pose.position, [1.0, 2.0, 3.0])
    assert pose.yaw == pytest.approx(-0.5 * math.pi, abs=1e-12)
    assert _wrap(-math.pi) == pytest.approx(math.pi, abs=1e-12)          # (-pi, pi]: pi stays
    assert _wrap(2.5 * math.pi) == pytest.approx(0.5 * math.pi, abs=1e-12)
    assert _wrap(-3.5 * math.pi) == pytest.approx(0.5 * math.pi, abs=1e-12)


# -- unwrapping -------------------------------------------------------------------------------

def _wrapped(yaw):
    return np.angle(np.exp(1j * np.asarray(yaw)))


def test_unwrapping_keeps_the_first_sample_and_unwraps_the_second():
    yaw = np.array([-3.0] * 9 + [-3.0 - 0.3])                 # a last step of -0.3 rad across -pi
    np.testing.assert_allclose(_unwrap_with_gaps(np.arange(10) * DT, _wrapped(yaw), DT), yaw, atol=1e-12)
    yaw = np.array([3.0, 3.3, 3.3, 3.3])                      # across +pi at the second sample
    np.testing.assert_allclose(_unwrap_with_gaps(np.arange(4) * DT, _wrapped(yaw), DT), yaw, atol=1e-12)


def test_without_a_gap_each_sample_is_nearest_the_one_before():
    """+3 rad a frame for 6 frames, then -0.5: without a gap the nearest multiple to the
    previous sample is the truth (-0.5, not +5.78, which an extrapolation would pick)."""
    yaw = np.concatenate([np.zeros(10), 3.0 * np.arange(1, 7), [17.5, 17.5]])
    t = np.arange(len(yaw)) * DT
    np.testing.assert_allclose(_unwrap_with_gaps(t, _wrapped(yaw), DT), yaw, atol=1e-9)


@pytest.mark.parametrize("lost", [2, 9])
def test_across_a_lost_frame_the_rate_before_it_is_extrapolated(lost):
    """2 rad a frame; frame ``lost`` missing: the step across it is 4 rad (> pi), which
    only the extrapolated rate recovers (also right after the first two samples)."""
    yaw_all = 2.0 * np.arange(16)
    keep = np.arange(16) != lost
    t = (np.arange(16) * DT)[keep]
    np.testing.assert_allclose(_unwrap_with_gaps(t, _wrapped(yaw_all[keep]), DT), yaw_all[keep], atol=1e-9)


# -- valid samples, resting segments ----------------------------------------------------------

def test_an_unknown_held_repeats_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match=r"^held_repeats must be 'auto', 'dropouts' or 'data', not 'x'$"):
        _valid_samples(_still_demo().values, ExtractionConfig(held_repeats="x"))


def test_a_track_with_exactly_half_its_frames_repeated_is_noisy():
    """'auto': noise-free only when MORE than half of the frames repeat a channel; at
    exactly half (5 of 10) the exact repeats are dropouts."""
    rng = np.random.default_rng(0)
    d = _still_demo(10)
    obj = CHANNELS.index("obj_x")
    d.values[:, obj:obj + 7] += rng.normal(0, 1e-4, (10, 7))
    for i in (2, 4, 6, 8, 9):
        d.values[i, obj:obj + 7] = d.values[i - 1, obj:obj + 7]
    assert list(_valid_samples(d.values, ExtractionConfig())) == [True, True, False, True, False,
                                                                  True, False, True, False, False]


def test_two_valid_samples_make_a_track_one_does_not():
    d = _still_demo(2)
    obj = CHANNELS.index("obj_x")
    d.values[1, obj] = 0.001
    assert len(object_track(d).t) == 2
    d.values[1, obj:] = np.nan
    with pytest.raises(TaskParameterError, match=r"^demonstration: fewer than 2 valid motion-capture samples$"):
        object_track(d)


def test_a_rest_is_judged_over_the_whole_window():
    """Creeping at 9.5 mm/s: over the 0.5 s window (7 samples each side at 30 Hz,
    0.233 s) the ends are 2.2 mm from the median, beyond the 2 mm rest radius: never at
    rest (over a 1/3-shorter window it would be)."""
    t = np.arange(90) * DT
    p = np.zeros((90, 3))
    p[:, 0] = 0.0095 * t
    assert resting_segments(_track(t, np.zeros(90), p)) == []


@pytest.mark.parametrize("rate, rests", [(6.0, True), (2.0, False)])
def test_a_window_needs_three_samples(rate, rests):
    """Still, sampled at 6 Hz: each 0.5 s window but the two at the ends (2 samples)
    holds 3 samples, a rest; at 2 Hz a window holds one."""
    t = np.arange(0, 3.0, 1 / rate)
    segments = resting_segments(_track(t, np.zeros(len(t))))
    assert (segments == [(1, len(t) - 1)]) if rests else (segments == [])


def test_a_gap_longer_than_max_gap_splits_a_rest_and_one_of_max_gap_does_not():
    t = np.arange(180) * DT                                   # still for 6 s
    long_gap = np.concatenate([t[:60], t[60:] + 1.5])         # 2 s, a 1.5 s gap, 4 s
    assert resting_segments(_track(long_gap, np.zeros(180))) == [(0, 60), (60, 180)]
    exact = np.concatenate([t[:61], t[90:]])                  # from 2.0 s to 3.0 s: exactly 1.0 s
    assert exact[61] - exact[60] == 1.0
    assert resting_segments(_track(exact, np.zeros(len(exact)))) == [(0, len(exact))]


def test_a_rest_needs_its_samples_and_its_duration():
    """Defaults: 5 samples and 0.3 s. 5 samples over 0.4 s (10 Hz, after 3 s of motion)
    count; 6 samples over 0.3125 s (16 Hz) count; 8 samples over 0.233 s (30 Hz) do not."""
    for rate, n, kept in ((10.0, 5, True), (16.0, 6, True), (30.0, 8, False)):
        t_move = np.arange(0, 3.0, 1 / 30)
        t_rest = 3.5 + np.arange(n) / rate
        t = np.concatenate([t_move, t_rest])
        p = np.zeros((len(t), 3))
        p[:len(t_move), 0] = -0.05 * (3.0 - t_move)            # 5 cm/s toward the rest point
        p[len(t_move):, 0] = 0.0
        segments = resting_segments(_track(t, np.zeros(len(t)), p))
        assert (segments[-1] == (len(t_move), len(t))) if kept else all(a < len(t_move) for a, _ in segments), rate


# -- what the refusals say ----------------------------------------------------------------------

def _moving_demo(x, source=None):
    """The object at x(t) (m) along T's x, 30 Hz, 4 s, level, no noise."""
    d = _still_demo(120)
    obj = CHANNELS.index("obj_x")
    d.values[:, obj] = x(d.t)
    d.values[:, obj + 1] = 1e-9 * np.arange(120)             # no exact repeats
    return Demonstration(t=d.t, values=d.values, source=source)


@pytest.mark.parametrize("source, name", [("fast.csv", r"fast\.csv"), (None, "demonstration")])
def test_never_at_rest_says_for_how_long_and_within_what(source, name):
    d = _moving_demo(lambda t: 5.0 * t, source=source)       # 5 m/s: 1.2 m over a window
    with pytest.raises(TaskParameterError,
                       match=f"^{name}: the object is never at rest for 0\\.3 s \\(within 500\\.0 mm\\)$"):
        extract_task_parameters(d, "pick_and_place", ExtractionConfig(rest_radius=0.5))


def test_first_seen_moving_says_from_when_it_rests():
    """5 cm/s until t = 2 s, then still: the first window (+-7 samples) within 2 mm of its
    median is sample 66's (sample 59 is 1.7 mm off, 58 3.3 mm): t = 2.20 s."""
    d = _moving_demo(lambda t: -0.05 * np.clip(2.0 - t, 0.0, None))
    with pytest.raises(TaskParameterError, match=r"^demonstration: the object is first seen moving "
                       r"\(first at rest from t = 2\.20 s\); its pick pose was not observed$"):
        extract_task_parameters(d, "pick_and_place")


@pytest.mark.parametrize("source, name", [("late.csv", r"late\.csv"), (None, "demonstration")])
def test_last_seen_moving_says_until_when_it_rested(source, name):
    """Still until t = 2 s, then 5 cm/s to the end (3.97 s): the last resting window is
    sample 54's (t = 1.80 s)."""
    d = _moving_demo(lambda t: 0.05 * np.clip(t - 2.0, 0.0, None), source=source)
    with pytest.raises(TaskParameterError, match=f"^{name}" + r": the object is last seen moving \(at t = 3\.97 s, "
                       r"last at rest until 1\.80 s\); its end pose was not observed$"):
        extract_task_parameters(d, "pick_and_place")


def test_a_recording_may_start_at_any_time():
    d = _still_demo(60)
    d = Demonstration(t=d.t + 10.0, values=d.values)
    params = extract_task_parameters(d, "pick_and_place", ExtractionConfig(held_repeats="data"))
    np.testing.assert_array_equal(params.pick.position, [0.0, 0.0, 0.0])


# -- the second round's survivors (docs/testing.md) ---------------------------------------------

KEEP = ExtractionConfig(held_repeats="data")  # these hand-made tracks have no noise: repeats are data


def _demo(t, x, yaw=None, lost=()):
    """The object at x (m) along T's x with yaw (rad) about T's z at the times t (s); the
    frames ``lost`` NaN (the tracker lost the object)."""
    t = np.asarray(t, float)
    obj = CHANNELS.index("obj_x")
    yaw = np.zeros(len(t)) if yaw is None else np.asarray(yaw, float)
    values = np.zeros((len(t), len(CHANNELS)))
    values[:, obj] = x
    values[:, obj + 3] = np.cos(yaw / 2)                     # (w, x, y, z) about z
    values[:, obj + 6] = np.sin(yaw / 2)
    values[list(lost), obj:obj + 7] = np.nan
    return Demonstration(t=t, values=values)


def test_first_seen_moving_is_judged_from_the_first_sample():
    """30 Hz. Frame 0 sees the object 0.1 m along x; the tracker loses it (frames 1 to 17)
    and sees it again at the origin from frame 18 (t = 0.60 s) to the end, still. Frame 0's
    window holds one sample (not a rest); frame 18's holds frames 18 to 25: the first rest
    begins at 0.60 s, 0.60 s after the first sample, beyond the 0.5 s rest_window: the pick
    pose was not observed. (Measured from the second sample, frame 18 itself, it would be 0.)"""
    t = np.arange(120) * DT
    x = np.where(np.arange(120) == 0, 0.1, 0.0)
    d = _demo(t, x, lost=range(1, 18))
    with pytest.raises(TaskParameterError, match=r"^demonstration: the object is first seen moving "
                       r"\(first at rest from t = 0\.60 s\); its pick pose was not observed$"):
        extract_task_parameters(d, "pick_and_place", KEEP)


def test_last_seen_moving_is_judged_from_the_last_sample():
    """30 Hz, still at the origin to frame 60 (t = 2.00 s); lost for frames 61 to 77; frame
    78 (t = 2.60 s, the last) sees it 0.1 m away, alone in its window (not a rest). The last
    rest ends at 2.00 s, 0.60 s before the last sample, beyond rest_window: the end pose was
    not observed. (From the second-last sample, frame 60 itself, it would be 0.)"""
    t = np.arange(79) * DT
    x = np.where(np.arange(79) == 78, 0.1, 0.0)
    d = _demo(t, x, lost=range(61, 78))
    with pytest.raises(TaskParameterError, match=r"^demonstration: the object is last seen moving \(at t = 2\.60 s, "
                       r"last at rest until 2\.00 s\); its end pose was not observed$"):
        extract_task_parameters(d, "pick_and_place", KEEP)


def test_the_end_pose_is_observed_when_the_last_sample_is_within_the_window_of_the_rests_last():
    """30 Hz, still at the origin throughout, but the tracker sees only frames 0 to 60,
    66 (t = 2.20 s) and 78 (t = 2.60 s). Frame 66's window (1.95 to 2.45 s) holds frames 59,
    60 and 66, all still: a rest; frame 78's holds itself only. The last rest ends at 2.20 s,
    0.40 s before the last sample, within the 0.5 s rest_window: the place pose is the
    origin. (Counted from the rest's second-last sample, 2.00 s, it would be 0.60 s: refused.)"""
    t = np.arange(79) * DT
    d = _demo(t, np.zeros(79), lost=[*range(61, 66), *range(67, 78)])
    params = extract_task_parameters(d, "pick_and_place", KEEP)
    np.testing.assert_array_equal(params.place.position, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(params.pick.position, [0.0, 0.0, 0.0])


DT32 = 1 / 32   # exact in binary; 0.2 s is 6.4 frame intervals: no sample on the rate span's edge


def test_the_rate_before_a_gap_is_taken_over_the_last_0_2_s():
    """32 Hz. Still for 1 s, then spun at 20 rad/s (0.625 rad a frame) from sample 32
    (t = 1 s); the tracker loses it after sample 38 (t = 1.1875 s) for 1.5 s, during which
    it turns 30 rad. The 0.2 s before the gap (from 0.9875 s) hold samples 32 to 38: the rate
    is 20 rad/s, the extrapolation exact, and the unwrapped yaw is the truth. Over one sample
    more (31, still) the rate is 6/7 of it, 4.3 rad short after 1.5 s; over 1.2 s, 25 rad
    short: either picks a wrong turn."""
    t_before = np.arange(39) * DT32
    t_after = 1.1875 + 1.5 + np.arange(8) * DT32
    t = np.concatenate([t_before, t_after])
    yaw = 20.0 * np.clip(t - 1.0, 0.0, None)
    assert t[38] == 1.1875 and t[39] - t[38] == 1.5
    np.testing.assert_allclose(_unwrap_with_gaps(t, _wrapped(yaw), DT32), yaw, atol=1e-9)


def test_the_rate_before_a_gap_is_not_the_last_frames_alone():
    """32 Hz, turning at 5 rad/s; the last sample before a 1 s gap reads 0.15 rad low (the
    tracker losing the object). Over the 0.2 s before the gap (6 intervals, 0.1875 s) the
    rate is 5 - 0.15 / 0.1875 = 4.2 rad/s: the extrapolation lands 0.95 rad short of the
    truth, within pi: the right turn. Over the last interval alone it would be
    5 - 0.15 x 32 = 0.2 rad/s, 4.95 rad short: a turn lost."""
    t = np.concatenate([np.arange(33) * DT32, 1.0 + 1.0 + np.arange(8) * DT32])
    yaw = 5.0 * t
    yaw[32] -= 0.15
    assert t[32] == 1.0 and t[33] - t[32] == 1.0
    np.testing.assert_allclose(_unwrap_with_gaps(t, _wrapped(yaw), DT32), yaw, atol=1e-9)


def test_the_yaw_at_arrival_stops_where_the_end_rest_begins():
    """10 Hz. A nut at rest 0.1 m along x (frames 0 to 9), carried to the axis at the origin
    in 20 mm steps (frames 10 to 13), on it from frame 14 (t = 1.4 s, the arrival: frame 13 is
    20 mm off, beyond axis_radius 5 mm); its yaw 0 there, 1 deg at frame 15, then 1.5 deg to
    the end. Each rest window holds +-2 frames: frame 16's (14 to 18) is all on the axis and
    within 1.5 deg of its median (1.5 deg), frame 15's still holds frame 13: the end rest
    begins at frame 16. The yaw at arrival is the median of the samples from the arrival up
    to the end rest, frames 14 and 15: 0.5 deg; the end rest's median 1.5 deg: 1 deg,
    1/360 turn. (Five samples from the arrival, into the end rest, would give 1.5 deg and 0
    turns.)"""
    n = 40
    t = np.arange(n) * 0.1
    x = np.zeros(n)
    x[:10] = 0.1
    x[10:14] = [0.08, 0.06, 0.04, 0.02]
    yaw = np.zeros(n)
    yaw[15] = math.radians(1.0)
    yaw[16:] = math.radians(1.5)
    params = extract_task_parameters(_demo(t, x, yaw), "screw", KEEP)
    assert params.turns == pytest.approx(1 / 360, abs=1e-12)
    np.testing.assert_allclose(params.pick.position, [0.1, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(params.axis_xy, [0.0, 0.0], atol=1e-15)
    assert params.end.yaw == pytest.approx(math.radians(1.5), abs=1e-12)


@pytest.mark.parametrize("n, kept", [(6, False), (7, True)])
def test_a_rest_of_four_samples_is_too_few_whatever_its_duration(n, kept):
    """Still, sampled at 6 Hz: each 0.5 s window holds +-1 sample, the two at the ends 2
    samples (not a rest). 6 samples: samples 1 to 4 rest, 4 samples over 0.5 s: long
    enough (0.3 s) but fewer than min_rest_samples 5, dropped; 7 samples: 5 over 0.667 s, kept."""
    t = np.arange(n) / 6
    assert resting_segments(_track(t, np.zeros(n))) == ([(1, n - 1)] if kept else [])
