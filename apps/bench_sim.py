"""Simulation benchmark: real-time factor of the compliant station (plant with
hydroelastic contact + impedance controller + sub-stepper, 1 ms step, one core).

    python -m apps.bench_sim --json bench_sim.json
    python -m apps.bench_sim --profile          # where each tick's time goes
    python -m apps.bench_sim --top-contact hydroelastic --wall-contact hydroelastic
    python -m apps.bench_sim --task all --floor --json floor.json   # each task's physics floor

--task TASK (or all) times the task's standard seeded episode (its shipped
scenario, the estimate errors of its documented figures, its default policy;
--seed another seed) instead of the station cases; --floor adds its physics
floor (diagrams.physics_floor): the same scene with the arm and fingers driven
along the episode's recorded joint trajectory by Drake's own C++ systems
(TrajectorySource into JointStiffnessController, plus the recorded actuation
as feedforward), no Python system in the loop, timed in the same process
over the same simulated time, and the ratio episode rtf / floor rtf (issue
24's target: at least 0.75).

Each case reports rtf (simulated per wall-clock second), rtf_cpu (per CPU
second of this process: on a loaded machine the wall clock also counts the
time other processes hold the core) and ms_per_step (wall ms per 1 ms tick).
With --profile, each case also reports its mean per-tick time (ms) in the
Python controller (kinematics, law), the sub-stepper, the contact query
(SceneGraph, timed on its own at states sampled during the run) and the rest
(multibody dynamics and the SAP contact solve, by subtraction); the Python
systems are timed by wrapping their methods, which adds a little overhead.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from diagrams import step_profile
from apps.common import ArgumentParser, checked, float_in, prepare_output, run_main, write_json
from apps.common import BadInput, ResultsWriter, UsageError, bad_numbers, bad_outputs, seed


def _scenario(config, p_HP, seconds, action, profile=None):
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from diagrams.compliant import MakeCompliantStation, ResetCompliant
    from diagrams.kinematics import SolvePoseIK
    from diagrams.station import TOOL_FRAME
    from models.scenes.peg_hole import X_WH
    compliant = MakeCompliantStation(config)
    diagram, stack = compliant.diagram, compliant.stack
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    cplant = stack.controller.controller_plant()
    R = cplant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(cplant.CreateDefaultContext()).rotation()
    X = RigidTransform(R, X_WH(config.scene) @ np.asarray(p_HP, float))
    q = SolvePoseIK(cplant, TOOL_FRAME, X, config.robot.q0)
    ResetCompliant(stack, ctx, q)
    diagram.GetInputPort("action").FixValue(ctx, np.zeros(6))
    sim.Initialize()
    sim.AdvanceTo(0.05)                       # settle
    if profile is not None:
        profile.clear()                       # count the measured ticks only
    t0, wall0, cpu0 = ctx.get_time(), time.perf_counter(), time.process_time()
    k, query_s, paused_s = 0, [], 0.0
    while ctx.get_time() < t0 + seconds:
        diagram.GetInputPort("action").FixValue(ctx, action(k))
        sim.AdvanceTo(ctx.get_time() + 0.13)
        k += 1
        if profile is not None:         # not counted in the wall time
            pause, cpu_pause = time.perf_counter(), time.process_time()
            query_s.append(step_profile.contact_query_seconds(stack.station.scene_graph, ctx))
            paused_s += time.perf_counter() - pause
            cpu0 += time.process_time() - cpu_pause
    wall = time.perf_counter() - wall0 - paused_s
    cpu = time.process_time() - cpu0
    sim_s = ctx.get_time() - t0
    ticks = sim_s / config.plant_config.time_step
    cr = diagram.GetOutputPort("contact_results").Eval(ctx)
    # rtf_cpu: per CPU second of this process, less sensitive to a shared machine
    out = dict(rtf=sim_s / wall, rtf_cpu=sim_s / cpu, ms_per_step=1000 * wall / ticks,
               contacts=cr.num_hydroelastic_contacts() + cr.num_point_pair_contacts())
    if profile is not None:
        out["ms_contact_query"] = 1000 * float(np.mean(query_s))
        out["ticks"] = int(round(ticks))
    return out


def _profiled_scenario(config, p_HP, seconds, action):
    """_scenario, with per-tick shares (ms) of the Python systems, the contact
    query and the rest (dynamics + SAP solve)."""
    with step_profile.timed_methods(step_profile.python_targets()) as totals:
        out = _scenario(config, p_HP, seconds, action, profile=totals)
    ticks = out.pop("ticks")
    python_ms = 0.0
    for label, s in totals.items():
        out[f"ms_{label}"] = 1000 * s / ticks
        python_ms += out[f"ms_{label}"]
    out["ms_dynamics_and_solver"] = out["ms_per_step"] - python_ms - out["ms_contact_query"]
    return out


def build_parser():
    p = ArgumentParser(prog="python -m apps.bench_sim", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    from diagrams.tasks import ordered
    p.add_argument("--seconds", type=float_in(0.13, 600.0, "s"), default=None,
                   help="simulated seconds per scenario (s, 0.13 to 600: at least one learning "
                        "step; default 2)")
    p.add_argument("--preset", default=None, help="peg-in-hole geometry of the station cases "
                   "(default thesis)")
    p.add_argument("--wall-contact", default=None, choices=["hydroelastic", "point"],
                   help="contact model of the hole's walls (default: point, see README)")
    p.add_argument("--top-contact", default=None, choices=["hydroelastic", "point"],
                   help="contact model of the block's top surface (default: the PegHoleScene default)")
    p.add_argument("--profile", action="store_true",
                   help="also report where each tick's time goes (ms per tick)")
    p.add_argument("--task", choices=["all", *ordered()], default=None,
                   help="time this task's standard episode (all: each task in turn) instead of "
                        "the station cases")
    p.add_argument("--floor", action="store_true",
                   help="with --task: also time the task's physics floor and report the ratio")
    p.add_argument("--seed", type=seed, default=None,
                   help="with --task: the episode's seed (default: the task's standard seed)")
    p.add_argument("--json", metavar="PATH")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--seconds", ("0", "-1", "inf", "x")),
    *bad_numbers((), "--preset", ("loose",)),
    *bad_numbers((), "--wall-contact", ("foo",)),
    *bad_numbers((), "--top-contact", ("foo",)),
    BadInput(("--profile", "yes"), "unrecognized", "--profile takes no value"),
    *bad_numbers((), "--task", ("foo", "")),
    *bad_numbers(("--task", "screw"), "--seed", ("-1", "x", "4294967296")),
    BadInput(("--seed", "3"), "--seed", "--seed without --task"),
    BadInput(("--floor",), "--floor", "--floor without --task"),
    BadInput(("--task", "screw", "--profile"), "--profile", "--profile with --task"),
    BadInput(("--task", "screw", "--seconds", "1"), "--seconds", "--seconds with --task"),
    BadInput(("--task", "screw", "--preset", "thesis"), "--preset", "--preset with --task"),
    BadInput(("--task", "screw", "--top-contact", "point"), "--top-contact",
             "--top-contact with --task"),
    BadInput(("--task", "screw", "--wall-contact", "point"), "--wall-contact",
             "--wall-contact with --task"),
    BadInput(("--task", "all", "--seed", "1"), "--seed", "--seed with --task all"),
    *bad_outputs((), "--json", ".json"),
    *bad_outputs(("--task", "screw", "--floor"), "--json", ".json"),
)


def _check_task_options(args) -> None:
    """The station cases' options do not apply to --task, nor --task's without it."""
    if args.task is None:
        for flag, value in (("--floor", args.floor), ("--seed", args.seed is not None)):
            if value:
                raise UsageError(f"{flag} needs --task")
        return
    for flag, value in (("--seconds", args.seconds), ("--preset", args.preset),
                        ("--wall-contact", args.wall_contact),
                        ("--top-contact", args.top_contact)):
        if value is not None:
            raise UsageError(f"{flag} sets the station cases, not --task "
                             "(the task's scenario does)")
    if args.profile:
        raise UsageError("--profile with --task is not implemented yet (issue 24): "
                         "profile the station cases without --task")
    if args.task == "all" and args.seed is not None:
        raise UsageError("--seed takes one task's seed, not --task all's (each its standard one)")


def _print(out: dict, prefix: str = "") -> None:
    for k, v in out.items():
        if isinstance(v, dict):
            _print(v, f"{prefix}{k}.")
        else:
            print(f"{prefix + k:36s} {v:.4g}" if isinstance(v, float) else f"{prefix + k:36s} {v}")


def task_main(args) -> int:
    """--task: each task's standard episode (and with --floor its physics
    floor) timed in this process, one task after the other."""
    from importlib.metadata import version

    from diagrams.physics_floor import BenchmarkTask
    from diagrams.tasks import ordered
    tasks = ordered() if args.task == "all" else [args.task]
    # On Ctrl-C the tasks that finished are written, marked interrupted (exit 130).
    with ResultsWriter(args.json, records_key="tasks", drake_version=version("drake"),
                       floor=args.floor) as results:
        for task in tasks:
            _print(results.add(BenchmarkTask(task, seed=args.seed, floor=args.floor)),
                   f"{task}.")
    return 0


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    _check_task_options(args)
    prepare_output(args.json, "--json", suffixes=(".json",))
    if args.task is not None:
        return task_main(args)
    args.seconds = 2.0 if args.seconds is None else args.seconds
    args.preset = "thesis" if args.preset is None else args.preset
    from diagrams.scenario import Scenario
    from diagrams.station import MakeStation
    from models.scenes.peg_hole import MeasureEffectiveRadialClearance, peg_hole_preset
    checked("--preset", peg_hole_preset, args.preset)
    extra = {k: v for k, v in (("wall_contact", args.wall_contact),
                               ("top_contact", args.top_contact)) if v is not None}
    config = Scenario(scene=peg_hole_preset(args.preset, **extra))
    c = config.scene
    zero = lambda k: np.zeros(6)
    sway = lambda k: np.array([0.01 if (k // 3) % 2 == 0 else -0.01, 0, 0, 0, 0, 0])
    press = lambda k: np.array([0.004 if (k // 4) % 2 == 0 else -0.004, 0, -0.004, 0, 0, 0])
    scenarios = {
        "hold": ([-0.12, 0.0, 0.2], zero),
        "free": ([-0.12, 0.0, 0.2], sway),
        "in_hole": ([0.0, 0.0, 0.05], zero),
        "contact": ([0.045, 0.0, c.hole_depth + 0.001], press),
    }
    cases = {}
    try:
        for name, (p_HP, action) in scenarios.items():
            run = _profiled_scenario if args.profile else _scenario
            cases[name] = run(config, p_HP, args.seconds, action)
    except KeyboardInterrupt:   # write the scenarios that finished, then exit 130
        if args.json:
            write_json(args.json, dict(preset=args.preset, interrupted=True, seconds=args.seconds,
                                       cases={k: v for k, v in cases.items()}))
        raise
    station = MakeStation(config)
    lo, hi = MeasureEffectiveRadialClearance(station.plant, station.scene_graph, c)
    from importlib.metadata import version
    out = dict(drake_version=version("drake"),
               time_step_s=config.plant_config.time_step, preset=args.preset,
               wall_contact=c.wall_contact, top_contact=c.top_contact,
               nominal_radial_clearance_m=c.radial_clearance,
               effective_radial_clearance_m=lo, effective_radial_clearance_max_m=hi)
    for name, r in cases.items():
        out[f"rtf_{name}"] = r.pop("rtf")
        for key, value in r.items():
            out[f"{key}_{name}"] = value
    out["interrupted"] = False
    for k, v in out.items():
        print(f"{k:36s} {v:.4g}" if isinstance(v, float) else f"{k:36s} {v}")
    if args.json:
        write_json(args.json, out)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
