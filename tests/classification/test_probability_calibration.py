"""Calibrated probabilities: the temperature fit, the wrapper, the reliability figures, apps.reliability."""

import json
import math

import numpy as np
import pytest
from sktime.utils.estimator_checks import check_estimator

from apps import reliability as reliability_app
from apps.common import run_main
from classification.probability_calibration import (
    CalibratedClassifier, choose_min_confidence, decision_scores, default_calibrated_model, fit_temperature,
    proba_is_calibrated, reliability, softmax)
from classification.minirocket import MiniRocketClassifier
from classification.svm import SVMClassifier
from classification.tsf import TSFClassifier
from classification.conversions import to_sktime_panel


def test_temperature_by_hand():
    # two classes, three samples each, every score [1, -1] on the true class: softmax gives
    # sigmoid(2 / T); Platt's target for n_c = 3 is 4 / 5, so the optimum is T = 2 / logit(0.8) = 2 / ln 4
    scores = np.array([[1.0, -1.0]] * 3 + [[-1.0, 1.0]] * 3)
    y = np.array([0, 0, 0, 1, 1, 1])
    T = fit_temperature(scores, y)
    assert T == pytest.approx(2 / math.log(4), rel=1e-4)
    np.testing.assert_allclose(softmax(scores, T)[0], [0.8, 0.2], rtol=1e-4)


def test_a_wrong_sample_raises_the_temperature():
    scores = np.array([[1.0, -1.0]] * 3 + [[-1.0, 1.0]] * 3)
    clean = fit_temperature(scores, np.array([0, 0, 0, 1, 1, 1]))
    one_wrong = fit_temperature(scores, np.array([0, 0, 1, 1, 1, 1]))
    assert one_wrong > clean  # less confident when the folds show a mistake


def test_reliability_table_and_ece_by_hand():
    r = reliability([0.95, 0.95, 0.55, 0.45], [True, False, True, True], n_bins=10)
    # bin [0.9, 1]: 2 at 0.95 with accuracy 0.5; [0.5, 0.6): 1 at 0.55, right; [0.4, 0.5): 1 at 0.45, right
    assert r["ece"] == pytest.approx(0.5 * 0.45 + 0.25 * 0.45 + 0.25 * 0.55)
    assert [b["n"] for b in r["bins"]] == [0, 0, 0, 0, 1, 1, 0, 0, 0, 2]
    assert r["bins"][9]["accuracy"] == 0.5 and r["accuracy"] == 0.75
    assert reliability([1.0], [True], 10)["bins"][9]["n"] == 1  # the last bin is closed


def test_min_confidence_is_the_lowest_threshold_meeting_the_target():
    conf, ok = [0.9, 0.8, 0.7, 0.6], [True, True, False, True]
    # accepted accuracy at 0.9, 0.8, 0.7, 0.6: 1, 1, 2/3, 3/4
    c = choose_min_confidence(conf, ok, target=0.99)
    assert c["min_confidence"] == 0.8 and c["accepted_share"] == 0.5
    assert choose_min_confidence(conf, ok, target=0.7)["min_confidence"] == 0.6
    assert choose_min_confidence([0.9], [False], target=0.5)["min_confidence"] is None


def test_sktime_check_estimator():
    check_estimator(CalibratedClassifier, raise_exceptions=True, verbose=False)


@pytest.fixture(scope="module")
def small_panel():
    from classification.synthesize import clean, synthesize_dataset

    ds = clean(synthesize_dataset(6, seed=0))
    return to_sktime_panel(ds.series), ds.labels.astype(str)


def test_calibrated_minirocket_is_not_one_hot_and_keeps_its_predictions(small_panel):
    X, y = small_panel
    base = MiniRocketClassifier(num_kernels=84, random_state=0)
    clf = CalibratedClassifier(base, cv=3, random_state=0).fit(X, y)
    assert base.get_params() == MiniRocketClassifier(num_kernels=84, random_state=0).get_params()  # not fitted in place
    p = clf.predict_proba(X)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    assert (p.max(axis=1) < 1.0 - 1e-6).all()  # one-hot no more
    raw = MiniRocketClassifier(num_kernels=84, random_state=0).fit(X, y)
    np.testing.assert_array_equal(clf.predict(X), raw.predict(X))
    assert clf.n_folds_ == 3 and clf.oof_scores_.shape == (len(y), 3) and clf.temperature_ > 0
    # a given temperature: no folds, and the probabilities are softmax(scores / T) of the refit
    fixed = CalibratedClassifier(MiniRocketClassifier(num_kernels=84, random_state=0), temperature=0.5).fit(X, y)
    assert fixed.n_folds_ == 0 and fixed.oof_scores_ is None
    np.testing.assert_allclose(fixed.predict_proba(X), softmax(decision_scores(raw, X), 0.5), rtol=1e-12)


def test_svm_scores_follow_its_predictions(small_panel):
    X, y = small_panel
    svm = SVMClassifier(n_timepoints=20, C_grid=(1.0,), kernels=("linear",), cv=2, calibrate=False,
                        random_state=0).fit(X, y)
    s = decision_scores(svm, X)
    assert s.shape == (len(y), 3)
    np.testing.assert_array_equal(svm.classes_[s.argmax(axis=1)], svm.predict(X))


def test_a_model_file_calibrated(small_panel, tmp_path):
    from classification.probability_calibration import calibrated_model_file
    from classification.model_io import save_model
    from classification.synthesize import clean, synthesize_dataset

    ds = clean(synthesize_dataset(6, seed=0))
    X, y = small_panel
    raw = MiniRocketClassifier(num_kernels=84, random_state=0).fit(X, y)
    path = save_model(tmp_path / "m.npz", "minirocket", raw, ds.series, y, seed=0)
    clf, meta = calibrated_model_file(path, cv=3)
    assert meta["method"] == "minirocket" and clf.n_folds_ == 3 and clf.estimator.num_kernels == 84
    np.testing.assert_array_equal(clf.predict(X), raw.predict(X))
    assert (clf.predict_proba(X).max(axis=1) < 1.0).all()


def test_which_probabilities_are_honest():
    assert not proba_is_calibrated(MiniRocketClassifier())
    assert not proba_is_calibrated(SVMClassifier(calibrate=False))
    assert proba_is_calibrated(SVMClassifier(calibrate=True))
    assert not proba_is_calibrated(TSFClassifier())
    assert proba_is_calibrated(CalibratedClassifier(MiniRocketClassifier()))


def test_default_calibrated_model_caches_its_temperature(tmp_path):
    from classification.probability_calibration import calibration_cache_path

    clf, meta = default_calibrated_model(progress=None)
    assert isinstance(clf, CalibratedClassifier) and meta["n_train"] == 93 and meta["n_folds"] == 5
    cached = json.loads(calibration_cache_path().read_text())
    assert cached["temperature"] == clf.temperature_
    again, meta2 = default_calibrated_model(progress=None)
    assert again.temperature_ == clf.temperature_ and again.n_folds_ == 0  # rebuilt from the cache, no folds


# ---------------------------------------------------------------------------------------
# apps.reliability


def test_reliability_app_smoke(tmp_path):
    out, plot = tmp_path / "r.json", tmp_path / "fig" / "r.png"
    assert run_main(reliability_app.main, ["--test", "--seed", "3", "--json", str(out), "--plot", str(plot),
                                           "--quiet"]) == 0
    res = json.loads(out.read_text())
    assert set(res["sets"]) == {"in_distribution", "noisier", "pooled"}
    assert res["sets"]["pooled"]["reliability"]["n"] == 24
    assert 0.0 <= res["sets"]["in_distribution"]["reliability"]["ece"] <= 1.0
    assert plot.stat().st_size > 1000


@pytest.mark.parametrize("argv", [["--seed", "0"], ["--n-per-class", "0"], ["--target", "1.5"], ["--bins", "0"],
                                  ["--plot", "out.txt"], ["--json", "out.csv"]])
def test_reliability_app_bad_input_exits_2_and_writes_nothing(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert run_main(reliability_app.main, argv + ["--test"]) == 2
    assert list(tmp_path.iterdir()) == []


def test_reliability_app_help(capsys):
    assert reliability_app.main(["--help"]) == 0         # under apps.common.run_main: exit 0
    assert "min-confidence" in capsys.readouterr().out
