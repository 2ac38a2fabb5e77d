"""A test helper: the peak speed of each arm joint over an episode, read from the
plant's own state (not from the command)."""

import numpy as np
from pydrake.systems.framework import EventStatus


def track_peak_arm_speed(episode) -> np.ndarray:
    """Install a monitor on the episode's simulator that keeps the largest
    |v| (rad/s) of each arm joint, read from the plant's state every step;
    returns the array it updates."""
    plant = episode.task.stack.station.plant
    index = [plant.GetJointByName(f"panda_joint{i}").velocity_start() for i in range(1, 8)]
    peak = np.zeros(7)

    def monitor(root_context):
        v = plant.GetVelocities(plant.GetMyContextFromRoot(root_context))[index]
        np.maximum(peak, np.abs(v), out=peak)
        return EventStatus.Succeeded()
    episode.simulator.set_monitor(monitor)
    return peak
