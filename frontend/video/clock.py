"""The clock offset between the video and the motion-capture track, estimated from the motions.

The two recordings run on their own clocks: t_track = t_video + clock_offset. While the hand
carries the object, the hand moves *with* the object: the same velocity, in the table frame
T (the hand through the camera's calibrated X_TC). While the object rests, the hand is free
(it reaches, lets go, withdraws) and says nothing about the offset. So the offset is the lag
at which the hand's velocity equals the object's over the times the object moves, weighted
by the object's speed w = |v_obj|:

    r(tau) = 2 sum_t w v_hand(t) . v_obj(t + tau) / sum_t w (|v_hand(t)|^2 + |v_obj(t + tau)|^2),
    w = |v_obj(t + tau)|,

over the times both recordings cover at lag tau. r is in [-1, 1] and 1 only where the two
velocities are equal wherever the object moves: a concordance, which, unlike a cosine
similarity, also counts a hand that moves in the object's direction at another speed as a
mismatch (r is the weighted cosine times 2ab / (a^2 + b^2), a and b the two weighted RMS
speeds), and, since the weight vanishes where the object rests, is not lowered by the
hand's free motions. Both are sampled on one grid of a quarter of the video's frame
period, after a moving average over
``smooth_s`` (the hand's landmarks jitter from frame to frame), and differentiated by
central differences. The peak of r is refined by a parabola through its neighbours.

The estimate's confidence is the peak's r (how much of the two motions agrees) and its
margin over the best r more than ``separation_s`` away from it (how unambiguous the peak is:
a periodic motion, a screw turned many times, has several peaks; so has a hand whose reach
resembles the carry that follows it). When the peak's r is below ``min_correlation`` the
motions do not correlate (the hand does not move the object, or the recordings are of
different takes), and when its margin is below ``min_margin`` the peak is ambiguous: either
way :class:`NoCorrelation` is raised.

Measured (docs/video.md, "The clock offset"): against the rendered recordings of seeds 1-2
of the three tasks and the synthetic demonstrations' own wrist of seeds 1-9, every peak lies
within 16 ms of the true offset, at r = 0.84-0.99; the rendered wrists (their first 3 s)
against a seeded random walk of the object reach r = 0.19-0.47, hence the default
``min_correlation`` of 0.6, between the two. (The cosine similarity of the velocities over
the whole overlap, used before, peaked at r = 0.24-0.75 on the same recordings and 2.2-3.4 s
off on 9 of the 33, 5 of them with a margin above 0.2, accepted: the hand's fast reach
outweighed its carry.)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


#: the least r accepted by default: above the r of an unrelated motion (see the module's docstring)
MIN_CORRELATION = 0.6


class NoCorrelation(ValueError):
    """The hand's and the object's motions do not correlate: no offset can be estimated."""


@dataclass
class OffsetEstimate:
    """offset_s: t_track - t_video (s); correlation: r at the peak; margin: the peak's r minus
    the best r more than separation_s away; step_s: the grid step; overlap_s: the time both
    recordings cover at the estimated offset; searched_s: the range of offsets searched."""
    offset_s: float
    correlation: float
    margin: float
    step_s: float
    overlap_s: float
    searched_s: tuple

    def summary(self) -> dict:
        d = asdict(self)
        d["searched_s"] = [float(v) for v in self.searched_s]
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in d.items()}


def _moving_average(x, n: int):
    """Column-wise centred moving average over ``n`` samples (odd), edges by the shorter window."""
    if n <= 1:
        return x
    kernel = np.ones(n)
    num = np.stack([np.convolve(x[:, j], kernel, mode="same") for j in range(x.shape[1])], axis=1)
    den = np.convolve(np.ones(len(x)), kernel, mode="same")[:, None]
    return num / den


def _velocity_on_grid(t, p, step: float, smooth_s: float):
    """(t0, v): positions p (n, 3) at times t (n,) (NaN rows are gaps, bridged linearly)
    resampled from t0 every ``step`` s, smoothed and differentiated (m/s)."""
    t = np.asarray(t, dtype=float)
    p = np.asarray(p, dtype=float)
    ok = np.isfinite(p).all(axis=1)
    t, p = t[ok], p[ok]
    grid = np.arange(t[0], t[-1] + 0.5 * step, step)
    q = np.stack([np.interp(grid, t, p[:, j]) for j in range(3)], axis=1)
    n = max(1, int(round(smooth_s / step)) | 1)
    q = _moving_average(q, n)
    return grid[0], np.gradient(q, step, axis=0)


def _lagged_sums(a, b):
    """c[L + N - 1] = sum_i a[i] * b[i + L] over the i where both exist, for every lag L from
    -(N - 1) to M - 1 (a (N,), b (M,))."""
    return np.correlate(b, a, mode="full")


def estimate_clock_offset(t_video, p_hand_T, t_track, p_object_T, *, max_offset_s: float | None = None,
                          min_correlation: float = MIN_CORRELATION, min_margin: float = 0.2, min_overlap_s: float = 2.0,
                          smooth_s: float = 0.2, separation_s: float = 0.5) -> OffsetEstimate:
    """The offset t_track - t_video (s) at which the hand's velocity (positions ``p_hand_T``
    (n, 3) m in T at ``t_video`` (n,) s; NaN rows: no hand) best matches the object's
    (``p_object_T`` (m, 3) at ``t_track`` (m,) s), among the offsets where both cover at least
    ``min_overlap_s`` together (and within ``max_offset_s`` of 0 when given). See the module's
    docstring. ValueError when a signal is too short or does not move; :class:`NoCorrelation`
    when the best r is below ``min_correlation`` or its margin below ``min_margin``."""
    t_video = np.asarray(t_video, dtype=float)
    seen = np.isfinite(np.asarray(p_hand_T, dtype=float)).all(axis=1)
    if seen.sum() < 10:
        raise ValueError(f"the hand is seen in {int(seen.sum())} frames: at least 10 are needed to estimate the "
                         "clock offset")
    step = float(np.median(np.diff(t_video))) / 4.0
    th0, vh = _velocity_on_grid(t_video, p_hand_T, step, smooth_s)
    to0, vo = _velocity_on_grid(t_track, p_object_T, step, smooth_s)
    for name, v in (("the hand", vh), ("the object", vo)):
        if np.sqrt(np.mean(np.sum(v * v, axis=1))) < 1e-4:
            raise ValueError(f"{name} does not move (RMS speed below 0.1 mm/s): its motion cannot fix the clock offset")
    N, M = len(vh), len(vo)
    w = np.linalg.norm(vo, axis=1)                      # the weight: the object's speed
    num = sum(_lagged_sums(vh[:, j], w * vo[:, j]) for j in range(3))
    energy_h = _lagged_sums(np.sum(vh * vh, axis=1), w)
    energy_o = _lagged_sums(np.ones(N), w ** 3)
    L = np.arange(-(N - 1), M)
    i0, i1 = np.maximum(0, -L), np.minimum(N, M - L)
    offsets = (to0 - th0) + L * step
    allowed = (i1 - i0) * step >= min_overlap_s
    if max_offset_s is not None:
        allowed &= np.abs(offsets) <= max_offset_s
    with np.errstate(divide="ignore", invalid="ignore"):
        r = 2.0 * num / (energy_h + energy_o)
    r[~allowed | ~np.isfinite(r)] = -np.inf
    if not np.isfinite(r).any():
        raise ValueError(f"the video ({t_video[0]:.2f}-{t_video[-1]:.2f} s) and the track ({t_track[0]:.2f}-"
                         f"{t_track[-1]:.2f} s) overlap by less than {min_overlap_s:g} s at every offset searched")
    k = int(np.argmax(r))
    best = float(r[k])
    shift = 0.0
    if 0 < k < len(r) - 1 and np.isfinite(r[k - 1]) and np.isfinite(r[k + 1]):
        denom = r[k - 1] - 2 * r[k] + r[k + 1]
        if denom < 0:
            shift = float(np.clip(0.5 * (r[k - 1] - r[k + 1]) / denom, -0.5, 0.5))
    offset = float(offsets[k] + shift * step)
    far = np.abs(offsets - offsets[k]) > separation_s
    second = float(np.max(r[far])) if np.isfinite(r[far]).any() else -1.0
    searched = (float(offsets[allowed].min()), float(offsets[allowed].max()))
    estimate = OffsetEstimate(offset_s=offset, correlation=best, margin=best - second, step_s=step,
                              overlap_s=float((i1[k] - i0[k]) * step), searched_s=searched)
    if best < min_correlation:
        raise NoCorrelation(f"the hand's and the object's velocities do not correlate: the best r is {best:.2f} "
                            f"(at an offset of {offset:.3f} s; at least {min_correlation:g} is needed), so the clock "
                            "offset cannot be estimated: give clock_offset in the calibration")
    if estimate.margin < min_margin:
        raise NoCorrelation(f"the clock offset is ambiguous: r = {best:.2f} at {offset:.3f} s, but {second:.2f} more than "
                            f"{separation_s:g} s away (a margin of {estimate.margin:.2f}, at least {min_margin:g} is "
                            "needed; a repeated motion?): give clock_offset in the calibration")
    return estimate
