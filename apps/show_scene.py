"""Show the peg-in-hole scene in Meshcat and run a short scripted motion.

    python -m apps.show_scene --record scene.html
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from apps.common import (ArgumentParser, checked, float_in, prepare_output, run_main, save_replay,
                         serve_until_interrupted, start_meshcat)
from apps.common import BadInput, bad_numbers, bad_outputs


def scripted_motion(meshcat, seconds: float, preset: str = "thesis", record=None):
    """The compliant station moves the peg over the hole and down into it."""
    from pydrake.systems.analysis import Simulator
    from diagrams.compliant import MakeCompliantStation, ResetCompliant
    from diagrams.scenario import Scenario
    from models.scenes.peg_hole import X_WH, peg_hole_preset
    config = Scenario(scene=peg_hole_preset(preset))
    compliant = MakeCompliantStation(config, meshcat)
    diagram, stack, vis = compliant.diagram, compliant.stack, compliant.visualizer
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    X0 = ResetCompliant(stack, ctx, config.robot.q0)
    if record:
        vis.StartRecording()
    target = X_WH(config.scene).translation()
    waypoints = [X0.translation() + [0, 0, 0.0], [target[0], target[1], X0.translation()[2]],
                 target + [0, 0, 0.03]]
    sub = stack.substepper
    for wp in waypoints:
        while ctx.get_time() < seconds:
            X = diagram.GetOutputPort("X_WC").Eval(ctx)
            d = np.asarray(wp) - X.translation()
            if np.linalg.norm(d) < 0.002:
                break
            diagram.GetInputPort("action").FixValue(ctx, np.concatenate([np.clip(d, -0.01, 0.01), np.zeros(3)]))
            count = sub.plan(sub.GetMyContextFromRoot(ctx)).count
            while sub.plan(sub.GetMyContextFromRoot(ctx)).count == count or \
                    not sub.plan(sub.GetMyContextFromRoot(ctx)).done:
                sim.AdvanceTo(ctx.get_time() + 0.001)
    if record:
        save_replay(vis, meshcat, record)
    return diagram.GetOutputPort("X_WC").Eval(ctx)


def build_parser():
    p = ArgumentParser(prog="python -m apps.show_scene", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay")
    p.add_argument("--seconds", type=float_in(0.001, 600.0, "s"), default=6.0,
                   help="simulated seconds at most (s, up to 600)")
    p.add_argument("--preset", default="thesis", help="thesis or tight")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--seconds", ("0", "-1", "nan", "1e9")),
    BadInput(("--host", "no.such.host.invalid"), "--host", "--host unresolvable"),
    *bad_numbers((), "--preset", ("loose",)),
    *bad_outputs((), "--record", ".html"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    prepare_output(args.record, "--record", suffixes=(".html",))
    from models.scenes.peg_hole import peg_hole_preset
    checked("--preset", peg_hole_preset, args.preset)
    meshcat = start_meshcat(args.host)      # resolves --host first: exit 2 within seconds
    X = scripted_motion(meshcat, args.seconds, args.preset, args.record)
    print(f"peg bottom at {np.round(X.translation(), 4)} m (world)")
    serve_until_interrupted(meshcat)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
