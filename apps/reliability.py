"""Reliability of the default classifier's calibrated probabilities on held-out demonstrations.

Trains (or loads from the cache) the calibrated default model of ``apps.classify predict``
(MiniRocket + temperature scaling on 5 folds, seeded synthetic set of seed 0), synthesizes
held-out demonstrations from seeds never used in training, and reports per set the
reliability table (accuracy against confidence in equal-width bins), the expected
calibration error (ECE) and the accuracy of the accepted demonstrations against a
confidence threshold; the default ``min_confidence`` is the lowest threshold at which the
accepted demonstrations of all held-out sets together are at least ``--target`` correct.

Two held-out sets, each ``--n-per-class`` demonstrations per task:

* ``in_distribution``: the default synthesizer (``synthesize_dataset(n, seed=S)``);
* ``noisier``: the same scripts with worse sensors and more left hands
  (landmark noise 4 mm / 15 mm instead of 1.5 / 6, motion capture 1 mm, half
  left-handed; seed S + 1), where the classifier does make mistakes.

Examples::

    python -m apps.reliability --json out/reliability.json --plot docs/figures/reliability.png --seed 1
    python -m apps.reliability --test --json /tmp/r.json          # smoke run: small model, few demonstrations

Exit status 0, or 2 on bad input (checked before any work; nothing is written).
"""

import sys
import time
import warnings
from pathlib import Path

from apps.common import (ArgumentParser, BadInput, UsageError, bad_numbers, bad_outputs, finite_float,
                         positive_int, prepare_output, probability, run_main, seed, write_json)
from d2a_io import atomic_open

TRAIN_SEED = 0
NOISIER = dict(landmark_noise_xy=0.004, landmark_noise_z=0.015, mocap_noise_pos=0.001, left_handed_fraction=0.5)


def build_parser():
    p = ArgumentParser(
        prog="python -m apps.reliability",
        description="Are the default classifier's probabilities honest? Reliability diagram, expected "
                    "calibration error and the choice of a default --min-confidence, measured on synthetic "
                    "demonstrations from seeds never used in training.",
        epilog="The calibrated model is the one classification.probability_calibration.default_calibrated_model() returns; "
               "its temperature is cached under .cache/classification (or $D2A_CACHE_DIR). "
               "Exit status 2 on bad input, before any work.")
    p.add_argument("--seed", type=seed, default=1,
                   help=f"seed of the held-out demonstrations (default 1; not {TRAIN_SEED}, the training seed)")
    p.add_argument("--n-per-class", type=positive_int, default=40, metavar="N",
                   help="held-out demonstrations per task and set (default 40: 240 in all)")
    p.add_argument("--method", default="minirocket", choices=("minirocket", "svm", "tsf", "dtw"),
                   help="classifier to calibrate (default minirocket, the default model of apps.classify predict)")
    p.add_argument("--bins", type=positive_int, default=10, help="confidence bins of the reliability table (default 10)")
    p.add_argument("--target", type=finite_float, default=0.99,
                   help="accuracy the accepted demonstrations must reach at the chosen min_confidence (default 0.99)")
    p.add_argument("--default", type=probability, default=None, metavar="C",
                   help="also report the sets at this threshold (default: classification.probability_calibration."
                        "DEFAULT_MIN_CONFIDENCE, the shipped default)")
    p.add_argument("--json", metavar="PATH", help="write the measured tables and the choice to PATH")
    p.add_argument("--plot", metavar="PNG", help="write the reliability diagram to PNG (.png, .svg or .pdf)")
    p.add_argument("--test", action="store_true",
                   help="smoke run: a small calibrated MiniRocket (84 kernels, 8 demonstrations per task, 3 folds) "
                        "and at most 4 held-out demonstrations per task and set")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    return p


#: Bad inputs this app must refuse (exit 2, one line naming the culprit, nothing
#: written); tests/fuzz_apps.py runs them, tests/test_fuzz_apps.py checks every option has one.
BAD_INPUTS = (
    *bad_numbers(("--test",), "--seed", ("-1", "x", "0")),
    *bad_numbers(("--test",), "--n-per-class", ("0", "1.5")),
    *bad_numbers(("--test",), "--method", ("rocket",)),
    *bad_numbers(("--test",), "--bins", ("0", "-2")),
    *bad_numbers(("--test",), "--target", ("1.5", "0", "nan")),
    *bad_numbers(("--test",), "--default", ("2", "-0.5")),
    *bad_outputs(("--test",), "--json", ".json"),
    *bad_outputs(("--test",), "--plot", ".png"),
)


def _check_args(args):
    if args.seed == TRAIN_SEED:
        raise UsageError(f"--seed {TRAIN_SEED} is the training set's seed; held-out data needs another seed")
    if not 0.0 < args.target <= 1.0:
        raise UsageError("--target must be in (0, 1]")
    prepare_output(args.json, "--json", suffixes=(".json",))
    prepare_output(args.plot, "--plot", suffixes=(".png", ".svg", ".pdf"))


def _model(args, log):
    from classification.probability_calibration import CalibratedClassifier, default_calibrated_model

    if not args.test:
        return default_calibrated_model(args.method, seed=TRAIN_SEED, progress=log)
    from classification.presets import make_classifier
    from classification.conversions import to_sktime_panel
    from classification.synthesize import clean, synthesize_dataset

    overrides = {"num_kernels": 84} if args.method == "minirocket" else {}
    ds = clean(synthesize_dataset(8, seed=TRAIN_SEED))
    clf = CalibratedClassifier(make_classifier(args.method, random_state=TRAIN_SEED, **overrides), cv=3,
                               random_state=TRAIN_SEED)
    clf.fit(to_sktime_panel(ds.series), ds.labels.astype(str))
    return clf, {"method": args.method, "calibration": "temperature", "temperature": clf.temperature_,
                 "test": True, "n_train": len(ds)}


def _held_out_sets(args):
    from classification.synthesize import SynthesisConfig, clean, synthesize_dataset

    n = min(args.n_per_class, 4) if args.test else args.n_per_class
    return {"in_distribution": clean(synthesize_dataset(n, seed=args.seed)),
            "noisier": clean(synthesize_dataset(n, seed=args.seed + 1, config=SynthesisConfig(**NOISIER)))}


def _evaluate(clf, sets, bins):
    import numpy as np

    from classification.probability_calibration import reliability
    from classification.conversions import to_sktime_panel

    out = {}
    for name, ds in sets.items():
        proba = clf.predict_proba(to_sktime_panel(ds.series))
        pred = clf.classes_[proba.argmax(axis=1)]
        truth = ds.labels.astype(str)
        conf = proba.max(axis=1)
        ok = pred == truth
        out[name] = {"reliability": reliability(conf, ok, bins),
                     "one_hot_ece": float(1.0 - ok.mean()),  # the uncalibrated model: confidence 1 always
                     "demonstrations": [{"source": d.source, "label": str(t), "predicted": str(p),
                                         "confidence": float(c)}
                                        for d, t, p, c in zip(ds.demonstrations, truth, pred, conf)],
                     "_conf": conf, "_ok": ok}
    out["pooled"] = {"_conf": np.concatenate([v["_conf"] for v in out.values()]),
                     "_ok": np.concatenate([v["_ok"] for v in out.values()])}
    out["pooled"]["reliability"] = reliability(out["pooled"]["_conf"], out["pooled"]["_ok"], bins)
    return out


def _accepted_at(result, threshold):
    import numpy as np

    m = result["_conf"] >= threshold
    return {"accepted_share": float(m.mean()), "accepted_accuracy": float(result["_ok"][m].mean()) if m.any() else None,
            "refused": int((~m).sum()), "wrong_accepted": int((m & ~result["_ok"]).sum())}


def _plot(res, choice, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax1.plot([0, 1], [0, 1], "k:", lw=1, label="perfect calibration")
    for name, style in (("in_distribution", "o-"), ("noisier", "s-")):
        rows = [b for b in res[name]["reliability"]["bins"] if b["n"]]
        ax1.plot([b["mean_confidence"] for b in rows], [b["accuracy"] for b in rows], style,
                 label=f"{name} (ECE {res[name]['reliability']['ece']:.3f})")
        for b in rows:
            ax1.annotate(str(b["n"]), (b["mean_confidence"], b["accuracy"]), fontsize=7,
                         textcoords="offset points", xytext=(3, -9))
    ax1.set(xlabel="confidence (top class probability)", ylabel="accuracy", xlim=(0, 1.02), ylim=(0, 1.02),
            title="reliability (numbers: demonstrations per bin)")
    ax1.legend(loc="lower right", fontsize=8)
    curve = choice["curve"]
    ax2.plot(curve["threshold"], curve["accepted_accuracy"], label="accuracy of the accepted")
    ax2.plot(curve["threshold"], curve["accepted_share"], label="share accepted")
    ax2.axhline(choice["target"], color="k", ls=":", lw=1, label=f"target {choice['target']:.2f}")
    if choice["min_confidence"] is not None:
        ax2.axvline(choice["min_confidence"], color="r", ls="--", lw=1,
                    label=f"min_confidence {choice['min_confidence']:.2f}")
    ax2.set(xlabel="confidence threshold", ylim=(0, 1.02), title="pooled held-out sets")
    ax2.legend(loc="lower left", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_open(path, "wb") as f:       # atomically, with the user's umask
            fig.savefig(f, dpi=110, format=path.suffix.lstrip(".").lower())
    finally:
        plt.close(fig)


def main_impl(argv=None):
    args = build_parser().parse_args(argv)
    _check_args(args)
    from classification.probability_calibration import DEFAULT_MIN_CONFIDENCE, choose_min_confidence
    from classification.schema import DemonstrationWarning

    warnings.simplefilter("ignore", FutureWarning)
    warnings.simplefilter("ignore", DemonstrationWarning)
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    t0 = time.perf_counter()
    clf, meta = _model(args, log)
    fit_s = time.perf_counter() - t0
    res = _evaluate(clf, _held_out_sets(args), args.bins)
    choice = choose_min_confidence(res["pooled"]["_conf"], res["pooled"]["_ok"], args.target)
    c = choice["min_confidence"]
    default = DEFAULT_MIN_CONFIDENCE if args.default is None else args.default
    summary = {name: {**{k: v for k, v in r.items() if not k.startswith("_")},
                      "at_min_confidence": None if c is None else _accepted_at(r, c),
                      "at_default": _accepted_at(r, default)}
               for name, r in res.items()}
    for name in ("in_distribution", "noisier", "pooled"):
        rel, s = summary[name]["reliability"], summary[name]
        print(f"{name:>15s}: {rel['n']} demonstrations, accuracy {rel['accuracy']:.3f}, mean confidence "
              f"{rel['mean_confidence']:.3f}, ECE {rel['ece']:.3f}")
        for what, at in (("min_confidence", s["at_min_confidence"]), (f"default {default:.2f}", s["at_default"])):
            if at is not None:
                acc = "-" if at["accepted_accuracy"] is None else f"{at['accepted_accuracy']:.3f}"
                print(f"{'':>17s}at {what}: {at['accepted_share']:.3f} accepted ({acc} correct), "
                      f"{at['refused']} refused, {at['wrong_accepted']} wrong accepted")
    print(f"min_confidence = {'none meets the target' if c is None else f'{c:.3f}'} "
          f"(lowest threshold with the accepted >= {args.target:.2f} correct, pooled held-out sets)")
    out = {"command": " ".join(["python -m apps.reliability"] + (sys.argv[1:] if argv is None else list(argv))),
           "model": meta, "fit_s": fit_s, "seed": args.seed, "train_seed": TRAIN_SEED, "noisier_config": NOISIER,
           "rule": f"lowest confidence threshold at which the accepted held-out demonstrations (both sets pooled) "
                   f"are >= {args.target} correct", "min_confidence": c, "default_min_confidence": default, "choice": choice, "sets": summary}
    if args.plot:
        title = (f"{meta['method']} + temperature scaling (T = {meta['temperature']:.3f}), held-out seeds "
                 f"{args.seed} / {args.seed + 1}")
        _plot(res, choice, args.plot, title)
    if args.json:
        write_json(args.json, out)
    return 0


def main(argv=None) -> int:
    return run_main(main_impl, argv)


if __name__ == "__main__":
    sys.exit(main())
