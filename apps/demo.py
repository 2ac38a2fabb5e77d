"""`make demo`: the scene in Meshcat, a scripted motion over and into the hole,
an HTML replay, then seeded insertion episodes with the shipped residual policy
(models/policies/residual.pt) beside the nominal and spiral baselines, under an 8 mm
hole-estimate error."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from apps.common import run_main, start_meshcat

SHIPPED = Path(__file__).resolve().parents[1] / "models" / "policies" / "residual.pt"


def main_impl(argv=None):
    p = argparse.ArgumentParser(prog="python -m apps.demo", description=__doc__)
    p.add_argument("--record", default="out/demo_scene.html", help="HTML replay path")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--host", default="localhost")
    args = p.parse_args(argv)
    Path(args.record).parent.mkdir(parents=True, exist_ok=True)
    from apps.show_scene import scripted_motion
    meshcat = start_meshcat(args.host)
    scripted_motion(meshcat, 6.0, "thesis", args.record)
    policies = "nominal,spiral" + (f",residual:{SHIPPED}" if SHIPPED.is_file() else "")
    from apps import insert
    return insert.main(["--policy", policies, "--episodes", str(args.episodes), "--seed", "900000",
                        "--hole-xy-error", "0.008", "--json", "out/demo_insert.json"])


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
