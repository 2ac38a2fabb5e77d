"""`make demo`: the scene in Meshcat, a scripted motion over and into the hole,
an HTML replay, then one nominal insertion episode with its figures."""

from __future__ import annotations

import argparse
import sys

from apps.common import run_main, start_meshcat


def main_impl(argv=None):
    p = argparse.ArgumentParser(prog="python -m apps.demo", description=__doc__)
    p.add_argument("--record", default="out/demo_scene.html", help="HTML replay path")
    p.add_argument("--host", default="localhost")
    args = p.parse_args(argv)
    from pathlib import Path
    Path(args.record).parent.mkdir(parents=True, exist_ok=True)
    from apps.show_scene import scripted_motion
    meshcat = start_meshcat(args.host)
    scripted_motion(meshcat, 6.0, "thesis", args.record)
    from apps import insert
    return insert.main(["--policy", "nominal", "--episodes", "1", "--json", "out/demo_insert.json"])


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
