"""Recognise the task of a human demonstration: synthesize, evaluate, train, predict, benchmark.

Run from the repository root as ``python -m apps.classify SUBCOMMAND --help``.

Examples::

    python -m apps.classify synthesize --out data/synthetic            # 93 demonstrations
    python -m apps.classify evaluate --data data/synthetic --json out/eval.json --plots out/plots
    python -m apps.classify train --data data/synthetic --method tsf --out out/tsf.npz
    python -m apps.classify predict demo.csv --model out/tsf.npz
    python -m apps.classify predict demo.csv                           # default model (cached)
    python -m apps.classify benchmark --dataset GunPoint BasicMotions JapaneseVowels --json out/bench.json
    python -m apps.classify benchmark --dataset all --json out/bench_all.json   # every set sktime ships

Exit status: 0 on success, 2 on bad input (a malformed file, an unknown data set or method,
a file that is not a model of ours); in that case nothing is written.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

from apps.common import (EXIT_USAGE, ArgumentParser, UsageError, input_file, nonnegative_int, positive_int,
                         prepare_output, probability, run_main, seed, write_json)
from apps.common import BadInput, bad_numbers, bad_outputs

EXIT_BAD_INPUT = EXIT_USAGE


def _progress(enabled):
    if not enabled:
        return None
    from tqdm import tqdm

    return lambda **kw: tqdm(file=sys.stderr, **kw)


def _load_data(path, max_gap, synthetic_seed=None):
    from classification.io_csv_npz import read_dataset

    if str(path).startswith("synthetic"):
        from classification.synthesize import clean, synthesize_dataset

        n = None
        if ":" in str(path):
            try:
                n = int(str(path).split(":", 1)[1])
            except ValueError:
                raise UsageError(f"--data {path}: expected synthetic or synthetic:N") from None
            if n < 1:
                raise UsageError(f"--data {path}: N must be >= 1")
        return clean(synthesize_dataset(n, seed=synthetic_seed or 0), max_gap=max_gap)
    return read_dataset(path, max_gap=max_gap)


# ---------------------------------------------------------------------------------------


def cmd_synthesize(args):
    from classification.io_csv_npz import write_dataset, write_npz
    from classification.synthesize import SynthesisConfig, synthesize_dataset

    if args.format == "npz":
        out = prepare_output(args.out, "--out", suffixes=(".npz",))
        if out.exists():
            raise UsageError(f"--out {out} exists")
    else:
        out = prepare_output(args.out, "--out", kind="dir", must_be_empty=True)
    prepare_output(args.json, "--json", suffixes=(".json",))
    cfg = SynthesisConfig(left_handed_fraction=args.left_handed_fraction)
    ds = synthesize_dataset(args.n_per_class, seed=args.seed, config=cfg)
    if args.format == "npz":
        write_npz(ds, out)
    else:
        write_dataset(ds, out, layout=args.format)
    info = {"out": str(out), "n": len(ds), "seed": args.seed, "format": args.format,
            "frames": [d.n_frames for d in ds.demonstrations]}
    if args.json:
        write_json(args.json, info)
    print(f"wrote {len(ds)} demonstrations ({args.n_per_class} per class, seed {args.seed}) to {out}")
    return 0


def cmd_evaluate(args):
    from classification.evaluate import EVAL_METHODS, evaluate, plot, table_6_1_markdown

    prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.plots, "--plots", kind="dir")
    methods = args.methods
    if methods:
        bad = [m for m in methods if m not in EVAL_METHODS]
        if bad:
            raise UsageError(f"unknown method(s) {bad}; choose from {list(EVAL_METHODS)}")
    if args.test:
        args.splits = min(args.splits, 2)
    ds = _load_data(args.data, args.max_gap, args.seed)
    classes = sorted({str(v) for v in ds.labels})
    if len(classes) < 2:
        raise UsageError(f"--data {args.data}: one class ({classes[0]}); the evaluation needs at least two")
    try:
        res = evaluate(ds, n_splits=args.splits, seed=args.seed, methods=methods,
                       n_per_class=args.test_per_class, progress=_progress(not args.quiet), test_mode=args.test)
    except ValueError as e:
        raise UsageError(str(e)) from None
    res["data"] = str(args.data)
    res["command"] = " ".join(["python -m apps.classify"] + sys.argv[1:]) if args.argv is None else \
        " ".join(["python -m apps.classify"] + list(args.argv))
    table = table_6_1_markdown(res)
    res["table_6_1_markdown"] = table
    if args.plots:
        plots = Path(args.plots)
        plots.mkdir(parents=True, exist_ok=True)
        # drawn into a temporary folder inside --plots, each figure then renamed into place
        # (atomic: same file system), so a failure leaves no half-written figure
        tmp = Path(tempfile.mkdtemp(prefix=".plots-", dir=plots))
        try:
            written = plot(res, tmp)
            res["plots"] = []
            for p in written:
                os.replace(p, plots / p.name)
                res["plots"].append(str(plots / p.name))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    if args.json:
        write_json(args.json, res)
    print(table)
    rep = res["repeated"]["results"]
    for m, r in rep.items():
        if r["accuracy_mean"] is not None:
            print(f"{m:>26s}: {r['accuracy_mean']:.3f} ± {r['accuracy_std'] or 0:.3f} over {res['repeated']['n_splits']} splits")
    return 0


def cmd_train(args):
    import numpy as np

    from classification.conversions import to_sktime_panel
    from classification.presets import METHODS, make_classifier
    from classification.model_io import save_model

    if args.method not in METHODS:
        raise UsageError(f"unknown method {args.method!r}")
    prepare_output(args.out, "--out", suffixes=(".npz",))
    prepare_output(args.json, "--json", suffixes=(".json",))
    ds = _load_data(args.data, args.max_gap, args.seed)
    labels = np.array([str(v) for v in ds.labels])
    if len(set(labels.tolist())) < 2:
        raise UsageError(f"--data {args.data}: need at least two classes")
    clf = make_classifier(args.method, random_state=args.seed)
    clf.fit(to_sktime_panel(ds.series), labels)
    save_model(args.out, args.method, clf, ds.series, labels, seed=args.seed, extra={"data": str(args.data)})
    info = {"model": str(args.out), "method": args.method, "n_train": len(ds), "classes": [str(c) for c in clf.classes_]}
    if args.method == "dtw":
        info["k"] = int(clf.n_neighbors_)
    if args.json:
        write_json(args.json, info)
    print(f"trained {args.method} on {len(ds)} demonstrations -> {args.out}")
    return 0


def cmd_predict(args):
    from classification.conversions import to_sktime_panel
    from classification.io_csv_npz import read_csv
    from classification.schema import CHANNELS
    from classification.model_io import default_model, describe, load_model, read_meta

    prepare_output(args.json, "--json", suffixes=(".json",))
    demos = [read_csv(p, max_gap=args.max_gap) for p in args.demo]  # validate all before any work
    if args.model:
        input_file(args.model, "--model", kind="model")
        meta, _ = read_meta(args.model)  # refuses foreign files before re-fitting
        if meta["channels"] != list(CHANNELS):
            raise UsageError(f"--model {args.model}: trained on {len(meta['channels'])} channels "
                           f"({', '.join(meta['channels'][:3])}, ...), demonstrations have the {len(CHANNELS)} "
                           f"channels {CHANNELS[0]}, ..., {CHANNELS[-1]}")
        if not args.quiet:
            print(describe(args.model), file=sys.stderr)
        clf, meta = load_model(args.model)
    else:
        clf, meta = default_model(args.method, seed=0,
                                  progress=None if args.quiet else (lambda m: print(m, file=sys.stderr)))
    proba = clf.predict_proba(to_sktime_panel([d.values for d in demos]))
    pred = clf.predict(to_sktime_panel([d.values for d in demos]))
    classes = [str(c) for c in clf.classes_]
    out = []
    for p, d, lab, pr in zip(args.demo, demos, pred, proba):
        out.append({"file": str(p), "label": str(lab), "probabilities": {c: float(v) for c, v in zip(classes, pr)},
                    "n_frames": d.n_frames})
        probs = "  ".join(f"{c}={v:.3f}" for c, v in zip(classes, pr))
        print(f"{p}: {lab}   ({probs})")
    if args.json:
        write_json(args.json, {"model": str(args.model or "default:" + meta["method"]), "method": meta["method"],
                                 "predictions": out})
    return 0


def cmd_benchmark(args):
    from classification.benchmark import ARCHIVE_METHODS, archive_benchmark
    from classification.archive import archive_names, classification_archive_names, load_archive
    from classification.schema import DemonstrationError

    prepare_output(args.json, "--json", suffixes=(".json",))
    methods = args.method or list(ARCHIVE_METHODS)
    bad = [m for m in methods if m not in ARCHIVE_METHODS]
    if bad:
        raise UsageError(f"unknown method(s) {bad}; choose from {list(ARCHIVE_METHODS)}")
    names = list(args.dataset)
    if "all" in names:
        if len(names) > 1:
            raise UsageError("--dataset all stands alone (it means every classification data set sktime ships)")
        names = classification_archive_names()
    for name in names:  # fail before any work
        try:
            load_archive(name)
        except DemonstrationError as e:
            raise UsageError(f"--dataset {e}") from None
    res = archive_benchmark(names, methods, seed=args.seed, progress=_progress(not args.quiet))
    for r in res:
        pub = f"  published {r['published']:.3f}" if r.get("published") is not None else ""
        print(f"{r['dataset']:>16s} {r['method']:>11s}  accuracy {r['accuracy']:.3f}  fit {r['fit_s']:.2f} s  "
              f"predict {r['predict_s']:.2f} s{pub}")
    if args.json:
        write_json(args.json, {"results": res, "datasets": names, "available": archive_names(),
                               "classification": classification_archive_names()})
    return 0


# ---------------------------------------------------------------------------------------


def build_parser():
    from classification.schema import DEFAULT_MAX_GAP

    p = ArgumentParser(
        prog="python -m apps.classify",
        description="Which task does a human demonstration show (pick-and-place, peg-in-hole, screw)? "
                    "Synthesize demonstrations, run the thesis's evaluation, train and use classifiers, "
                    "benchmark them on public UEA/UCR archive data.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Data: a folder with one subfolder of CSV files per class, or a labels.csv (file,label), or an .npz "
               "written by 'synthesize --format npz'; 'synthetic' (or synthetic:N per class) generates the seeded set. "
               "Each CSV: header 't' + 34 channels (see docs/classification.md). Exit status 2 on bad input.")
    sub = p.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")

    def common(sp, data=True):
        sp.add_argument("--seed", type=seed, default=0, help="random seed, 0 to 2**32-1 (default 0)")
        sp.add_argument("--json", metavar="PATH", help="write machine-readable results to PATH")
        sp.add_argument("--quiet", action="store_true", help="no progress bars")
        if data:
            sp.add_argument("--max-gap", type=nonnegative_int, default=DEFAULT_MAX_GAP, metavar="FRAMES",
                            help=f"fill landmark dropouts (NaN) of up to FRAMES frames by interpolation "
                                 f"(default {DEFAULT_MAX_GAP}; 0: reject any NaN)")

    s = sub.add_parser("synthesize", help="write a seeded synthetic data set of demonstrations",
                       description="Generate realistic demonstrations of the three tasks (see classification/synthesize.py).")
    s.add_argument("--out", required=True, help="output folder (or .npz file with --format npz); must not exist or be empty")
    s.add_argument("--n-per-class", type=positive_int, default=31, help="demonstrations per task (default 31, 93 in all)")
    s.add_argument("--format", choices=("folders", "labels", "npz"), default="folders",
                   help="one subfolder per class (default), a flat folder with labels.csv, or one NPZ file")
    s.add_argument("--left-handed-fraction", type=probability, default=0.1, help="share of left-handed demonstrators (default 0.1)")
    common(s, data=False)
    s.set_defaults(func=cmd_synthesize)

    e = sub.add_parser("evaluate", help="the thesis's evaluation: Table 6.1, figures 6.1 and 6.2",
                       description="Hold-out of 8 per class (as the thesis) plus repeated stratified splits; "
                                   "TSF, TSF fewer hand features, TSF without object, DTW+kNN, SVM, MiniRocket.")
    e.add_argument("--data", required=True, help="data set folder, .npz, or 'synthetic'")
    e.add_argument("--plots", metavar="DIR", help="write figure_6_1.png, figure_6_2.png, accuracy_repeated.png to DIR")
    e.add_argument("--splits", type=positive_int, default=20, help="repeated stratified splits (default 20)")
    e.add_argument("--test-per-class", type=positive_int, default=8, help="test demonstrations per class (default 8, 24 in all)")
    e.add_argument("--methods", nargs="+", metavar="METHOD", help="subset of the table's columns, e.g. 'TSF' 'DTW+kNN'")
    e.add_argument("--test", action="store_true", help="smoke run: 2 splits, small forests and kernels")
    common(e)
    e.set_defaults(func=cmd_evaluate)

    t = sub.add_parser("train", help="train a classifier and write a model file",
                       description="Train on a data set and write our model file (NPZ, no pickle).")
    t.add_argument("--data", required=True, help="data set folder, .npz, or 'synthetic'")
    t.add_argument("--method", required=True, choices=("tsf", "dtw", "svm", "minirocket"))
    t.add_argument("--out", required=True, metavar="MODEL", help="model file to write (.npz)")
    common(t)
    t.set_defaults(func=cmd_train)

    r = sub.add_parser("predict", help="label demonstration CSV files",
                       description="Print the label and the class probabilities of each demonstration. Without "
                                   "--model the default model is trained at first use from the seeded synthetic "
                                   "data set and cached under .cache/classification (or $D2A_CACHE_DIR).")
    r.add_argument("demo", nargs="+", metavar="DEMO.csv")
    r.add_argument("--model", metavar="MODEL", help="model file written by 'train'")
    r.add_argument("--method", default="minirocket", choices=("tsf", "dtw", "svm", "minirocket"),
                   help="method of the default model when --model is not given (default minirocket)")
    common(r)
    r.set_defaults(func=cmd_predict)

    b = sub.add_parser("benchmark", help="accuracy on public UEA/UCR archive data sets",
                       description="Standard train/test split of data sets shipped with sktime (loaded offline) or "
                                   "of NAME_TRAIN.ts paths (NAME_TEST.ts beside them). Prints each method's "
                                   "accuracy, fit and predict seconds; progress bars over the runs and the SVM's "
                                   "search on stderr.",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="Examples:\n"
                              "  python -m apps.classify benchmark --dataset GunPoint --method dtw minirocket\n"
                              "  python -m apps.classify benchmark --dataset all --json out/bench_all.json   "
                              "# every classification set sktime ships, about 3 minutes here")
    b.add_argument("--dataset", nargs="+", required=True, metavar="NAME",
                   help="e.g. GunPoint BasicMotions JapaneseVowels, a NAME_TRAIN.ts path, or 'all': every "
                        "classification data set sktime ships (the regression sets Covid3Month and Tecator are "
                        "refused)")
    b.add_argument("--method", nargs="+", metavar="METHOD", help="dtw svm tsf tsf-concat minirocket (default: all)")
    common(b, data=False)
    b.set_defaults(func=cmd_benchmark)
    return p


_BASE = ("evaluate", "--data", "synthetic:3", "--test", "--quiet")
_BASE2 = ("train", "--data", "synthetic:2", "--method", "dtw", "--quiet")
_BASE3 = ("synthesize", "--out", "{out}/s", "--n-per-class", "1")

#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(("synthesize", "--out", "{out}/s"), "--n-per-class", ("0", "-1", "abc", "1.5")),
    *bad_numbers(_BASE3, "--seed", ("-5", "abc", "1099511627776", "1e3")),
    *bad_numbers(_BASE3, "--left-handed-fraction", ("2", "-0.1", "nan", "inf", "x")),
    *bad_numbers(("synthesize", "--out", "{out}/s"), "--format", ("xml",)),
    BadInput(("synthesize", "--out", "{in}/nonempty"), "--out", "--out not empty"),
    BadInput(("synthesize", "--out", "{in}/afile"), "--out", "--out is a file"),
    BadInput(("synthesize", "--out", "{in}/afile/s"), "--out", "--out under a file"),
    BadInput(("synthesize", "--out", "/proc/d2a/s"), "--out", "--out in /proc"),
    BadInput(("synthesize", "--format", "npz", "--out", "{out}/s.csv"), "--out", "npz --out .csv"),
    BadInput(("synthesize", "--format", "npz", "--out", "{in}/notnpz.npz"), "--out",
        "npz --out exists"),
    *bad_outputs(_BASE3, "--json", ".json"),
    *bad_numbers(_BASE, "--test-per-class", ("0", "-2", "x")),
    *bad_numbers(_BASE, "--splits", ("-3", "0", "1.5")),
    *bad_numbers(_BASE, "--max-gap", ("-1", "x")),
    BadInput(("evaluate", "--data", "{in}/missing"), "missing", "--data missing"),
    *bad_numbers(("evaluate",), "--data", ("synthetic:0", "synthetic:x")),
    BadInput(("evaluate", "--data", "{in}/good.csv"), "good.csv", "--data a CSV file"),
    BadInput(("evaluate", "--data", "{in}/notnpz.npz"), "notnpz.npz", "--data pickle as .npz"),
    BadInput(("evaluate", "--data", "{in}/emptyfolder"), "emptyfolder", "--data empty folder"),
    BadInput(("evaluate", "--data", "{in}/labelsbad"), "labels.csv", "labels.csv missing file"),
    BadInput(("evaluate", "--data", "{in}/badset"), "a.csv", "--data with a bad CSV"),
    BadInput(("evaluate", "--data", "{in}/oneclass"), "at least two", "--data one class"),
    BadInput(("evaluate", "--data", "{in}/labelshead"), "file,label", "labels.csv bad header"),
    BadInput(("evaluate", "--data", "{in}/npz_missing.npz", "--quiet"), "'values' missing",
        "--data npz_missing.npz"),
    BadInput(("evaluate", "--data", "{in}/npz_format.npz", "--quiet"), "format",
        "--data npz_format.npz"),
    BadInput(("evaluate", "--data", "{in}/npz_sizes.npz", "--quiet"), "sizes",
        "--data npz_sizes.npz"),
    BadInput(("evaluate", "--data", "{in}/npz_object.npz", "--quiet"), "npz_object",
        "--data npz_object.npz"),
    BadInput(("evaluate", "--data", "{in}/npz_inf.npz", "--quiet"), "infinite",
        "--data npz_inf.npz"),
    BadInput(("evaluate", "--data", "{in}/npz_channels.npz", "--quiet"), "channel",
        "--data npz_channels.npz"),
    BadInput((*_BASE, "--methods", "Foo"), "Foo", "--methods Foo"),
    BadInput(("evaluate", "--data", "{in}/good.csv", "--plots", "{in}/afile"), "--plots",
        "--plots is a file"),
    *bad_outputs(_BASE, "--json", ".json"),
    BadInput(("train", "--data", "synthetic:2", "--method", "knn", "--out", "{out}/m.npz"),
        "--method", "--method knn"),
    BadInput(("train", "--data", "{in}/oneclass", "--method", "dtw", "--out", "{out}/m.npz"),
        "two classes", "--data one class"),
    BadInput(("train", "--data", "{in}/emptyfolder", "--method", "dtw", "--out", "{out}/m.npz"),
        "emptyfolder", "--data empty folder"),
    BadInput(_BASE2, "--out", "--out missing"),
    *bad_outputs(_BASE2, "--out", ".npz"),
    BadInput(("predict", "{in}/nonnumber.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "line 3", "demo nonnumber.csv"),
    BadInput(("predict", "{in}/inf.csv", "--model", "{in}/model_dtw.npz", "--json", "{out}/p.json",
        "--quiet"), "infinite", "demo inf.csv"),
    BadInput(("predict", "{in}/objnan.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "motion-capture", "demo objnan.csv"),
    BadInput(("predict", "{in}/badheader.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "'t'", "demo badheader.csv"),
    BadInput(("predict", "{in}/fewfields.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "fields", "demo fewfields.csv"),
    BadInput(("predict", "{in}/onerow.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "too short", "demo onerow.csv"),
    BadInput(("predict", "{in}/backwards.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "increasing", "demo backwards.csv"),
    BadInput(("predict", "{in}/zeroquat.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "quaternion", "demo zeroquat.csv"),
    BadInput(("predict", "{in}/empty.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "empty", "demo empty.csv"),
    BadInput(("predict", "{in}/binary.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "not a text file", "demo binary.csv"),
    BadInput(("predict", "{in}/pickle.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "pickle.csv", "demo pickle.csv"),
    BadInput(("predict", "{in}/dupchannel.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "duplicate", "demo dupchannel.csv"),
    BadInput(("predict", "{in}/unknownchannel.csv", "--model", "{in}/model_dtw.npz", "--json",
        "{out}/p.json", "--quiet"), "elbow_y", "demo unknownchannel.csv"),
    BadInput(("predict", "{in}/nothere.csv", "--json", "{out}/p.json"), "nothere.csv",
        "demo missing"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_1ch.npz"), "channels", "--model model_1ch", subprocess=True),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_1ch_lying.npz"), "model_1ch_lying", "--model model_1ch_lying", subprocess=True),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_lengths.npz"), "model_lengths", "--model model_lengths"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_nan.npz"), "model_nan", "--model model_nan"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_method.npz"), "model_method", "--model model_method"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_params.npz"), "model_params", "--model model_params", subprocess=True),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_version.npz"), "version", "--model model_version"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model_pickle.npz"), "pickle", "--model model_pickle"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/model.json"), "model.json", "--model a JSON file"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/none.npz"), "none.npz", "--model missing"),
    BadInput(("predict", "{in}/good.csv", "--json", "{out}/p.json", "--quiet", "--model",
        "{in}/adir"), "adir", "--model a folder"),
    *bad_numbers(("predict", "{in}/good.csv"), "--method", ("foo",)),
    *bad_outputs(("predict", "{in}/good.csv", "--model", "{in}/model_dtw.npz"), "--json", ".json"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "{in}/Dims_TRAIN.ts"),
        "dimensions", "--dataset Dims.ts", subprocess=True),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset",
        "{in}/OneClass_TRAIN.ts"), "class", "--dataset OneClass.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset",
        "{in}/Missing_TRAIN.ts"), "missing value", "--dataset Missing.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "{in}/Inf_TRAIN.ts"),
        "finite", "--dataset Inf.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset",
        "{in}/NoData_TRAIN.ts"), "@data", "--dataset NoData.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset",
        "{in}/Binary_TRAIN.ts"), "Binary_TRAIN.ts", "--dataset Binary.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset",
        "{in}/Lonely_TRAIN.ts"), "_TEST", "--dataset Lonely.ts"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "NoSuchSet"),
        "NoSuchSet", "--dataset unknown name"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "all", "GunPoint"),
        "stands alone", "--dataset all with a name"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "Tecator"),
        "regression", "--dataset a regression set"),
    BadInput(("benchmark", "--quiet", "--json", "{out}/b.json", "--dataset", "BasicMotions",
        "--method", "foo"), "foo", "--method foo"),
    *bad_outputs(("benchmark", "--dataset", "BasicMotions"), "--json", ".json"),
    BadInput(("nosuchcommand",), "nosuchcommand", "unknown subcommand"),
    BadInput((), "required", "no subcommand"),
    BadInput(("predict", "{in}/r2_fifo.csv", "--model", "{in}/model_dtw.npz", "--quiet"), "FIFO",
        "r2: predict a FIFO CSV"),
    BadInput(("predict", "{in}/r2_passwd.csv", "--model", "{in}/model_dtw.npz", "--quiet"),
        "r2_passwd.csv", "r2: predict a link to a system file: its first line not echoed",
        forbidden="SECRET"),
    BadInput(("predict", "{in}/r2_long.csv", "--model", "{in}/model_dtw.npz", "--quiet"), "samples",
        "r2: predict more than an hour at 120 Hz"),
    BadInput(("evaluate", "--data", "{in}/r2_declared.npz", "--quiet"), "declare",
        "r2: --data NPZ declaring 1e10 samples"),
    BadInput(("predict", "{in}/good.csv", "--model", "{in}/r2_kernels.npz", "--quiet"),
        "num_kernels", "r2: --model of 1e9 kernels"),
    BadInput(("evaluate", "--data", "{in}/r2_complex.npz", "--quiet"), "complex",
        "r2: --data NPZ of complex values"),
    *bad_numbers(_BASE, "--seed", ("-1", "x")),
    *bad_numbers((*_BASE2, "--out", "{out}/m.npz"), "--seed", ("-1",)),
    *bad_numbers((*_BASE2, "--out", "{out}/m.npz"), "--max-gap", ("-1",)),
    *bad_outputs((*_BASE2, "--out", "{out}/m.npz"), "--json", ".json"),
    *bad_numbers(("predict", "{in}/good.csv", "--model", "{in}/model_dtw.npz", "--quiet"), "--seed",
        ("-1",)),
    *bad_numbers(("predict", "{in}/good.csv", "--model", "{in}/model_dtw.npz", "--quiet"),
        "--max-gap", ("-1", "x")),
    *bad_numbers(("benchmark", "--dataset", "BasicMotions", "--quiet"), "--seed", ("-1",)),
)


def main_impl(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = argv
    from classification.schema import DemonstrationWarning

    warnings.simplefilter("ignore", FutureWarning)
    warnings.simplefilter("always", DemonstrationWarning)
    _show = warnings.showwarning

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, DemonstrationWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            _show(message, category, filename, lineno, file, line)

    warnings.showwarning = showwarning
    try:
        return args.func(args)
    finally:
        warnings.showwarning = _show


def main(argv=None) -> int:
    """Exit status 0, 2 on bad input (one line ``error: ...``, nothing written), 130 on Ctrl-C."""
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
