"""Fast batched Mamdani inference with scikit-fuzzy's exact semantics (compiled with numba).

For each row r (an agent, or an agent of one candidate controller) with its own sampled sets:

1. **inputs** are clipped to their universes (skfuzzy's ``clip_to_bounds``); a NaN input gives
   the output 0.0 (no change: the allocator then holds trim);
2. **fuzzification**: the membership of each input set is ``np.interp`` of its sampled array at
   the input (as skfuzzy does, not the analytic Gaussian) — replicated here operation by
   operation, including numpy's special cases;
3. **rules**: firing = min(μ1[i], μ2[j]); each output set's cut = max of the firings of the rules
   that conclude it (clipping implication, max accumulation);
4. **aggregation** on skfuzzy's *upsampled* universe: the points where each clipped set crosses
   its cut (``_interp_universe_fast``: linear interpolation where ``mf >= cut`` changes, or
   ``mf > 0`` for a zero cut) are merged into the output universe (``np.union1d``), and the
   aggregated membership there is max over sets of min(cut, interp(set));
5. **centroid**: skfuzzy's piecewise-linear centroid (rectangles, triangles, trapezoids with the
   same branch order and arithmetic). If every clipped set is zero (no rule fires) the output is
   0.0, the centre of the symmetric output universe (skfuzzy raises there).

A plain Σxμ/Σμ centroid on the grid differs from skfuzzy by up to ~5e-3; this replica matches it
to ~1e-15 (tests/controllers/test_fuzzy_equality.py checks 1e-9).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .spec import Sampled

_EPS = float(np.finfo(float).eps)


@kernel
def _search(xp: np.ndarray, r: int, x: float) -> int:
    """numpy's binary search in row r of ``xp``: −1 below, len above, else j with
    xp[r, j] <= x < xp[r, j+1] (len−1 when x equals the last point)."""
    n = xp.shape[1]
    if x < xp[r, 0]:
        return -1
    if x > xp[r, n - 1]:
        return n
    if x == xp[r, n - 1]:
        return n - 1
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[r, mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@kernel
def _interp_at(xp: np.ndarray, fp: np.ndarray, r: int, m: int, x: float, j: int) -> float:
    """``np.interp(x, xp[r], fp[r, m])`` given j = _search(xp, r, x) (default left/right)."""
    n = xp.shape[1]
    if j == -1:
        return fp[r, m, 0]
    if j >= n - 1:
        return fp[r, m, n - 1]
    if xp[r, j] == x:
        return fp[r, m, j]
    slope = (fp[r, m, j + 1] - fp[r, m, j]) / (xp[r, j + 1] - xp[r, j])
    res = slope * (x - xp[r, j]) + fp[r, m, j]
    if math.isnan(res):
        res = slope * (x - xp[r, j + 1]) + fp[r, m, j + 1]
        if math.isnan(res) and fp[r, m, j] == fp[r, m, j + 1]:
            res = fp[r, m, j]
    return res


@kernel
def _peaks(mfo: np.ndarray, peak: np.ndarray) -> None:
    """Peak index of every sampled output set, or −1 where the samples are not unimodal
    (non-decreasing, then non-increasing) — there the crossing search scans every sample."""
    for r in range(mfo.shape[0]):
        for m in range(mfo.shape[1]):
            mf = mfo[r, m]
            k = 0
            n = mf.shape[0]
            while k + 1 < n and mf[k + 1] >= mf[k]:
                k += 1
            top = 0
            for q in range(n):
                if mf[q] > mf[top]:
                    top = q
            ok = True
            for q in range(top, n - 1):
                if mf[q + 1] > mf[q]:
                    ok = False
                    break
            for q in range(0, top):
                if mf[q + 1] < mf[q]:
                    ok = False
                    break
            peak[r, m] = top if ok else -1


@kernel
def _colpeaks(mfo: np.ndarray, colpeak: np.ndarray) -> None:
    """For every row and grid point k, the output set with the largest sample at k, or −1
    unless the samples at k fall off monotonically on both sides of it (then aggregation at
    k may stop walking away from that set as soon as a sample is no larger than the running
    max: every farther set is smaller still)."""
    n_out = mfo.shape[1]
    for r in range(mfo.shape[0]):
        for k in range(mfo.shape[2]):
            top = 0
            for m in range(n_out):
                if mfo[r, m, k] > mfo[r, top, k]:
                    top = m
            ok = True
            for m in range(top, n_out - 1):
                if mfo[r, m + 1, k] > mfo[r, m, k]:
                    ok = False
            for m in range(0, top):
                if mfo[r, m + 1, k] < mfo[r, m, k]:
                    ok = False
            colpeak[r, k] = top if ok else -1


@kernel
def _above(mf: np.ndarray, r: int, m: int, k: int, y: float) -> bool:
    return mf[r, m, k] > y if y == 0.0 else mf[r, m, k] >= y


@kernel
def _cross_at(xo: np.ndarray, mf: np.ndarray, r: int, m: int, k: int, y: float) -> float:
    """skfuzzy's crossing between samples k and k+1: x + (y − f)·Δx / Δf, same order."""
    return (xo[r, k] + (y - mf[r, m, k]) * (xo[r, k + 1] - xo[r, k])
            / (mf[r, m, k + 1] - mf[r, m, k]))


@kernel
def _crossings(xo: np.ndarray, mf: np.ndarray, r: int, m: int, y: float, peak: int,
               cross: np.ndarray, nc: int) -> int:
    """Append the points where set m of row r crosses level ``y`` (skfuzzy's
    ``_interp_universe_fast``: wherever ``mf >= y`` — ``mf > 0`` for y = 0 — changes between
    neighbouring samples) to ``cross[nc:]``; return the new count."""
    P = mf.shape[2]
    if peak < 0:  # not unimodal: scan like skfuzzy
        prev = _above(mf, r, m, 0, y)
        for k in range(P - 1):
            nxt = _above(mf, r, m, k + 1, y)
            if nxt != prev:
                cross[nc] = _cross_at(xo, mf, r, m, k, y)
                nc += 1
            prev = nxt
        return nc
    if not _above(mf, r, m, peak, y):
        return nc  # the peak is below the cut: the predicate is false everywhere
    lo, hi = -1, peak  # first index at or left of the peak where the predicate holds
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _above(mf, r, m, mid, y):
            hi = mid
        else:
            lo = mid
    if hi > 0:
        cross[nc] = _cross_at(xo, mf, r, m, hi - 1, y)
        nc += 1
    lo, hi = peak, P  # last index at or right of the peak where the predicate holds
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _above(mf, r, m, mid, y):
            lo = mid
        else:
            hi = mid
    if lo < P - 1:
        cross[nc] = _cross_at(xo, mf, r, m, lo, y)
        nc += 1
    return nc


@kernel
def _evaluate(u1: np.ndarray, mf1: np.ndarray, u2: np.ndarray, mf2: np.ndarray,
              uo: np.ndarray, mfo: np.ndarray, peak: np.ndarray, colpeak: np.ndarray,
              rules: np.ndarray,
              x1: np.ndarray, x2: np.ndarray, out: np.ndarray) -> None:
    n_rows = x1.shape[0]
    n_in = mf1.shape[1]
    n_out = mfo.shape[1]
    P = uo.shape[1]
    mu1 = np.empty(n_in)
    mu2 = np.empty(n_in)
    cut = np.empty(n_out)
    has = np.zeros(n_out, dtype=np.bool_)
    order = np.empty(n_out, dtype=np.int64)
    n_cross_max = n_out * (P - 1)
    cross = np.empty(n_cross_max)
    merged = np.empty(P + n_cross_max)
    grid = np.empty(P + n_cross_max, dtype=np.int64)
    agg = np.empty(P + n_cross_max)
    for r in range(n_rows):
        a, b = x1[r], x2[r]
        if math.isnan(a) or math.isnan(b):
            out[r] = 0.0
            continue
        # 1. clip to the universes
        a = max(min(a, u1[r, u1.shape[1] - 1]), u1[r, 0])
        b = max(min(b, u2[r, u2.shape[1] - 1]), u2[r, 0])
        # 2. fuzzify by interpolation of the sampled sets
        ja = _search(u1, r, a)
        jb = _search(u2, r, b)
        for k in range(n_in):
            mu1[k] = _interp_at(u1, mf1, r, k, a, ja)
            mu2[k] = _interp_at(u2, mf2, r, k, b, jb)
        # 3. rules: min AND, max accumulation per output set
        has[:] = False
        for i in range(n_in):
            for j in range(n_in):
                m = rules[i, j]
                f = min(mu1[i], mu2[j])
                if has[m]:
                    cut[m] = max(f, cut[m])
                else:
                    cut[m] = f
                    has[m] = True
        # sets by decreasing cut: a set whose cut is below the running max cannot raise it
        no = 0
        for m in range(n_out):
            if has[m]:
                q = no
                while q > 0 and cut[order[q - 1]] < cut[m]:
                    order[q] = order[q - 1]
                    q -= 1
                order[q] = m
                no += 1
        # 4a. crossing points of every clipped set, sorted
        nc = 0
        for q in range(no):
            m = order[q]
            nc = _crossings(uo, mfo, r, m, cut[m], peak[r, m], cross, nc)
        for q in range(1, nc):  # insertion sort (a few dozen points)
            v = cross[q]
            t = q
            while t > 0 and cross[t - 1] > v:
                cross[t] = cross[t - 1]
                t -= 1
            cross[t] = v
        # 4b. union with the grid (sorted, duplicates dropped), as np.union1d
        nm = 0
        g = 0
        c = 0
        while g < P or c < nc:
            if c >= nc or (g < P and uo[r, g] <= cross[c]):
                v = uo[r, g]
                gi = g
                g += 1
            else:
                v = cross[c]
                gi = -1
                c += 1
            if nm > 0 and merged[nm - 1] == v:
                if gi >= 0:
                    grid[nm - 1] = gi
                continue
            merged[nm] = v
            grid[nm] = gi
            nm += 1
        # 4c. aggregated membership: max over sets of min(cut, set) (skfuzzy starts from 0)
        total = 0.0
        for p in range(nm):
            gi = grid[p]
            best = 0.0
            top = colpeak[r, gi] if gi >= 0 else -1
            if top >= 0:  # grid point: walk out from the largest set while samples can win
                for m in range(top, -1, -1):
                    mv = mfo[r, m, gi]
                    if mv <= best:
                        break
                    best = max(best, min(cut[m], mv))
                for m in range(top + 1, n_out):
                    mv = mfo[r, m, gi]
                    if mv <= best:
                        break
                    best = max(best, min(cut[m], mv))
            elif gi >= 0:
                for q in range(no):
                    m = order[q]
                    if cut[m] <= best:
                        break
                    best = max(best, min(cut[m], mfo[r, m, gi]))
            else:  # a crossing point: interpolate every set that can still win
                v = merged[p]
                jj = _search(uo, r, v)
                for q in range(no):
                    m = order[q]
                    if cut[m] <= best:
                        break
                    if 0 <= jj < P - 1:
                        # the interpolant lies between its two samples (to a few ulps):
                        # when both are below the running max it cannot win, skip it
                        hi_s = max(mfo[r, m, jj], mfo[r, m, jj + 1])
                        if hi_s * (1.0 + 1e-12) <= best:
                            continue
                    best = max(best, min(cut[m], _interp_at(uo, mfo, r, m, v, jj)))
            agg[p] = best
            total += best
        if total == 0.0:
            out[r] = 0.0
            continue
        # 5. skfuzzy's piecewise-linear centroid
        sma = 0.0
        sa = 0.0
        for p in range(1, nm):
            xa = merged[p - 1]
            xb = merged[p]
            ya = agg[p - 1]
            yb = agg[p]
            if not ((ya == yb and yb == 0.0) or xa == xb):
                if ya == yb:
                    moment = 0.5 * (xa + xb)
                    area = (xb - xa) * ya
                elif ya == 0.0 and yb != 0.0:
                    moment = 2.0 / 3.0 * (xb - xa) + xa
                    area = 0.5 * (xb - xa) * yb
                elif yb == 0.0 and ya != 0.0:
                    moment = 1.0 / 3.0 * (xb - xa) + xa
                    area = 0.5 * (xb - xa) * ya
                else:
                    moment = (2.0 / 3.0 * (xb - xa) * (yb + 0.5 * ya)) / (ya + yb) + xa
                    area = 0.5 * (xb - xa) * (ya + yb)
                sma += moment * area
                sa += area
        out[r] = sma / max(sa, _EPS)


def output_peaks(s: Sampled) -> tuple[np.ndarray, np.ndarray]:
    """Per-row shape facts of the sampled output sets, computed once per Sampled: the peak
    index of every set (−1: not unimodal) and the largest set at every grid point (−1: not
    monotone around it)."""
    cached = getattr(s, "_peaks_cache", None)
    if cached is None:
        peak = np.empty(s.mfo.shape[:2], dtype=np.int64)
        _peaks(s.mfo, peak)
        colpeak = np.empty((s.mfo.shape[0], s.mfo.shape[2]), dtype=np.int64)
        _colpeaks(s.mfo, colpeak)
        cached = (peak, colpeak)
        object.__setattr__(s, "_peaks_cache", cached)
    return cached


def evaluate(s: Sampled, x1: np.ndarray, x2: np.ndarray, out: np.ndarray | None = None
             ) -> np.ndarray:
    """Crisp output of the FIS for every row (row r uses the sets of row r of ``s``).

    Args:
        s: Sampled sets for n rows (:func:`.spec.sample`).
        x1, x2: Crisp inputs, shape (n,), in the FIS's input units.
        out: Optional output buffer of shape (n,).
    """
    x1 = np.ascontiguousarray(x1, dtype=float)
    x2 = np.ascontiguousarray(x2, dtype=float)
    n = s.u1.shape[0]
    if x1.shape != (n,) or x2.shape != (n,):
        raise ValueError(f"inputs must have shape ({n},), got {x1.shape} and {x2.shape}")
    if out is None:
        out = np.empty(n)
    peak, colpeak = output_peaks(s)
    _evaluate(s.u1, s.mf1, s.u2, s.mf2, s.uo, s.mfo, peak, colpeak, s.fis.rules, x1, x2, out)
    return out
