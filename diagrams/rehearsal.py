"""The hardware path against the plain simulation: the same task, seed and
policies, once on MakeStation and once on the rehearsal station (the hardware
station and the simulated driver over ``memq://`` in this process).

``CompareRehearsal(task, seeds)`` returns per seed both runs' success, the
RMS distance between the two tool-frame trajectories (tick by tick), their
end-state distance, and the rehearsal's control loop rate: control ticks per
wall-clock second and the largest wall-clock gap between two ticks."""

import dataclasses
import time

import numpy as np

from diagrams.episode import TaskEpisode, run_episode
from diagrams.tasks import TASKS


def with_station(config, station: str):
    """The task config with ``scenario.hardware.station`` set."""
    s = config.scenario
    return dataclasses.replace(config, scenario=dataclasses.replace(
        s, hardware=dataclasses.replace(s.hardware, station=station)))


class _Recorder:
    """A Simulator monitor: p_WC (m) at every control tick, the wall clock at
    each and, where the task diagram exports them, its policy's ``phase`` and
    the finger width its ``gripper_state`` reports (m: q_left + q_right; on
    the hardware path the hand's last status)."""
    def __init__(self, episode, period):
        self.controller = episode.task.stack.controller
        self.period = period
        self.diagram = episode.diagram
        names = {self.diagram.get_output_port(i).get_name()
                 for i in range(self.diagram.num_output_ports())}
        self.has_phase = "phase" in names
        self.has_width = "gripper_state" in names
        self.reset()

    def reset(self):
        self.ticks, self.p, self.wall, self.phase, self.width = [], [], [], [], []

    def __call__(self, root_context):
        k = int(round(root_context.get_time() / self.period))
        if not self.ticks or k > self.ticks[-1]:
            cc = self.controller.GetMyContextFromRoot(root_context)
            self.ticks.append(k)
            self.p.append(np.array(self.controller.GetOutputPort("X_WC").Eval(cc).translation()))
            self.wall.append(time.perf_counter())
            if self.has_phase:
                self.phase.append(int(self.diagram.GetOutputPort("phase").Eval(root_context)[0]))
            if self.has_width:
                g = self.diagram.GetOutputPort("gripper_state").Eval(root_context)
                self.width.append(float(g[0] + g[1]))


def phase_segments(ticks, phases, widths=None) -> list:
    """The runs of equal phase in a per-tick record: [phase, first tick, number
    of ticks, finger width read at the run's last tick (m; None without
    widths)] each, in order."""
    out, start = [], 0
    for i in range(1, len(phases) + 1):
        if i == len(phases) or phases[i] != phases[start]:
            w = None if widths is None or not len(widths) else float(widths[i - 1])
            out.append([int(phases[start]), int(ticks[start]), int(ticks[i - 1] - ticks[start] + 1), w])
            start = i
    return out


def run_recorded(task: str, config, seed: int):
    """One seeded episode with the task's shipped policies; returns (record,
    ticks, p_WC (n x 3), wall times, the recorder: its per-tick phase and
    finger width)."""
    spec = TASKS[task]
    episode = TaskEpisode(task, config, **spec.perform_options(config))
    rec = _Recorder(episode, config.scenario.plant_config.time_step)
    station = episode.task.stack.station
    if getattr(station, "gate", None) is not None:       # the hardware path: guarded
        from diagrams.hardware_station import GuardSimulator, SafetyStop
        GuardSimulator(episode.simulator, station.gate, on_tick=rec)
    else:
        SafetyStop = ()
        episode.simulator.set_monitor(rec)
    try:
        record = run_episode(episode, None, seed)
    except SafetyStop as stop:
        record = dict(seed=int(seed), success=False, steps=episode.steps, reason=str(stop),
                      wall_s=float("nan"))
    return record, np.array(rec.ticks), np.array(rec.p), np.array(rec.wall), rec


def CompareRehearsal(task: str, seeds, config=None, phases: bool = False) -> list:
    """Per seed: simulation vs rehearsal (see the module's docstring); with
    ``phases``, also each run's ``phase_segments`` (where the task diagram
    exports its policy's phase) as ``phases_sim`` and ``phases_rehearsal``."""
    spec = TASKS[task]
    config = config if config is not None else spec.config_type()
    results = []
    for seed in seeds:
        sim, t_s, p_s, _, rec_s = run_recorded(task, with_station(config, "simulation"), seed)
        hw, t_h, p_h, wall, rec_h = run_recorded(task, with_station(config, "rehearsal"), seed)
        n = min(len(t_s), len(t_h))
        common = t_s[:n] == t_h[:n]
        d = np.linalg.norm(p_s[:n][common] - p_h[:n][common], axis=1)
        gaps = np.diff(wall)
        results.append(dict(
            seed=int(seed), success_sim=sim["success"], success_rehearsal=hw["success"],
            reason_sim=sim.get("reason"), reason_rehearsal=hw.get("reason"),
            steps_sim=sim["steps"], steps_rehearsal=hw["steps"],
            ticks_sim=int(len(t_s)), ticks_rehearsal=int(len(t_h)),
            tool_rms_m=float(np.sqrt(np.mean(d ** 2))), tool_max_m=float(d.max()),
            end_distance_m=float(np.linalg.norm(p_s[-1] - p_h[-1])),
            ticks_per_s=float((len(wall) - 1) / (wall[-1] - wall[0])),
            largest_gap_s=float(gaps.max()), wall_s_sim=sim["wall_s"], wall_s_rehearsal=hw["wall_s"]))
        if phases and rec_s.has_phase:
            results[-1]["phases_sim"] = phase_segments(rec_s.ticks, rec_s.phase, rec_s.width)
            results[-1]["phases_rehearsal"] = phase_segments(rec_h.ticks, rec_h.phase, rec_h.width)
    return results
