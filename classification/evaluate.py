"""The thesis's evaluation (section 6.1), done honestly.

* Hold-out as in the thesis: a test set of 8 demonstrations per class (24 of 93), chosen
  by the seed; Table 6.1 (accuracy, per-class precision, recall, f1) for each method.
* A 24-sample test set has a standard error of about 8 % in accuracy, so the same methods
  are also run on ``n_splits`` (>= 20) repeated stratified splits of the same size and
  reported as mean +- standard deviation.
* Figure 6.1: DTW+kNN hold-out accuracy over k, on full-length and on cropped (last 40
  frames) series. Unlike the thesis, the k of the DTW+kNN row is chosen by leave-one-out
  cross-validation on the training set only; the curve shows what choosing k on the test
  set (the thesis's "best result for each k") would give.
* Figure 6.2: confusion matrices of the hold-out.

Methods (the thesis's columns plus MiniRocket): TSF (all 34 channels), TSF with fewer hand
features (landmarks 0, 4, 8 - wrist, thumb tip, index tip - plus the object), TSF without
object information (the 27 hand channels), DTW+kNN, SVM, MiniRocket.
"""

from __future__ import annotations

import time

import numpy as np

from .conversions import to_sktime_panel
from .presets import make_classifier
from .labels import SHORT
from .schema import CHANNELS, HAND_CHANNELS, OBJECT_CHANNELS, TASKS, Dataset
from .dtw import kneighbors, vote

FEWER_HAND = tuple(f"{n}_{a}" for n in ("wrist", "thumb_tip", "index_tip") for a in "xyz")

#: name -> (method, channels)
EVAL_METHODS = {
    "TSF": ("tsf", CHANNELS),
    "TSF fewer hand features": ("tsf", FEWER_HAND + OBJECT_CHANNELS),
    "TSF without object": ("tsf", HAND_CHANNELS),
    "DTW+kNN": ("dtw", CHANNELS),
    "SVM": ("svm", CHANNELS),
    "MiniRocket": ("minirocket", CHANNELS),
}

#: the thesis's Table 6.1 (0: pick-and-place, 1: peg-in-hole, 2: screw)
THESIS_TABLE_6_1 = {
    "TSF": {"accuracy": 0.88, "precision": [0.78, 0.86, 1.00], "recall": [0.88, 0.75, 1.00], "f1": [0.82, 0.80, 1.00]},
    "TSF fewer hand features": {"accuracy": 0.83, "precision": [0.75, 0.75, 1.00], "recall": [0.75, 0.75, 1.00],
                                "f1": [0.75, 0.75, 1.00]},
    "TSF without object": {"accuracy": 0.75, "precision": [0.67, 0.75, 0.88], "recall": [1.00, 0.38, 0.88],
                           "f1": [0.80, 0.50, 0.88]},
    "DTW+kNN": {"accuracy": 0.79, "precision": [0.70, 0.75, 1.00], "recall": [0.88, 0.75, 0.75], "f1": [0.78, 0.75, 0.86]},
    "SVM": {"accuracy": 0.38, "precision": [1.00, 0.35, 0.00], "recall": [0.12, 1.00, 0.00], "f1": [0.22, 0.52, 0.00]},
}


def select_channels(series, channels):
    idx = [CHANNELS.index(c) for c in channels]
    return [np.ascontiguousarray(s[:, idx]) for s in series]


def holdout_split(labels, n_per_class=8, seed=0):
    """Test indices: ``n_per_class`` of each class drawn with the seed; the rest train."""
    labels = np.asarray(labels)
    rng = np.random.default_rng(seed)
    test = np.concatenate([rng.choice(np.flatnonzero(labels == c), n_per_class, replace=False)
                           for c in sorted(set(labels.tolist()))])
    test = np.sort(test)
    train = np.setdiff1d(np.arange(len(labels)), test)
    return train, test


def repeated_splits(labels, n_splits=20, n_per_class=8, seed=0):
    ss = np.random.SeedSequence(seed)
    return [holdout_split(labels, n_per_class, int(s.generate_state(1)[0])) for s in ss.spawn(n_splits)]


def scores(y_true, y_pred, classes):
    from sklearn.metrics import confusion_matrix, precision_recall_fscore_support

    p, r, f, _ = precision_recall_fscore_support(y_true, y_pred, labels=classes, zero_division=0)
    return {
        "accuracy": float(np.mean(np.asarray(y_true) == np.asarray(y_pred))),
        "precision": [float(v) for v in p],
        "recall": [float(v) for v in r],
        "f1": [float(v) for v in f],
        "confusion": confusion_matrix(y_true, y_pred, labels=classes).tolist(),
    }


def run_method(name, series, labels, train, test, classes, seed=0, test_mode=False):
    method, channels = EVAL_METHODS[name]
    X = select_channels(series, channels)
    overrides = {}
    if test_mode:
        overrides = {"tsf": {"n_estimators": 20}, "minirocket": {"num_kernels": 840},
                     "svm": {"C_grid": (1.0, 10.0), "gamma_grid": ("scale",)}, "dtw": {"k_grid": (1, 3)}}.get(method, {})
    clf = make_classifier(method, random_state=seed, **overrides)
    t0 = time.perf_counter()
    clf.fit(to_sktime_panel([X[i] for i in train]), labels[train])
    t1 = time.perf_counter()
    pred = clf.predict(to_sktime_panel([X[i] for i in test]))
    t2 = time.perf_counter()
    out = scores(labels[test], pred, classes)
    out.update(fit_s=t1 - t0, predict_s=t2 - t1)
    if method == "dtw":
        out["k"] = int(clf.n_neighbors_)
        out["cv_accuracy"] = {str(k): v for k, v in clf.cv_accuracy_.items()}
    if method == "svm":
        out["best_params"] = {k: (v if isinstance(v, (str, int, float)) else str(v)) for k, v in clf.best_params_.items()}
    return out


def dtw_k_curve(series, labels, train, test, classes, ks, n_timepoints=None):
    """Hold-out accuracy of DTW+kNN (channel-standardised, as the DTW+kNN row) for each k."""
    from .dtw_knn import DTWKNNClassifier

    clf = DTWKNNClassifier(n_neighbors=max(ks), scale=True, n_timepoints=n_timepoints)
    clf.fit(to_sktime_panel([series[i] for i in train]), labels[train])
    q = clf._prep([series[i] for i in test])
    kmax = min(max(ks), len(train))
    idx, d2 = kneighbors(q, clf.train_series_, kmax)
    ytr = labels[train]
    acc = []
    for k in ks:
        _, pred = vote(ytr[idx[:, :k]], d2[:, :k], clf.classes_, "uniform")
        acc.append(float((clf.classes_[pred] == labels[test]).mean()))
    return acc


def evaluate(dataset: Dataset, *, n_splits=20, seed=0, methods=None, ks=tuple(range(1, 16)), n_per_class=8,
             progress=None, test_mode=False):
    """Run the evaluation; returns a JSON-ready dict. ``progress``: a tqdm-like factory or None."""
    series = dataset.series
    labels = np.asarray([str(v) for v in dataset.labels])
    present = set(labels.tolist())
    classes = [t for t in TASKS if t in present] + sorted(present - set(TASKS))  # the thesis's 0, 1, 2
    methods = list(EVAL_METHODS) if methods is None else list(methods)
    for m in methods:
        if m not in EVAL_METHODS:
            raise ValueError(f"unknown method {m!r}; choose from {list(EVAL_METHODS)}")
    counts = {c: int((labels == c).sum()) for c in classes}
    if min(counts.values()) <= n_per_class:
        raise ValueError(f"each class needs more than {n_per_class} demonstrations, got {counts}")
    train, test = holdout_split(labels, n_per_class, seed)
    splits = repeated_splits(labels, n_splits, n_per_class, seed)
    total = len(methods) * (1 + len(splits)) + (2 if "DTW+kNN" in methods else 0)
    bar = progress(total=total, desc="evaluate") if progress else None

    def tick(msg):
        if bar is not None:
            bar.set_postfix_str(msg)
            bar.update(1)

    holdout = {}
    for m in methods:
        holdout[m] = run_method(m, series, labels, train, test, classes, seed, test_mode)
        tick(f"hold-out {m}")
    curve = None
    if "DTW+kNN" in methods:
        ks = [k for k in ks if k <= len(train)]
        curve = {"k": list(ks),
                 "full": dtw_k_curve(series, labels, train, test, classes, ks)}
        tick("k curve full")
        curve["cropped"] = dtw_k_curve(series, labels, train, test, classes, ks, n_timepoints=40)
        tick("k curve cropped")
    repeated = {m: {"accuracy": [], "precision": [], "recall": [], "f1": [], "k": []} for m in methods}
    for si, (tr, te) in enumerate(splits):
        for m in methods:
            r = run_method(m, series, labels, tr, te, classes, seed, test_mode)
            for key in ("accuracy", "precision", "recall", "f1"):
                repeated[m][key].append(r[key])
            if "k" in r:
                repeated[m]["k"].append(r["k"])
            tick(f"split {si + 1} {m}")
    if bar is not None:
        bar.close()
    summary = {}
    for m, r in repeated.items():
        acc = np.asarray(r["accuracy"])
        summary[m] = {
            "accuracy_mean": float(acc.mean()) if acc.size else None,
            "accuracy_std": float(acc.std(ddof=1)) if acc.size > 1 else None,
            "accuracies": [float(a) for a in acc],
            "precision_mean": np.mean(r["precision"], axis=0).tolist() if acc.size else None,
            "recall_mean": np.mean(r["recall"], axis=0).tolist() if acc.size else None,
            "f1_mean": np.mean(r["f1"], axis=0).tolist() if acc.size else None,
        }
        if r["k"]:
            summary[m]["k_chosen"] = [int(k) for k in r["k"]]
    return {
        "classes": classes,
        "n": int(len(labels)),
        "counts": counts,
        "seed": int(seed),
        "n_test_per_class": int(n_per_class),
        "holdout": {"test_indices": test.tolist(), "results": holdout},
        "repeated": {"n_splits": len(splits), "results": summary},
        "dtw_k_curve": curve,
        "thesis_table_6_1": THESIS_TABLE_6_1,
    }


def table_6_1_markdown(result) -> str:
    """Markdown table in the thesis's layout, with mean +- std of the repeated splits."""
    methods = list(result["holdout"]["results"])
    classes = result["classes"]
    hold = result["holdout"]["results"]
    rep = result["repeated"]["results"]
    head = "| | " + " | ".join(methods) + " |\n|---|" + "---|" * len(methods) + "\n"
    rows = ["| Accuracy (hold-out) | " + " | ".join(f"{hold[m]['accuracy']:.2f}" for m in methods) + " |"]
    if rep[methods[0]]["accuracy_mean"] is not None:
        rows.append(f"| Accuracy ({result['repeated']['n_splits']} splits, mean ± std) | " + " | ".join(
            f"{rep[m]['accuracy_mean']:.2f} ± {(rep[m]['accuracy_std'] or 0):.2f}" for m in methods) + " |")
    for key, label in (("precision", "Precision"), ("recall", "Recall"), ("f1", "f1-score")):
        for ci, c in enumerate(classes):
            rows.append(f"| {label}({ci}: {c}) | " + " | ".join(f"{hold[m][key][ci]:.2f}" for m in methods) + " |")
    return head + "\n".join(rows) + "\n"


def plot(result, out_dir):
    """figure_6_1.png (accuracy over k), figure_6_2.png (confusion matrices), accuracy.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    curve = result.get("dtw_k_curve")
    if curve:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), sharey=True)
        for ax, key, title in zip(axes, ("full", "cropped"), ("(a) full length", "(b) cropped to 40 frames")):
            ax.plot(curve["k"], curve[key], "o-")
            ax.set_xlabel("k")
            ax.set_title(title)
            ax.grid(True, alpha=0.3)
        axes[0].set_ylabel("hold-out accuracy")
        fig.suptitle("Figure 6.1: DTW+kNN accuracy over k")
        fig.tight_layout()
        p = out_dir / "figure_6_1.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(p)
    hold = result["holdout"]["results"]
    classes = result["classes"]
    ticks = [SHORT.get(c, c) for c in classes]
    fig, axes = plt.subplots(1, len(hold), figsize=(3.0 * len(hold), 3.2))
    axes = np.atleast_1d(axes)
    for ax, (m, r) in zip(axes, hold.items()):
        cm = np.asarray(r["confusion"])
        ax.imshow(cm, cmap="Blues")
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                ax.text(j, i, str(cm[i, j]), ha="center", va="center")
        ax.set_xticks(range(len(classes)), ticks)
        ax.set_yticks(range(len(classes)), ticks)
        ax.set_title(f"{m}\nacc {r['accuracy']:.2f}", fontsize=9)
        ax.set_xlabel("predicted")
    axes[0].set_ylabel("true")
    fig.tight_layout()
    p = out_dir / "figure_6_2.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(p)
    rep = result["repeated"]["results"]
    if all(rep[m]["accuracy_mean"] is not None for m in rep):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        names = list(rep)
        ax.bar(range(len(names)), [rep[m]["accuracy_mean"] for m in names],
               yerr=[rep[m]["accuracy_std"] or 0 for m in names], capsize=4)
        ax.set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=8)
        ax.set_ylabel("accuracy")
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{result['repeated']['n_splits']} repeated stratified splits (mean ± std)")
        fig.tight_layout()
        p = out_dir / "accuracy_repeated.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(p)
    return written
