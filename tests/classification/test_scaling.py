"""The classifiers' cost that scales (issue 14 part 4): the SVM's cached-kernel search
against scikit-learn's own grid search, the linear kernel's length-invariant C, and the
benchmark's data set listing."""

import numpy as np
import pytest

from classification.svm import SVMClassifier


def _panel(rng, n=36, d=2, m=30, classes=3):
    y = np.array([str(i % classes) for i in range(n)])
    t = np.linspace(0, 1, m)
    X = np.stack([np.stack([np.sin(2 * np.pi * (int(c) + 1) * t + ch) for ch in range(d)]) for c in y])
    return X + rng.normal(scale=0.8, size=X.shape), y


def test_svm_search_equals_gridsearchcv(rng):
    """Every grid point's mean fold accuracy and the choice equal GridSearchCV's over the
    scaler + SVC pipeline (the linear kernel as libsvm's degree-1 polynomial with gamma 1/p)."""
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    X, y = _panel(rng)
    C_grid, gammas = (0.01, 1.0, 100.0), ("scale", 1e-2, 1e-4)
    clf = SVMClassifier(n_timepoints=None, C_grid=C_grid, gamma_grid=gammas, cv=4, calibrate=False,
                        random_state=7).fit(X, y)
    F = X.reshape(len(y), -1)
    p = F.shape[1]
    grid = [{"svc__kernel": ["rbf"], "svc__C": list(C_grid), "svc__gamma": list(gammas)},
            {"svc__kernel": ["poly"], "svc__degree": [1], "svc__coef0": [0.0], "svc__gamma": [1.0 / p],
             "svc__C": list(C_grid)}]
    gs = GridSearchCV(make_pipeline(StandardScaler(), SVC(random_state=7)), grid,
                      cv=StratifiedKFold(4, shuffle=True, random_state=7)).fit(F, y)
    np.testing.assert_allclose(clf.cv_scores_, gs.cv_results_["mean_test_score"], rtol=0, atol=1e-12)
    assert clf.cv_accuracy_ == pytest.approx(gs.best_score_, abs=1e-12)
    best = gs.best_params_
    assert clf.best_params_["C"] == best["svc__C"]
    assert clf.best_params_["kernel"] == ("linear" if best["svc__kernel"] == "poly" else "rbf")
    np.testing.assert_array_equal(clf.predict(X), gs.predict(F))


def test_svm_linear_c_does_not_depend_on_the_feature_count(rng):
    """Repeating every channel doubles p but leaves the mean-product kernel (and the RBF
    kernel with gamma='scale') unchanged: same scores, same choice, same predictions."""
    X, y = _panel(rng, d=1, m=40)
    X2 = np.concatenate([X, X, X], axis=1)
    kw = dict(n_timepoints=None, C_grid=(0.1, 10.0), gamma_grid=("scale",), cv=3, calibrate=False, random_state=0)
    a = SVMClassifier(**kw).fit(X, y)
    b = SVMClassifier(**kw).fit(X2, y)
    assert b.n_features_ == 3 * a.n_features_
    np.testing.assert_allclose(a.cv_scores_, b.cv_scores_, atol=1e-12)
    assert a.best_params_ == b.best_params_
    np.testing.assert_array_equal(a.predict(X), b.predict(X2))
    lin = dict(kw, kernels=("linear",), C_grid=(1.0,))
    np.testing.assert_allclose(SVMClassifier(**lin).fit(X, y).pipeline_.decision_function(X.reshape(len(y), -1)),
                               SVMClassifier(**lin).fit(X2, y).pipeline_.decision_function(X2.reshape(len(y), -1)),
                               atol=1e-9)


def test_svm_search_shows_its_progress(rng, capsys):
    X, y = _panel(rng, n=12)
    SVMClassifier(n_timepoints=None, C_grid=(1.0, 10.0), gamma_grid=("scale",), cv=2, calibrate=False,
                  verbose=True, random_state=0).fit(X, y)
    err = capsys.readouterr().err
    assert "svm search" in err and "/8 " in err  # (2 C rbf + 2 C linear) x 2 folds


def test_svm_refuses_an_unknown_kernel(rng):
    X, y = _panel(rng, n=12)
    with pytest.raises(ValueError, match="kernel 'poly'"):
        SVMClassifier(kernels=("poly",), n_timepoints=None).fit(X, y)


def test_every_bundled_classification_set_loads_and_regression_sets_are_refused():
    from classification.archive import archive_names, classification_archive_names, load_archive
    from classification.schema import DemonstrationError

    names = classification_archive_names()
    assert {"PLAID", "UnitTest", "ACSF1", "GunPoint", "JapaneseVowels"} <= set(names)
    assert not {"Tecator", "Covid3Month"} & set(names) and set(names) <= set(archive_names())
    Xtr, ytr, Xte, yte = load_archive("UnitTest")  # '%' comment lines before @data
    assert len(Xtr) == 20 and Xtr[0].shape == (24, 1) and set(ytr.tolist()) == {"1", "2"}
    Xtr, ytr, _, _ = load_archive("PLAID")  # the larger unequal-length set of the issue
    assert len(Xtr) == 537 and max(x.shape[0] for x in Xtr) == 1344 and min(x.shape[0] for x in Xtr) == 100
    for name in ("Tecator", "Covid3Month"):
        with pytest.raises(DemonstrationError, match="regression"):
            load_archive(name)


def test_ts_targets_and_percent_comments(tmp_path):
    from classification.ts_format import read_ts

    p = tmp_path / "r_TRAIN.ts"
    p.write_text("% an ARFF-style comment\n@problemName r\n@targetLabel true\n@data\n1,2,3:0.5\n4,5,6:1.25\n")
    X, y, meta = read_ts(p)
    assert y.tolist() == ["0.5", "1.25"] and X[1][:, 0].tolist() == [4.0, 5.0, 6.0]
    assert meta["targetlabel"] == "true"
