"""The screw task's figure: one seeded episode's nut angle and height against
time, the regrasps marked.

    python -m apps.screw_trace --seed 5 --pose-error 0.002 --yaw-error 0.1745 \\
        --plot docs/figures/screw_trace.png --json out/screw_trace.json
"""

import math
import sys

from apps.common import (ArgumentParser, float_in, length_m, prepare_output, run_main,
                         save_figure, seed, write_json)
from apps.common import bad_numbers, bad_outputs


def trace_episode(config, episode_seed):
    """Run one episode; per learning step: time (s), nut angle (rad above the
    seat), nut height (m above the seat), phase name. Returns (record, trace)."""
    from diagrams.episode import TaskEpisode, run_episode
    from models.scenes.nut_bolt import GetNutAngle
    from systems.screw.screw_policy import PHASE_NAMES
    episode = TaskEpisode("screw", config)
    plant, scene = episode.task.stack.station.plant, episode.task.stack.station.scene
    z_seat = scene.X_WGoal.translation()[2]
    trace = []

    def on_step(e, obs, a_l, info):
        pc = plant.GetMyContextFromRoot(e.context)
        z = plant.EvalBodyPoseInWorld(pc, scene.object_body).translation()[2]
        trace.append(dict(t=e.context.get_time(), angle=GetNutAngle(plant, pc),
                          height=z - z_seat, phase=PHASE_NAMES[info["phase"]]))
    record = run_episode(episode, None, episode_seed, on_step=on_step)
    return record, trace


def plot(record, trace, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = [r["t"] for r in trace]
    closes = [b["t"] for a, b in zip(trace[:-1], trace[1:])
              if b["phase"] == "close" and a["phase"] != "close"][1:]
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
    a1.plot(t, [r["angle"] / (2 * math.pi) for r in trace])
    a1.set_ylabel("nut angle (turns above seat)")
    a2.plot(t, [1000 * r["height"] for r in trace])
    a2.set_ylabel("nut height above seat (mm)")
    a2.set_xlabel("simulated time (s)")
    for axis in (a1, a2):
        for c in closes:
            axis.axvline(c, color="0.6", lw=0.8, ls="--")
    a1.set_title(f"screw, seed {record['seed']}: {len(closes)} regrasps (dashed), "
                 f"{'seated' if record['success'] else 'not seated'}")
    save_figure(fig, path)


def build_parser():
    p = ArgumentParser(prog="python -m apps.screw_trace", description=__doc__)
    p.add_argument("--seed", type=seed, default=5, help="episode seed (default 5)")
    p.add_argument("--pose-error", type=length_m(0.0, 0.01), default=0.002, help="m")
    p.add_argument("--yaw-error", type=float_in(0.0, 0.5236, "rad"), default=0.1745)
    p.add_argument("--plot", default="docs/figures/screw_trace.png", help="PNG path")
    p.add_argument("--json", help="the trace and the episode record as JSON")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--seed", ("-1", "x")),
    *bad_numbers((), "--pose-error", ("0.5", "-0.001", "nan")),
    *bad_numbers((), "--yaw-error", ("9", "-1")),
    *bad_outputs((), "--plot", ".png"),
    *bad_outputs(("--plot", "{out}/t.png"), "--json", ".json"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    png = prepare_output(args.plot, "--plot", suffixes=(".png",))
    out = prepare_output(args.json, "--json", suffixes=(".json",))
    import dataclasses
    from diagrams.tasks import load_task_config
    config = dataclasses.replace(load_task_config("screw"), pose_error=args.pose_error,
                                 yaw_error=args.yaw_error)
    record, trace = trace_episode(config, args.seed)
    plot(record, trace, png)
    if out:
        write_json(out, dict(record=record, trace=trace))
    print(f"seed {args.seed}: {'seated' if record['success'] else 'not seated'}, "
          f"{record['turns']:.3f} turns, {record['regrasps']} regrasps")
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
