"""DTW kernels against a naive O(nm) reference; pruned k-NN against brute force."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from classification import dtw
from classification.archive import load_archive
from classification.conversions import to_sktime_panel
from classification.dtw_knn import DTWKNNClassifier


def naive_dtw(a, b, r=None):
    """Textbook dependent DTW: full (n+1) x (m+1) matrix, squared Euclidean local cost."""
    n, m = len(a), len(b)
    w = max(n, m) if r is None or r >= 1 else max(int(np.floor(r * max(n, m))), abs(n - m))
    D = np.full((n + 1, m + 1), np.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            if abs(i - j) > w:
                continue
            cost = float(np.sum((a[i - 1] - b[j - 1]) ** 2))
            D[i, j] = cost + min(D[i - 1, j - 1], D[i - 1, j], D[i, j - 1])
    return D[n, m]


def _r(r):
    return -1.0 if r is None else r


series_pair = st.integers(1, 4).flatmap(lambda d: st.tuples(
    arrays(np.float64, st.tuples(st.integers(1, 14), st.just(d)), elements=st.floats(-5, 5, width=32)),
    arrays(np.float64, st.tuples(st.integers(1, 14), st.just(d)), elements=st.floats(-5, 5, width=32)),
    st.one_of(st.none(), st.floats(0.0, 1.0)),
))


@settings(max_examples=300)
@given(series_pair)
def test_dtw_equals_naive_reference_and_bounds_hold(p):
    a, b, r = p
    ref = naive_dtw(a, b, r)
    got = dtw.dtw_sq(a, b, _r(r))
    assert got == pytest.approx(ref, rel=1e-12, abs=1e-12)
    # symmetric, exactly
    assert dtw.dtw_sq(b, a, _r(r)) == got
    # lower bounds never exceed the true distance
    assert dtw.lb_kim(a, b) <= got
    assert dtw.lb_keogh(a, b, _r(r)) <= got
    assert dtw.lb_keogh(b, a, _r(r)) <= got
    # LB_Enhanced (bands + LB_Keogh of the middle rows) and its V=2 bands-only form
    n, m = len(b), len(a)  # a: candidate (rows), b: query (columns)
    w = dtw.window_radius(n, m, _r(r))
    lo = np.empty((m, a.shape[1]))
    hi = np.empty((m, a.shape[1]))
    dtw.envelope(b, m, w, lo, hi)
    terms = np.empty(m)
    dtw.lb_keogh_terms(a, lo, hi, terms)
    for V in range(1, min(m // 2, n // 2) + 1):
        assert dtw.lb_enhanced(a, b, w, V, terms) <= got
        assert dtw.lb_enhanced(a, b, w, V, terms, False) <= got
    if m >= 4 and n >= 4:
        assert dtw.lb_kim2(a, b, w) <= got


@given(series_pair, st.floats(0.0, 2.0))
def test_early_abandoning_is_exact_below_the_bound(p, frac):
    a, b, r = p
    full = dtw.dtw_sq(a, b, _r(r))
    ub = full * frac
    got = dtw.dtw_sq(a, b, _r(r), ub)
    if full <= ub:
        assert got == full
    else:
        assert got > ub


def test_dtw_known_value():
    a = np.array([[0.0], [1.0], [2.0]])
    b = np.array([[0.0], [2.0]])
    # best path (0,0) (1,0)|(1,1) (2,1): costs 0 + 1 + 0
    assert dtw.dtw_sq(a, b) == 1.0
    # a window of 0 is widened to |n - m| = 1, so the end stays reachable
    assert dtw.dtw_sq(a, b, 0.0) == 1.0


@pytest.mark.parametrize("k", [1, 3, 5])
@pytest.mark.parametrize("window", [None, 0.1, 0.3])
@pytest.mark.parametrize("d", [1, 3])
def test_pruned_knn_equals_bruteforce(k, window, d, random_series):
    rng = np.random.default_rng(k * 100 + d)
    train = random_series(rng, 40, d, 3, 25)
    train += [train[3].copy(), train[3].copy()]  # exact ties: the lower index must win
    queries = random_series(rng, 15, d, 3, 25) + [train[3]]
    i_p, d_p = dtw.kneighbors(queries, train, k, window)
    i_b, d_b = dtw.kneighbors(queries, train, k, window, method="brute")
    np.testing.assert_array_equal(i_p, i_b)
    np.testing.assert_array_equal(d_p, d_b)
    assert i_p[-1, 0] == 3 and d_p[-1, 0] == 0.0


def test_leave_one_out_excludes_self(rng, random_series):
    train = random_series(rng, 20, 2, 4, 10)
    i_p, _ = dtw.kneighbors(train, train, 3, exclude=np.arange(20))
    i_b, _ = dtw.kneighbors(train, train, 3, exclude=np.arange(20), method="brute")
    np.testing.assert_array_equal(i_p, i_b)
    assert not (i_p == np.arange(20)[:, None]).any()


def test_pruning_actually_prunes():
    Xtr, ytr, Xte, yte = load_archive("GunPoint")
    _, _, stats = dtw.kneighbors(Xte[:30], Xtr, 1, return_stats=True)
    assert stats["dtw_calls"] < stats["pairs"]


def test_vote_tie_goes_to_nearest_class():
    proba, pred = dtw.vote(np.array([["b", "a"]]), np.array([[1.0, 2.0]]), np.array(["a", "b"]))
    np.testing.assert_array_equal(proba, [[0.5, 0.5]])
    assert pred[0] == 1  # "b" is nearer
    proba, pred = dtw.vote(np.array([["b", "a", "a"]]), np.array([[0.0, 4.0, 9.0]]), np.array(["a", "b"]),
                           weights="distance")
    np.testing.assert_array_equal(proba, [[0.0, 1.0]])  # an exact match takes all the weight


@pytest.mark.parametrize("weights", ["uniform", "distance"])
def test_classifier_equals_bruteforce_on_unequal_multivariate(weights, random_series):
    rng = np.random.default_rng(7)
    X = random_series(rng, 40, 3, 5, 30)
    y = np.array(["p", "q", "r", "s"] * 10)
    clf = DTWKNNClassifier(n_neighbors="cv", k_grid=(1, 3, 5), weights=weights, scale=True)
    clf.fit(to_sktime_panel(X[:30]), y[:30])
    Xq = to_sktime_panel(X[30:])
    np.testing.assert_array_equal(clf.predict(Xq), clf.predict_bruteforce(Xq))
    assert clf.n_neighbors_ in (1, 3, 5) and set(clf.cv_accuracy_) == {1, 3, 5}


@pytest.mark.parametrize("name, published", [("GunPoint", 0.907), ("BasicMotions", 0.975), ("JapaneseVowels", 0.949)])
def test_published_1nn_dtw_accuracy(name, published):
    Xtr, ytr, Xte, yte = load_archive(name)
    clf = DTWKNNClassifier(n_neighbors=1, window=None, scale=False).fit(to_sktime_panel(Xtr), ytr)
    acc = float(np.mean(clf.predict(to_sktime_panel(Xte)) == yte))
    assert round(acc, 3) == published


def test_array_list_fast_path_equals_sktime_path(random_series):
    rng = np.random.default_rng(3)
    X = random_series(rng, 20, 2, 4, 15)
    y = np.array(["a", "b"] * 10)
    clf = DTWKNNClassifier(n_neighbors=3).fit(to_sktime_panel(X[:14]), y[:14])
    np.testing.assert_array_equal(clf.predict(X[14:]), clf.predict(to_sktime_panel(X[14:])))
    np.testing.assert_array_equal(clf.predict_proba(X[14:]), clf.predict_proba(to_sktime_panel(X[14:])))


def _vote_loop(neighbor_labels, neighbor_d2, classes, weights):
    """The per-query reference of dtw.vote (counts or 1/DTW weights, ties to the nearest)."""
    index = {c: i for i, c in enumerate(classes)}
    proba = np.zeros((len(neighbor_labels), len(classes)))
    pred = np.empty(len(neighbor_labels), dtype=np.int64)
    for q, (labs, d2) in enumerate(zip(neighbor_labels, neighbor_d2)):
        d = np.sqrt(np.asarray(d2, dtype=float))
        w = np.ones(len(labs)) if weights == "uniform" else ((d == 0).astype(float) if (d == 0).any() else 1.0 / d)
        for lab, wi in zip(labs, w):
            proba[q, index[lab]] += wi
        tied = set(np.flatnonzero(proba[q] == proba[q].max()).tolist())
        pred[q] = next(index[lab] for lab in labs if index[lab] in tied)
        proba[q] /= proba[q].sum()
    return proba, pred


@settings(max_examples=200)
@given(st.integers(1, 6), st.integers(1, 7), st.integers(1, 4), st.integers(0, 2**32 - 1),
       st.sampled_from(["uniform", "distance"]))
def test_vectorised_vote_equals_the_per_query_loop(nq, k, nc, seed, weights):
    rng = np.random.default_rng(seed)
    classes = np.array(sorted(rng.choice(list("abcdefg"), nc, replace=False)))
    labels = rng.choice(classes, size=(nq, k))
    d2 = np.sort(rng.choice([0.0, 0.25, 1.0, 2.0, 4.0], size=(nq, k)), axis=1)  # ties and exact matches
    proba, pred = dtw.vote(labels, d2, classes, weights)
    ref_p, ref_c = _vote_loop(labels, d2, classes, weights)
    np.testing.assert_array_equal(proba, ref_p)
    np.testing.assert_array_equal(pred, ref_c)
