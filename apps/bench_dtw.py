"""1-NN DTW (full window) predict time: ours against sktime, aeon, tslearn and dtaidistance.

Run from the repository root::

    python -m apps.bench_dtw --json out/bench_dtw.json
    python -m apps.bench_dtw --dataset GunPoint JapaneseVowels --repeats 5

Every library classifies the same test set with the same training set, after a warm-up
(compilation, reported as ``compile_s``); ``predict_s`` is the best of ``--repeats`` runs,
single-threaded. ``agrees_with_reference`` compares with our brute-force search. Peers
that are not installed (the optional ``bench`` extra) are reported as missing. The
synthetic set is the thesis-style hold-out (69 train, 24 test) of the seeded demonstrations,
channel-standardised with the training statistics, so all libraries see the same numbers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from apps.common import ArgumentParser, ResultsWriter, UsageError, positive_int, prepare_output, run_main, seed
from apps.common import BadInput, bad_numbers, bad_outputs

DEFAULT_DATASETS = ("GunPoint", "BasicMotions", "JapaneseVowels", "synthetic")


def _synthetic(seed):
    import numpy as np

    from classification.evaluate import holdout_split
    from classification.synthesize import clean, synthesize_dataset

    ds = clean(synthesize_dataset(seed=seed))
    y = np.array([str(v) for v in ds.labels])
    tr, te = holdout_split(y, 8, seed)
    X = ds.series
    allf = np.concatenate([X[i] for i in tr], axis=0)
    mu, sd = allf.mean(axis=0), allf.std(axis=0)
    sd[sd == 0] = 1.0
    Z = [np.ascontiguousarray((x - mu) / sd) for x in X]
    return [Z[i] for i in tr], y[tr], [Z[i] for i in te], y[te]


PEERS = ("sktime", "aeon", "tslearn", "dtaidistance")


def build_parser():
    p = ArgumentParser(prog="python -m apps.bench_dtw", description=__doc__.split("\n\n")[0],
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="Data sets: names shipped with sktime (GunPoint, BasicMotions, JapaneseVowels, "
                              "...), NAME_TRAIN.ts paths, or 'synthetic'. Exit status 2 on bad input (nothing "
                              "written), 130 on Ctrl-C (the data sets finished so far are written).")
    p.add_argument("--dataset", nargs="+", default=list(DEFAULT_DATASETS), metavar="NAME")
    p.add_argument("--library", nargs="+", metavar="LIB", choices=PEERS,
                   help="peers to run (default: every installed one of sktime aeon tslearn dtaidistance)")
    p.add_argument("--repeats", type=positive_int, default=3,
                   help="timed runs per library; the best is reported (default 3)")
    p.add_argument("--seed", type=seed, default=0, help="seed of the synthetic set (default 0)")
    p.add_argument("--json", metavar="PATH", help="write {'results': [...]} to PATH")
    return p


_BASE = ("--dataset", "BasicMotions", "--library", "sktime")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(_BASE, "--repeats", ("0", "-1", "x", "1.5")),
    *bad_numbers(_BASE, "--seed", ("-1", "x")),
    *bad_numbers((), "--library", ("foo",)),
    BadInput(("--dataset", "NoSuchSet"), "NoSuchSet", "--dataset unknown"),
    BadInput(("--dataset", "{in}/Dims_TRAIN.ts"), "dimensions", "--dataset 1 vs 3000 dims",
        subprocess=True),
    BadInput(("--dataset", "{in}/Inf_TRAIN.ts"), "finite", "--dataset with inf"),
    BadInput(("--dataset", "{in}/Missing_TRAIN.ts"), "missing", "--dataset with ?"),
    *bad_outputs(_BASE, "--json", ".json"),
)


def main_impl(argv=None) -> int:
    args = build_parser().parse_args(argv)
    json_path = prepare_output(args.json, "--json", suffixes=(".json",))
    from classification.archive import load_archive
    from classification.benchmark import available_peers, speed_benchmark
    from classification.schema import DemonstrationError

    peers = available_peers() if args.library is None else args.library
    data = {}
    try:
        for name in args.dataset:
            data[name] = _synthetic(args.seed) if name == "synthetic" else load_archive(name)
    except DemonstrationError as e:
        raise UsageError(f"--dataset {e}") from None
    missing = [lib for lib in ("aeon", "tslearn", "dtaidistance") if lib not in available_peers()]
    with ResultsWriter(json_path, records_key="results", missing_peers=missing, repeats=args.repeats) as out:
        for name, (Xtr, ytr, Xte, yte) in data.items():
            label = Path(name).name.replace("_TRAIN.ts", "")

            def show(r):
                if r.get("predict_s") is None:
                    print(f"{label:>16s} {r['library']:>13s}  skipped: {r.get('skipped')}", flush=True)
                else:
                    print(f"{label:>16s} {r['library']:>13s}  predict {r['predict_s']:.4f} s (cpu {r['predict_cpu_s']:.4f} s)  "
                          f"compile {r['compile_s']:.2f} s  "
                          f"accuracy {r['accuracy']:.3f}  agrees {r['agrees_with_reference']}", flush=True)

            rows = speed_benchmark(label, Xtr, ytr, Xte, yte, libraries=peers, repeats=args.repeats, progress=show)
            ours = rows[0]
            if "ratio_to_fastest_peer" in ours:
                print(f"{label:>16s}  ours / fastest peer ({ours['fastest_peer']}) = {ours['ratio_to_fastest_peer']:.3f} wall, "
                      f"{ours['ratio_to_fastest_peer_cpu']:.3f} cpu ({ours['fastest_peer_cpu']})"
                      f"  (target <= 0.2: {'met' if ours['ratio_to_fastest_peer'] <= 0.2 else 'MISSED'})", flush=True)
            for r in rows:
                out.add(r)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
