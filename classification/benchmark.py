"""Benchmarks on public data: archive accuracy, and 1-NN DTW speed against other libraries.

Archive data sets come from sktime's bundled ``datasets/data`` folder (read offline with our
own ``.ts`` reader) on their standard train/test split, or from ``.ts`` paths.

Peers of the speed benchmark (the optional ``bench`` extra: aeon, tslearn, dtaidistance;
sktime is a core dependency) each run 1-NN with DTW, full window, on the same data; each is
warmed up first (numba compilation is timed separately as ``compile_s``), then its
predict time is the best of ``repeats`` runs, single-threaded: wall time ``predict_s`` and
CPU time ``predict_cpu_s`` (steadier on a shared machine).
"""

from __future__ import annotations

import importlib.util
import time
import warnings

import numpy as np

from .archive import load_archive
from .conversions import to_sktime_panel
from .presets import make_classifier
from .dtw import kneighbors

#: published accuracies on the standard split (UCR/UEA archive and the MiniRocket paper)
PUBLISHED = {
    "GunPoint": {"dtw": 0.907, "tsf": 0.973, "minirocket": 0.992},
    "OSULeaf": {"dtw": 0.591, "minirocket": 0.958},  # UCR archive: 1-NN DTW full window error 0.409
}
#: measured by the issue's author with sktime, aeon, tslearn, dtaidistance (1-NN DTW) and
#: sktime's TSF with a column concatenator, on the same splits
ISSUE_MEASURED = {
    "GunPoint": {"dtw": 0.907, "tsf-concat": 0.947, "svm": 0.81},
    "BasicMotions": {"dtw": 0.975, "tsf-concat": 1.000, "svm": 0.85},
    "JapaneseVowels": {"dtw": 0.949, "tsf-concat": 0.970, "svm": 0.98},
}

ARCHIVE_METHODS = ("dtw", "svm", "tsf", "tsf-concat", "minirocket")


def archive_benchmark(names, methods=ARCHIVE_METHODS, seed=0, progress=None):
    """Accuracy, fit and predict seconds of each method on each data set's standard split.

    ``fit_s`` includes any compilation at first use; ``predict_s`` is timed after a warm-up
    prediction of two test series (``warmup_s``)."""
    results = []
    jobs = [(n, m) for n in names for m in methods]
    bar = progress(total=len(jobs), desc="benchmark") if progress else None
    cache = {}
    for name, method in jobs:
        if name not in cache:
            cache[name] = load_archive(name)
        Xtr, ytr, Xte, yte = cache[name]
        over = {"verbose": True} if (method == "svm" and progress is not None) else {}  # the search's bar
        clf = make_classifier(method, random_state=seed, archive=True, **over)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            clf.fit(to_sktime_panel(Xtr), ytr)
            t1 = time.perf_counter()
            clf.predict(to_sktime_panel(Xte[:2]))  # warm-up: numba compilation is not predict time
            t1b = time.perf_counter()
            pred = clf.predict(to_sktime_panel(Xte))
        t2 = time.perf_counter()
        label = str(name).rsplit("/", 1)[-1].replace("_TRAIN.ts", "")
        results.append({
            "dataset": label, "method": method,
            "k": int(clf.n_neighbors_) if method == "dtw" else None,
            "window": None if method != "dtw" else clf.window,
            "accuracy": float(np.mean(pred == yte)),
            "fit_s": t1 - t0, "predict_s": t2 - t1b, "warmup_s": t1b - t1,
            "fit_predict_s": (t1 - t0) + (t2 - t1), "best_params": getattr(clf, "best_params_", None),
            "n_train": len(Xtr), "n_test": len(Xte), "n_channels": int(Xtr[0].shape[1]),
            "length_min": int(min(x.shape[0] for x in Xtr)), "length_max": int(max(x.shape[0] for x in Xtr)),
            "published": PUBLISHED.get(label, {}).get(method),
            "issue_measured": ISSUE_MEASURED.get(label, {}).get(method),
        })
        if bar is not None:
            bar.set_postfix_str(f"{label} {method} {results[-1]['accuracy']:.3f}")
            bar.update(1)
    if bar is not None:
        bar.close()
    return results


# ---------------------------------------------------------------------------------------
# DTW speed


def available_peers():
    return [p for p in ("sktime", "aeon", "tslearn", "dtaidistance") if importlib.util.find_spec(p) is not None]


def _peer_runner(lib, Xtr, ytr):
    """Returns (warmup(), predict(Xte) -> labels) for a peer library, or raises RuntimeError."""
    equal = len({x.shape for x in Xtr}) == 1
    if lib == "sktime":
        from sktime.classification.distance_based import KNeighborsTimeSeriesClassifier

        if not equal:
            raise RuntimeError("sktime's KNeighborsTimeSeriesClassifier refuses unequal-length data")
        clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, distance="dtw")
        clf.fit(to_sktime_panel(Xtr), ytr)
        return lambda X: clf.predict(to_sktime_panel(X))
    if lib == "aeon":
        from aeon.classification.distance_based import KNeighborsTimeSeriesClassifier

        clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, distance="dtw", n_jobs=1)
        conv = (lambda X: np.stack([x.T for x in X])) if equal else (lambda X: [np.ascontiguousarray(x.T) for x in X])
        clf.fit(conv(Xtr), ytr)
        return lambda X: clf.predict(conv(X))
    if lib == "tslearn":
        from tslearn.neighbors import KNeighborsTimeSeriesClassifier
        from tslearn.utils import to_time_series_dataset

        clf = KNeighborsTimeSeriesClassifier(n_neighbors=1, metric="dtw", n_jobs=1)
        clf.fit(to_time_series_dataset(Xtr), ytr)
        return lambda X: clf.predict(to_time_series_dataset(X))
    if lib == "dtaidistance":
        from dtaidistance import dtw, dtw_ndim

        ntr = len(Xtr)
        univariate = Xtr[0].shape[1] == 1

        def predict(X):
            if univariate:
                series = [np.ascontiguousarray(x[:, 0], dtype=np.double) for x in Xtr] + \
                         [np.ascontiguousarray(x[:, 0], dtype=np.double) for x in X]
                D = dtw.distance_matrix_fast(series, block=((0, ntr), (ntr, ntr + len(X))), compact=False,
                                             parallel=False)
            else:
                series = [np.ascontiguousarray(x, dtype=np.double) for x in Xtr] + \
                         [np.ascontiguousarray(x, dtype=np.double) for x in X]
                D = dtw_ndim.distance_matrix_fast(series, block=((0, ntr), (ntr, ntr + len(X))), compact=False,
                                                  parallel=False)
            D = np.asarray(D)[:ntr, ntr:]
            return np.asarray(ytr)[np.argmin(D, axis=0)]

        return predict
    raise RuntimeError(f"unknown library {lib!r}")


def _time_predict(fn, X, repeats, cpu=None):
    """Best wall time of ``repeats`` runs; ``cpu`` (a dict) receives the best CPU time."""
    best = np.inf
    best_cpu = np.inf
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        c0 = time.process_time()
        out = fn(X)
        best_cpu = min(best_cpu, time.process_time() - c0)
        best = min(best, time.perf_counter() - t0)
    if cpu is not None:
        cpu["cpu"] = best_cpu
    return best, out


def speed_benchmark(name, Xtr, ytr, Xte, yte, libraries=None, repeats=3, progress=None):
    """1-NN DTW full window: predict time, compile time, accuracy and agreement per library.

    The reference predictions are our brute-force search (every DTW in full, ties to the
    lower training index)."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats = {repeats!r}: must be an integer >= 1")
    from .dtw_knn import DTWKNNClassifier

    libraries = ["ours"] + (available_peers() if libraries is None else [lib for lib in libraries if lib != "ours"])
    ytr = np.asarray(ytr)
    yte = np.asarray(yte)
    ref_idx, _ = kneighbors(Xte, Xtr, 1, method="brute")
    ref = ytr[ref_idx[:, 0]]
    results = []
    for lib in libraries:
        row = {"dataset": name, "library": lib}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                if lib == "ours":
                    clf = DTWKNNClassifier(n_neighbors=1, window=None, scale=False)
                    clf.fit(to_sktime_panel(Xtr), ytr)
                    # our native input: a list of (n_timepoints, n_channels) arrays
                    fn = lambda X, clf=clf: clf.predict(list(X))  # noqa: E731
                else:
                    fn = _peer_runner(lib, Xtr, ytr)
                fn(Xte[:2])  # warm-up: compilation
                row["compile_s"] = time.perf_counter() - t0
                cpu = {}
                row["predict_s"], pred = _time_predict(fn, Xte, repeats, cpu)
                row["predict_cpu_s"] = cpu["cpu"]
                if lib == "ours":  # the same through sktime's input checks and conversion
                    row["predict_sktime_api_s"], pred_api = _time_predict(
                        lambda X: clf.predict(to_sktime_panel(X)), Xte, repeats)
                    if not np.array_equal(np.asarray(pred_api), np.asarray(pred)):
                        raise RuntimeError("sktime-API predictions differ from the native ones")
            pred = np.asarray(pred).astype(ytr.dtype)
            row["accuracy"] = float(np.mean(pred == yte))
            row["agrees_with_reference"] = bool(np.array_equal(pred, ref))
            row["n_disagreements"] = int((pred != ref).sum())
        except (RuntimeError, ValueError, TypeError) as e:
            row.update(predict_s=None, compile_s=None, accuracy=None, agrees_with_reference=None,
                       skipped=f"{type(e).__name__}: {e}")
        results.append(row)
        if progress:
            progress(row)
    ours = next(r for r in results if r["library"] == "ours")
    peers = [r for r in results if r["library"] != "ours" and r.get("predict_s")]
    for r in peers:
        r["ratio_ours_over_this"] = ours["predict_s"] / r["predict_s"]
        r["ratio_ours_over_this_cpu"] = ours["predict_cpu_s"] / r["predict_cpu_s"]
    if peers:
        fastest = min(peers, key=lambda r: r["predict_s"])
        ours["fastest_peer"] = fastest["library"]
        ours["ratio_to_fastest_peer"] = ours["predict_s"] / fastest["predict_s"]
        fastest_cpu = min(peers, key=lambda r: r["predict_cpu_s"])
        ours["fastest_peer_cpu"] = fastest_cpu["library"]
        ours["ratio_to_fastest_peer_cpu"] = ours["predict_cpu_s"] / fastest_cpu["predict_cpu_s"]
    return results
