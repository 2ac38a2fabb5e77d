"""End-to-end benchmark of the front end: held-out synthetic demonstrations,
each classified, refused below the confidence threshold or performed with the
parameters taken from it; the scene is laid out from the synthesizer's truth,
the policies see the demonstration's estimates.

    python -m apps.bench_reproduce --per-class 30 --json out/bench_reproduce.json

Reports label accuracy, refusals, task success, a confusion table and the
failures by cause (wrong label, refused, task failed).
"""

import sys
import time

from apps.common import (ArgumentParser, ResultsWriter, UsageError, positive_int, prepare_output,
                         probability, run_main, seed)
from apps.common import BadInput, bad_numbers, bad_outputs

HELD_OUT_SEED = 910000       # training and the reliability study use seeds below 10000


def build_parser():
    from classification.probability_calibration import DEFAULT_MIN_CONFIDENCE
    from frontend.runtime import DemonstratedTasks
    order = DemonstratedTasks()
    p = ArgumentParser(prog="python -m apps.bench_reproduce", description=__doc__)
    p.add_argument("--per-class", type=positive_int, default=30,
                   help="held-out demonstrations per primitive (default 30)")
    p.add_argument("--seed", type=seed, default=HELD_OUT_SEED,
                   help=f"first demonstration seed (default {HELD_OUT_SEED})")
    p.add_argument("--tasks", default=",".join(order),
                   help="comma-separated primitives (default all three)")
    p.add_argument("--min-confidence", type=probability, default=DEFAULT_MIN_CONFIDENCE)
    p.add_argument("--json", help="write the records and the summary as JSON")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--per-class", ("0", "x")),
    BadInput(("--tasks", "juggle"), "--tasks", "--tasks unknown"),
    BadInput(("--tasks", ""), "--tasks", "--tasks empty"),
    *bad_outputs((), "--json", ".json"),
    *bad_numbers(("--per-class", "1"), "--seed", ("-1", "x")),
    *bad_numbers(("--per-class", "1"), "--min-confidence", ("1.5", "nan")),
)


def main_impl(argv=None):
    from frontend.runtime import DemonstratedTasks
    order = DemonstratedTasks()
    args = build_parser().parse_args(argv)
    tasks = [t.strip() for t in args.tasks.split(",")]
    if not tasks or any(t not in order for t in tasks):
        raise UsageError(f"--tasks {args.tasks!r}: choose from {','.join(order)}")
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    from tqdm import tqdm
    from frontend import pipeline
    from frontend.runtime import BenchOne, BenchSeed, DefaultTableFrame, SummarizeBench
    classifier = pipeline.load_classifier(progress=lambda m: print(m, file=sys.stderr))
    table_frame = DefaultTableFrame()
    t0 = time.perf_counter()
    with ResultsWriter(json_path, summarize=SummarizeBench, seed=args.seed,
                       per_class=args.per_class, min_confidence=args.min_confidence) as results:
        for task in tasks:
            for k in tqdm(range(args.per_class), desc=task, unit="demo", file=sys.stderr):
                results.add(BenchOne(task, BenchSeed(task, args.seed, k), classifier,
                                     table_frame, args.min_confidence))
        results.summary["wall_s"] = time.perf_counter() - t0
    s = SummarizeBench(results.records)
    print(f"label accuracy {s['label_accuracy']:.3f}, refused {s['refusals']}, right primitive "
          f"performed successfully {s['right_primitive_performed']:.3f}; failures "
          f"{s['failures_by_cause']}")
    print("confusion (rows: truth):", s["confusion"])
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
