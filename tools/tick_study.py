"""The stack's share of each tick (issue 24, docs/throughput.md): profile each task's
standard episode, and check that a change leaves the episodes the same tick by tick.

    PYTHONPATH=. python tools/tick_study.py profile [TASK ...]
    PYTHONPATH=. python tools/tick_study.py record OUT_PREFIX [TASK ...]
    PYTHONPATH=. python tools/tick_study.py compare BASE_PREFIX NEW_PREFIX [TASK ...]

``profile`` runs the standard episode (diagrams.physics_floor.StandardConfig, the
task's standard seed) once as warm-up, then under cProfile, and prints each
per-tick Python callback's cumulative time per tick and its share of the profiled
episode (cProfile inflates Python calls: read the shares, not the microseconds; a
callback's cumulative time holds the cache entries it is the first to evaluate).
``record`` writes OUT_PREFIX_TASK.npz with the arm's (and fingers') q, v and the
plant's actuation at every tick (physics_floor.RecordEpisode); ``compare`` says
whether two such records are equal to the bit, else the largest difference per
field. Default tasks: all three."""
import cProfile
import pstats
import sys

import numpy as np

TASK_NAMES = ("pick_and_place", "peg_in_hole", "screw")

# (label, module file, function): cumulative time of each per-tick callback.
CALLBACKS = (
    ("controller update (kinematics, law, limits)", "cartesian_impedance_controller.py", "_UpdateTorque"),
    ("  of which the kinematics cache", "cartesian_impedance_controller.py", "_CalcScratch"),
    ("sub-stepper set-point", "trajectory_substepper.py", "_CalcSetpoint"),
    ("sub-stepper update", "trajectory_substepper.py", "_Update"),
    ("finger controller", "finger_controller.py", "_calc_force"),
    ("pick-and-place policy update", "pick_place_policy.py", "_Update"),
    ("pick-and-place policy gripper command", "pick_place_policy.py", "_CalcGripper"),
    ("screw policy update", "screw_policy.py", "_Update"),
    ("screw policy gripper command", "screw_policy.py", "_CalcGripper"),
)


def _episode(task):
    from diagrams.episode import TaskEpisode
    from diagrams.physics_floor import StandardConfig
    from diagrams.tasks import TASKS
    return TaskEpisode(task, StandardConfig(task)), TASKS[task].standard_episode.seed


def profile(task) -> None:
    from diagrams.episode import run_episode
    episode, seed = _episode(task)
    run_episode(episode, seed=seed)                       # warm-up
    profiler = cProfile.Profile()
    profiler.enable()
    record = run_episode(episode, seed=seed)
    profiler.disable()
    stats = pstats.Stats(profiler)
    ticks = round(record["sim_s"] / episode.config.scenario.plant_config.time_step)
    cumulative, own = {}, {}
    for (path, _, name), (_, _, tt, ct, _) in stats.stats.items():
        key = (path.rsplit("/", 1)[-1], name)
        cumulative[key] = cumulative.get(key, 0.0) + ct
        own[key] = own.get(key, 0.0) + tt
    total = stats.total_tt
    print(f"{task}: {ticks} ticks, profiled {total:.2f} s")
    cpp = own.get(("~", "<built-in method pydrake.systems.analysis.AdvanceTo>"), 0.0)
    print(f"  {'C++ (AdvanceTo own time: dynamics, SAP, framework)':52s} {1e6 * cpp / ticks:7.1f} us/tick {100 * cpp / total:5.1f} %")
    for label, module, name in CALLBACKS:
        t = cumulative.get((module, name), 0.0)
        if t:
            print(f"  {label:52s} {1e6 * t / ticks:7.1f} us/tick {100 * t / total:5.1f} %")


def record(prefix, task) -> None:
    from diagrams.physics_floor import RecordEpisode
    episode, seed = _episode(task)
    r = RecordEpisode(episode, seed)
    np.savez(f"{prefix}_{task}.npz", t=r.t, q=r.q, v=r.v, u=r.u, q_end=r.q_end, p_WO_end=r.p_WO_end)
    print(task, len(r.t), "ticks, success", r.result["success"], "steps", r.result["steps"])


def compare(base, new, task) -> bool:
    a, b = np.load(f"{base}_{task}.npz"), np.load(f"{new}_{task}.npz")
    diffs = {k: ("shape" if a[k].shape != b[k].shape else float(np.max(np.abs(a[k] - b[k]), initial=0.0)))
             for k in a.files if a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])}
    print(task, "bit-identical" if not diffs else f"DIFFERS {diffs}")
    return not diffs


def main(argv) -> int:
    if not argv or argv[0] not in ("profile", "record", "compare"):
        print(__doc__)
        return 2
    command, rest = argv[0], argv[1:]
    nargs = {"profile": 0, "record": 1, "compare": 2}[command]
    args, tasks = rest[:nargs], rest[nargs:] or TASK_NAMES
    if len(args) < nargs or any(t not in TASK_NAMES for t in tasks):
        print(__doc__)
        return 2
    ok = True
    for task in tasks:
        if command == "profile":
            profile(task)
        elif command == "record":
            record(args[0], task)
        else:
            ok &= compare(args[0], args[1], task)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
