"""How well are task parameters taken from synthesized demonstrations? Extracted against true.

For each primitive, ``--n`` demonstrations from ``synthesize_with_truth`` (seeds
``SeedSequence([seed, i])``, optionally with motion-capture dropouts held by the recorder)
go through the reader's validation and :func:`classification.task_parameters.extract_task_parameters`;
the errors against the synthesizer's truth (table frame) are printed and, with ``--json``,
written per demonstration: position errors in mm (Euclidean), yaw errors in degrees,
screw turns in turns.

Example::

    python -m apps.bench_task_parameters --seed 4242 --n 40 --mocap-dropout-rate 2 --json out/task_parameters.json

Exit status 0, or 2 on bad input (before any work).
"""

import math
import sys
import warnings

import numpy as np

from apps.common import (ArgumentParser, BadInput, bad_numbers, bad_outputs, float_in, positive_int,
                         prepare_output, run_main, seed, write_json)


def build_parser():
    p = ArgumentParser(prog="python -m apps.bench_task_parameters",
                       description="Errors of the task parameters taken from synthesized demonstrations "
                                   "(pick/place poses, hole, screw axis and turns) against the "
                                   "synthesizer's truth.")
    p.add_argument("--seed", type=seed, default=4242, help="seed of the demonstrations (default 4242)")
    p.add_argument("--n", type=positive_int, default=40, help="demonstrations per primitive (default 40)")
    p.add_argument("--mocap-dropout-rate", type=float_in(0.0, 100.0), default=0.0, metavar="RATE",
                   help="mean number of motion-capture dropouts (held poses, 0.1-0.5 s) per demonstration, "
                        "0 to 100 (default 0, as the classification data)")
    p.add_argument("--json", metavar="PATH", help="write the errors per demonstration to PATH")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers((), "--seed", ("-1", "x")),
    *bad_numbers((), "--n", ("0", "-3", "1.5")),
    *bad_numbers((), "--mocap-dropout-rate", ("-1", "nan", "1e9")),
    *bad_outputs(("--n", "1"), "--json", ".json"),
)


def _pose_errors(got, true):
    return {"position_mm": float(np.linalg.norm(got.position - true.position) * 1e3),
            "yaw_deg": abs(math.degrees(math.remainder(got.yaw - true.yaw, 2 * math.pi)))}


def _errors(task, got, true):
    """Errors of every parameter, read from the parameters' own fields (no
    per-task table): a pose's position (mm) and yaw (deg), a number's absolute
    error and its true value (``true_NAME``)."""
    import dataclasses
    e = {}
    for f in dataclasses.fields(got):
        a, b = getattr(got, f.name), getattr(true, f.name)
        if hasattr(a, "position"):
            e.update({f"{f.name}_{k}": v for k, v in _pose_errors(a, b).items()})
        elif isinstance(a, (int, float)):
            e[f.name] = abs(a - b)
            e[f"true_{f.name}"] = b
    return e


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    from classification.labels import LABELS as TASKS
    from classification.schema import DemonstrationWarning
    from classification.validation import validate
    from classification.synthesize import SynthesisConfig, synthesize_with_truth
    from classification.task_parameters import TaskParameterError, extract_task_parameters

    warnings.simplefilter("ignore", DemonstrationWarning)
    cfg = SynthesisConfig(mocap_dropout_rate=args.mocap_dropout_rate)
    out = {"seed": args.seed, "n": args.n, "mocap_dropout_rate": args.mocap_dropout_rate, "tasks": {}}
    for task in TASKS:
        rows, failures = [], []
        for i in range(args.n):
            demo, truth = synthesize_with_truth(task, np.random.SeedSequence([args.seed, i]), cfg)
            try:
                got = extract_task_parameters(validate(demo.t, demo.values, file=f"{task}:{i}"), task)
            except TaskParameterError as e:
                failures.append({"index": i, "error": str(e)})
                continue
            rows.append({"index": i, **_errors(task, got, truth)})
        keys = [k for k in (rows[0] if rows else {}) if k != "index" and not k.startswith("true_")]
        stats = {k: {"median": float(np.median([r[k] for r in rows])), "max": float(np.max([r[k] for r in rows]))}
                 for k in keys}
        out["tasks"][task] = {"errors": stats, "failures": failures, "per_demonstration": rows}
        print(f"{task}: {len(rows)} of {args.n} extracted; " +
              ", ".join(f"{k} median {s['median']:.4f} max {s['max']:.4f}" for k, s in stats.items()))
    if json_path:
        write_json(json_path, out)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
