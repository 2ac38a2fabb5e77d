"""Thesis figure 5.2: a 1 mm set-point step in free space for several gains and
sub-step counts; overshoot, 2 % settling time, steady-state error, peak torque
and torque rate.

    python -m apps.step_response --json out/step_response.json --plot out/step_response.png
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from apps.common import ArgumentParser, ResultsWriter, float_in, prepare_output, run_main, save_figure
from apps.common import bad_numbers, bad_outputs


def measure(kp: float, substeps_per_mm: float, *, step=0.001, duration=0.6, axis=0):
    from pydrake.systems.analysis import Simulator
    from diagrams.compliant import MakeCompliantStation, ResetCompliant
    from diagrams.scenario import ControllerConfig, Scenario, SubstepperConfig
    config = Scenario(
        controller=ControllerConfig(translational_stiffness=kp),
        substepper=SubstepperConfig(substeps_per_mm=substeps_per_mm, ticks_per_substep=1,
                                    settle_ticks=int(duration * 1000), continue_threshold=0.0))
    compliant = MakeCompliantStation(config)
    diagram, stack = compliant.diagram, compliant.stack
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    X0 = ResetCompliant(stack, ctx, config.robot.q0)
    a = np.zeros(6)
    a[axis] = step
    diagram.GetInputPort("action").FixValue(ctx, a)
    dt = config.plant_config.time_step
    limits = stack.controller.torque_limits()
    t, x, tau = [], [], []
    saturated = False
    n = int(round(duration / dt))
    for k in range(1, n + 1):
        sim.AdvanceTo(k * dt)
        t.append(ctx.get_time())
        x.append(diagram.GetOutputPort("X_WC").Eval(ctx).translation()[axis] - X0.translation()[axis])
        tau.append(np.array(diagram.GetOutputPort("tau").Eval(ctx)))
        diag = diagram.GetOutputPort("diagnostics").Eval(ctx)
        saturated |= bool(np.any(diag[13:20] > 0))
    t, x, tau = np.array(t), np.array(x), np.array(tau)
    n_sub = max(1, int(np.ceil(1000 * step * substeps_per_mm - 1e-9)))
    t_last = n_sub * dt                          # time of the last sub-set-point
    err = np.abs(x - step)
    outside = np.nonzero(err > 0.02 * step)[0]
    settle = t[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(t) else (t[0] if not len(outside) else np.nan)
    rate = np.abs(np.diff(tau, axis=0)).max() / dt
    return dict(kp=kp, substeps_per_mm=substeps_per_mm,
                overshoot_pct=float(max(0.0, (x.max() - step) / step * 100)),
                settling_time_s=float(settle),
                settling_after_last_setpoint_s=float(settle - t_last),
                steady_state_error_m=float(np.abs(x[-50:] - step).mean()),
                peak_torque_nm=float(np.abs(tau).max()),
                peak_torque_rate_nm_s=float(rate),
                limits_violated=bool(np.any(np.abs(tau) > limits + 1e-9) or rate > 1000.0 + 1e-6),
                saturation_engaged=saturated), (t, x)


def build_parser():
    p = ArgumentParser(prog="python -m apps.step_response", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--kp", type=float_in(1.0, 1e5, "s^-2"), nargs="+", default=[1000, 2000, 3900],
                   help="translational stiffness S (s^-2, 1 to 1e5)")
    p.add_argument("--substeps", type=float_in(0.1, 1000.0), nargs="+", default=[1, 10, 50],
                   help="sub-steps per mm (0.1 to 1000)")
    p.add_argument("--json", metavar="PATH")
    p.add_argument("--plot", metavar="PATH.png")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--kp", ("nan", "-1", "0", "1e9", "x")),
    *bad_numbers((), "--substeps", ("0", "-1", "inf")),
    *bad_outputs((), "--json", ".json"),
    *bad_outputs((), "--plot", ".png"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.plot, "--plot", suffixes=(".png", ".svg", ".pdf"))
    from tqdm import tqdm
    curves = {}
    with ResultsWriter(json_path) as results:   # on Ctrl-C: the records done, "interrupted"
        for kp in tqdm(args.kp, desc="gains", file=sys.stderr):
            for s in args.substeps:
                r, curve = measure(kp, s)
                results.add(r)
                curves[(kp, s)] = curve
    records = results.records
    print(f"{'Kp':>6} {'sub/mm':>6} {'overshoot%':>10} {'settle s':>9} {'after last':>10} "
          f"{'ss err mm':>9} {'tau max':>8} {'rate max':>9} viol")
    for r in records:
        print(f"{r['kp']:6.0f} {r['substeps_per_mm']:6.0f} {r['overshoot_pct']:10.2f} "
              f"{r['settling_time_s']:9.3f} {r['settling_after_last_setpoint_s']:10.3f} "
              f"{1000 * r['steady_state_error_m']:9.4f} {r['peak_torque_nm']:8.2f} "
              f"{r['peak_torque_rate_nm_s']:9.1f} {r['limits_violated']}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, len(args.substeps), figsize=(5 * len(args.substeps), 4), sharey=True)
        for ax, s in zip(np.atleast_1d(axes), args.substeps):
            for kp in args.kp:
                t, x = curves[(kp, s)]
                ax.plot(t * 1000, x * 1000, label=f"S = {kp:.0f} s$^{{-2}}$")
            ax.axhline(1.0, color="k", lw=0.5)
            ax.set_title(f"{s:.0f} sub-steps per mm")
            ax.set_xlabel("t (ms)")
        np.atleast_1d(axes)[0].set_ylabel("peg displacement (mm)")
        np.atleast_1d(axes)[0].legend()
        save_figure(fig, args.plot)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
