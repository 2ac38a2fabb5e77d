"""SVM: scikit-learn ``SVC`` on the standard-scaled last 40 frames (thesis section 5.1),
C, gamma and kernel chosen by stratified cross-validation, Platt-scaled probabilities.

Cost. The search fits ``len(grid) * cv`` SVCs. Each fold's kernel is computed once (one
matrix product of the fold's scaled features, O(n^2 p) for n series of p features) and
every (kernel, C, gamma) of the grid is fitted on it precomputed, so the search's cost no
longer multiplies the feature count by the grid size. The linear kernel is the *mean*
product of the features, ``<x, x'> / p`` (libsvm's polynomial kernel of degree 1 with
gamma = 1 / p): its C then means the same for 40 features as for 1344, as ``gamma="scale"``
does for the RBF kernel. On the raw product ``<x, x'>`` (values of order p) a C of 1 or
more made libsvm's solver run for more than 15 minutes on PLAID (537 series of 1344
resampled samples) without converging.
"""

from __future__ import annotations

import numpy as np
from sktime.classification.base import BaseClassifier

from .conversions import to_series_list
from .estimator_base import COMMON_TAGS, FixedLengthMixin, cv_folds


def _params(kernel, C, gamma):
    out = {"kernel": kernel, "C": C}
    if kernel != "linear":
        out["gamma"] = gamma
    return out


def _gamma_value(gamma, Z):
    """The RBF width as scikit-learn's SVC resolves it on the (scaled) features Z."""
    if gamma == "scale":
        var = Z.var()
        return 1.0 / (Z.shape[1] * var) if var != 0 else 1.0
    if gamma == "auto":
        return 1.0 / Z.shape[1]
    return float(gamma)


def _svc(kernel, C, gamma, n_features, random_state):
    from sklearn.svm import SVC

    if kernel == "linear":  # <x, x'> / p: libsvm's (gamma <x, x'> + coef0) ** degree
        return SVC(kernel="poly", degree=1, gamma=1.0 / n_features, coef0=0.0, C=C, random_state=random_state)
    if kernel == "precomputed":
        return SVC(kernel="precomputed", C=C, random_state=random_state)
    return SVC(kernel=kernel, C=C, gamma=gamma, random_state=random_state)


def _grid_scores(F, y, grid, splitter, random_state, verbose=False):
    """Accuracy of every (kernel, C, gamma) of ``grid`` on every fold of ``splitter``:
    (len(grid), n_folds). The features are standard-scaled on each training fold (as a
    scaler + SVC pipeline in ``GridSearchCV``) and each fold's kernel matrices are computed
    once and shared by all C (and, for the linear kernel, all gamma)."""
    from sklearn.preprocessing import StandardScaler

    splits = list(splitter.split(F, y))
    scores = np.zeros((len(grid), len(splits)))
    bar = None
    if verbose:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(grid) * len(splits), desc="svm search", file=sys.stderr, leave=False)
    try:
        for f, (tr, te) in enumerate(splits):
            scaler = StandardScaler().fit(F[tr])
            A = scaler.transform(F[tr])
            B = scaler.transform(F[te])
            p = A.shape[1]
            G_tr = A @ A.T
            G_te = B @ A.T
            # one kernel matrix at a time (memory O(n^2)), shared by every C of it
            groups = {}
            for i, (kern, C, gamma) in enumerate(grid):
                if kern not in ("linear", "rbf"):
                    raise ValueError(f"kernel {kern!r}: choose 'linear' or 'rbf'")
                key = ("linear", None) if kern == "linear" else ("rbf", _gamma_value(gamma, A))
                groups.setdefault(key, []).append(i)
            if any(key[0] == "rbf" for key in groups):
                na = np.einsum("ij,ij->i", A, A)
                nb = np.einsum("ij,ij->i", B, B)
                D_tr = np.maximum(na[:, None] + na[None, :] - 2.0 * G_tr, 0.0)
                D_te = np.maximum(nb[:, None] + na[None, :] - 2.0 * G_te, 0.0)
            for (kern, g), members in groups.items():
                if kern == "linear":
                    K_tr, K_te = G_tr / p, G_te / p
                else:
                    K_tr, K_te = np.exp(-g * D_tr), np.exp(-g * D_te)
                for i in members:
                    svc = _svc("precomputed", grid[i][1], None, p, random_state).fit(K_tr, y[tr])
                    scores[i, f] = float(np.mean(svc.predict(K_te) == y[te]))
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return scores


class SVMClassifier(FixedLengthMixin, BaseClassifier):
    """SVC on the flattened, standard-scaled last ``n_timepoints`` frames (thesis 5.1).

    Parameters
    ----------
    n_timepoints : int or None, default 40
    C_grid, gamma_grid, kernels : the grid searched by stratified ``cv``-fold
        cross-validation (folds limited by the smallest class; no search below 2).
        ``kernels``: ``"rbf"`` and ``"linear"`` (the mean product of the p features,
        ``<x, x'> / p``, so that C does not depend on the series length; see the module
        docstring).
    cv : int, default 5
    calibrate : bool, default True
        Class probabilities by Platt scaling on cross-validated decision values; False:
        one-hot probabilities of the prediction.
    verbose : bool, default False
        A tqdm progress bar (stderr) over the search's fits.
    random_state : int or None

    Attributes
    ----------
    best_params_ : dict, the chosen kernel, C (and gamma).
    cv_accuracy_ : float or None, its mean cross-validated accuracy.
    cv_scores_ : array or None, the mean cross-validated accuracy of every grid point, in
        the order of ``kernels``, then ``C_grid``, then ``gamma_grid``.
    n_features_ : int, p = channels x timepoints.

    Examples
    --------
    >>> import numpy as np
    >>> from classification.svm import SVMClassifier
    >>> X = np.random.default_rng(0).normal(size=(8, 2, 12))
    >>> y = np.array(["a", "b"] * 4)
    >>> SVMClassifier(n_timepoints=10, C_grid=(1.0,), kernels=("linear",), cv=2, calibrate=False,
    ...               random_state=0).fit(X, y).predict(X).shape
    (8,)
    """

    _tags = {**COMMON_TAGS, "capability:random_state": True}

    def __init__(self, n_timepoints=40, C_grid=(0.1, 1.0, 10.0, 100.0), gamma_grid=("scale", 1e-3, 1e-4),
                 kernels=("rbf", "linear"), cv=5, calibrate=True, verbose=False, random_state=None):
        self.calibrate = calibrate
        self.n_timepoints = n_timepoints
        self.C_grid = C_grid
        self.gamma_grid = gamma_grid
        self.kernels = kernels
        self.cv = cv
        self.verbose = verbose
        self.random_state = random_state
        super().__init__()

    def _grid(self):
        """(kernel, C, gamma) in the order GridSearchCV visits a list of per-kernel grids."""
        grid = []
        for kern in self.kernels:
            if kern not in ("rbf", "linear"):
                raise ValueError(f"kernel {kern!r}: choose 'linear' or 'rbf'")
            for C in self.C_grid:
                for gamma in ((None,) if kern == "linear" else self.gamma_grid):
                    grid.append((kern, C, gamma))
        if not grid:
            raise ValueError("empty grid: kernels and C_grid (and gamma_grid for rbf) need a value each")
        return grid

    def _pipeline(self, kernel, C, gamma, n_features):
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        return make_pipeline(StandardScaler(), _svc(kernel, C, gamma, n_features, self.random_state))

    def _fit(self, X, y):
        from sklearn.base import clone
        from sklearn.calibration import CalibratedClassifierCV
        from sklearn.model_selection import StratifiedKFold

        F = self._fit_length(to_series_list(X)).reshape(len(y), -1)
        grid = self._grid()
        folds = cv_folds(y, self.cv)
        self.n_features_ = int(F.shape[1])
        self.cv_scores_ = None
        self.cv_accuracy_ = None
        self.calibrated_ = None
        if len(grid) == 1 and not self.calibrate:
            folds = 1  # nothing to choose and nothing to calibrate: one fit
        if folds < 2:
            if len(grid) == 1:
                self.best_params_ = _params(*grid[0])
                self.pipeline_ = self._pipeline(*grid[0], F.shape[1]).fit(F, y)
            else:  # no fold to choose with: scikit-learn's defaults
                self.best_params_ = {}
                self.pipeline_ = self._pipeline("rbf", 1.0, "scale", F.shape[1]).fit(F, y)
            return self
        seed = self.random_state if self.random_state is not None else 0
        scores = _grid_scores(F, y, grid, StratifiedKFold(folds, shuffle=True, random_state=seed),
                              self.random_state, self.verbose)
        means = scores.mean(axis=1)
        best = int(np.argmax(means))  # the first of equal means, as GridSearchCV ranks them
        self.cv_scores_ = means
        self.best_params_ = _params(*grid[best])
        self.cv_accuracy_ = float(means[best])
        self.pipeline_ = self._pipeline(*grid[best], F.shape[1]).fit(F, y)
        # probabilities: Platt scaling of the chosen SVC's decision values, fitted on
        # cross-validated predictions (predict stays the SVC's own decision)
        if self.calibrate:
            self.calibrated_ = CalibratedClassifierCV(clone(self.pipeline_), method="sigmoid", ensemble=False,
                                                      cv=StratifiedKFold(folds, shuffle=True, random_state=0))
            self.calibrated_.fit(F, y)
        return self

    def _features(self, X):
        series = to_series_list(X)
        return self._apply_length(series).reshape(len(series), -1)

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
