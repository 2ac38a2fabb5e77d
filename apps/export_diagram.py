"""Export a diagram of the project as Graphviz (.dot; .svg/.png when `dot` exists).

    python -m apps.export_diagram peg_in_hole --out peg_in_hole.svg
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

from apps.common import UsageError, run_main


def _builders():
    from diagrams.compliant import CompliantConfig, MakeCompliantStation
    from diagrams.peg_in_hole import MakePegInHole, TaskConfig
    from diagrams.station import MakePegInHoleStation, StationConfig
    return {"station": lambda: MakePegInHoleStation(StationConfig()),
            "compliant": lambda: MakeCompliantStation(CompliantConfig()),
            "peg_in_hole": lambda: MakePegInHole(TaskConfig())}


NAMES = ("station", "compliant", "peg_in_hole")


def main_impl(argv=None):
    p = argparse.ArgumentParser(prog="python -m apps.export_diagram", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", help=f"which diagram: {', '.join(NAMES)}")
    p.add_argument("--out", required=True, help="output file: .dot, .svg or .png")
    p.add_argument("--depth", type=int, default=1, help="Graphviz max depth (default 1)")
    args = p.parse_args(argv)
    if args.name not in NAMES:
        raise UsageError(f"unknown diagram {args.name!r}; choose one of {NAMES}")
    out = Path(args.out)
    if out.suffix not in (".dot", ".svg", ".png"):
        raise UsageError("--out must end in .dot, .svg or .png")
    dot = _builders()[args.name]().GetGraphvizString(max_depth=args.depth)
    out.parent.mkdir(parents=True, exist_ok=True)
    dot_path = out.with_suffix(".dot")
    dot_path.write_text(dot)
    if out.suffix != ".dot":
        if shutil.which("dot") is None:
            raise UsageError(f"wrote {dot_path}; `dot` (graphviz) is not installed for {out.suffix}")
        subprocess.run(["dot", f"-T{out.suffix[1:]}", str(dot_path), "-o", str(out)], check=True)
    print(f"wrote {out}")
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
