"""Thesis figure 5.3: track a demonstration trajectory with the compliant
stack, at 1 and 10 sub-steps per mm; RMS and max distance of the peg to the
reference path, and the simulated time taken.

    python -m apps.track_trajectory --json out/track.json --plot out/track.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from apps.common import (ArgumentParser, ResultsWriter, UsageError, float_in, input_file, prepare_output, run_main,
                         save_figure)
from apps.common import BadInput, bad_numbers, bad_outputs

SAMPLE = Path(__file__).resolve().parents[1] / "models" / "trajectories" / "demo_sample.csv"
MAX_REACH_M = 1.2     # m from the world origin (the Panda reaches about 0.86 m from its base)
MAX_ROWS = 100000


def load_path(path) -> np.ndarray:
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as e:
        raise UsageError(f"{path}: cannot read a t,x,y,z CSV ({e})") from None
    if data.shape[1] != 4:
        raise UsageError(f"{path}: {data.shape[1]} columns, expected 4 (t,x,y,z)")
    if len(data) < 2 or not np.all(np.isfinite(data)):
        raise UsageError(f"{path}: need at least 2 rows of finite t,x,y,z")
    if len(data) > MAX_ROWS:
        raise UsageError(f"{path}: {len(data)} rows, at most {MAX_ROWS}")
    far = np.flatnonzero(np.linalg.norm(data[:, 1:], axis=1) > MAX_REACH_M)
    if far.size:
        raise UsageError(f"{path}: line {far[0] + 2} is {np.linalg.norm(data[far[0], 1:]):.3g} m from the "
                         f"world origin, beyond the {MAX_REACH_M} m a path of the Panda can reach")
    return data[:, 1:]


def resample(points, max_step=0.01):
    """Insert points so that consecutive points are at most max_step apart."""
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / max_step)))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    return np.array(out)


def distance_to_polyline(p, poly):
    a, b = poly[:-1], poly[1:]
    ab = b - a
    s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0, 1)
    return np.min(np.linalg.norm(a + s[:, None] * ab - p, axis=1))


def track(points, substeps_per_mm):
    from pydrake.math import RigidTransform
    from pydrake.systems.analysis import Simulator
    from diagrams.compliant import MakeCompliantStation, ResetCompliant
    from diagrams.kinematics import SolvePoseIK
    from diagrams.scenario import Scenario, SubstepperConfig
    from diagrams.station import TOOL_FRAME
    config = Scenario(substepper=SubstepperConfig(
        substeps_per_mm=substeps_per_mm, ticks_per_substep=1, settle_ticks=0,
        continue_threshold=1.0))          # always continue from the last goal
    compliant = MakeCompliantStation(config)
    diagram, stack = compliant.diagram, compliant.stack
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    cplant = stack.controller.controller_plant()
    R = cplant.GetFrameByName(TOOL_FRAME).CalcPoseInWorld(cplant.CreateDefaultContext()).rotation()
    q = SolvePoseIK(cplant, TOOL_FRAME, RigidTransform(R, points[0]), config.robot.q0)
    ResetCompliant(stack, ctx, q)
    sub = stack.substepper
    sub_ctx = sub.GetMyContextFromRoot(ctx)
    dt = config.plant_config.time_step
    actual = []
    for a, b in zip(points[:-1], points[1:]):
        diagram.GetInputPort("action").FixValue(ctx, np.concatenate([b - a, np.zeros(3)]))
        count = sub.plan(sub_ctx).count
        while True:
            sim.AdvanceTo(ctx.get_time() + dt)
            actual.append(diagram.GetOutputPort("X_WC").Eval(ctx).translation().copy())
            plan = sub.plan(sub_ctx)
            if plan.count > count:
                diagram.GetInputPort("action").FixValue(ctx, np.zeros(6))
                if plan.done or plan.tick >= plan.total_ticks - 1:
                    break
    for _ in range(100):                  # the peg comes to rest at the end
        sim.AdvanceTo(ctx.get_time() + dt)
        actual.append(diagram.GetOutputPort("X_WC").Eval(ctx).translation().copy())
    actual = np.array(actual)
    d = np.array([distance_to_polyline(p, points) for p in actual])
    return dict(substeps_per_mm=substeps_per_mm, rms_error_m=float(np.sqrt(np.mean(d**2))),
                max_error_m=float(d.max()), final_error_m=float(np.linalg.norm(actual[-1] - points[-1])),
                sim_duration_s=float(ctx.get_time())), actual


def build_parser():
    p = ArgumentParser(prog="python -m apps.track_trajectory", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--csv", default=str(SAMPLE), help="t,x,y,z CSV in the world frame (m)")
    p.add_argument("--substeps", type=float_in(0.1, 1000.0), nargs="+", default=[1, 10],
                   help="sub-steps per mm (0.1 to 1000)")
    p.add_argument("--json", metavar="PATH")
    p.add_argument("--plot", metavar="PATH.png")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("--csv", "{in}/none.csv"), "none.csv", "--csv missing"),
    BadInput(("--csv", "{in}/traj3.csv"), "3 columns", "--csv 3 columns"),
    BadInput(("--csv", "{in}/trajnan.csv"), "trajnan.csv", "--csv NaN"),
    BadInput(("--csv", "{in}/traj1.csv"), "traj1.csv", "--csv one row"),
    BadInput(("--csv", "{in}/trajfar.csv"), "trajfar.csv", "--csv 40 m away"),
    BadInput(("--csv", "{in}/trajbin.csv"), "trajbin.csv", "--csv a pickle"),
    BadInput(("--csv", "{in}/adir"), "adir", "--csv a folder"),
    *bad_numbers((), "--substeps", ("0", "nan")),
    *bad_outputs((), "--json", ".json"),
    *bad_outputs((), "--plot", ".png"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.plot, "--plot", suffixes=(".png", ".svg", ".pdf"))
    points = resample(load_path(input_file(args.csv, "--csv")))
    runs = {}
    with ResultsWriter(json_path, csv=args.csv, n_points=len(points)) as results:
        for s in args.substeps:
            r, actual = track(points, s)
            results.add(r)
            runs[s] = actual
            print(f"{s:4.0f} sub-steps/mm: RMS {1000 * r['rms_error_m']:.3f} mm, max "
                  f"{1000 * r['max_error_m']:.3f} mm, final {1000 * r['final_error_m']:.3f} mm, "
                  f"{r['sim_duration_s']:.2f} s simulated")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, len(runs), figsize=(5 * len(runs), 4.5), sharey=True)
        for ax, (s, actual) in zip(np.atleast_1d(axes), runs.items()):
            ax.plot(points[:, 0] * 1000, points[:, 2] * 1000, "k--", label="reference")
            ax.plot(actual[:, 0] * 1000, actual[:, 2] * 1000, label="peg P")
            ax.set_title(f"{s:.0f} sub-steps per mm")
            ax.set_xlabel("x (mm)")
        np.atleast_1d(axes)[0].set_ylabel("z (mm)")
        np.atleast_1d(axes)[0].legend()
        save_figure(fig, args.plot)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
