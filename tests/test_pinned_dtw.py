"""classification.dtw's public entries: values worked out by hand on 3 x 3 cost matrices,
and every argument check with its whole message (the kernels index without bounds checks,
so each check is what keeps a bad argument out of them). Fast: the module's mutation tests
run these (docs/testing.md)."""

import re
import warnings

import numpy as np
import pytest

from classification import dtw

# a = (0, 0, 2), b = (0, 2, 2), one channel. Local costs c(i, j) = (a_i - b_j)^2:
#        b: 0  2  2
#   a 0:    0  4  4
#   a 0:    0  4  4
#   a 2:    4  0  0
# Cumulative D(i, j) = c(i, j) + min(D(i-1, j-1), D(i-1, j), D(i, j-1)):
#   0  4  8
#   0  4  8
#   4  0  0      -> DTW = 0 (path (0,0) (1,0) (2,1) (2,2)).
# With r = 0 the band is |i - j| <= max(floor(0 * 3), |3 - 3|) = 0: the diagonal only,
# 0 + 4 + 0 = 4.
A = np.array([[0.0], [0.0], [2.0]])
B = np.array([[0.0], [2.0], [2.0]])


def _raises(msg, fn, *args, exc=ValueError, **kw):
    with pytest.raises(exc, match="^" + re.escape(msg) + "$"):
        fn(*args, **kw)


def test_dtw_by_hand_on_a_3x3_cost_matrix():
    assert dtw.dtw_sq(A, B) == 0.0
    assert dtw.dtw_sq(A, B, 0.0) == 4.0
    assert dtw.dtw_sq(A, B, 0.5) == 0.0  # floor(1.5) = 1: (1,0) and (2,1) are in the band
    # a list of ints is taken as real numbers (converted to float64)
    assert dtw.dtw_sq([[0], [0], [2]], [[0], [2], [2]], 0.0) == 4.0
    assert dtw.dtw_sq(A.astype(np.float32), B.astype(np.int64), 0.0) == 4.0
    # a Fortran-ordered 2-channel copy (channel 2 all zero) gives the same distance
    a2 = np.asfortranarray(np.hstack([A, np.zeros((3, 1))]))
    b2 = np.asfortranarray(np.hstack([B, np.zeros((3, 1))]))
    assert dtw.dtw_sq(a2, b2, 0.0) == 4.0
    # early abandoning: exact when the result is <= ub, above ub otherwise
    assert dtw.dtw_sq(A, B, 0.0, 4.0) == 4.0
    assert dtw.dtw_sq(A, B, 0.0, 3.5) > 3.5
    assert dtw.dtw_sq(A, B, 0.0, np.float64(4)) == 4.0
    assert dtw.dtw_sq(A, B, np.float64(0.0), 4) == 4.0


def test_the_lower_bounds_by_hand():
    # LB_Kim: first and last cells, c(0, 0) + c(2, 2) = 0 + 0; with a = (1, 0, 2): 1 + 0
    assert dtw.lb_kim(A, B) == 0.0
    assert dtw.lb_kim([[1.0], [0.0], [2.0]], B) == 1.0
    # LB_Keogh of cand = b against the envelope of q = a, band 0: sum of (b_j - a_j)^2 outside
    # [a_j, a_j]: 0 + 4 + 0 = 4; the full window: envelope [0, 2] everywhere, b inside: 0
    assert dtw.lb_keogh(A, B, 0.0) == 4.0
    assert dtw.lb_keogh(A, B) == 0.0


def test_the_envelope_and_its_terms_by_hand():
    q = np.array([[0.0], [3.0], [1.0]])
    lo, hi = np.full((3, 1), np.nan), np.full((3, 1), np.nan)
    dtw.envelope(q, 3, 1, lo, hi)  # min / max of q over j-1..j+1
    np.testing.assert_array_equal(lo[:, 0], [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(hi[:, 0], [3.0, 3.0, 3.0])
    dtw.envelope(q, np.int32(3), np.int64(0), lo, hi)  # band 0: q itself
    np.testing.assert_array_equal(lo[:, 0], q[:, 0])
    np.testing.assert_array_equal(hi[:, 0], q[:, 0])
    big_lo, big_hi = np.zeros((4, 1)), np.zeros((4, 1))  # larger than needed: accepted
    dtw.envelope(q, 3, 0, big_lo, big_hi)
    np.testing.assert_array_equal(big_lo[:3, 0], q[:, 0])
    # terms of cand = (2, 3, -1) against [q, q]: (2 - 0)^2, 0, (1 - -1)^2
    terms = np.full(3, np.nan)
    assert dtw.lb_keogh_terms([[2.0], [3.0], [-1.0]], lo, hi, terms) == 8.0
    np.testing.assert_array_equal(terms, [4.0, 0.0, 4.0])


def test_the_series_checks_name_the_problem():
    _raises("a: not an array (ValueError)", dtw.dtw_sq, [[1.0, 2.0], [3.0]], B)
    _raises("a: dtype complex128 (expected real numbers, float64)", dtw.dtw_sq, A.astype(complex), B)
    _raises("a: dtype float16 (expected real numbers, float64)", dtw.dtw_sq, A.astype(np.float16), B)
    _raises("b: dtype bool (expected real numbers, float64)", dtw.dtw_sq, A, B > 0)
    _raises("b: dtype <U1 (expected real numbers, float64)", dtw.dtw_sq, A, [["x"]])
    _raises("a: shape (3,) (expected (n_timepoints, n_channels))", dtw.dtw_sq, A[:, 0], B)
    _raises("a: shape (0, 1) (needs at least 1 frame(s) and 1 channel)", dtw.dtw_sq, A[:0], B)
    _raises("a: shape (3, 0) (needs at least 1 frame(s) and 1 channel)", dtw.dtw_sq, A[:, :0], B)
    _raises("b: 2 channels, expected 1 (the other series' channel count)", dtw.dtw_sq, A, np.ones((3, 2)))
    _raises("b: contains NaN or infinite values", dtw.dtw_sq, A, [[0.0], [np.inf]])
    _raises("a: contains NaN or infinite values", dtw.dtw_sq, [[np.nan]], B)
    # lb_kim2 needs 4 frames each: 3 refused, 4 accepted
    _raises("cand: shape (3, 1) (needs at least 4 frame(s) and 1 channel)", dtw.lb_kim2, A, np.ones((4, 1)), 1)
    _raises("q: shape (3, 1) (needs at least 4 frame(s) and 1 channel)", dtw.lb_kim2, np.ones((4, 1)), A, 1)
    _raises("q: 1 channels, expected 2 (the other series' channel count)", dtw.lb_kim2,
            np.ones((4, 2)), np.ones((4, 1)), 1)
    assert dtw.lb_kim2(np.ones((4, 1)), np.ones((4, 1)), 1) == 0.0
    _raises("b: 2 channels, expected 1 (the other series' channel count)", dtw.lb_kim, A, np.ones((3, 2)))
    _raises("cand: 2 channels, expected 1 (the other series' channel count)", dtw.lb_keogh, A, np.ones((3, 2)))


def test_the_window_and_bound_checks_name_the_problem():
    _raises("r: True is not a number", dtw.dtw_sq, A, B, True)
    _raises("r: np.False_ is not a number", dtw.dtw_sq, A, B, np.False_)
    _raises("r: 'x' is not a number", dtw.dtw_sq, A, B, "x")
    _raises("r: None is not a number", dtw.dtw_sq, A, B, None)
    _raises("r: inf is not finite", dtw.dtw_sq, A, B, np.inf)
    _raises("r: nan is not finite", dtw.lb_keogh, A, B, np.nan)
    _raises("ub: True is not a number", dtw.dtw_sq, A, B, 0.0, True)
    _raises("ub: np.True_ is not a number", dtw.dtw_sq, A, B, 0.0, np.True_)
    _raises("ub: 'x' is not a number", dtw.dtw_sq, A, B, 0.0, "x")
    _raises("ub: None is not a number", dtw.dtw_sq, A, B, 0.0, None)
    _raises("ub is NaN", dtw.dtw_sq, A, B, 0.0, np.nan)
    _raises("window: 'x' is not a number", dtw.pairwise, [A], [B], "x")


def test_the_integer_checks_name_the_problem():
    q = np.ones((4, 1))
    terms = np.zeros(4)
    _raises("w: True is not an integer", dtw.lb_kim2, q, q, True)
    _raises("w: 1.0 is not an integer", dtw.lb_kim2, q, q, 1.0)
    _raises("w = -1: must be in [0, None]", dtw.lb_kim2, q, q, -1)
    assert dtw.lb_kim2(q, q, 0) == 0.0
    # V in [1, min(m, n) // 2]: with 4 and 5 frames, [1, 2]
    _raises("V = 3: must be in [1, 2]", dtw.lb_enhanced, q, np.ones((5, 1)), 1, 3, terms)
    _raises("V = 0: must be in [1, 2]", dtw.lb_enhanced, q, np.ones((5, 1)), 1, 0, terms)
    assert dtw.lb_enhanced(q, np.ones((5, 1)), 1, 2, terms) == 0.0
    _raises("V: np.True_ is not an integer", dtw.lb_enhanced, q, q, 1, np.True_, terms)
    _raises("m = 0: must be in [1, None]", dtw.envelope, q, 0, 0, np.zeros((1, 1)), np.zeros((1, 1)))
    _raises("w = -1: must be in [0, None]", dtw.envelope, q, 1, -1, np.zeros((1, 1)), np.zeros((1, 1)))
    _raises("k: 1.0 is not an integer", dtw.kneighbors, [A], [B], 1.0)
    _raises("k = 0: must be in [1, None]", dtw.kneighbors, [A], [B], 0)


def test_the_output_checks_name_the_problem():
    q = np.ones((3, 1))
    msg = "lo: expected a writable C-contiguous float64 array"
    _raises(msg, dtw.envelope, q, 3, 0, [[0.0]] * 3, np.zeros((3, 1)))
    _raises(msg, dtw.envelope, q, 3, 0, np.zeros((3, 1), np.float32), np.zeros((3, 1)))
    _raises(msg, dtw.envelope, q, 3, 0, np.zeros((3, 2))[:, :1], np.zeros((3, 1)))
    ro = np.zeros((3, 1))
    ro.flags.writeable = False
    _raises(msg, dtw.envelope, q, 3, 0, ro, np.zeros((3, 1)))
    _raises("hi: expected a writable C-contiguous float64 array", dtw.envelope, q, 3, 0, np.zeros((3, 1)), ro)
    _raises("lo: shape (2, 1), expected at least (3, 1)", dtw.envelope, q, 3, 0, np.zeros((2, 1)), np.zeros((3, 1)))
    _raises("hi: shape (3,), expected at least (3, 1)", dtw.envelope, q, 3, 0, np.zeros((3, 1)), np.zeros(3))
    _raises("lo, hi: 2/1 channels, the query has 1", dtw.envelope, q, 3, 0, np.zeros((3, 2)), np.zeros((3, 1)))
    _raises("lo, hi: 1/2 channels, the query has 1", dtw.envelope, q, 3, 0, np.zeros((3, 1)), np.zeros((3, 2)))
    env = np.zeros((3, 1))
    _raises("lo: 2 channels, the candidate has 1", dtw.lb_keogh_terms, q, np.zeros((3, 2)), env, np.zeros(3))
    _raises("hi: 2 channels, the candidate has 1", dtw.lb_keogh_terms, q, env, np.zeros((3, 2)), np.zeros(3))
    _raises("hi: shape (2, 1), expected at least (3, 1)", dtw.lb_keogh_terms, q, env, np.zeros((2, 1)), np.zeros(3))
    _raises("terms: shape (2,), expected at least (3,)", dtw.lb_keogh_terms, q, env, env, np.zeros(2))
    _raises("cand: shape (3,) (expected (n_timepoints, n_channels))", dtw.lb_keogh_terms, np.ones(3), env, env,
            np.zeros(3))
    _raises("terms: expected a writable C-contiguous float64 array", dtw.lb_enhanced, q, q, 0, 1, np.zeros(3, int))
    _raises("terms: shape (2,), expected at least (3,)", dtw.lb_enhanced, q, q, 0, 1, np.zeros(2))


def _knn(fn, *, Q=None, qo=None, T=None, to=None, k=1, excl=None, oi=None, od=None, stats=None):
    """dtw.knn_search / knn_bruteforce on query (A) and training (A, B, A), defaults valid."""
    Q = A if Q is None else Q
    qo = np.array([0, 3]) if qo is None else qo
    T = np.vstack([A, B, A]) if T is None else T
    to = np.array([0, 3, 6, 9]) if to is None else to
    excl = np.array([-1]) if excl is None else excl
    oi = np.zeros((1, k), np.int64) if oi is None else oi
    od = np.zeros((1, k)) if od is None else od
    args = (Q, qo, T, to, k, 0.0, excl, oi, od)
    if fn is dtw.knn_search:
        fn(*args, np.zeros(3, np.int64) if stats is None else stats)
    else:
        fn(*args)
    return oi, od


@pytest.mark.parametrize("fn", [dtw.knn_search, dtw.knn_bruteforce])
def test_the_knn_checks_name_the_problem(fn):
    oi, od = _knn(fn, k=3)  # r = 0: distances 0 (A), 4 (B, the diagonal), 0 (A); ties to the lower index
    np.testing.assert_array_equal(oi, [[0, 2, 1]])
    np.testing.assert_array_equal(od, [[0.0, 0.0, 4.0]])
    oi, od = _knn(fn, k=2, excl=np.array([0], np.int32))
    np.testing.assert_array_equal(oi, [[2, 1]])
    np.testing.assert_array_equal(od, [[0.0, 4.0]])
    off = "queries offsets: expected a 1-D integer array of n + 1 >= 2 offsets"
    _raises(off, _knn, fn, qo=[0, 3])
    _raises(off, _knn, fn, qo=np.array([0.0, 3.0]))
    _raises(off, _knn, fn, qo=np.array([[0, 3]]))
    _raises(off, _knn, fn, qo=np.array([3]))
    inc = "train offsets: must start at 0, increase by at least 1 and end at 9"
    _raises(inc, _knn, fn, to=np.array([1, 3, 6, 9]))
    _raises(inc, _knn, fn, to=np.array([0, 3, 6, 8]))
    _raises(inc, _knn, fn, to=np.array([0, 3, 3, 9]))
    _raises("train offsets: must start at 0, increase by at least 1 and end at 9", _knn, fn,
            to=np.array([0, 6, 3, 9]))
    _raises("train: 2 channels, expected 1 (the other series' channel count)", _knn, fn, T=np.ones((9, 2)))
    _raises("exclude: expected 1 integer training indices (-1: none)", _knn, fn, excl=np.array([-1, -1]))
    _raises("exclude: expected 1 integer training indices (-1: none)", _knn, fn, excl=np.array([-1.0]))
    _raises("exclude: indices must be -1 or in [0, 3)", _knn, fn, excl=np.array([3]))
    _raises("exclude: indices must be -1 or in [0, 3)", _knn, fn, excl=np.array([-2]))
    _raises("k = 4: only 3 training series to choose from", _knn, fn, k=4)
    _raises("k = 3: only 2 training series to choose from", _knn, fn, k=3, excl=np.array([1]))
    _raises("out_i: shape (1, 1), expected at least (1, 2)", _knn, fn, k=2, oi=np.zeros((1, 1), np.int64))
    _raises("out_d: expected a writable C-contiguous float64 array", _knn, fn, od=np.zeros((1, 1), np.float32))
    _raises("out_i: expected a writable C-contiguous int64 array", _knn, fn, oi=np.zeros((1, 1), np.int32))
    _raises("r: 'x' is not a number", fn, A, np.array([0, 3]), A, np.array([0, 3]), 1, "x", np.array([-1]),
            np.zeros((1, 1), np.int64), np.zeros((1, 1)), *([np.zeros(3, np.int64)] if fn is dtw.knn_search else []))
    if fn is dtw.knn_search:
        _raises("stats: shape (2,), expected at least (3,)", _knn, fn, stats=np.zeros(2, np.int64))


def test_the_distance_matrix_by_hand():
    # rows A, B; columns B, A (full window): DTW(A, B) = 0 (above), DTW(A, A) = 0, DTW(B, B) = 0;
    # with r = 0: the diagonal, 4 off it
    np.testing.assert_array_equal(dtw.pairwise([A, B], [B, A], 0.0), [[4.0, 0.0], [0.0, 4.0]])
    np.testing.assert_array_equal(dtw.pairwise([A], [B]), [[0.0]])
    np.testing.assert_array_equal(dtw.dtw_matrix(np.vstack([A, B]), np.array([0, 3, 6]), B, np.array([0, 3]), 0.0),
                                  [[4.0], [0.0]])
    _raises("B: 2 channels, expected 1 (the other series' channel count)", dtw.dtw_matrix, A, np.array([0, 3]),
            np.ones((3, 2)), np.array([0, 3]), 0.0)
    _raises("A offsets: must start at 0, increase by at least 1 and end at 3", dtw.dtw_matrix, A,
            np.array([0, 2]), B, np.array([0, 3]), 0.0)
    _raises("B[0]: 2 channels, expected 1 (the other series' channel count)", dtw.pairwise, [A], [np.ones((3, 2))])


def test_concat_by_hand_and_its_refusals():
    X, off = dtw.concat([A, [[5.0]]])
    np.testing.assert_array_equal(X[:, 0], [0.0, 0.0, 2.0, 5.0])
    np.testing.assert_array_equal(off, [0, 3, 4])
    assert off.dtype == np.int64 and X.dtype == np.float64 and X.flags.c_contiguous
    X, off = dtw.concat(iter([A]))
    np.testing.assert_array_equal(off, [0, 3])
    _raises("series: expected a list of (n_timepoints, n_channels) arrays, got one array", dtw.concat, A)
    _raises("series: expected a list of (n_timepoints, n_channels) arrays", dtw.concat, 5)
    _raises("series: no series", dtw.concat, [])
    _raises("train: no series", dtw.concat, [], "train")
    _raises("s[1]: 2 channels, expected 1 (the other series' channel count)", dtw.concat, [A, np.ones((2, 2))], "s")
    _raises("s[0]: 2 channels, expected 1 (the other series' channel count)", dtw.concat, [np.ones((2, 2))], "s", 1)
    s = dtw.SeriesSet([A, B, A])
    assert len(s) == 3
    np.testing.assert_array_equal(s.offsets, [0, 3, 6, 9])
    _raises("train: no series", dtw.SeriesSet, [], "train")
    _raises("series: no series", dtw.SeriesSet, [])


def test_kneighbors_by_hand():
    # query A against (A, B, A) with r = 0: distances 0, 4, 0; ties to the lower index
    for method in ("pruned", "brute"):
        i, d = dtw.kneighbors([A], [A, B, A], 3, 0.0, method=method)
        np.testing.assert_array_equal(i, [[0, 2, 1]])
        np.testing.assert_array_equal(d, [[0.0, 0.0, 4.0]])
        i, d = dtw.kneighbors([A], dtw.SeriesSet([A, B, A]), 5, 0.0, np.array([0]), method=method)
        np.testing.assert_array_equal(i, [[2, 1]])  # k clipped to the 2 left
        np.testing.assert_array_equal(d, [[0.0, 4.0]])
    i, d = dtw.kneighbors([A], [B], 1)  # window None: the full window, 0
    assert d[0, 0] == 0.0
    _raises("not enough training series", dtw.kneighbors, [A], [B], 1, None, [0])
    _raises("unknown method 'fast'", dtw.kneighbors, [A], [B], 1, method="fast")
    _raises("queries[0]: 2 channels, expected 1 (the other series' channel count)", dtw.kneighbors,
            [np.ones((3, 2))], [B], 1)
    # the counters: brute force counts nothing; the pruned search with one candidate computes
    # its DTW once; with (A, B + 10, B + 20) the first visited (A, bound 0) is exact, then
    # the bounds of the others exceed 0 and visiting stops: 1 call, 2 pruned, none abandoned
    _, _, st = dtw.kneighbors([A, B], [A, B, A], 1, method="brute", return_stats=True)
    assert st == {"dtw_calls": 0, "pruned_by_bound": 0, "abandoned": 0, "pairs": 6}
    _, _, st = dtw.kneighbors([A], [B], 1, return_stats=True)
    assert st == {"dtw_calls": 1, "pruned_by_bound": 0, "abandoned": 0, "pairs": 1}
    _, _, st = dtw.kneighbors([A], [A, B + 10.0, B + 20.0], 1, return_stats=True)
    assert st == {"dtw_calls": 1, "pruned_by_bound": 2, "abandoned": 0, "pairs": 3}
    assert len(dtw.kneighbors([A], [B], 1)) == 2


def test_vote_by_hand():
    classes = np.array(["a", "b", "c"])
    # distance weights 1/sqrt(d2): a: 1/1 + 1/4, b: 1/2 -> (1.25, 0.5, 0) / 1.75
    p, c = dtw.vote([["a", "b", "a"]], [[1.0, 4.0, 16.0]], classes, "distance")
    np.testing.assert_allclose(p, [[1.25 / 1.75, 0.5 / 1.75, 0.0]], rtol=1e-15)
    assert c.tolist() == [0] and c.dtype == np.int64
    # uniform: a twice, b once
    p, c = dtw.vote([["b", "a", "a"]], [[1.0, 4.0, 16.0]], classes)
    np.testing.assert_allclose(p, [[2 / 3, 1 / 3, 0.0]], rtol=1e-15)
    assert c.tolist() == [0]
    # classes given unsorted: the indices are into the array as given
    p, c = dtw.vote([["c", "c"], ["a", "b"]], [[1.0, 1.0], [1.0, 2.0]], np.array(["c", "a", "b"]))
    np.testing.assert_array_equal(p, [[1.0, 0.0, 0.0], [0.0, 0.5, 0.5]])
    assert c.tolist() == [0, 1]
    with pytest.raises(KeyError) as e:
        dtw.vote([["a", "z"]], [[1.0, 2.0]], classes)
    assert e.value.args == ("z",)
    with pytest.raises(KeyError) as e:  # past the last class: not taken as "c"
        dtw.vote([["d"]], [[1.0]], classes)
    assert e.value.args == ("d",)
    _raises("unknown weights 'inverse'", dtw.vote, [["a"]], [[1.0]], classes, "inverse")


def test_vote_an_exact_match_warns_nothing():
    # 1 / 0 for the exact match is computed and discarded; it must not warn
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p, c = dtw.vote([["b", "a"]], [[0.0, 1.0]], np.array(["a", "b"]), "distance")
    np.testing.assert_array_equal(p, [[0.0, 1.0]])
    assert c.tolist() == [1]


def test_each_entry_names_its_own_arguments():
    bad = np.ones(3)  # 1-D: refused naming the argument
    shape = "{}: shape (3,) (expected (n_timepoints, n_channels))"
    _raises(shape.format("a"), dtw.lb_kim, bad, B)
    _raises(shape.format("q"), dtw.lb_keogh, bad, B)
    _raises(shape.format("q"), dtw.envelope, bad, 3, 0, np.zeros((3, 1)), np.zeros((3, 1)))
    _raises(shape.format("cand"), dtw.lb_enhanced, bad, B, 0, 1, np.zeros(3))
    _raises(shape.format("q"), dtw.lb_enhanced, B, bad, 0, 1, np.zeros(3))
    _raises("q: 2 channels, expected 1 (the other series' channel count)", dtw.lb_enhanced, B, np.ones((3, 2)), 0, 1,
            np.zeros(3))
    _raises("w = -1: must be in [0, None]", dtw.lb_enhanced, B, B, -1, 1, np.zeros(3))
    _raises("r: 'x' is not a number", dtw.dtw_matrix, A, np.array([0, 3]), B, np.array([0, 3]), "x")
    _raises("A[0]: shape (3,) (expected (n_timepoints, n_channels))", dtw.pairwise, [bad], [B])


def test_lb_enhanced_adds_the_middle_terms_by_default():
    # identical all-zero series: the bands cost 0; the middle rows (V = 1: frames 1..6 of 8)
    # add their given terms, 6 x 5 = 30, unless use_terms is False
    z = np.zeros((8, 1))
    terms = np.array([0.0, 5, 5, 5, 5, 5, 5, 0])
    assert dtw.lb_enhanced(z, z, 8, 1, terms) == 30.0
    assert dtw.lb_enhanced(z, z, 8, 1, terms, True) == 30.0
    assert dtw.lb_enhanced(z, z, 8, 1, terms, False) == 0.0


def test_kneighbors_names_the_training_series_it_refuses():
    # a list of training series is checked as "train", each series by its index
    _raises("train[1]: 2 channels, expected 1 (the other series' channel count)", dtw.kneighbors,
            [A], [B, np.ones((3, 2))], 1)
    _raises("train[0]: contains NaN or infinite values", dtw.kneighbors, [A], [[[np.nan]]], 1)
    _raises("train: no series", dtw.kneighbors, [A], [], 1)


@pytest.mark.parametrize("fn", [dtw.knn_search, dtw.knn_bruteforce])
def test_the_knn_entries_check_k_themselves(fn):
    # k at least 1, an integer, named "k" (the kernels would index best_d[k - 1])
    _raises("k = 0: must be in [1, None]", _knn, fn, k=0)
    _raises("k = -1: must be in [1, None]", _knn, fn, k=-1, oi=np.zeros((1, 1), np.int64),
            od=np.zeros((1, 1)))
    _raises("k: 1.0 is not an integer", _knn, fn, k=1.0, oi=np.zeros((1, 1), np.int64),
            od=np.zeros((1, 1)))
    oi, od = _knn(fn, k=np.int32(1))                 # a numpy integer is taken
    np.testing.assert_array_equal(oi, [[0]])
    np.testing.assert_array_equal(od, [[0.0]])


@pytest.mark.parametrize("fn", [dtw.knn_search, dtw.knn_bruteforce])
def test_excluding_the_first_training_series_leaves_one_fewer(fn):
    # index 0 excluded is an exclusion like any other (-1 is "none")
    _raises("k = 3: only 2 training series to choose from", _knn, fn, k=3, excl=np.array([0]))


def test_a_float32_series_is_taken_at_float64_precision():
    # a = 1 + 2^-23 and b = 2^-24, both exact in float32: (a - b)^2 = (1 + 2^-24)^2
    # = 1 + 2^-23 + 2^-48, exact in float64; in float32 a - b would round (to even) to 1
    a = np.array([[1.0 + 2.0 ** -23]], np.float32)
    b = np.array([[2.0 ** -24]], np.float32)
    assert dtw.dtw_sq(a, b) == 1.0 + 2.0 ** -23 + 2.0 ** -48


def test_the_offsets_allow_one_frame_series_and_refuse_decreasing_unsigned_ones():
    # B and the one-frame (5): against A, 4 on the diagonal (above) and, one column,
    # (0 - 5)^2 + (0 - 5)^2 + (2 - 5)^2 = 59
    np.testing.assert_array_equal(
        dtw.dtw_matrix(A, np.array([0, 3]), np.vstack([B, [[5.0]]]), np.array([0, 3, 4]), 0.0),
        [[4.0, 59.0]])
    # unsigned offsets that decrease (6 then 3) are refused as signed ones are
    _raises("B offsets: must start at 0, increase by at least 1 and end at 9", dtw.dtw_matrix,
            A, np.array([0, 3]), np.vstack([A, B, A]), np.array([0, 6, 3, 9], np.uint64), 0.0)
