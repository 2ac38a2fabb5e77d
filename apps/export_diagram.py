"""Export a diagram of the project as Graphviz (.dot; .svg/.png when `dot` exists).

    python -m apps.export_diagram peg_in_hole --out peg_in_hole.svg
    python -m apps.export_diagram station --scenario models/scenarios/pick_and_place.yaml --out s.svg

Names: every task of the registry (its shipped scenario, or --scenario), and
``station`` / ``compliant`` (the station alone, or with the controller and
sub-stepper, of the peg-in-hole scenario or of --scenario's: the task that the
file names by its top-level tag, e.g. ``!PickAndPlace``).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys

from apps.common import (ArgumentParser, UsageError, checked, input_file, nonnegative_int,
                         prepare_output, run_main)
from apps.common import BadInput, bad_numbers, bad_outputs


def names():
    from diagrams.tasks import ordered
    return ("station", "compliant", *ordered())


def build(name, scenario_file=None):
    """The named diagram, from the given task config file or the default; a
    task's diagram is the one it runs with: the policy its config names
    (TaskSpec.perform_options), e.g. the force-guided search of the tight
    peg-in-hole scenario."""
    from diagrams.compliant import MakeCompliantStation
    from diagrams.station import MakeStation
    from diagrams.tasks import TASKS, load_task_config, task_of_file
    if name in TASKS:
        config = checked("--scenario", load_task_config, name, scenario_file)
        return TASKS[name].make(config, **TASKS[name].perform_options(config)).diagram
    task = checked("--scenario", task_of_file, scenario_file) if scenario_file else "peg_in_hole"
    scenario = checked("--scenario", load_task_config, task, scenario_file).scenario
    return MakeStation(scenario).diagram if name == "station" else \
        MakeCompliantStation(scenario).diagram


def build_parser():
    p = ArgumentParser(prog="python -m apps.export_diagram", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", help=f"which diagram: {', '.join(names())}")
    p.add_argument("--scenario", metavar="FILE.yaml", help="task config YAML to build from")
    p.add_argument("--out", required=True, help="output file: .dot, .svg or .png")
    p.add_argument("--depth", type=nonnegative_int, default=1, help="Graphviz max depth (default 1)")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(("screw", "--out", "{out}/d.dot"), "--depth", ("-1", "x")),
    BadInput(("teleporter", "--out", "{out}/d.dot"), "teleporter", "unknown name"),
    BadInput(("station", "--out", "{out}/d.dot", "--scenario", "{in}/scn_unknown.yaml"),
        "scn_unknown", "--scenario of no task"),
    *bad_outputs(("peg_in_hole",), "--out", ".dot"),
    BadInput(("peg_in_hole", "--out", "{out}/d.dot", "--scenario", "{in}/r2_nan_xy.yaml"),
        "block_xy", "r2: --scenario r2_nan_xy", subprocess=True),
    BadInput(("peg_in_hole", "--out", "{out}/d.dot", "--scenario", "{in}/r2_huge_xy.yaml"),
        "block_xy", "r2: --scenario r2_huge_xy", subprocess=True),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    if args.name not in names():
        raise UsageError(f"unknown diagram {args.name!r}; choose one of {names()}")
    out = prepare_output(args.out, "--out", suffixes=(".dot", ".svg", ".png"))
    if args.scenario:
        input_file(args.scenario, "--scenario", suffixes=(".yaml", ".yml"))
    if out.suffix != ".dot" and shutil.which("dot") is None:
        raise UsageError(f"--out {out}: `dot` (graphviz) is not installed for {out.suffix}; "
                         "write .dot instead")
    dot = build(args.name, args.scenario).GetGraphvizString(max_depth=args.depth)
    from d2a_io import write_bytes, write_text
    if out.suffix == ".dot":
        write_text(out, dot)
    else:
        rendered = subprocess.run(["dot", f"-T{out.suffix[1:]}"], input=dot.encode(),
                                  capture_output=True, check=True).stdout
        write_bytes(out, rendered)
    print(f"wrote {out}")
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
