"""Run seeded peg-in-hole episodes with residual policies and report the
success rate: the peg-in-hole face of the shared task runner (apps.run_task),
with the residual policies and the geometry options of the thesis.

    python -m apps.insert --policy nominal --episodes 20 --seed 0 --json out.json
    python -m apps.insert --policy spiral --hole-xy-error 0.008 --episodes 100
    python -m apps.insert --policy spiral --episodes 100 --workers 2    # 2 Ray workers
"""

from __future__ import annotations

import argparse
import sys


from apps.common import (EXIT_INTERRUPTED, ArgumentParser, UsageError, checked, float_in,
                         input_file, length_m, positive_int, prepare_output, run_main, seed,
                         serve_until_interrupted, start_meshcat, write_json)
from apps.run_task import add_workers_argument, check_workers, print_summary


def build_parser():
    p = ArgumentParser(prog="python -m apps.insert", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="nominal",
                   help="nominal (residual 0), spiral (scripted Archimedean search), or "
                        "residual:PATH (a trained actor, run inside the Drake diagram); "
                        "a comma-separated list runs each on the same seeds")
    p.add_argument("--episodes", type=positive_int, default=20, help="number of episodes (default 20)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first episode; episode i uses seed+i")
    p.add_argument("--scenario", metavar="FILE.yaml",
                   help="peg-in-hole config YAML (default models/scenarios/peg_in_hole.yaml)")
    p.add_argument("--preset", default="thesis", choices=["thesis", "tight"],
                   help="geometry: thesis (5 mm radial clearance) or tight (0.5 mm)")
    p.add_argument("--friction", default="small", choices=["small", "big"],
                   help="Coulomb friction: small (0.3) or big (1.0), thesis figure 6.3")
    p.add_argument("--hole-xy-error", type=length_m(0.0, 0.05), default=0.0,
                   help="radius (m) of the disk from which the hole-estimate error is drawn")
    p.add_argument("--horizon", type=positive_int, default=60, help="learning steps per episode")
    p.add_argument("--mixer", choices=["constant", "region", "decayed"], default="region",
                   help="lambda mixer mode (default region)")
    p.add_argument("--lam", type=float_in(0.0, 1.0), default=None,
                   help="lambda in region III (region mode) or everywhere (constant mode)")
    p.add_argument("--wall-contact", default=None, choices=["hydroelastic", "point"],
                   help="contact model of the hole's walls (default: the PegHoleScene default)")
    p.add_argument("--top-contact", default=None, choices=["hydroelastic", "point"],
                   help="contact model of the block's top surface (default: the PegHoleScene default)")
    add_workers_argument(p)
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    p.add_argument("--meshcat", action="store_true", help="visualise in Meshcat (prints the URL)")
    p.add_argument("--record", metavar="PATH.html", help="write a static HTML replay (implies --meshcat)")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    return p


def load_residual(name):
    """The actor of ``residual:PATH``, or None for the scripted policies."""
    if not name.startswith("residual:"):
        return None
    from models.residual_actor import PolicyFileError, load_actor
    try:
        return load_actor(name.split(":", 1)[1])
    except PolicyFileError as e:
        raise UsageError(str(e)) from None


def make_policy(name, config):
    from diagrams.baselines import NominalPolicy, SpiralSearchPolicy
    if name == "nominal" or name.startswith("residual:"):
        return NominalPolicy()
    if name == "spiral":
        return SpiralSearchPolicy(lam=config.mixer.lam, hole_depth=config.scene.hole_depth)
    raise UsageError(f"unknown policy {name!r}: use nominal or spiral")


def make_task_config(args):
    """The scenario file's config with the command line's geometry, friction,
    mixer and estimate error."""
    import dataclasses
    from diagrams.tasks import load_task_config
    from models.scenes.peg_hole import peg_hole_preset
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    config = checked("--scenario", load_task_config, "peg_in_hole", args.scenario)
    mixer = dataclasses.replace(config.mixer, mode=args.mixer)
    if args.lam is not None:
        mixer.lam = args.lam
    extra = {k: v for k, v in (("wall_contact", args.wall_contact),
                               ("top_contact", args.top_contact)) if v is not None}
    scene = peg_hole_preset(args.preset, friction=0.3 if args.friction == "small" else 1.0, **extra)
    return checked("--hole-xy-error/--horizon/--lam", lambda: dataclasses.replace(
        config, hole_xy_error=args.hole_xy_error, horizon=args.horizon, mixer=mixer,
        scenario=dataclasses.replace(config.scenario, scene=scene)).validate())


def run_policy(args, name, meshcat=None):
    """Run args.episodes seeded episodes with one policy; return the summary."""
    from apps.run_task import run_episodes, summarize
    config = make_task_config(args)
    records, interrupted = run_episodes(
        "peg_in_hole", config, args.episodes, args.seed, policy=make_policy(name, config),
        meshcat=meshcat, record=args.record, desc=name.split("/")[-1],
        workers=args.workers, residual_actor=load_residual(name))
    if not records:
        raise KeyboardInterrupt
    return dict(policy=name, preset=args.preset, friction=args.friction,
                wall_contact=config.scene.wall_contact, top_contact=config.scene.top_contact,
                hole_xy_error=args.hole_xy_error,
                seed=args.seed, **summarize(records, interrupted))


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.record, "--record", suffixes=(".html",))
    names = [n.strip() for n in args.policy.split(",")]
    if not all(names):
        raise UsageError(f"--policy {args.policy!r}: an empty policy name")
    make_task_config(args)                  # validate before anything runs
    for name in names:                      # refuse bad policies before running any
        load_residual(name)
        make_policy(name, make_task_config(args))
    if args.record and len(names) > 1:
        raise UsageError("--record takes one policy")
    check_workers(args)
    meshcat = start_meshcat(args.host) if (args.meshcat or args.record) else None
    summaries = []
    for name in names:
        summary = run_policy(args, name, meshcat)
        summaries.append(summary)
        print_summary(name, summary)
        if summary.get("interrupted"):
            break
    if json_path:
        write_json(json_path, summaries[0] if len(summaries) == 1 else
                   {"seed": args.seed, "n_episodes": args.episodes, "policies": summaries})
    if meshcat is not None and not args.record:
        serve_until_interrupted(meshcat)
    return EXIT_INTERRUPTED if summaries[-1].get("interrupted") else 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
