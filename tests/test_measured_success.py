"""What the robot can tell by itself agrees with the truth-based success."""

import numpy as np
from pydrake.math import RigidTransform

from diagrams.episode import TaskEpisode
from diagrams.measured_success import MeasuredSuccess
from diagrams.tasks import TASKS, load_task_config
from systems.peg_in_hole.measured_insertion import MeasuredInsertion


def test_depth_and_width_by_hand():
    s = MeasuredInsertion(0.0, tolerance=0.005, held_width_min=0.048)
    held = [0.0245, 0.0245, 0, 0]                                  # 49 mm between the pads
    assert s.success(RigidTransform([0.55, 0, 0.004]), held)
    assert not s.success(RigidTransform([0.55, 0, 0.006]), held)    # 6 mm above the bottom
    assert not s.success(RigidTransform([0.55, 0, 0.004]), [0.01, 0.01, 0, 0])   # peg lost


def test_peg_in_hole_measured_success_agrees_with_the_truth_on_a_seeded_episode():
    import dataclasses
    # Starting 10-15 mm above the block top over the hole: a short episode.
    config = dataclasses.replace(load_task_config("peg_in_hole"),
                                 initial_min=[-0.002, -0.002, 0.14], initial_max=[0.002, 0.002, 0.145])
    episode = TaskEpisode("peg_in_hole", config, **TASKS["peg_in_hole"].perform_options(config))
    episode.reset(3)
    truth, measured = [], []
    while True:
        _, _, done, truncated, info = episode.step()
        truth.append(info["success"])
        measured.append(MeasuredSuccess(episode))
        if done or truncated:
            break
    assert truth[-1] and not truth[0]          # the episode does go from not inserted to inserted
    np.testing.assert_array_equal(measured, truth)
