"""The clock offset estimate (frontend/video/clock.py, issue 25) on motions built by hand.

A hand that reaches for an object, holds still, carries it and withdraws; the object rests,
is carried, rests. The video's clock is the true time, the track's runs 0.8 s ahead, so the
offset t_track - t_video is 0.8 s by construction. The hand's reach goes the carry's way,
faster and farther: the lag that lays the reach over the carry must not win.
"""

import numpy as np
import pytest

from frontend.video.clock import NoCorrelation, estimate_clock_offset

FPS, MOCAP_HZ, OFFSET = 30.0, 120.0, 0.8


def _min_jerk(t, t0, t1, a, b):
    """Positions (n, 3) moving from a to b between t0 and t1 (s) along 10s^3 - 15s^4 + 6s^5."""
    s = np.clip((np.asarray(t) - t0) / (t1 - t0), 0.0, 1.0)[:, None]
    return np.asarray(a) + (np.asarray(b) - np.asarray(a)) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)


A, B = np.array([0.0, 0.0, 0.05]), np.array([0.20, 0.10, 0.05])   # the object's rest poses (m, table frame)
GRASP = np.array([-0.06, 0.0, 0.04])                                # the wrist relative to the object


def _object(t):
    """The object at true time t: at A, carried to B over 3.0-4.5 s."""
    return _min_jerk(t, 3.0, 4.5, A, B)


def _wrist(t):
    """The wrist at true time t: from 0.32 m behind the grasp (along the carry) to it over
    1.0-1.8 s, still until 3.0 s, with the object to B + GRASP over 3.0-4.5 s, up 0.15 m over
    5.5-6.5 s."""
    start = A + GRASP - 0.32 * (B - A) / np.linalg.norm(B - A)
    p = _min_jerk(t, 1.0, 1.8, start, A + GRASP)
    p += _min_jerk(t, 3.0, 4.5, np.zeros(3), B - A)
    return p + _min_jerk(t, 5.5, 6.5, np.zeros(3), [0.0, 0.0, 0.15])


def _recording(seed=0, noise_m=0.002):
    """(t_video, p_wrist_T, t_track, p_object_T): 8 s of video at 30 Hz with 2 mm of seeded
    noise on the wrist (a landmark's jitter), the track at 120 Hz from -1 to 10 s of true time,
    on its clock t_true + OFFSET."""
    rng = np.random.default_rng(seed)
    t_video = np.arange(0.0, 8.0, 1.0 / FPS)
    wrist = _wrist(t_video) + rng.normal(0.0, noise_m, (len(t_video), 3))
    t_true = np.arange(-1.0, 10.0, 1.0 / MOCAP_HZ)
    return t_video, wrist, t_true + OFFSET, _object(t_true)


def test_the_offset_of_a_carry_is_found_and_not_the_reach():
    """Within a quarter of a frame (8.3 ms) of 0.8 s, with a clear peak: the reach (0.32 m in
    0.8 s, the carry's direction) laid over the carry (0.22 m in 1.5 s) is a lag of
    3.0 - 1.0 = 2.0 s off, where the speeds differ."""
    t_video, wrist, t_track, obj = _recording()
    est = estimate_clock_offset(t_video, wrist, t_track, obj)
    assert abs(est.offset_s - OFFSET) < 0.25 / FPS, est
    assert est.correlation > 0.9 and est.margin > 0.2, est
    assert est.searched_s[0] < OFFSET - 2.0 and est.searched_s[1] > OFFSET + 2.0


def test_a_gap_without_a_hand_and_a_narrowed_search():
    """Frames without a hand (NaN) over the still hold are bridged; --max-offset 1.0 keeps
    the search within 1 s of 0 and the estimate the same."""
    t_video, wrist, t_track, obj = _recording(seed=1)
    wrist[60:75] = np.nan                    # 2.0-2.5 s: the hand holds still at the grasp
    est = estimate_clock_offset(t_video, wrist, t_track, obj, max_offset_s=1.0)
    assert abs(est.offset_s - OFFSET) < 0.25 / FPS, est
    assert -1.0 <= est.searched_s[0] and est.searched_s[1] <= 1.0


def test_an_unrelated_object_is_refused():
    """The same wrist against an object that moves on its own (a seeded random walk, 2 mm
    steps at 120 Hz): the velocities do not agree at any lag."""
    t_video, wrist, t_track, _ = _recording()
    walk = np.cumsum(np.random.default_rng(7).normal(0.0, 0.002, (len(t_track), 3)), axis=0)
    with pytest.raises(NoCorrelation, match="do not correlate"):
        estimate_clock_offset(t_video, wrist, t_track, walk)


def test_a_repeated_carry_is_ambiguous():
    """The object carried A -> B -> A -> B ... every 2 s (and the wrist with it): a lag of one
    period lays every carry but one over the next, as well as the true lag does: refused as
    ambiguous, not a guess."""
    def back_and_forth(t):
        phase = np.mod(t, 2.0)
        return np.where((phase < 1.0)[:, None], _min_jerk(phase, 0.0, 1.0, A, B), _min_jerk(phase, 1.0, 2.0, B, A))

    t_video = np.arange(0.0, 8.0, 1.0 / FPS)
    t_true = np.arange(-1.0, 10.0, 1.0 / MOCAP_HZ)
    wrist = back_and_forth(t_video) + GRASP
    with pytest.raises(NoCorrelation, match="ambiguous"):
        estimate_clock_offset(t_video, wrist, t_true + OFFSET, back_and_forth(t_true))


def test_a_still_object_is_an_error():
    """An object that never moves cannot fix the offset (ValueError, not a guess)."""
    t_video, wrist, t_track, obj = _recording()
    with pytest.raises(ValueError, match="does not move"):
        estimate_clock_offset(t_video, wrist, t_track, np.repeat(A[None], len(t_track), axis=0))
