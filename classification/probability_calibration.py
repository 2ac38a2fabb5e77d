"""Honest class probabilities: temperature scaling on cross-validated scores (issue 12, item 2).

MiniRocket's ridge classifier has no probabilities (its ``predict_proba`` is one-hot), nor
has an SVM without Platt scaling. :class:`CalibratedClassifier` wraps such a classifier:

1. out-of-fold decision scores s (n, K): the wrapped classifier is re-fitted on ``cv``
   stratified folds and scores the fold it did not see (:func:`decision_scores`: the ridge's
   or the SVM's decision values, else the log of the wrapped ``predict_proba``);
2. one temperature T > 0 is fitted to them, p = softmax(s / T), by minimising the
   cross-entropy against Platt's smoothed targets (the true class of a sample gets
   (n_c + 1) / (n_c + 2), n_c the number of samples of its class, the other classes share
   the rest): on perfectly separated folds the fit stays finite, and no sample is ever given
   more confidence than 93 demonstrations can support;
3. the wrapped classifier is fitted on all the data; ``predict`` is its own prediction
   and ``predict_proba`` its softmax(s / T) (a temperature does not change the argmax of
   the scores, which is the prediction for MiniRocket and TSF; an SVC predicts by
   one-vs-one votes, which its one-vs-rest decision values follow except at near-ties).

Which estimators give honest probabilities without the wrapper is answered by
:func:`proba_is_calibrated` (sktime has no tag for it; see its docstring).

:func:`default_calibrated_model` is the calibrated version of the default model of
``apps.classify predict`` (``model_io.default_model``: MiniRocket, seed 0, trained on the
seeded synthetic set); the fitted temperature is cached beside it. :func:`reliability`
computes the reliability table, the expected calibration error and the accuracy of the
accepted demonstrations against a confidence threshold.
"""

import json
import math
from pathlib import Path

import numpy as np
from sktime.classification.base import BaseClassifier

from .estimator_base import COMMON_TAGS
from .minirocket import MiniRocketClassifier
from .svm import SVMClassifier
from .presets import make_classifier
from .conversions import to_series_list

__all__ = ["DEFAULT_MIN_CONFIDENCE", "CalibratedClassifier", "decision_scores", "proba_is_calibrated", "fit_temperature", "softmax",
           "default_calibrated_model", "calibrated_model_file", "calibration_cache_path", "reliability", "choose_min_confidence"]

#: Refuse to act below this calibrated confidence (docs/classification.md, "Calibrated
#: confidence"): the lowest threshold at which the accepted held-out demonstrations were
#: >= 99 % correct was 0.769, 0.807 and 0.836 on three held-out seeds (600 demonstrations
#: each, ``python -m apps.reliability --n-per-class 100 --seed 1|3|5``); the largest,
#: rounded up to the next 0.05.
DEFAULT_MIN_CONFIDENCE = 0.85

_LOG_FLOOR = 1e-3  # probabilities below this are clipped before the log (vote fractions of 0)


def softmax(scores, temperature=1.0) -> np.ndarray:
    """Row-wise softmax of ``scores / temperature`` (n, K)."""
    z = np.asarray(scores, dtype=float) / float(temperature)
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def _as_columns(scores, n_classes):
    """sklearn's binary decision values (n,) -> (n, 2) = [-s, s]."""
    s = np.asarray(scores, dtype=float)
    if s.ndim == 1:
        s = np.stack([-s, s], axis=1) / 2.0
    if s.shape[1] != n_classes:
        raise ValueError(f"{s.shape[1]} score columns for {n_classes} classes")
    return s


def decision_scores(estimator, X) -> np.ndarray:
    """(n, K) scores of a fitted classifier, columns in ``estimator.classes_`` order.

    MiniRocket: the ridge's decision values; SVM: the SVC's decision values (one-vs-rest);
    any other classifier: log of its ``predict_proba``, clipped at 1e-3. ``X`` is an sktime
    panel (numpy3D or df-list) or a list of (n_timepoints, n_channels) arrays.
    """
    k = len(estimator.classes_)
    if isinstance(estimator, MiniRocketClassifier):
        F = np.asarray(estimator.transformer_.transform(estimator._apply_length(to_series_list(X))))
        return _reorder(_as_columns(estimator.ridge_.decision_function(F), k), estimator.ridge_.classes_, estimator)
    if isinstance(estimator, SVMClassifier):
        pipe = estimator.pipeline_
        return _reorder(_as_columns(pipe.decision_function(estimator._features(X)), k), pipe.classes_, estimator)
    return np.log(np.clip(estimator.predict_proba(X), _LOG_FLOOR, 1.0))


def _reorder(scores, score_classes, estimator):
    cols = [list(score_classes).index(c) for c in estimator.classes_]
    return scores[:, cols]


def proba_is_calibrated(estimator) -> bool:
    """Whether ``predict_proba`` is fitted to held-out data (an honest probability).

    True: :class:`CalibratedClassifier`; ``SVMClassifier(calibrate=True)`` (Platt scaling on
    cross-validated decision values). False: MiniRocket (one-hot), an uncalibrated SVM
    (one-hot), TSF (fractions of tree votes) and DTW-kNN (fractions of neighbour votes):
    probabilities by construction, not calibrated. sktime's registry has no such tag (its
    ``check_estimator`` refuses unknown tags), so this function is the declaration; the
    standard ``capability:predict_proba`` tag stays True for all, as sktime defines it.
    """
    if isinstance(estimator, CalibratedClassifier):
        return True
    if isinstance(estimator, SVMClassifier):
        return bool(estimator.calibrate)
    return False


def _smoothed_targets(y_idx, n_classes):
    """Platt's targets: (n_c + 1) / (n_c + 2) on the true class, the rest shared equally."""
    counts = np.bincount(y_idx, minlength=n_classes)
    on = (counts[y_idx] + 1.0) / (counts[y_idx] + 2.0)
    T = np.repeat(((1.0 - on) / max(n_classes - 1, 1))[:, None], n_classes, axis=1)
    T[np.arange(len(y_idx)), y_idx] = on
    return T


def fit_temperature(scores, y_idx, bounds=(1e-3, 1e3)) -> float:
    """Temperature minimising the cross-entropy of softmax(scores / T) against Platt's targets.

    ``y_idx``: (n,) integer class index of each row. Searched in log T within ``bounds``.
    """
    from scipy.optimize import minimize_scalar

    scores = np.asarray(scores, dtype=float)
    targets = _smoothed_targets(np.asarray(y_idx, dtype=int), scores.shape[1])

    def loss(log_t):
        z = scores / math.exp(log_t)
        z = z - z.max(axis=1, keepdims=True)
        log_p = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
        return float(-(targets * log_p).sum(axis=1).mean())

    res = minimize_scalar(loss, bounds=(math.log(bounds[0]), math.log(bounds[1])), method="bounded",
                          options={"xatol": 1e-6})
    return float(math.exp(res.x))


def _take(X, idx):
    return X[idx] if isinstance(X, np.ndarray) else [X[i] for i in idx]


class CalibratedClassifier(BaseClassifier):
    """A classifier with probabilities from temperature scaling of cross-validated scores.

    Parameters
    ----------
    estimator : sktime classifier of this package (unfitted; cloned for every fit)
    cv : int, default 5
        Stratified folds for the out-of-fold scores (limited by the smallest class).
    temperature : float or None, default None
        None: fitted on the out-of-fold scores. A number: used as given, no folds (to
        rebuild a calibrated model from a stored temperature with a single fit).
    random_state : int or None, default None
        Seed of the fold shuffling.

    Attributes
    ----------
    estimator_ : the wrapped classifier fitted on all the data.
    temperature_ : float, T of p = softmax(s / T).
    oof_scores_ : (n, K) out-of-fold scores (None when ``temperature`` was given).
    oof_proba_ : (n, K) out-of-fold calibrated probabilities (None likewise).
    n_folds_ : int, folds used (0: temperature given, or too few samples; then T = 1 if None).

    Examples
    --------
    >>> import numpy as np
    >>> from classification.probability_calibration import CalibratedClassifier
    >>> from classification.minirocket import MiniRocketClassifier
    >>> X = np.random.default_rng(0).normal(size=(12, 2, 12))
    >>> y = np.array(["a", "b"] * 6)
    >>> clf = CalibratedClassifier(MiniRocketClassifier(num_kernels=84, random_state=0), cv=3, random_state=0)
    >>> clf.fit(X, y).predict_proba(X).shape
    (12, 2)
    """

    _tags = {**COMMON_TAGS, "capability:random_state": True}

    def __init__(self, estimator, cv=5, temperature=None, random_state=None):
        self.estimator = estimator
        self.cv = cv
        self.temperature = temperature
        self.random_state = random_state
        super().__init__()

    def _fit(self, X, y):
        from sklearn.base import clone

        y = np.asarray(y)
        self.oof_scores_ = self.oof_proba_ = None
        self.n_folds_ = 0
        if self.temperature is not None:
            if not float(self.temperature) > 0:
                raise ValueError("temperature must be > 0")
            self.temperature_ = float(self.temperature)
        else:
            self.temperature_ = self._cross_validated_temperature(X, y)
        self.estimator_ = clone(self.estimator).fit(X, y)
        return self

    def _cross_validated_temperature(self, X, y):
        from sklearn.base import clone
        from sklearn.model_selection import StratifiedKFold

        y_idx = np.searchsorted(self.classes_, y)
        folds = int(min(self.cv, np.bincount(y_idx).min()))
        if folds < 2:
            return 1.0
        scores = np.zeros((len(y), len(self.classes_)))
        split = StratifiedKFold(folds, shuffle=True, random_state=0 if self.random_state is None else self.random_state)
        for train, test in split.split(np.zeros(len(y)), y):  # every class in every training part
            part = clone(self.estimator).fit(_take(X, train), y[train])
            scores[test] = decision_scores(part, _take(X, test))
        self.n_folds_ = folds
        self.oof_scores_ = scores
        temperature = fit_temperature(scores, y_idx)
        self.oof_proba_ = softmax(scores, temperature)
        return temperature

    def _predict_proba(self, X):
        return softmax(decision_scores(self.estimator_, X), self.temperature_)

    def _predict(self, X):
        return self.estimator_.predict(X)

    @classmethod
    def get_test_params(cls, parameter_set="default"):
        return [{"estimator": MiniRocketClassifier(num_kernels=84, random_state=0), "cv": 2, "random_state": 0},
                {"estimator": MiniRocketClassifier(num_kernels=84, random_state=1), "temperature": 0.5}]


# ---------------------------------------------------------------------------------------
# the default model of apps.classify predict, calibrated


def calibration_cache_path(method="minirocket", seed=0) -> Path:
    """Where the default model's fitted temperature is cached (beside model_io's default model)."""
    from .model_io import cache_dir

    return cache_dir() / f"default-{method}-seed{seed}-temperature.json"


def default_calibrated_model(method="minirocket", seed=0, cv=5, progress=print):
    """The default model of ``apps.classify predict`` with calibrated probabilities.

    Returns ``(classifier, meta)`` like ``model_io.default_model``: a fitted
    :class:`CalibratedClassifier` around ``make_classifier(method, random_state=seed)``,
    trained on ``clean(synthesize_dataset(seed=seed))`` (93 demonstrations). At first use
    the temperature is fitted on ``cv`` folds (cv + 1 fits) and cached as JSON at
    :func:`calibration_cache_path`; later calls fit the classifier once with that
    temperature (as ``model_io.load_model`` re-fits its stored model).
    """
    from .conversions import to_sktime_panel
    from .synthesize import clean, synthesize_dataset

    path = calibration_cache_path(method, seed)
    ds = clean(synthesize_dataset(seed=seed))
    X, y = to_sktime_panel(ds.series), np.array([str(v) for v in ds.labels])
    meta = {"method": method, "calibration": "temperature", "seed": int(seed), "n_train": len(y),
            "data": f"synthetic seed {seed}"}
    stored = _read_cached_temperature(path, method, seed, cv)
    if stored is not None:
        clf = CalibratedClassifier(make_classifier(method, random_state=seed), temperature=stored["temperature"])
        meta.update(stored)
        return clf.fit(X, y), meta
    if progress:
        progress(f"calibrating the default {method} model on the synthetic data set (seed {seed}, {cv} folds); "
                 f"temperature cached at {path}")
    clf = CalibratedClassifier(make_classifier(method, random_state=seed), cv=cv, random_state=seed).fit(X, y)
    record = {"method": method, "seed": int(seed), "cv": int(cv), "n_folds": clf.n_folds_,
              "temperature": clf.temperature_,
              "oof_accuracy": float((clf.classes_[clf.oof_proba_.argmax(axis=1)] == y).mean()),
              "oof_mean_confidence": float(clf.oof_proba_.max(axis=1).mean())}
    _write_json_atomic(path, record)
    meta.update(record)
    return clf, meta


def calibrated_model_file(path, cv=5):
    """A model file of ``apps.classify train`` with calibrated probabilities: ``(classifier, meta)``.

    The stored classifier (``model_io.load_model``: its parameters and the hyper-parameters
    its training chose) is wrapped in a :class:`CalibratedClassifier` and fitted on the
    file's training data, with the temperature from ``cv`` folds (cv + 2 fits in all).
    """
    from sklearn.base import clone

    from .conversions import to_sktime_panel
    from .model_io import check_demonstration_channels, load_model, read_meta

    check_demonstration_channels(path)      # as classify predict: before anything is fitted
    stored, meta = load_model(path)
    _, arrays = read_meta(path)
    series = np.split(arrays["values"], np.cumsum(arrays["lengths"])[:-1])
    clf = CalibratedClassifier(clone(stored), cv=cv, random_state=meta["seed"])
    clf.fit(to_sktime_panel(series), arrays["labels"].astype(str))
    return clf, {**meta, "calibration": "temperature", "temperature": clf.temperature_, "n_folds": clf.n_folds_}


def _read_cached_temperature(path, method, seed, cv):
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    ok = (record.get("method") == method and record.get("seed") == int(seed) and record.get("cv") == int(cv)
          and isinstance(record.get("temperature"), float) and record["temperature"] > 0)
    return record if ok else None


def _write_json_atomic(path, obj):
    """The cached temperature: atomically, with the user's umask (d2a_io)."""
    from d2a_io import write_json

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, obj)


# ---------------------------------------------------------------------------------------
# reliability


def reliability(confidence, correct, n_bins=10) -> dict:
    """Reliability table and expected calibration error.

    ``confidence``: (n,) the top class probability; ``correct``: (n,) whether the top class
    was right. Bins of equal width on [0, 1] (the last one closed). ECE = sum over bins of
    n_b / n * |accuracy_b - mean confidence_b|.
    """
    conf = np.asarray(confidence, dtype=float)
    ok = np.asarray(correct, dtype=bool)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.clip(np.searchsorted(edges, conf, side="right") - 1, 0, n_bins - 1)
    rows, ece = [], 0.0
    for b in range(n_bins):
        m = which == b
        n_b = int(m.sum())
        row = {"lo": float(edges[b]), "hi": float(edges[b + 1]), "n": n_b,
               "accuracy": float(ok[m].mean()) if n_b else None,
               "mean_confidence": float(conf[m].mean()) if n_b else None}
        if n_b:
            ece += n_b / len(conf) * abs(row["accuracy"] - row["mean_confidence"])
        rows.append(row)
    return {"bins": rows, "ece": float(ece), "accuracy": float(ok.mean()), "mean_confidence": float(conf.mean()),
            "n": int(len(conf))}


def choose_min_confidence(confidence, correct, target=0.99) -> dict:
    """The lowest threshold c whose accepted set {confidence >= c} is at least ``target`` correct.

    Candidates are the observed confidences (accepting everything at the lowest one).
    Returns c, the accuracy and the share of demonstrations accepted at c, and the curve
    (threshold, accepted share, accepted accuracy) over all candidates.
    """
    conf = np.asarray(confidence, dtype=float)
    ok = np.asarray(correct, dtype=bool)
    order = np.argsort(-conf, kind="stable")
    c_sorted, ok_sorted = conf[order], ok[order]
    n_acc = np.arange(1, len(conf) + 1)
    acc = np.cumsum(ok_sorted) / n_acc
    last = np.r_[c_sorted[1:] != c_sorted[:-1], True]  # one point per distinct threshold
    thresholds, accepted, accuracy = c_sorted[last], n_acc[last] / len(conf), acc[last]
    good = np.flatnonzero(accuracy >= target)  # thresholds run from high to low
    i = int(good[-1]) if good.size else None
    return {"target": float(target), "min_confidence": None if i is None else float(thresholds[i]),
            "accepted_share": None if i is None else float(accepted[i]),
            "accepted_accuracy": None if i is None else float(accuracy[i]),
            "curve": {"threshold": thresholds.tolist(), "accepted_share": accepted.tolist(),
                      "accepted_accuracy": accuracy.tolist()}}
