"""Run seeded peg-in-hole episodes with residual policies and report the
success rate: the peg-in-hole face of the shared task runner (apps.run_task),
with the residual policies and the geometry options of the thesis.

    python -m apps.insert --policy nominal --episodes 20 --seed 0 --json out.json
    python -m apps.insert --policy spiral --hole-xy-error 0.008 --episodes 100
    python -m apps.insert --preset tight --grasp friction --hole-xy-error 0.008 --policy nominal,spiral
    python -m apps.insert --policy spiral --episodes 100 --workers 2    # 2 Ray workers

The hard condition of docs/hard_residual.md (0.5 mm radial clearance, the peg
held by friction between the fingers, 8 mm hole error) is the scenario file
models/scenarios/peg_in_hole_tight.yaml, or the flags of the last line (the
file adds its tuned spiral and its 50 mm free-space steps).
Geometry, grasp, friction, estimate error and horizon default to the scenario
file's (default models/scenarios/peg_in_hole.yaml, the thesis geometry).
"""

from __future__ import annotations

import argparse
import sys


from apps.common import (EXIT_INTERRUPTED, ArgumentParser, UsageError, add_workers_argument,
                         check_workers, checked, float_in, input_file, length_m, positive_int,
                         prepare_output, run_main, save_replay, seed, serve_until_interrupted,
                         start_meshcat, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs


def build_parser():
    p = ArgumentParser(prog="python -m apps.insert", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="nominal",
                   help="nominal (residual 0), spiral (scripted Archimedean search), "
                        "force_search (lift, move, press and read the contact moment: the "
                        "scenario's force_search:, inside the Drake diagram), or "
                        "residual:PATH (a trained actor, run inside the Drake diagram, on top of "
                        "the base its file records: the nominal or the force search); "
                        "a comma-separated list runs each on the same seeds")
    p.add_argument("--episodes", type=positive_int, default=20, help="number of episodes (default 20)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the first episode; episode i uses seed+i")
    p.add_argument("--scenario", metavar="FILE.yaml",
                   help="peg-in-hole config YAML (default models/scenarios/peg_in_hole.yaml)")
    p.add_argument("--preset", default=None, choices=["thesis", "tight"],
                   help="geometry: thesis (5 mm radial clearance) or tight (0.5 mm); "
                        "default: the scenario file's")
    p.add_argument("--grasp", default=None, choices=["weld", "friction"],
                   help="weld (the peg welded to the hand, thesis eq. 4.1) or friction (held "
                        "between the Panda's fingers, so it can slip and tilt); default: the "
                        "scenario file's")
    p.add_argument("--friction", default=None, choices=["small", "big"],
                   help="Coulomb friction: small (0.3) or big (1.0), thesis figure 6.3; "
                        "default: the scenario file's")
    p.add_argument("--pose-error", "--hole-xy-error", dest="hole_xy_error",
                   type=length_m(0.0, 0.05), default=None,
                   help="radius (m) of the disk from which the hole-estimate error is drawn "
                        "(default: the scenario file's; 0 in the thesis scenario; "
                        "--hole-xy-error is its old name)")
    p.add_argument("--horizon", type=positive_int, default=None,
                   help="learning steps per episode (default: the scenario file's, 60)")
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


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--episodes", ("0", "x")),
    *bad_numbers((), "--hole-xy-error", ("10", "-0.1", "nan")),
    *bad_numbers((), "--lam", ("1.5", "-0.1")),
    *bad_numbers((), "--horizon", ("0", "-3", "x")),
    *bad_numbers((), "--policy", (",",)),
    BadInput(("--policy", "teleport"), "teleport", "--policy unknown"),
    BadInput(("--policy", "residual:{in}/pickle.pt"), "pickle.pt", "--policy a pickle"),
    BadInput(("--policy", "residual:{in}/nohidden.pt"), "nohidden.pt", "--policy without hidden"),
    *bad_numbers((), "--preset", ("loose",)),
    *bad_numbers((), "--grasp", ("glue",)),
    *bad_numbers((), "--friction", ("sticky",)),
    BadInput(("--scenario", "{in}/scn_history.yaml"), "history",
        "--scenario observation history 0"),
    BadInput(("--scenario", "{in}/scn_spiral.yaml"), "spiral", "--scenario spiral pitch < 0"),
    BadInput(("--policy", "residual:{in}/badobs.pt"), "observation size",
        "--policy bad observation size"),
    BadInput(("--policy", "residual:{in}/shortnorm.pt"), "normalisation",
        "--policy normalisation shorter than its observation"),
    *bad_numbers((), "--top-contact", ("soft",)),
    BadInput(("--scenario", "{in}/scn_tag.yaml"), "Glue", "--scenario bad tag"),
    BadInput(("--policy", "nominal,spiral", "--record", "{out}/r.html"), "--record",
        "--record two policies"),
    *bad_outputs((), "--json", ".json"),
    *bad_numbers((), "--workers", ("0", "x")),
    BadInput(("--workers", "2", "--meshcat"), "--workers", "--workers 2 --meshcat"),
    BadInput(("--episodes", "1", "--scenario", "{in}/r2_nan_xy.yaml"), "block_xy",
        "r2: --scenario r2_nan_xy", subprocess=True),
    BadInput(("--episodes", "1", "--scenario", "{in}/r2_huge_xy.yaml"), "block_xy",
        "r2: --scenario r2_huge_xy", subprocess=True),
    BadInput(("--episodes", "1", "--horizon", "1000000000"), "horizon", "r2: --horizon 1e9"),
    BadInput(("--episodes", "1", "--policy", "residual:{in}/r2_nanweights.pt"), "r2_nanweights.pt",
        "r2: --policy with NaN weights"),
    *bad_numbers((), "--seed", ("-1", "x")),
    *bad_numbers((), "--mixer", ("foo",)),
    *bad_numbers((), "--wall-contact", ("soft",)),
    BadInput(("--meshcat", "--host", "no.such.host.invalid"), "--host", "--host unresolvable"),
)


def load_residual(name):
    """The actor of ``residual:PATH``, or None for the scripted policies."""
    from diagrams.peg_in_hole_baselines import LoadResidual
    from models.residual_actor import PolicyFileError
    try:
        return LoadResidual(name)
    except PolicyFileError as e:
        raise UsageError(str(e)) from None


def make_policy(name, config):
    """(policy, config, builder options) of a policy name (UsageError if bad)."""
    from diagrams.peg_in_hole_baselines import MakePolicy
    load_residual(name)
    return checked("--scenario (spiral)" if name == "spiral" else "--policy",
                   MakePolicy, name, config)


def make_task_config(args):
    """The scenario file's config with the command line's geometry, grasp,
    friction, mixer, estimate error and horizon (each only where given)."""
    from diagrams.peg_in_hole import Configure
    from diagrams.tasks import load_task_config
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    config = checked("--scenario", load_task_config, "peg_in_hole", args.scenario)
    return checked("--hole-xy-error/--horizon/--lam", Configure, config, preset=args.preset,
                   grasp=args.grasp, friction=args.friction, wall_contact=args.wall_contact,
                   top_contact=args.top_contact, mixer=args.mixer, lam=args.lam,
                   hole_xy_error=args.hole_xy_error, horizon=args.horizon)


def run_policy(args, name, meshcat=None):
    """Run args.episodes seeded episodes with one policy; return the summary."""
    import dataclasses

    from diagrams.peg_in_hole import GraspName, PresetName
    from frontend.runtime import RunEpisodes, Summarize
    policy, config, options = make_policy(name, make_task_config(args))
    runs = RunEpisodes("peg_in_hole", config, range(args.seed, args.seed + args.episodes),
                       args.workers, policy=policy, builder_options=options, meshcat=meshcat,
                       record=bool(args.record), desc=name.split("/")[-1])
    if args.record:
        save_replay(runs.visualizer, meshcat, args.record)
    if not runs.records:
        raise KeyboardInterrupt
    scene = config.scene
    return dict(policy=name, preset=PresetName(scene), grasp=GraspName(config),
                friction=scene.friction, wall_contact=scene.wall_contact,
                top_contact=scene.top_contact, radial_clearance_m=scene.radial_clearance,
                hole_xy_error=config.hole_xy_error, horizon=config.horizon,
                observation=dataclasses.asdict(config.observation),
                seed=args.seed, **Summarize(runs.records, runs.interrupted))


def main_impl(argv=None):
    from frontend.runtime import SummaryLine
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.record, "--record", suffixes=(".html",))
    names = [n.strip() for n in args.policy.split(",")]
    if not all(names):
        raise UsageError(f"--policy {args.policy!r}: an empty policy name")
    make_task_config(args)                  # validate before anything runs
    for name in names:                      # refuse bad policies before running any
        make_policy(name, make_task_config(args))
    if args.record and len(names) > 1:
        raise UsageError("--record takes one policy")
    check_workers(args)
    meshcat = start_meshcat(args.host) if (args.meshcat or args.record) else None
    summaries = []
    for name in names:
        summary = run_policy(args, name, meshcat)
        summaries.append(summary)
        print(SummaryLine(name, summary))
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
