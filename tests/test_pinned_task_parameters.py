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
    p[:10, 0] = 0.0                                           # never off the axis: from the start
    p[3, 0] = 0.02
    assert _arrival_at_axis(_track(np.arange(20) * DT, np.zeros(20), p), np.zeros(2), (10, 20), 0.005) == 4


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
