"""`make demo`: the whole pipeline, from a demonstration to the robot.

Three demonstrations, one of each primitive, are synthesized with fixed seeds
that training never used (written to out/demos/), then each one is read,
classified by the calibrated default model, its task's parameters taken from
the object's motion capture, the diagram its label chooses built, and the task
performed in Meshcat (the URL is printed; a replay of each is written to
out/demo_TASK.html). A table sums up: file, label, probability, success,
steps, wall time.
"""

import sys
import time
from pathlib import Path

from apps.common import (ArgumentParser, prepare_output, run_main, save_replay, seed,
                         start_meshcat, write_json)
from apps.common import BadInput, bad_numbers

DEMO_SEED = 900000          # synthetic training sets use seeds 0..99


def synthesize_demos(folder: Path, seed0: int):
    """One demonstration per primitive the classifier names, in the registry's
    display order (CSV), and its ground truth (table frame)."""
    from classification.io_csv_npz import write_csv
    from classification.synthesize import SynthesisConfig, synthesize_with_truth
    from frontend.runtime import DemonstratedTasks
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for k, task in enumerate(DemonstratedTasks()):
        demo, truth = synthesize_with_truth(task, seed0 + k, SynthesisConfig())
        path = folder / f"{task}.csv"
        write_csv(demo, path)
        out.append((path, truth))
    return out


def build_parser():
    p = ArgumentParser(prog="python -m apps.demo", description=__doc__)
    p.add_argument("--out", default="out", help="folder for demonstrations, replays and JSON")
    p.add_argument("--seed", type=seed, default=DEMO_SEED,
                   help=f"seed of the first demonstration (default {DEMO_SEED})")
    p.add_argument("--host", default="localhost", help="Meshcat host (default localhost)")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    BadInput(("--out", "{in}/afile"), "--out", "--out is a file"),
    BadInput(("--out", "/proc/d2a/demo"), "--out", "--out in /proc"),
    *bad_numbers((), "--seed", ("-4",)),
    BadInput(("--host", "no.such.host.invalid", "--out", "{out}/d"), "--host",
        "--host unresolvable"),
)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    out = prepare_output(args.out, "--out", kind="dir")
    from classification.task_parameters import to_world
    from frontend import pipeline
    from frontend.runtime import DefaultTableFrame, Reproduce, ReproduceRequest
    meshcat = start_meshcat(args.host)
    meshcat.SetCameraPose([1.45, -0.95, 0.85], [0.45, 0.0, 0.1])       # the work cell
    classifier = pipeline.load_classifier(progress=lambda m: print(m, file=sys.stderr))
    table_frame = DefaultTableFrame()
    rows, replays = [], []
    for path, truth in synthesize_demos(out / "demos", args.seed):
        t0 = time.perf_counter()
        result = Reproduce(ReproduceRequest(demo_path=str(path), table_frame=table_frame,
                                            truth=to_world(truth, table_frame), record=True),
                           classifier=classifier, meshcat=meshcat, log=print)
        if result.performed:
            replays.append(out / f"demo_{path.stem}.html")
            save_replay(result.visualizer, meshcat, replays[-1])
        row = result.as_json()
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
    print()
    print(f"{'file':34s} {'label':15s} {'p':>6s} {'success':>8s} {'steps':>6s} {'wall s':>7s}")
    for r in rows:
        print(f"{r['file']:34s} {r['label']:15s} {r['probabilities'][r['label']]:6.3f} "
              f"{str(r['success']):>8s} {r['steps']:6d} {r['wall_s']:7.1f}")
    write_json(out / "demo.json", {"demonstrations": rows})
    print(f"\nreplays: {', '.join(str(r) for r in replays)}")
    return 0 if all(r["success"] for r in rows) else 1


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
