"""Run seeded episodes of any task of the registry and report its success.

    python -m apps.run_task pick_and_place --episodes 100 --seed 0 --json out/pp.json
    python -m apps.run_task pick_and_place --pose-error 0.005 --yaw-error 0.0873 --record pp.html
    python -m apps.run_task peg_in_hole --pose-error 0.008 --episodes 20
    python -m apps.run_task screw --episodes 100 --workers 2     # 2 Ray workers

The task's shipped scenario (models/scenarios/TASK.yaml) is the default
configuration; --scenario takes another file of the same task. --pose-error
(m) and --yaw-error (rad) set the estimate errors that the task's policy sees
(drawn at reset; success is judged on the truth). Episode i uses seed S + i.

--hardware runs the task on the hardware station over Drake's Panda LCM
protocol (diagrams.hardware_station); with the default --lcm-url memq:// the
simulated driver (diagrams.sim_driver) runs in this process: a rehearsal of
what the robot would receive. --dry-run publishes no command. A safety stop
(status older than the limit, a refused message, a limit, the workspace box)
exits with status 4.
"""

import argparse
import contextlib
import sys
import time

import numpy as np

from apps.common import (EXIT_INTERRUPTED, ArgumentParser, UsageError, checked, float_in,
                         input_file, int_in, length_m, positive_int, prepare_output, run_main,
                         save_replay, seed, serve_until_interrupted, start_meshcat, write_json)

# Which config fields --pose-error and --yaw-error set, per task.
ESTIMATE_FIELDS = {"pick_and_place": ("pose_error", "yaw_error"),
                   "peg_in_hole": ("hole_xy_error", "hole_yaw_error"),
                   "screw": ("pose_error", "yaw_error")}


def build_parser():
    from diagrams.tasks import TASKS
    p = ArgumentParser(prog="python -m apps.run_task", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", choices=sorted(TASKS), help="which primitive")
    p.add_argument("--scenario", metavar="FILE.yaml",
                   help="task config YAML (default: the task's shipped scenario)")
    p.add_argument("--episodes", type=positive_int, default=10,
                   help="number of episodes (default 10)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--pose-error", type=length_m(0.0, 0.05), default=None,
                   help="radius (m) of the disk from which the position-estimate error is drawn")
    p.add_argument("--yaw-error", type=float_in(0.0, 3.1416, "rad"), default=None,
                   help="bound (rad) of the uniform yaw-estimate error")
    p.add_argument("--horizon", type=positive_int, default=None,
                   help="learning steps per episode")
    p.add_argument("--policy", choices=["shipped", "force_search"], default="shipped",
                   help="shipped: the task's own (peg_in_hole: the shipped residual); "
                        "force_search: peg_in_hole's force-guided search (the scenario's "
                        "force_search:)")
    add_workers_argument(p)
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    p.add_argument("--graphviz", metavar="PATH.dot", help="write the task's diagram as Graphviz")
    p.add_argument("--meshcat", action="store_true", help="visualise in Meshcat (prints the URL)")
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay (implies --meshcat)")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    from apps.hardware_common import add_hardware_arguments
    add_hardware_arguments(p)
    return p


def add_workers_argument(p):
    p.add_argument("--workers", type=int_in(1, 1024), default=1,
                   help="episodes in parallel on a local Ray instance of N CPUs (needs the [ray] "
                        "extra; default 1: serial, in this process); the same records, in seed order")


def task_config(args):
    """The task's config: the scenario file, then the command-line overrides
    (UsageError naming the flag or the file on a bad value)."""
    import dataclasses
    from diagrams.tasks import load_task_config
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    config = checked("--scenario", load_task_config, args.task, args.scenario)
    changes = {}
    fields = ESTIMATE_FIELDS.get(args.task)
    for value, name in zip((args.pose_error, args.yaw_error), fields or ()):
        if value is not None:
            changes[name] = value
    if args.horizon is not None:
        changes["horizon"] = args.horizon
    return checked("--pose-error/--yaw-error/--horizon",
                   lambda: dataclasses.replace(config, **changes).validate())


def policy_options(args, config):
    """(config, builder options) for --policy: the task's shipped policies
    inside the diagram, or peg-in-hole's force search."""
    from diagrams.tasks import TASKS
    if args.policy == "shipped":
        return config, TASKS[args.task].perform_options()
    if args.task != "peg_in_hole":
        raise UsageError(f"--policy {args.policy} is a peg_in_hole policy")
    if config.mixer.mode != "region":
        raise UsageError("--policy force_search acts through the region mixer (the scenario's "
                         "mixer.mode: region)")
    from diagrams.peg_force_search import searching
    return checked("--scenario", searching, config), {"force_search": True}


def summarize(records, interrupted=False) -> dict:
    """Success rate, steps, times and contact figures over episode records."""
    ok = [r for r in records if r["success"]]
    sim = sum(r["sim_s"] for r in records)
    wall = sum(r["wall_s"] for r in records)
    n = len(records)
    out = dict(n_episodes=n, success_rate=len(ok) / n if n else None,
               mean_steps=float(np.mean([r["steps"] for r in records])) if n else None,
               mean_steps_successful=float(np.mean([r["steps"] for r in ok])) if ok else None,
               mean_sim_s=sim / n if n else None, mean_wall_s=wall / n if n else None,
               rtf=sim / wall if wall > 0 else None,
               max_contact_force_n=float(max(r["max_contact_force_n"] for r in records)) if n else None,
               slip_count=int(sum(r["slip_steps"] > 0 for r in records)),
               drop_count=int(sum(r["drop_steps"] > 0 for r in records)),
               records=records)
    if interrupted:
        out["interrupted"] = True
    return out


def check_workers(args) -> None:
    """--workers N > 1 needs Ray (the optional extra) and no Meshcat; checked before any work."""
    if args.workers > 1:
        if args.meshcat or args.record:
            raise UsageError("--workers > 1 runs episodes in other processes: no --meshcat or --record")
        from training.parallel import require_ray
        require_ray("--workers")


def run_episodes(task, config, episodes, seed, *, policy=None, meshcat=None, record=None,
                 desc=None, workers=1, ray=None, **builder_options):
    """Run ``episodes`` seeded episodes (seed + i); returns (records,
    interrupted). With ``record`` (an HTML path) the Meshcat recording of all
    episodes is written as a replay; Ctrl-C stops after the finished ones.
    ``workers`` > 1: across that many Ray actors (training.parallel) of the
    session ``ray``, or of a local Ray instance of ``workers`` CPUs started
    here; the records are the serial run's, in seed order."""
    if workers > 1:
        from training.parallel import ray_session, run_episodes as run_parallel
        with contextlib.nullcontext(ray) if ray is not None else ray_session(workers) as session:
            return run_parallel(session, task, config, range(seed, seed + episodes), workers,
                                policy=policy, desc=desc, **builder_options)
    from tqdm import tqdm
    from diagrams.episode import TaskEpisode, run_episode
    episode = TaskEpisode(task, config, meshcat, **builder_options)
    vis = episode.task.visualizer
    if record:
        vis.StartRecording()
    records, interrupted = [], False
    bar = tqdm(range(episodes), desc=desc or task, unit="ep", file=sys.stderr)
    try:
        for i in bar:
            records.append(run_episode(episode, policy, seed + i))
            bar.set_postfix(success=f"{np.mean([r['success'] for r in records]):.2f}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    if record:
        save_replay(vis, meshcat, record)
    return records, interrupted


def print_summary(name, summary):
    print(f"{name}: success {summary['success_rate']:.2%} over {summary['n_episodes']} "
          f"episodes, mean steps {summary['mean_steps']:.1f}, {summary['mean_wall_s']:.2f} s "
          f"wall per episode, rtf {summary['rtf']:.2f}")


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.record, "--record", suffixes=(".html",))
    prepare_output(args.graphviz, "--graphviz", suffixes=(".dot",))
    config = task_config(args)
    if args.hardware or args.dry_run or args.lcm_url is not None:
        import dataclasses
        from apps.hardware_common import describe_connection, hardware_scenario
        if args.workers > 1:
            raise UsageError("--hardware: one robot, one worker (no --workers)")
        config = dataclasses.replace(config, scenario=hardware_scenario(config.scenario, args))
        print(describe_connection(config.scenario))
    check_workers(args)
    config, options = policy_options(args, config)
    if args.graphviz:
        from d2a_io import write_text
        from diagrams.tasks import TASKS
        write_text(args.graphviz,
                   TASKS[args.task].make(config, **options).diagram.GetGraphvizString(max_depth=1))
        print(f"wrote {args.graphviz}")
    meshcat = start_meshcat(args.host) if (args.meshcat or args.record) else None
    t0 = time.perf_counter()
    from diagrams.hardware_station import SafetyStop
    try:
        records, interrupted = run_episodes(args.task, config, args.episodes, args.seed,
                                            meshcat=meshcat, record=args.record,
                                            workers=args.workers, **options)
    except SafetyStop as stop:
        from apps.hardware_common import report_safety_stop
        return report_safety_stop(stop)
    if not records:
        raise KeyboardInterrupt          # nothing finished: run_main exits 130
    summary = dict(task=args.task, seed=args.seed, wall_s=time.perf_counter() - t0,
                   **{k: getattr(config, k) for k in ESTIMATE_FIELDS.get(args.task, ())},
                   **summarize(records, interrupted))
    print_summary(args.task, summary)
    if json_path:
        write_json(json_path, summary)
    if meshcat is not None and not args.record:
        serve_until_interrupted(meshcat)
    return EXIT_INTERRUPTED if interrupted else 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
