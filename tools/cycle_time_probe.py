"""Peak joint speeds and accelerations of seeded episodes, read from the plant's
state at every 1 ms step, as shares of Franka's datasheet limits (models/panda.py),
and the simulated time spent in each phase of the task's policy (docs/throughput.md,
"Cycle time").

    PYTHONPATH=. python tools/cycle_time_probe.py pick_and_place models/scenarios/pick_and_place.yaml 0 5
    PYTHONPATH=. python tools/cycle_time_probe.py screw models/scenarios/screw.yaml 0 3

Arguments: task, scenario YAML, first seed, number of episodes; the estimate
errors are the standard ones (screw 2 mm / 10 deg, pick-and-place 5 mm / 5 deg).
With ``--exact`` after them, the estimates are exact (errors 0); with
``--yaw-error RAD`` the yaw error is that (apps.run_task's --yaw-error 0.0873
draws other errors than the default np.radians(5)). One JSON
line per episode: the peak speed shares over the episode and in each phase
(by the policy's phase index), and the simulated time in each phase."""
import json
import sys

import numpy as np
from pydrake.systems.framework import EventStatus

from diagrams.episode import TaskEpisode, run_episode
from diagrams.tasks import load_task_config
from frontend.runtime import WithErrors
from models.panda import ARM_ACCELERATION_LIMITS, ARM_VELOCITY_LIMITS


def main(task, path, seed0, n, exact=False, yaw_error=None):
    errors = (0.002, np.radians(10)) if task == "screw" else (0.005, np.radians(5))
    errors = (0.0, 0.0) if exact else (errors[0], yaw_error if yaw_error is not None else errors[1])
    episode = TaskEpisode(task, WithErrors(task, load_task_config(task, path), *errors))
    plant = episode.task.stack.station.plant
    dt = episode.config.scenario.plant_config.time_step
    index = [plant.GetJointByName(f"panda_joint{i}").velocity_start() for i in range(1, 8)]
    peak = {}

    def monitor(root_context):
        t = root_context.get_time()
        k = round(t / dt)
        if abs(t / dt - k) > 1e-6:          # the runner's half-tick stops
            return EventStatus.Succeeded()
        v = plant.GetVelocities(plant.GetMyContextFromRoot(root_context))[index]
        if peak.get("k") == k - 1:
            peak["a"] = np.maximum(peak["a"], np.abs(v - peak["v_last"]) / dt)
        peak["v"] = np.maximum(peak["v"], np.abs(v))
        peak["v_last"], peak["k"] = v, k
        phase = int(episode.port("phase")[0])
        peak["phases"][phase] = peak["phases"].get(phase, 0) + 1
        peak["phase_v"][phase] = np.maximum(peak["phase_v"].get(phase, 0.0), np.abs(v))
        return EventStatus.Succeeded()
    episode.simulator.set_monitor(monitor)
    for seed in range(seed0, seed0 + n):
        peak.clear()
        peak.update(v=np.zeros(7), a=np.zeros(7), phases={}, phase_v={})
        r = run_episode(episode, None, seed)
        print(json.dumps(dict(
            seed=seed, success=r["success"], sim_s=round(r["sim_s"], 4), steps=r["steps"],
            speed_share=np.round(peak["v"] / ARM_VELOCITY_LIMITS, 2).tolist(),
            acceleration_share=np.round(peak["a"] / ARM_ACCELERATION_LIMITS, 2).tolist(),
            phase_s={k: round(c * dt, 3) for k, c in sorted(peak["phases"].items())},
            phase_speed_share={k: np.round(v / ARM_VELOCITY_LIMITS, 2).tolist()
                               for k, v in sorted(peak["phase_v"].items())})), flush=True)


if __name__ == "__main__":
    options = sys.argv[5:]
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), "--exact" in options,
         float(options[options.index("--yaw-error") + 1]) if "--yaw-error" in options else None)
