"""Exact dependent multivariate DTW and a pruned k-nearest-neighbour search (numba).

Distance (thesis section 3.1.2, "dependent" multivariate DTW): the local cost of aligning
frame ``i`` of ``a`` with frame ``j`` of ``b`` is the squared Euclidean distance over all
channels, ``c(i, j) = sum_ch (a[i, ch] - b[j, ch])**2``; DTW is the minimum sum of local
costs along a warping path from (0, 0) to (n-1, m-1) with steps (1,0), (0,1), (1,1).
Functions return that sum of squares (``dtw_sq``); the distance is its square root. Series
may have different lengths; the optional Sakoe-Chiba window ``r`` (a fraction of the longer
length) allows cells with ``|i - j| <= max(floor(r * max(n, m)), |n - m|)`` (the band is
widened to ``|n - m|`` so that the end cell stays reachable). ``r=None`` (or >= 1) is the
full window.

The search follows the UCR Suite (Rakthanmanon et al. 2012) and EAPrunedDTW (Herrmann &
Webb 2021), keeping results *exactly* those of brute force:

* LB_Kim (first and last frames) and LB_Keogh (candidate frames against the query's
  envelope) for every candidate; candidates are visited in order of their bound (for
  equal lengths the Euclidean distance, an upper bound of DTW, orders them);
* visiting stops as soon as a bound exceeds the current k-th best distance;
* the DTW itself abandons early: cells above the k-th best are pruned from each row, and
  the row is abandoned when its minimum plus the LB_Keogh tail of the remaining rows
  exceeds the k-th best (with a 1e-9 relative slack so that floating-point rounding can
  only make the search visit more, never prune a true neighbour).

Ties between equal distances go to the lower training index, in the pruned search and in
the brute-force reference alike.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_SLACK = 1.0 + 1e-9
_ONE = np.uint64(1)
_BANDS = 3  # LB_Enhanced bands at each end


@njit(cache=True, inline="always")
def _cost(a, i, b, j):
    iu = np.uint64(i)  # indices are >= 0: unsigned spares numba's wraparound checks
    ju = np.uint64(j)
    s = 0.0
    for c in range(a.shape[1]):
        d = a[iu, c] - b[ju, c]
        s += d * d
    return s


@njit(cache=True)
def window_radius(n, m, r):
    """Band half-width for lengths n, m and window fraction r (r < 0 or r >= 1: full)."""
    big = max(n, m)
    if r < 0.0 or r >= 1.0:
        return big
    w = int(np.floor(r * big))
    return max(w, abs(n - m))


@njit(cache=True)
def _dtw_core(a, b, w, ub, cb, prev, cur, bT, cost):
    """DTW sum of squares of a (rows) and b (columns) with pruning against ``ub``.

    Returns the exact value when it is <= ub, and a value > ub (possibly inf) otherwise.
    ``cb[i]`` is a lower bound of the cost contributed by rows i..n-1 (cb[n] = 0).
    ``bT`` is ``b`` transposed (C-contiguous (d, m)) and ``cost`` a work array of m + 1:
    the local costs of a row are computed channel by channel over the columns (SIMD),
    summed over the channels in the same order everywhere, so the values are identical.
    Cells above ``ub`` are pruned from both ends of each row (EAPrunedDTW): a cell whose
    true value is <= ub has an optimal path of cells <= ub, which are all computed, so its
    value is exact; every other value is at least its true value.
    """
    n = a.shape[0]
    m = b.shape[0]
    d = a.shape[1]
    inf = np.inf
    ub_s = ub * _SLACK
    prev[0] = 0.0
    p_start = 0  # computed columns of the previous row: [p_start, p_end]
    p_end = 0
    for i in range(1, n + 1):
        # first column of the previous row with a value <= ub (cells left of it are > ub)
        p_lo = p_start
        while p_lo <= p_end and prev[p_lo] > ub:
            p_lo += 1
        jlo = i - w
        if jlo < 1:
            jlo = 1
        jhi = i + w
        if jhi > m:
            jhi = m
        start = jlo if jlo > p_lo else p_lo
        if start < 1:
            start = 1
        cur[start - 1] = inf
        rowmin = inf
        left = inf
        # phase 1: columns with both upper neighbours in the previous row
        stop1 = p_end if p_end < jhi else jhi
        # unsigned indices: numba then needs no negative-index wraparound, and LLVM
        # vectorises these loops (2-4 times faster); all indices here are >= 0
        us = np.uint64(start)
        ue = np.uint64(stop1 + 1)
        for j in range(us, ue):
            cost[j] = 0.0
        for c in range(d):
            ac = a[i - 1, c]
            row = bT[c]
            for j in range(us, ue):
                e = ac - row[j - _ONE]
                cost[j] += e * e
        for j in range(us, ue):
            dg = prev[j - _ONE]
            up = prev[j]
            best = dg if dg < up else up
            best = left if left < best else best
            v = cost[j] + best
            cur[j] = v
            left = v
            rowmin = v if v < rowmin else rowmin
        # phase 2: beyond the previous row only the diagonal (once) and the left cell
        last = stop1 if stop1 >= start else start - 1
        j = last + 1
        while j <= jhi:
            best = left
            if j == p_end + 1:
                dg = prev[j - 1]
                if dg < best:
                    best = dg
            if best > ub:
                break
            s = 0.0
            for c in range(d):
                e = a[i - 1, c] - bT[c, j - 1]
                s += e * e
            v = s + best
            cur[j] = v
            left = v
            last = j
            if v < rowmin:
                rowmin = v
            j += 1
        if rowmin > ub or rowmin + cb[i] > ub_s:
            return inf
        p_start = start
        p_end = last
        tmp = prev
        prev = cur
        cur = tmp
    if p_end == m:
        return prev[m]
    return inf


@njit(cache=True)
def _dtw_sq(a, b, r=-1.0, ub=np.inf):
    """DTW sum of squared costs between (n, d) and (m, d) float arrays.

    Exact when the result is <= ``ub``; otherwise some value > ``ub`` (early abandoning).
    """
    n = a.shape[0]
    m = b.shape[0]
    w = window_radius(n, m, r)
    prev = np.empty(m + 1)
    cur = np.empty(m + 1)
    cb = np.zeros(n + 1)
    bT = np.ascontiguousarray(b.T)
    cost = np.empty(m + 1)
    return _dtw_core(a, b, w, ub, cb, prev, cur, bT, cost)


@njit(cache=True)
def _lb_kim(a, b):
    """LB_KimFL: cost of the first and the last cells, which every warping path contains."""
    n = a.shape[0]
    m = b.shape[0]
    s = _cost(a, 0, b, 0)
    if n > 1 or m > 1:
        s += _cost(a, n - 1, b, m - 1)
    return s


@njit(cache=True)
def _envelope(q, m, w, lo, hi):
    """Envelope of query q (n, d) for candidate positions 0..m-1 and band half-width w.

    lo[j], hi[j] are the min and max of q[i] over i in [j - w, j + w] clipped to [0, n-1].
    """
    n = q.shape[0]
    d = q.shape[1]
    if w >= max(n, m) - 1:  # the band covers all of q: global extremes
        for c in range(d):
            mn = q[0, c]
            mx = q[0, c]
            for i in range(1, n):
                if q[i, c] < mn:
                    mn = q[i, c]
                if q[i, c] > mx:
                    mx = q[i, c]
            for j in range(m):
                lo[j, c] = mn
                hi[j, c] = mx
        return
    for j in range(m):
        i0 = max(0, j - w)
        i1 = min(n - 1, j + w)
        for c in range(d):
            mn = q[i0, c]
            mx = q[i0, c]
            for i in range(i0 + 1, i1 + 1):
                v = q[i, c]
                if v < mn:
                    mn = v
                if v > mx:
                    mx = v
            lo[j, c] = mn
            hi[j, c] = mx


@njit(cache=True)
def _lb_keogh_terms(cand, lo, hi, terms):
    """Per-frame LB_Keogh terms of candidate frames against an envelope; returns their sum.

    Channels in the outer loop, frames inner: the frames' sums are independent, so the
    additions overlap instead of waiting on each other (same order per frame as a
    frame-by-frame loop, so the same values)."""
    m = cand.shape[0]
    d = cand.shape[1]
    for j in range(m):
        terms[j] = 0.0
    for c in range(d):
        for j in range(m):
            v = cand[j, c]
            h = hi[j, c]
            l = lo[j, c]
            e = v - h if v > h else (l - v if v < l else 0.0)
            terms[j] += e * e
    total = 0.0
    for j in range(m):
        total += terms[j]
    return total


@njit(cache=True)
def _lb_kim2(cand, q, w):
    """LB_Enhanced's bands with V=2 (LB_Kim plus the cheapest of the next three cells at
    each end), the 8 cell costs computed in one pass over the channels. Needs m, n >= 4."""
    m = cand.shape[0]
    n = q.shape[0]
    d = cand.shape[1]
    s00 = 0.0
    s10 = 0.0
    s01 = 0.0
    s11 = 0.0
    e00 = 0.0
    e10 = 0.0
    e01 = 0.0
    e11 = 0.0
    mu = np.uint64(m)
    nu = np.uint64(n)
    one = np.uint64(1)
    two = np.uint64(2)
    for c in range(d):
        a0 = cand[0, c]
        a1 = cand[1, c]
        b0 = q[0, c]
        b1 = q[1, c]
        aL = cand[mu - one, c]
        aK = cand[mu - two, c]
        bL = q[nu - one, c]
        bK = q[nu - two, c]
        t = a0 - b0
        s00 += t * t
        t = a1 - b0
        s10 += t * t
        t = a0 - b1
        s01 += t * t
        t = a1 - b1
        s11 += t * t
        t = aL - bL
        e00 += t * t
        t = aK - bL
        e10 += t * t
        t = aL - bK
        e01 += t * t
        t = aK - bK
        e11 += t * t
    b1min = s11
    if w >= 1:
        if s10 < b1min:
            b1min = s10
        if s01 < b1min:
            b1min = s01
    e1min = e11
    if abs((m - 2) - (n - 1)) <= w and e10 < e1min:
        e1min = e10
    if abs((m - 1) - (n - 2)) <= w and e01 < e1min:
        e1min = e01
    return ((s00 + b1min) + e1min) + e00


@njit(cache=True)
def _lb_keogh(q, cand, r=-1.0):
    """LB_Keogh of ``cand`` against the envelope of ``q`` (any lengths)."""
    n = q.shape[0]
    m = cand.shape[0]
    w = window_radius(n, m, r)
    lo = np.empty((m, q.shape[1]))
    hi = np.empty((m, q.shape[1]))
    _envelope(q, m, w, lo, hi)
    terms = np.empty(m)
    return _lb_keogh_terms(cand, lo, hi, terms)


@njit(cache=True)
def _lb_enhanced(cand, q, w, V, terms, use_terms=True):
    """LB_Enhanced (Tan et al. 2019) with V bands at each end and LB_Keogh in between.

    Every warping path crosses each of the L-shaped bands {max(i, j) = l} and
    {max(m-1-i, n-1-j) = l}, l < V, in that order, and visits every middle row; the bound
    adds the cheapest cell of each band and the LB_Keogh terms (``terms``, already
    computed for the candidate rows) of rows V..m-V-1 (``use_terms=False``: the bands
    alone). Valid for any window; needs V <= min(m, n) // 2.
    """
    m = cand.shape[0]
    n = q.shape[0]
    s = 0.0
    for l in range(V):
        mn = np.inf
        for t in range(l + 1):
            if l - t <= w:
                c1 = _cost(cand, l, q, t)
                c2 = _cost(cand, t, q, l)
                if c1 < mn:
                    mn = c1
                if c2 < mn:
                    mn = c2
        s += mn
    if use_terms:
        for j in range(V, m - V):
            s += terms[j]
    for l in range(V - 1, -1, -1):
        mn = np.inf
        i0 = m - 1 - l
        j0 = n - 1 - l
        for t in range(l + 1):
            # (i0, n-1-t) and (m-1-t, j0)
            if abs(i0 - (n - 1 - t)) <= w:
                c1 = _cost(cand, i0, q, n - 1 - t)
                if c1 < mn:
                    mn = c1
            if abs((m - 1 - t) - j0) <= w:
                c2 = _cost(cand, m - 1 - t, q, j0)
                if c2 < mn:
                    mn = c2
        s += mn
    return s


@njit(cache=True)
def _insert(best_d, best_i, dist, idx):
    k = best_d.shape[0]
    if dist > best_d[k - 1] or (dist == best_d[k - 1] and idx > best_i[k - 1]):
        return
    p = k - 1
    while p > 0 and (best_d[p - 1] > dist or (best_d[p - 1] == dist and best_i[p - 1] > idx)):
        best_d[p] = best_d[p - 1]
        best_i[p] = best_i[p - 1]
        p -= 1
    best_d[p] = dist
    best_i[p] = idx


@njit(cache=True)
def _knn_search(queries, q_off, train, t_off, k, r, exclude, out_i, out_d, stats):
    """Pruned exact k-NN under DTW.

    ``queries``/``train`` are concatenated (total, d) arrays with offsets (len n+1).
    ``exclude[q]`` is a training index to skip for query q (-1: none; for leave-one-out).
    Writes neighbour indices and squared DTW distances (sorted by distance, then index)
    into out_i/out_d (n_queries, k). ``stats``: [dtw calls, pruned by bound, abandoned].
    """
    nq = q_off.shape[0] - 1
    nt = t_off.shape[0] - 1
    d = train.shape[1]
    maxm = 0
    for c in range(nt):
        maxm = max(maxm, t_off[c + 1] - t_off[c])
    maxn = 0
    for qi in range(nq):
        maxn = max(maxn, q_off[qi + 1] - q_off[qi])
    lo = np.empty((maxm, d))
    hi = np.empty((maxm, d))
    terms = np.empty(maxm)
    cb = np.zeros(maxm + 1)
    prev = np.empty(maxn + 1)
    cur = np.empty(maxn + 1)
    cost = np.empty(maxn + 1)
    lb = np.empty(nt)
    best_d = np.empty(k)
    best_i = np.empty(k, dtype=np.int64)
    seen = np.zeros(nt, dtype=np.bool_)
    vis = np.empty(nt, dtype=np.int64)
    sel = np.empty(nt, dtype=np.int64)
    sel_lb = np.empty(nt)
    full = r < 0.0 or r >= 1.0
    for qi in range(nq):
        q = queries[q_off[qi]:q_off[qi + 1]]
        n = q.shape[0]
        qT = np.ascontiguousarray(q.T)
        last_w = -1
        last_m = -1
        if full:  # one envelope (the query's extremes) serves every candidate
            _envelope(q, maxm, n + maxm, lo, hi)
        # a cheap bound of every candidate (LB_Kim with the two next cells at each end:
        # LB_Enhanced's bands with V=2) and, among candidates of the query's length, the
        # one with the smallest Euclidean distance (an upper bound of its DTW): it is
        # visited first, so that the bound is tight from the start
        seed_c = -1
        seed_e = np.inf
        for c in range(nt):
            cand = train[t_off[c]:t_off[c + 1]]
            m = cand.shape[0]
            if m >= 4 and n >= 4:
                lb[c] = _lb_kim2(cand, q, window_radius(n, m, r))
            else:
                lb[c] = _lb_kim(cand, q)
        # seed: the candidate of the query's length with the smallest Euclidean distance
        # (sums abandoned above the best so far: the minimum is exact)
        for c in range(nt):
            cand = train[t_off[c]:t_off[c + 1]]
            if cand.shape[0] != n or c == exclude[qi]:
                continue
            e = 0.0
            for j in range(n):
                e += _cost(cand, j, q, j)
                if e >= seed_e:
                    break
            if e < seed_e:
                seed_e = e
                seed_c = c
        for c in range(nt):
            seen[c] = False
        for p in range(k):
            best_d[p] = np.inf
            best_i[p] = nt + 1
        # visiting order: the seed, then (k = 1) the candidate of smallest bound, then the
        # others whose bound does not exceed the k-th best found so far, in bound order
        # (stable: ties keep the lower index first); which candidates are visited in which
        # order changes only the work, never the result
        nv = 0
        if seed_c >= 0:
            vis[nv] = seed_c
            seen[seed_c] = True
            nv += 1
        if k == 1:
            c0 = -1
            for t in range(nt):
                if not seen[t] and t != exclude[qi] and (c0 < 0 or lb[t] < lb[c0]):
                    c0 = t
            if c0 >= 0:
                vis[nv] = c0
                seen[c0] = True
                nv += 1
        n_head = nv
        p = 0
        while True:
            if p == nv:
                if n_head < 0:
                    break  # the tail is done
                ub = best_d[k - 1]
                cnt = 0
                for t in range(nt):
                    if seen[t] or t == exclude[qi]:
                        continue
                    if lb[t] > ub * _SLACK:
                        stats[1] += 1
                        continue
                    sel[cnt] = t
                    sel_lb[cnt] = lb[t]
                    cnt += 1
                sub = np.argsort(sel_lb[:cnt], kind="mergesort")
                for t in range(cnt):
                    vis[nv + t] = sel[sub[t]]
                nv += cnt
                n_head = -1  # the sorted tail is queued
                continue
            c = vis[p]
            p += 1
            if c == exclude[qi]:
                continue
            ub = best_d[k - 1]
            if lb[c] > ub * _SLACK:
                stats[1] += 1
                if n_head < 0:
                    # the tail is in bound order: every later candidate is pruned too
                    stats[1] += nv - p
                    break
                continue
            cand = train[t_off[c]:t_off[c + 1]]
            m = cand.shape[0]
            w = window_radius(n, m, r)
            if not full and (w != last_w or m != last_m):
                _envelope(q, m, w, lo, hi)
                last_w = w
                last_m = m
            keo = _lb_keogh_terms(cand, lo, hi, terms)
            if keo > ub * _SLACK:
                stats[1] += 1
                continue
            V = min(_BANDS, m // 2, n // 2)
            if V >= 1 and _lb_enhanced(cand, q, w, V, terms) > ub * _SLACK:
                stats[1] += 1
                continue
            # cb[i]: LB_Keogh of the rows still to come after DTW row i (1-based), i.e.
            # of the 0-based candidate frames i..m-1
            acc = 0.0
            cb[m] = 0.0
            for j in range(m - 1, -1, -1):
                acc += terms[j]
                cb[j] = acc
            stats[0] += 1
            bound = ub
            if c == seed_c and seed_e < bound:
                bound = seed_e  # DTW <= Euclidean distance, exactly in floating point
            dist = _dtw_core(cand, q, w, bound, cb, prev, cur, qT, cost)
            if dist > ub:
                stats[2] += 1
                continue
            _insert(best_d, best_i, dist, c)
        for p in range(k):
            out_i[qi, p] = best_i[p]
            out_d[qi, p] = best_d[p]


@njit(cache=True)
def _knn_bruteforce(queries, q_off, train, t_off, k, r, exclude, out_i, out_d):
    """Reference: every DTW in full (no bound, no abandoning), sorted by (distance, index)."""
    nq = q_off.shape[0] - 1
    nt = t_off.shape[0] - 1
    dist = np.empty(nt)
    for qi in range(nq):
        q = queries[q_off[qi]:q_off[qi + 1]]
        for c in range(nt):
            dist[c] = _dtw_sq(train[t_off[c]:t_off[c + 1]], q, r, np.inf)
        if exclude[qi] >= 0:
            dist[exclude[qi]] = np.inf
        order = np.argsort(dist, kind="mergesort")  # stable: ties keep the lower index first
        for p in range(k):
            out_i[qi, p] = order[p]
            out_d[qi, p] = dist[order[p]]


@njit(cache=True)
def _dtw_matrix(A, a_off, B, b_off, r):
    """Full matrix of squared DTW distances between two concatenated collections."""
    na = a_off.shape[0] - 1
    nb = b_off.shape[0] - 1
    out = np.empty((na, nb))
    for i in range(na):
        for j in range(nb):
            out[i, j] = _dtw_sq(B[b_off[j]:b_off[j + 1]], A[a_off[i]:a_off[i + 1]], r, np.inf)
    return out


# ---------------------------------------------------------------------------------------
# Python-level helpers


# Every public entry below checks its arguments before any compiled code runs: the
# kernels index without bounds checks (and with unsigned indices), so a channel count,
# length, offset, index or output shape that does not match would read or write out of
# bounds. A bad argument raises ValueError (TypeError for a wrong container type).


def _series(x, name, d=None, min_len=1) -> np.ndarray:
    """One (n, d) real, finite series as a C-contiguous float64 array (a copy if needed)."""
    if isinstance(x, np.ndarray):
        arr = x
    else:
        try:
            arr = np.asarray(x)
        except Exception as e:  # noqa: BLE001 - ragged lists and the like
            raise ValueError(f"{name}: not an array ({type(e).__name__})") from None
    if arr.dtype.kind not in "fiu" or arr.dtype == np.float16:
        raise ValueError(f"{name}: dtype {arr.dtype} (expected real numbers, float64)")
    if arr.ndim != 2:
        raise ValueError(f"{name}: shape {arr.shape} (expected (n_timepoints, n_channels))")
    if arr.shape[0] < min_len or arr.shape[1] < 1:
        raise ValueError(f"{name}: shape {arr.shape} (needs at least {min_len} frame(s) and 1 channel)")
    if d is not None and arr.shape[1] != d:
        raise ValueError(f"{name}: {arr.shape[1]} channels, expected {d} (the other series' channel count)")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def _window(r, name="window") -> float:
    """A finite window fraction (negative or >= 1: the full window)."""
    if isinstance(r, (bool, np.bool_)):
        raise ValueError(f"{name}: {r!r} is not a number")
    try:
        r = float(r)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {r!r} is not a number") from None
    if not np.isfinite(r):
        raise ValueError(f"{name}: {r!r} is not finite")
    return r


def _bound(ub, name="ub") -> float:
    if isinstance(ub, (bool, np.bool_)):
        raise ValueError(f"{name}: {ub!r} is not a number")
    try:
        ub = float(ub)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {ub!r} is not a number") from None
    if np.isnan(ub):
        raise ValueError(f"{name} is NaN")
    return ub


def _int(v, name, lo=None, hi=None) -> int:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise ValueError(f"{name}: {v!r} is not an integer")
    v = int(v)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{name} = {v}: must be in [{lo}, {hi}]")
    return v


def _out(arr, name, shape, dtype):
    """An output array the kernel writes into: exact dtype, C-contiguous, writable, big enough."""
    if not isinstance(arr, np.ndarray) or arr.dtype != dtype or not arr.flags.c_contiguous or \
            not arr.flags.writeable:
        raise ValueError(f"{name}: expected a writable C-contiguous {np.dtype(dtype).name} array")
    if arr.ndim != len(shape) or any(a < b for a, b in zip(arr.shape, shape)):
        raise ValueError(f"{name}: shape {arr.shape}, expected at least {tuple(shape)}")
    return arr


def _collection(X, off, name, d=None):
    """A concatenated (total, d) collection and its offsets (n + 1, from 0, increasing)."""
    X = _series(X, name, d)
    if not isinstance(off, np.ndarray) or off.dtype.kind not in "iu" or off.ndim != 1 or off.shape[0] < 2:
        raise ValueError(f"{name} offsets: expected a 1-D integer array of n + 1 >= 2 offsets")
    off = np.ascontiguousarray(off, dtype=np.int64)
    if off[0] != 0 or off[-1] != X.shape[0] or (np.diff(off) < 1).any():
        raise ValueError(f"{name} offsets: must start at 0, increase by at least 1 and end at {X.shape[0]}")
    return X, off


def dtw_sq(a, b, r=-1.0, ub=np.inf):
    """DTW sum of squared costs between (n, d) and (m, d) float arrays.

    Exact when the result is <= ``ub``; otherwise some value > ``ub`` (early abandoning).
    """
    a = _series(a, "a")
    b = _series(b, "b", a.shape[1])
    return _dtw_sq(a, b, _window(r, "r"), _bound(ub))


def lb_kim(a, b):
    """LB_KimFL: cost of the first and the last cells, which every warping path contains."""
    a = _series(a, "a")
    return _lb_kim(a, _series(b, "b", a.shape[1]))


def lb_keogh(q, cand, r=-1.0):
    """LB_Keogh of ``cand`` against the envelope of ``q`` (any lengths)."""
    q = _series(q, "q")
    return _lb_keogh(q, _series(cand, "cand", q.shape[1]), _window(r, "r"))


def envelope(q, m, w, lo, hi):
    """Envelope of query q (n, d) for candidate positions 0..m-1 and band half-width w
    (written into ``lo`` and ``hi``, float64 arrays of at least (m, d))."""
    q = _series(q, "q")
    m = _int(m, "m", 1)
    w = _int(w, "w", 0)
    _out(lo, "lo", (m, q.shape[1]), np.float64)
    _out(hi, "hi", (m, q.shape[1]), np.float64)
    if lo.shape[1] != q.shape[1] or hi.shape[1] != q.shape[1]:
        raise ValueError(f"lo, hi: {lo.shape[1]}/{hi.shape[1]} channels, the query has {q.shape[1]}")
    _envelope(q, m, w, lo, hi)


def lb_keogh_terms(cand, lo, hi, terms):
    """Per-frame LB_Keogh terms of candidate frames against an envelope; returns their sum."""
    cand = _series(cand, "cand")
    m, d = cand.shape
    for name, arr in (("lo", lo), ("hi", hi)):
        _out(arr, name, (m, d), np.float64)
        if arr.shape[1] != d:
            raise ValueError(f"{name}: {arr.shape[1]} channels, the candidate has {d}")
    _out(terms, "terms", (m,), np.float64)
    return _lb_keogh_terms(cand, lo, hi, terms)


def lb_kim2(cand, q, w):
    """LB_Enhanced's bands with V=2 (both series need at least 4 frames)."""
    cand = _series(cand, "cand", min_len=4)
    q = _series(q, "q", cand.shape[1], min_len=4)
    return _lb_kim2(cand, q, _int(w, "w", 0))


def lb_enhanced(cand, q, w, V, terms, use_terms=True):
    """LB_Enhanced (Tan et al. 2019) with V bands at each end and LB_Keogh in between
    (``terms``: the candidate's per-frame LB_Keogh terms; needs 1 <= V <= min(m, n) // 2)."""
    cand = _series(cand, "cand")
    q = _series(q, "q", cand.shape[1])
    w = _int(w, "w", 0)
    V = _int(V, "V", 1, min(cand.shape[0], q.shape[0]) // 2)
    _out(terms, "terms", (cand.shape[0],), np.float64)
    return _lb_enhanced(cand, q, w, V, terms, bool(use_terms))


def _knn_args(queries, q_off, train, t_off, k, r, exclude, out_i, out_d):
    Q, qo = _collection(queries, q_off, "queries")
    T, to = _collection(train, t_off, "train", Q.shape[1])
    nq, nt = qo.shape[0] - 1, to.shape[0] - 1
    k = _int(k, "k", 1)
    excl = np.asarray(exclude)
    if excl.dtype.kind not in "iu" or excl.shape != (nq,):
        raise ValueError(f"exclude: expected {nq} integer training indices (-1: none)")
    excl = np.ascontiguousarray(excl, dtype=np.int64)
    if ((excl < -1) | (excl >= nt)).any():
        raise ValueError(f"exclude: indices must be -1 or in [0, {nt})")
    avail = nt - (1 if (excl >= 0).any() else 0)
    if k > avail:
        raise ValueError(f"k = {k}: only {avail} training series to choose from")
    _out(out_i, "out_i", (nq, k), np.int64)
    _out(out_d, "out_d", (nq, k), np.float64)
    return Q, qo, T, to, k, _window(r, "r"), excl


def knn_search(queries, q_off, train, t_off, k, r, exclude, out_i, out_d, stats):
    """Pruned exact k-NN under DTW (see :func:`_knn_search`); arguments checked first."""
    Q, qo, T, to, k, r, excl = _knn_args(queries, q_off, train, t_off, k, r, exclude, out_i, out_d)
    _out(stats, "stats", (3,), np.int64)
    _knn_search(Q, qo, T, to, k, r, excl, out_i, out_d, stats)


def knn_bruteforce(queries, q_off, train, t_off, k, r, exclude, out_i, out_d):
    """Reference k-NN: every DTW in full; arguments checked first."""
    Q, qo, T, to, k, r, excl = _knn_args(queries, q_off, train, t_off, k, r, exclude, out_i, out_d)
    _knn_bruteforce(Q, qo, T, to, k, r, excl, out_i, out_d)


def dtw_matrix(A, a_off, B, b_off, r):
    """Full matrix of squared DTW distances between two concatenated collections."""
    A, ao = _collection(A, a_off, "A")
    B, bo = _collection(B, b_off, "B", A.shape[1])
    return _dtw_matrix(A, ao, B, bo, _window(r, "r"))


def concat(series, name="series", d=None):
    """List of (n_i, d) arrays -> (concatenated float64 C array, offsets int64), checked:
    every series non-empty, real, finite and with the same channel count (``d`` if given)."""
    if isinstance(series, np.ndarray) and series.ndim == 2:
        raise ValueError(f"{name}: expected a list of (n_timepoints, n_channels) arrays, got one array")
    try:
        series = list(series)
    except TypeError:
        raise ValueError(f"{name}: expected a list of (n_timepoints, n_channels) arrays") from None
    if not series:
        raise ValueError(f"{name}: no series")
    out = []
    for i, s in enumerate(series):
        out.append(_series(s, f"{name}[{i}]", d))
        d = out[0].shape[1]
    off = np.zeros(len(out) + 1, dtype=np.int64)
    off[1:] = np.cumsum([s.shape[0] for s in out])
    return np.ascontiguousarray(np.concatenate(out, axis=0)), off


def _r(window):
    return -1.0 if window is None else _window(window)


class SeriesSet:
    """A checked, concatenated collection (what :func:`concat` returns), built once: a
    classifier keeps its training set as one, so that each ``kneighbors`` call does not
    copy and check it again."""

    __slots__ = ("values", "offsets")

    def __init__(self, series, name="series"):
        self.values, self.offsets = concat(series, name)

    def __len__(self):
        return len(self.offsets) - 1


def kneighbors(queries, train, k, window=None, exclude=None, *, method="pruned", return_stats=False):
    """k nearest training series (indices, squared DTW) of each query, exact.

    ``method="pruned"`` (bounds + early abandoning) or ``"brute"`` (the reference).
    ``train``: a list of (n_timepoints, n_channels) arrays or a :class:`SeriesSet`.
    Queries must have the training series' channel count (ValueError otherwise).
    """
    T, to = (train.values, train.offsets) if isinstance(train, SeriesSet) else concat(train, "train")
    Q, qo = concat(queries, "queries", T.shape[1])
    nq, nt = len(qo) - 1, len(to) - 1
    k = _int(k, "k", 1)
    excl = np.full(nq, -1, dtype=np.int64) if exclude is None else np.asarray(exclude)
    k_eff = min(k, nt - (1 if exclude is not None else 0))
    if k_eff < 1:
        raise ValueError("not enough training series")
    out_i = np.empty((nq, k_eff), dtype=np.int64)
    out_d = np.empty((nq, k_eff))
    stats = np.zeros(3, dtype=np.int64)
    if method == "pruned":
        knn_search(Q, qo, T, to, k_eff, _r(window), excl, out_i, out_d, stats)
    elif method == "brute":
        knn_bruteforce(Q, qo, T, to, k_eff, _r(window), excl, out_i, out_d)
    else:
        raise ValueError(f"unknown method {method!r}")
    if return_stats:
        return out_i, out_d, {"dtw_calls": int(stats[0]), "pruned_by_bound": int(stats[1]),
                              "abandoned": int(stats[2]), "pairs": nq * nt}
    return out_i, out_d


def pairwise(A, B, window=None):
    """Matrix of squared DTW distances (rows: A, columns: B)."""
    Aa, ao = concat(A, "A")
    Bb, bo = concat(B, "B", Aa.shape[1])
    return _dtw_matrix(Aa, ao, Bb, bo, _r(window))


def vote(neighbor_labels, neighbor_d2, classes, weights="uniform"):
    """Class probabilities and decisions from sorted neighbour lists.

    ``uniform``: counts; ``distance``: weights 1/DTW (an exact match takes all the weight).
    A tie between classes goes to the class of the nearest neighbour among the tied ones.
    Returns (proba (n, n_classes), predicted class index (n,)). Vectorised over the
    queries (a Python loop per query cost more than the search on JapaneseVowels).
    """
    neighbor_labels = np.asarray(neighbor_labels)
    nq, k = neighbor_labels.shape
    classes = np.asarray(classes)
    order = np.argsort(classes, kind="stable")
    pos = np.searchsorted(classes[order], neighbor_labels.ravel())
    pos = np.minimum(pos, len(classes) - 1)
    labs = order[pos].reshape(nq, k)
    if not np.array_equal(classes[labs], neighbor_labels):
        bad = neighbor_labels[classes[labs] != neighbor_labels][0]
        raise KeyError(bad)
    d = np.sqrt(np.asarray(neighbor_d2, dtype=float).reshape(nq, k))
    if weights == "uniform":
        w = np.ones((nq, k))
    elif weights == "distance":
        exact = d == 0
        with np.errstate(divide="ignore"):
            w = np.where(exact.any(axis=1, keepdims=True), exact.astype(float), 1.0 / d)
    else:
        raise ValueError(f"unknown weights {weights!r}")
    proba = np.zeros((nq, len(classes)))
    rows = np.repeat(np.arange(nq), k)
    # the same additions, in the same order (nearest first), as a loop over the neighbours
    for j in range(k):
        proba[np.arange(nq), labs[:, j]] += w[:, j]
    tied = proba == proba.max(axis=1, keepdims=True)
    first = np.argmax(tied[rows, labs.ravel()].reshape(nq, k), axis=1)  # nearest tied neighbour
    pred = labs[np.arange(nq), first].astype(np.int64)
    proba /= proba.sum(axis=1, keepdims=True)
    return proba, pred
