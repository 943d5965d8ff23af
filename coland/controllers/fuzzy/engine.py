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

from coland.controllers.fuzzy.spec import Sampled
from coland.controllers.jit import kernel

_EPS = float(np.finfo(float).eps)


@kernel
def _search(xp: np.ndarray, r: int, x: float) -> int:
    """numpy's binary-search result in row r of ``xp``: −1 below, len above, else j with
    xp[r, j] <= x < xp[r, j+1] (len−1 when x equals the last point). The universes are
    ``np.linspace`` grids, so j is guessed from the spacing and corrected on the samples."""
    n = xp.shape[1]
    if x < xp[r, 0]:
        return -1
    if x > xp[r, n - 1]:
        return n
    if x == xp[r, n - 1]:
        return n - 1
    j = int((x - xp[r, 0]) / ((xp[r, n - 1] - xp[r, 0]) / (n - 1)))
    j = min(max(j, 0), n - 2)
    while j > 0 and xp[r, j] > x:
        j -= 1
    while j < n - 2 and xp[r, j + 1] <= x:
        j += 1
    return j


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
            n = mfo.shape[2]
            top = 0
            for q in range(n):
                if mfo[r, m, q] > mfo[r, m, top]:
                    top = q
            ok = True
            for q in range(top, n - 1):
                if mfo[r, m, q + 1] > mfo[r, m, q]:
                    ok = False
                    break
            for q in range(0, top):
                if mfo[r, m, q + 1] < mfo[r, m, q]:
                    ok = False
                    break
            peak[r, m] = top if ok else -1


@kernel
def _above(mf: np.ndarray, r: int, m: int, k: int, y: float) -> bool:
    return mf[r, m, k] > y if y == 0.0 else mf[r, m, k] >= y


@kernel
def _add_crossing(xo: np.ndarray, mf: np.ndarray, r: int, m: int, k: int, y: float,
                  cross: np.ndarray, cidx: np.ndarray, nc: int) -> int:
    """skfuzzy's crossing between samples k and k+1, x + (y − f)·Δx / Δf in the same order,
    kept with the interval it falls in."""
    v = (xo[r, k] + (y - mf[r, m, k]) * (xo[r, k + 1] - xo[r, k])
         / (mf[r, m, k + 1] - mf[r, m, k]))
    cross[nc] = v
    cidx[nc] = k
    return nc + 1


@kernel
def _crossings(xo: np.ndarray, mf: np.ndarray, r: int, m: int, y: float, peak: int,
               cross: np.ndarray, cidx: np.ndarray, nc: int) -> int:
    """Append the points where set m of row r crosses level ``y`` (skfuzzy's
    ``_interp_universe_fast``: wherever ``mf >= y`` — ``mf > 0`` for y = 0 — changes between
    neighbouring samples) to ``cross[nc:]``; return the new count.

    For a unimodal set the predicate holds on one run of samples around the peak; its ends are
    found by bisection on the samples of either side, so the result is exactly the scan's,
    without scanning.
    """
    P = mf.shape[2]
    if peak < 0:  # not unimodal: scan like skfuzzy
        prev = _above(mf, r, m, 0, y)
        for k in range(P - 1):
            nxt = _above(mf, r, m, k + 1, y)
            if nxt != prev:
                nc = _add_crossing(xo, mf, r, m, k, y, cross, cidx, nc)
            prev = nxt
        return nc
    # mf > 0 is mf >= the least subnormal (no fastmath: subnormals are kept), so one
    # comparison serves both cases of the predicate
    ye = y if y != 0.0 else 5e-324
    if not mf[r, m, peak] >= ye:
        return nc  # the peak is below the cut: the predicate is false everywhere
    # the predicate is monotone on either side of the peak: branch-free bisection for the
    # first index at or left of the peak where it holds ...
    lo = 0
    n = peak + 1
    while n > 1:
        half = n >> 1
        lo = lo + half if mf[r, m, lo + half - 1] < ye else lo
        n -= half
    if lo > 0:
        nc = _add_crossing(xo, mf, r, m, lo - 1, y, cross, cidx, nc)
    # ... and for the first index right of the peak where it fails (P if none)
    lo = peak
    n = P - peak
    while n > 1:
        half = n >> 1
        lo = lo + half if mf[r, m, lo + half - 1] >= ye else lo
        n -= half
    k = lo + (1 if mf[r, m, lo] >= ye else 0) - 1  # the last index where it holds
    if k < P - 1:
        nc = _add_crossing(xo, mf, r, m, k, y, cross, cidx, nc)
    return nc


@kernel
def _skipped(xa: float, ya: float, xb: float, yb: float) -> bool:
    """skfuzzy's centroid skips a segment of zero height at both ends or of zero width."""
    return (ya == yb and yb == 0.0) or xa == xb


@kernel
def _segment(xa: float, ya: float, xb: float, yb: float) -> tuple[float, float]:
    """skfuzzy's centroid terms (moment · area, area) of a segment it does not skip
    (:func:`_skipped`)."""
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
    return moment * area, area


@kernel
def _evaluate(u1: np.ndarray, mf1: np.ndarray, u2: np.ndarray, mf2: np.ndarray,
              uo: np.ndarray, mfo: np.ndarray, peak: np.ndarray, rules: np.ndarray,
              rows: np.ndarray, x1: np.ndarray, x2: np.ndarray, out: np.ndarray,
              work: np.ndarray, iwork: np.ndarray) -> None:
    n_eval = x1.shape[0]
    n_in = mf1.shape[1]
    n_out = mfo.shape[1]
    P = uo.shape[1]
    ncm = work.shape[0] - 2 * n_in - n_out - P  # most crossings there can be
    mu1 = work[0:n_in]
    mu2 = work[n_in:2 * n_in]
    cut = work[2 * n_in:2 * n_in + n_out]
    base = 2 * n_in + n_out
    cross = work[base:base + ncm]
    gagg = work[base + ncm:base + ncm + P]
    order = iwork[0:n_out]
    has = iwork[n_out:2 * n_out]
    cidx = iwork[2 * n_out:2 * n_out + ncm]
    for e in range(n_eval):
        r = rows[e]  # the sets (parameter row) this evaluation uses
        a, b = x1[e], x2[e]
        if math.isnan(a) or math.isnan(b):
            out[e] = 0.0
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
        for m in range(n_out):
            has[m] = 0
        for i in range(n_in):
            for j in range(n_in):
                m = rules[i, j]
                f = min(mu1[i], mu2[j])
                if has[m]:
                    cut[m] = max(f, cut[m])
                else:
                    cut[m] = f
                    has[m] = 1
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
        # 4a. crossing points of every clipped set, sorted (with their grid interval)
        nc = 0
        for q in range(no):
            m = order[q]
            nc = _crossings(uo, mfo, r, m, cut[m], peak[r, m], cross, cidx, nc)
        for q in range(1, nc):  # insertion sort (a few dozen points)
            v = cross[q]
            vi = cidx[q]
            t = q
            while t > 0 and cross[t - 1] > v:
                cross[t] = cross[t - 1]
                cidx[t] = cidx[t - 1]
                t -= 1
            cross[t] = v
            cidx[t] = vi
        # 4b. aggregated membership on the grid: max over sets of min(cut, set), skfuzzy
        # starting from 0 (set by set: a branch-free loop the compiler vectorises)
        for k in range(P):
            gagg[k] = 0.0
        for q in range(no):
            m = order[q]
            cm = cut[m]
            if cm <= 0.0:
                break
            for k in range(P):
                v = mfo[r, m, k]
                t = cm if cm < v else v
                gagg[k] = gagg[k] if gagg[k] >= t else t
        # 4c. union with the grid (sorted, duplicates dropped, as np.union1d); at a crossing
        # point the aggregate is evaluated on numpy's interpolants of every set that can win
        # 5. and skfuzzy's piecewise-linear centroid over that union, in one streaming pass:
        # a point is *pending* until the next distinct one arrives (a grid point equal to it
        # may still replace its value), then its segment from the previous point is summed in
        # the order skfuzzy sums them
        g = 0
        c = 0
        total = 0.0
        sma = 0.0
        sa = 0.0
        npts = 0  # points seen so far (the pending one included)
        px = 0.0  # previous (finalised) point
        py = 0.0
        qx = 0.0  # pending point
        qy = 0.0
        while g < P or c < nc:
            if c >= nc or (g < P and uo[r, g] <= cross[c]):
                v = uo[r, g]
                val = gagg[g]
                gi = g
                g += 1
            else:
                v = cross[c]
                gi = -1
                jj = cidx[c]
                c += 1
                if not (uo[r, jj] <= v < uo[r, jj + 1]):  # rounding moved it: search again
                    jj = _search(uo, r, v)
                val = 0.0
                if npts > 0 and qx == v:
                    continue
                for q in range(no):
                    m = order[q]
                    if cut[m] <= val:
                        break
                    if jj < 0 or jj >= P - 1:
                        mv = _interp_at(uo, mfo, r, m, v, jj)
                    elif uo[r, jj] == v:
                        mv = mfo[r, m, jj]
                    else:
                        f0 = mfo[r, m, jj]
                        f1 = mfo[r, m, jj + 1]
                        # the interpolant lies between its two samples (to a few ulps):
                        # when both are below the running max it cannot win, skip it
                        if max(f0, f1) * (1.0 + 1e-12) <= val:
                            continue
                        mv = (f1 - f0) / (uo[r, jj + 1] - uo[r, jj]) * (v - uo[r, jj]) + f0
                        if math.isnan(mv):
                            mv = _interp_at(uo, mfo, r, m, v, jj)
                    val = max(val, min(cut[m], mv))
            if npts > 0 and qx == v:  # a grid point equal to a crossing: one point
                if gi >= 0:
                    total += val - qy
                    qy = val
                continue
            if npts > 1 and not _skipped(px, py, qx, qy):  # finalise the pending point:
                dm, da = _segment(px, py, qx, qy)  # its segment from the previous one
                sma += dm
                sa += da
            px = qx
            py = qy
            qx = v
            qy = val
            total += val
            npts += 1
        if npts > 1 and not _skipped(px, py, qx, qy):
            dm, da = _segment(px, py, qx, qy)
            sma += dm
            sa += da
        if total == 0.0:
            out[e] = 0.0
            continue
        out[e] = sma / max(sa, _EPS)


class _Prepared:
    """Per-Sampled facts computed once: set peaks and work buffers (sized for two crossings per
    set when every set is unimodal, as sampled Gaussians are)."""

    def __init__(self, s: Sampled) -> None:
        n, n_out, P = s.mfo.shape
        self.peak = np.empty((n, n_out), dtype=np.int64)
        _peaks(s.mfo, self.peak)
        n_in = s.mf1.shape[1]
        ncm = 2 * n_out if np.all(self.peak >= 0) else n_out * (P - 1)
        self.work = np.empty(2 * n_in + n_out + ncm + P)
        self.iwork = np.empty(2 * n_out + ncm, dtype=np.int64)
        self.identity = np.arange(n, dtype=np.int64)
        self.args = (s.u1, s.mf1, s.u2, s.mf2, s.uo, s.mfo, self.peak,
                     s.fis.rules)


def _prepared(s: Sampled) -> _Prepared:
    prep = getattr(s, "_prepared", None)
    if prep is None:
        prep = _Prepared(s)
        object.__setattr__(s, "_prepared", prep)
    return prep


def evaluate(s: Sampled, x1: np.ndarray, x2: np.ndarray, out: np.ndarray | None = None,
             rows: np.ndarray | None = None) -> np.ndarray:
    """Crisp output of the FIS for every input pair.

    Args:
        s: Sampled sets (:func:`.spec.sample`), one parameter row each.
        x1, x2: Crisp inputs, shape (n,), in the FIS's input units (float arrays).
        out: Optional output buffer of shape (n,).
        rows: Which row of ``s`` each input pair uses (int64, shape (n,)); default: pair i
            uses row i. Agents that share parameters share one row (less memory to stream).
    """
    prep = _prepared(s)
    if rows is None:
        rows = prep.identity
    n = rows.shape[0]
    if x1.shape != (n,) or x2.shape != (n,):
        raise ValueError(f"inputs must have shape ({n},), got {x1.shape} and {x2.shape}")
    if out is None:
        out = np.empty(n)
    _evaluate(*prep.args, rows, np.ascontiguousarray(x1, dtype=float),
              np.ascontiguousarray(x2, dtype=float), out, prep.work, prep.iwork)
    return out
