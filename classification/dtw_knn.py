"""DTW k-NN: k-nearest neighbours under our exact, pruned dependent-DTW (:mod:`.dtw`),
k chosen by leave-one-out cross-validation."""

from __future__ import annotations

import numpy as np
from sktime.classification.base import BaseClassifier

from . import dtw as _dtw
from .conversions import to_series_list
from .estimator_base import COMMON_TAGS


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
    n_channels_ : int, the training series' channel count (queries must match it).
    cv_accuracy_ : dict k -> leave-one-out accuracy (only with ``n_neighbors="cv"``).

    Examples
    --------
    >>> import numpy as np
    >>> from classification.dtw_knn import DTWKNNClassifier
    >>> X = np.random.default_rng(0).normal(size=(6, 2, 10))
    >>> y = np.array(["a", "b"] * 3)
    >>> DTWKNNClassifier(n_neighbors=1).fit(X, y).predict(X[:2]).tolist()
    ['a', 'b']
    """

    _tags = dict(COMMON_TAGS)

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
        n_ch = getattr(self, "n_channels_", None)
        for i, x in enumerate(series):
            if n_ch is not None and (x.ndim != 2 or x.shape[1] != n_ch):
                raise ValueError(f"series {i} has shape {x.shape}: this classifier was trained on "
                                 f"{n_ch} channels")
        series = self._crop(series)
        if not self.scale:
            return series
        return [np.ascontiguousarray((s - self.mean_) / self.std_) for s in series]

    def _fit(self, X, y):
        series = to_series_list(X)
        self.n_channels_ = None
        _dtw.concat(series, "X")  # real, finite, one channel count (ValueError otherwise)
        self.n_channels_ = int(series[0].shape[1])
        if self.scale:
            allf = np.concatenate(self._crop(series), axis=0)
            self.mean_ = allf.mean(axis=0)
            std = allf.std(axis=0)
            self.std_ = np.where(std > 0, std, 1.0)
        self.train_series_ = self._prep(series)
        self._train_set = _dtw.SeriesSet(self.train_series_, "train")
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
                idx, d2 = _dtw.kneighbors(self.train_series_, self._train_set, kmax, self.window,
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

    def _training_set(self):
        """The training series concatenated once (rebuilt if a model file or a copy lacks it)."""
        if getattr(self, "_train_set", None) is None:
            self._train_set = _dtw.SeriesSet(self.train_series_, "train")
        return self._train_set

    def kneighbors(self, X, n_neighbors=None, method="pruned"):
        """Indices into the training set and DTW distances (not squared) of the neighbours."""
        self.check_is_fitted()
        k = self.n_neighbors_ if n_neighbors is None else int(n_neighbors)
        series = self._prep(to_series_list(X))
        idx, d2 = _dtw.kneighbors(series, self._training_set(), k, self.window, method=method)
        return idx, np.sqrt(d2)

    def _vote(self, X, method="pruned"):
        series = self._prep(to_series_list(X))
        idx, d2 = _dtw.kneighbors(series, self._training_set(), self.n_neighbors_, self.window, method=method)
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
