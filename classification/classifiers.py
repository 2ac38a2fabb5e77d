"""The classifiers, all sktime ``BaseClassifier`` subclasses.

* :class:`DTWKNNClassifier` - our exact, pruned dependent-DTW k-NN (k by leave-one-out CV).
* :class:`SVMClassifier` - scikit-learn ``SVC`` on the standard-scaled last 40 frames
  (thesis section 5.1), C, gamma and kernel chosen by stratified cross-validation.
* :class:`TSFClassifier` - time series forest. sktime's ``TimeSeriesForestClassifier`` is
  univariate. ``strategy="intervals"`` (default) is Deng et al.'s TSF made multivariate the
  way the interval is meant: each tree draws random intervals and splits (entropy) on the
  mean, standard deviation and slope of *every channel* over each interval, so one split
  can use the wrist height and another the object yaw of the same interval; the channels
  stay aligned in time. ``strategy="concatenate"`` is sktime's own TSF on the channels
  concatenated end to end (sktime's ``ColumnConcatenator``), kept as the reference: its
  intervals may straddle two channels, which has no physical meaning.
* :class:`MiniRocketClassifier` - sktime's ``MiniRocketMultivariate`` and a ridge
  classifier with cross-validated regularisation.

Series of unequal length: DTW-kNN uses them natively; the others take the last
``n_timepoints`` frames (the thesis's cropping, series that are shorter are padded at the
front with their first frame) or, with ``n_timepoints=None``, use equal-length input as it
is and linearly resample unequal-length input to the longest training length.
"""

from __future__ import annotations

import warnings

import numpy as np
from sktime.classification.base import BaseClassifier

from . import dtw as _dtw

__all__ = ["DTWKNNClassifier", "SVMClassifier", "TSFClassifier", "MiniRocketClassifier",
           "to_series_list", "fixed_length", "make_classifier", "METHODS"]

_COMMON_TAGS = {
    "X_inner_mtype": ["df-list", "numpy3D"],
    "y_inner_mtype": "numpy1D",
    "capability:multivariate": True,
    "capability:unequal_length": True,
    "capability:missing_values": False,
    "capability:predict_proba": True,
    "authors": ["demo2assembly"],
    "maintainers": ["demo2assembly"],
}


def to_series_list(X) -> list:
    """sktime numpy3D (n, d, m) or df-list -> list of C-contiguous (m_i, d) float arrays."""
    if isinstance(X, np.ndarray):
        if X.ndim != 3:
            raise ValueError("expected a 3D array (n_instances, n_channels, n_timepoints)")
        return [np.ascontiguousarray(x.T, dtype=np.float64) for x in X]
    if isinstance(X, (list, tuple)):
        out = []
        for x in X:
            a = x.to_numpy(dtype=np.float64) if hasattr(x, "to_numpy") else np.asarray(x, dtype=np.float64)
            if a.ndim == 1:
                a = a[:, None]
            out.append(np.ascontiguousarray(a))
        return out
    raise TypeError(f"unsupported data container {type(X).__name__}")


def fixed_length(series, n_timepoints, length=None):
    """Equal-length (n, d, length) array from a list of (m_i, d) arrays.

    ``n_timepoints`` int: the last ``n_timepoints`` frames (front padding with the first
    frame). ``None``: series as they are if they all have ``length`` frames, else linear
    resampling to ``length``.
    """
    out = []
    for s in series:
        m = s.shape[0]
        if n_timepoints is not None:
            if m >= n_timepoints:
                x = s[m - n_timepoints:]
            else:
                x = np.concatenate([np.repeat(s[:1], n_timepoints - m, axis=0), s], axis=0)
        elif m == length:
            x = s
        else:
            src = np.linspace(0.0, 1.0, m) if m > 1 else np.zeros(1)
            dst = np.linspace(0.0, 1.0, length)
            x = np.stack([np.interp(dst, src, s[:, c]) if m > 1 else np.full(length, s[0, c])
                          for c in range(s.shape[1])], axis=1)
        out.append(x.T)
    return np.ascontiguousarray(np.stack(out), dtype=np.float64)


class _FixedLengthMixin:
    def _fit_length(self, series):
        if self.n_timepoints is not None:
            self.series_length_ = int(self.n_timepoints)
        else:
            self.series_length_ = int(max(s.shape[0] for s in series))
        return fixed_length(series, self.n_timepoints, self.series_length_)

    def _apply_length(self, series):
        return fixed_length(series, self.n_timepoints, self.series_length_)


def _cv_folds(y, cv):
    _, counts = np.unique(y, return_counts=True)
    return int(min(cv, counts.min()))


# ---------------------------------------------------------------------------------------


class DTWKNNClassifier(BaseClassifier):
    """k-nearest neighbours under exact dependent multivariate DTW (pruned, numba).

    Parameters
    ----------
    n_neighbors : int or "cv", default "cv"
        k; ``"cv"`` picks it from ``k_grid`` by leave-one-out accuracy on the training set
        (ties: the smaller k).
    k_grid : tuple of int, default (1, 3, 5, 7, 9)
    window : float or None, default None
        Sakoe-Chiba window as a fraction of the longer series; None is the full window.
    weights : {"uniform", "distance"}, default "uniform"
        Vote weights (``distance``: 1 / DTW distance).
    scale : bool, default False
        Standardise each channel with the training set's mean and standard deviation
        (over all frames) before DTW; useful for demonstrations whose channels have
        different units.
    n_timepoints : int or None, default None
        Use only the last ``n_timepoints`` frames of each series (the thesis's cropped
        variant); None uses the full series.

    Attributes
    ----------
    n_neighbors_ : int, the k used.
    cv_accuracy_ : dict k -> leave-one-out accuracy (only with ``n_neighbors="cv"``).

    Examples
    --------
    >>> import numpy as np
    >>> from classification.classifiers import DTWKNNClassifier
    >>> X = np.random.default_rng(0).normal(size=(6, 2, 10))
    >>> y = np.array(["a", "b"] * 3)
    >>> DTWKNNClassifier(n_neighbors=1).fit(X, y).predict(X[:2]).tolist()
    ['a', 'b']
    """

    _tags = dict(_COMMON_TAGS)

    def __init__(self, n_neighbors="cv", k_grid=(1, 3, 5, 7, 9), window=None, weights="uniform", scale=False,
                 n_timepoints=None):
        self.n_neighbors = n_neighbors
        self.k_grid = k_grid
        self.window = window
        self.weights = weights
        self.scale = scale
        self.n_timepoints = n_timepoints
        super().__init__()

    def _crop(self, series):
        if self.n_timepoints is None:
            return series
        return [np.ascontiguousarray(s[max(0, s.shape[0] - int(self.n_timepoints)):]) for s in series]

    def _prep(self, series):
        series = self._crop(series)
        if not self.scale:
            return series
        return [np.ascontiguousarray((s - self.mean_) / self.std_) for s in series]

    def _fit(self, X, y):
        series = to_series_list(X)
        if self.scale:
            allf = np.concatenate(self._crop(series), axis=0)
            self.mean_ = allf.mean(axis=0)
            std = allf.std(axis=0)
            self.std_ = np.where(std > 0, std, 1.0)
        self.train_series_ = self._prep(series)
        self.train_y_ = np.asarray(y)
        self.cv_accuracy_ = {}
        n = len(series)
        if isinstance(self.n_neighbors, str):
            if self.n_neighbors != "cv":
                raise ValueError("n_neighbors must be an int or 'cv'")
            grid = sorted({int(k) for k in self.k_grid if 1 <= int(k) <= max(1, n - 1)}) or [1]
            if n < 2:
                self.n_neighbors_ = 1
            else:
                kmax = max(grid)
                idx, d2 = _dtw.kneighbors(self.train_series_, self.train_series_, kmax, self.window,
                                          exclude=np.arange(n))
                for k in grid:
                    _, pred = _dtw.vote(self.train_y_[idx[:, :k]], d2[:, :k], self.classes_, self.weights)
                    self.cv_accuracy_[k] = float((self.classes_[pred] == self.train_y_).mean())
                best = max(self.cv_accuracy_.values())
                self.n_neighbors_ = min(k for k, a in self.cv_accuracy_.items() if a == best)
        else:
            self.n_neighbors_ = int(self.n_neighbors)
            if self.n_neighbors_ < 1:
                raise ValueError("n_neighbors must be >= 1")
        return self

    def kneighbors(self, X, n_neighbors=None, method="pruned"):
        """Indices into the training set and DTW distances (not squared) of the neighbours."""
        self.check_is_fitted()
        k = self.n_neighbors_ if n_neighbors is None else int(n_neighbors)
        series = self._prep(to_series_list(X))
        idx, d2 = _dtw.kneighbors(series, self.train_series_, k, self.window, method=method)
        return idx, np.sqrt(d2)

    def _vote(self, X, method="pruned"):
        series = self._prep(to_series_list(X))
        idx, d2 = _dtw.kneighbors(series, self.train_series_, self.n_neighbors_, self.window, method=method)
        return _dtw.vote(self.train_y_[idx], d2, self.classes_, self.weights)

    def _predict(self, X):
        _, pred = self._vote(X)
        return self.classes_[pred]

    def _predict_proba(self, X):
        proba, _ = self._vote(X)
        return proba

    @staticmethod
    def _is_array_list(X):
        return isinstance(X, list) and len(X) > 0 and all(isinstance(x, np.ndarray) and x.ndim == 2 for x in X)

    def predict(self, X):
        """sktime ``predict``; also takes a list of (n_timepoints, n_channels) numpy arrays
        directly (unequal lengths allowed, no conversion to pandas)."""
        if self._is_array_list(X):
            self.check_is_fitted()
            return self._predict(X)
        return super().predict(X)

    def predict_proba(self, X):
        """sktime ``predict_proba``; also takes a list of (n_timepoints, n_channels) arrays."""
        if self._is_array_list(X):
            self.check_is_fitted()
            return self._predict_proba(X)
        return super().predict_proba(X)

    def predict_bruteforce(self, X):
        """Reference predictions from every DTW in full (for testing the pruning)."""
        self.check_is_fitted()
        X_inner = self._check_convert_X_for_predict(X)
        _, pred = self._vote(X_inner, method="brute")
        return self.classes_[pred]

    @classmethod
    def get_test_params(cls, parameter_set="default"):
        return [{"n_neighbors": 1}, {"n_neighbors": "cv", "k_grid": (1, 3), "window": 0.2,
                                     "weights": "distance", "scale": True, "n_timepoints": 8}]


class SVMClassifier(_FixedLengthMixin, BaseClassifier):
    """SVC on the flattened, standard-scaled last ``n_timepoints`` frames (thesis 5.1).

    Parameters
    ----------
    n_timepoints : int or None, default 40
    C_grid, gamma_grid, kernels : the grid searched by stratified ``cv``-fold
        cross-validation (folds limited by the smallest class; no search below 2).
    cv : int, default 5
    calibrate : bool, default True
        Class probabilities by Platt scaling on cross-validated decision values; False:
        one-hot probabilities of the prediction.
    random_state : int or None

    Examples
    --------
    >>> import numpy as np
    >>> from classification.classifiers import SVMClassifier
    >>> X = np.random.default_rng(0).normal(size=(8, 2, 12))
    >>> y = np.array(["a", "b"] * 4)
    >>> SVMClassifier(n_timepoints=10, C_grid=(1.0,), kernels=("linear",), cv=2, calibrate=False,
    ...               random_state=0).fit(X, y).predict(X).shape
    (8,)
    """

    _tags = {**_COMMON_TAGS, "capability:random_state": True}

    def __init__(self, n_timepoints=40, C_grid=(0.1, 1.0, 10.0, 100.0), gamma_grid=("scale", 1e-3, 1e-4),
                 kernels=("rbf", "linear"), cv=5, calibrate=True, random_state=None):
        self.calibrate = calibrate
        self.n_timepoints = n_timepoints
        self.C_grid = C_grid
        self.gamma_grid = gamma_grid
        self.kernels = kernels
        self.cv = cv
        self.random_state = random_state
        super().__init__()

    def _fit(self, X, y):
        from sklearn.model_selection import GridSearchCV, StratifiedKFold
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC

        F = self._fit_length(to_series_list(X)).reshape(len(y), -1)
        base = make_pipeline(StandardScaler(), SVC(random_state=self.random_state))
        folds = _cv_folds(y, self.cv)
        n_combos = sum(len(self.C_grid) * (1 if k == "linear" else len(self.gamma_grid)) for k in self.kernels)
        if n_combos == 1:  # nothing to choose: no search
            kern = self.kernels[0]
            params = {"svc__kernel": kern, "svc__C": self.C_grid[0]}
            if kern != "linear":
                params["svc__gamma"] = self.gamma_grid[0]
            base.set_params(**params)
            folds = min(folds, 1) if not self.calibrate else folds
            if folds < 2:
                self.best_params_ = {k.replace("svc__", ""): v for k, v in params.items()}
                self.cv_accuracy_ = None
                self.pipeline_ = base.fit(F, y)
                self.calibrated_ = None
                return self
        if folds >= 2:
            grid = []
            for kern in self.kernels:
                g = {"svc__kernel": [kern], "svc__C": list(self.C_grid)}
                if kern != "linear":
                    g["svc__gamma"] = list(self.gamma_grid)
                grid.append(g)
            search = GridSearchCV(base, grid, cv=StratifiedKFold(folds, shuffle=True, random_state=self.random_state
                                                                 if self.random_state is not None else 0),
                                  n_jobs=1)
            search.fit(F, y)
            self.best_params_ = {k.replace("svc__", ""): v for k, v in search.best_params_.items()}
            self.cv_accuracy_ = float(search.best_score_)
            self.pipeline_ = search.best_estimator_
            # probabilities: Platt scaling of the chosen SVC's decision values, fitted on
            # cross-validated predictions (predict stays the SVC's own decision)
            from sklearn.base import clone
            from sklearn.calibration import CalibratedClassifierCV

            self.calibrated_ = None if not self.calibrate else CalibratedClassifierCV(clone(self.pipeline_), method="sigmoid", ensemble=False,
                                                      cv=StratifiedKFold(folds, shuffle=True, random_state=0))
            if self.calibrated_ is not None:
                self.calibrated_.fit(F, y)
        else:
            self.best_params_ = {}
            self.cv_accuracy_ = None
            self.pipeline_ = base.fit(F, y)
            self.calibrated_ = None
        return self

    def _features(self, X):
        return self._apply_length(to_series_list(X)).reshape(len(to_series_list(X)), -1)

    def _predict(self, X):
        return self.pipeline_.predict(self._features(X))

    def _predict_proba(self, X):
        F = self._features(X)
        if self.calibrated_ is None:
            pred = self.pipeline_.predict(F)
            return (pred[:, None] == self.classes_[None, :]).astype(float)
        p = self.calibrated_.predict_proba(F)
        out = np.zeros((p.shape[0], len(self.classes_)))
        cols = [list(self.classes_).index(c) for c in self.calibrated_.classes_]
        out[:, cols] = p
        return out

    @classmethod
    def get_test_params(cls, parameter_set="default"):
        return [{"n_timepoints": 10, "C_grid": (1.0,), "gamma_grid": ("scale",), "kernels": ("rbf",), "cv": 2,
                 "calibrate": False, "random_state": 0},
                {"n_timepoints": None, "C_grid": (1.0,), "kernels": ("linear",), "cv": 2, "calibrate": False,
                 "random_state": 1}]  # calibration (slow in the generic suite) is tested on its own


def _interval_features(X, starts, ends):
    """Mean, std and least-squares slope of every channel over each interval.

    X: (n, d, m). Returns (n, n_intervals * 3 * d)."""
    feats = []
    for s, e in zip(starts, ends):
        seg = X[:, :, s:e]
        L = e - s
        t = np.arange(L, dtype=float) - (L - 1) / 2.0
        mean = seg.mean(axis=2)
        std = seg.std(axis=2)
        denom = (t * t).sum()
        slope = (seg * t).sum(axis=2) / denom if denom > 0 else np.zeros_like(mean)
        feats += [mean, std, slope]
    return np.concatenate(feats, axis=1)


class TSFClassifier(_FixedLengthMixin, BaseClassifier):
    """Time series forest for multivariate series (see the module docstring for the choice).

    Parameters
    ----------
    n_estimators : int, default 200
    min_interval : int, default 3
    strategy : {"intervals", "concatenate"}, default "intervals"
    n_timepoints : int or None, default 40 (the thesis's cropping)
    random_state : int or None

    Attributes
    ----------
    intervals_ : list of (starts, ends) per tree (``strategy="intervals"``).

    Examples
    --------
    >>> import numpy as np
    >>> from classification.classifiers import TSFClassifier
    >>> X = np.random.default_rng(0).normal(size=(8, 2, 12))
    >>> y = np.array(["a", "b"] * 4)
    >>> TSFClassifier(n_estimators=5, n_timepoints=None, random_state=0).fit(X, y).predict_proba(X).shape
    (8, 2)
    """

    _tags = {**_COMMON_TAGS, "capability:random_state": True}

    def __init__(self, n_estimators=200, min_interval=3, strategy="intervals", n_timepoints=40, random_state=None):
        self.n_estimators = n_estimators
        self.min_interval = min_interval
        self.strategy = strategy
        self.n_timepoints = n_timepoints
        self.random_state = random_state
        super().__init__()

    def _fit(self, X, y):
        X3 = self._fit_length(to_series_list(X))
        if self.strategy == "concatenate":
            from sktime.classification.interval_based import TimeSeriesForestClassifier
            from sktime.transformations.colconcat import ColumnConcatenator

            self.pipeline_ = ColumnConcatenator() * TimeSeriesForestClassifier(
                n_estimators=self.n_estimators, min_interval=self.min_interval, random_state=self.random_state)
            with warnings.catch_warnings():  # the concatenator makes the series univariate
                warnings.filterwarnings("ignore", message=".*cannot handle multivariate series.*")
                self.pipeline_.fit(X3, y)
            return self
        if self.strategy != "intervals":
            raise ValueError("strategy must be 'intervals' or 'concatenate'")
        from sklearn.tree import DecisionTreeClassifier

        rng = np.random.default_rng(self.random_state)
        m = X3.shape[2]
        min_int = max(1, min(self.min_interval, m))
        n_int = max(1, int(np.sqrt(m)))
        self.intervals_ = []
        self.estimators_ = []
        for _ in range(self.n_estimators):
            starts = rng.integers(0, m - min_int + 1, size=n_int)
            lengths = np.array([rng.integers(min_int, m - s + 1) for s in starts])
            ends = starts + lengths
            tree = DecisionTreeClassifier(criterion="entropy", random_state=int(rng.integers(2**31 - 1)))
            tree.fit(_interval_features(X3, starts, ends), y)
            self.intervals_.append((starts, ends))
            self.estimators_.append(tree)
        return self

    def _predict_proba(self, X):
        X3 = self._apply_length(to_series_list(X))
        if self.strategy == "concatenate":
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=".*cannot handle multivariate series.*")
                return self.pipeline_.predict_proba(X3)
        out = np.zeros((X3.shape[0], len(self.classes_)))
        cls = list(self.classes_)
        for (s, e), tree in zip(self.intervals_, self.estimators_):
            p = tree.predict_proba(_interval_features(X3, s, e))
            cols = [cls.index(c) for c in tree.classes_]
            out[:, cols] += p
        return out / len(self.estimators_)

    def _predict(self, X):
        return self.classes_[np.argmax(self._predict_proba(X), axis=1)]

    @classmethod
    def get_test_params(cls, parameter_set="default"):
        return [{"n_estimators": 5, "n_timepoints": None, "random_state": 0},
                {"n_estimators": 3, "strategy": "concatenate", "n_timepoints": 8, "random_state": 1}]


class MiniRocketClassifier(_FixedLengthMixin, BaseClassifier):
    """MiniRocket features (sktime ``MiniRocketMultivariate``) + standard scaling + ridge.

    Parameters
    ----------
    num_kernels : int, default 10000
    n_timepoints : int or None, default None (series shorter than 9 frames are padded)
    alphas : ridge regularisation grid, chosen by efficient leave-one-out (RidgeClassifierCV)
    random_state : int or None

    Examples
    --------
    >>> import numpy as np
    >>> from classification.classifiers import MiniRocketClassifier
    >>> X = np.random.default_rng(0).normal(size=(8, 2, 12))
    >>> y = np.array(["a", "b"] * 4)
    >>> MiniRocketClassifier(num_kernels=84, random_state=0).fit(X, y).predict(X).shape
    (8,)
    """

    _tags = {**_COMMON_TAGS, "capability:random_state": True}

    def __init__(self, num_kernels=10000, n_timepoints=None, alphas=tuple(np.logspace(-3, 3, 10)), random_state=None):
        self.num_kernels = num_kernels
        self.n_timepoints = n_timepoints
        self.alphas = alphas
        self.random_state = random_state
        super().__init__()

    def _fit(self, X, y):
        from sklearn.linear_model import RidgeClassifierCV
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sktime.transformations.panel.rocket import MiniRocketMultivariate

        X3 = self._pad9(self._fit_length(to_series_list(X)))
        self.transformer_ = MiniRocketMultivariate(num_kernels=self.num_kernels, random_state=self.random_state)
        F = self.transformer_.fit_transform(X3)
        self.ridge_ = make_pipeline(StandardScaler(), RidgeClassifierCV(alphas=np.asarray(self.alphas)))
        self.ridge_.fit(np.asarray(F), y)
        return self

    @staticmethod
    def _pad9(X3):
        """MiniRocket needs at least 9 frames: pad at the front with the first frame."""
        if X3.shape[2] >= 9:
            return X3
        pad = np.repeat(X3[:, :, :1], 9 - X3.shape[2], axis=2)
        return np.ascontiguousarray(np.concatenate([pad, X3], axis=2))

    def _apply_length(self, series):
        return self._pad9(fixed_length(series, self.n_timepoints, self.series_length_))

    def _predict(self, X):
        F = np.asarray(self.transformer_.transform(self._apply_length(to_series_list(X))))
        return self.ridge_.predict(F)

    def _predict_proba(self, X):
        pred = self._predict(X)
        out = np.zeros((len(pred), len(self.classes_)))
        for i, p in enumerate(pred):
            out[i, list(self.classes_).index(p)] = 1.0
        return out

    @classmethod
    def get_test_params(cls, parameter_set="default"):
        return [{"num_kernels": 84, "random_state": 0}, {"num_kernels": 84, "n_timepoints": 12, "random_state": 1}]


METHODS = ("tsf", "dtw", "svm", "minirocket")


def make_classifier(method: str, *, random_state=0, archive=False, **overrides):
    """The configured classifier for a method name.

    ``archive=True``: settings for UEA/UCR data (full length, no channel scaling, 1-NN DTW
    full window as in the published tables); otherwise settings for demonstrations.
    """
    if method == "dtw":
        kw = dict(n_neighbors=1, window=None, scale=False) if archive else dict(n_neighbors="cv", scale=True)
        kw.update(overrides)
        return DTWKNNClassifier(**kw)
    if method == "svm":
        kw = dict(n_timepoints=None if archive else 40, random_state=random_state)
        kw.update(overrides)
        return SVMClassifier(**kw)
    if method == "tsf":
        kw = dict(n_timepoints=None if archive else 40, random_state=random_state)
        kw.update(overrides)
        return TSFClassifier(**kw)
    if method == "tsf-concat":
        kw = dict(n_timepoints=None if archive else 40, strategy="concatenate", random_state=random_state)
        kw.update(overrides)
        return TSFClassifier(**kw)
    if method == "minirocket":
        kw = dict(n_timepoints=None, random_state=random_state)
        kw.update(overrides)
        return MiniRocketClassifier(**kw)
    raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS + ('tsf-concat',))}")
