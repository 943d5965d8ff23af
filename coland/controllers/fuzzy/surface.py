"""The ``surface`` backend: each FIS tabulated exactly on a grid, interpolated in the loop.

A FIS of the allocator is a fixed map of two crisp inputs to one output once its parameter
vector is known, so it can be tabulated. For each parameter row and FIS the exact engine
(``engine.evaluate``, scikit-fuzzy's semantics to ~1e-15) is evaluated on a :data:`GRID` ×
:data:`GRID` grid over the two input universes ([−span, span] each); in the loop the output is
the bilinear interpolant of the four nodes around the input.

Choices and where the numbers come from:

* **Grid.** :data:`GRID` = 101 nodes per input, the universes' own sampling
  (``spec.FisDef.n_points_in``): the memberships are ``np.interp`` of sampled sets, so their
  kinks fall on grid lines, and the nodes cost 101² ≈ 10⁴ exact evaluations per FIS (≈ 31 ms
  with the fast engine at ≈ 3 µs each; 201² would cost ≈ 120 ms).
  Measured over 10⁵ random inputs (10 % beyond the universes) the plain bilinear
  error on 101² is 1.2e-3° (TVC) and 8.5e-3° (elevator) for the shipped tuned vector and
  1.1e-2° for the hand-tuned elevator FIS; for random vectors within the bounds it reaches
  0.11° (σ ratio 0.4, output span 15°) and 0.17° at σ ratio 0.2, because the min/max kinks
  make the error first order (it halves, not quarters, from 101² to 201² to 401²). A uniform
  grid therefore cannot meet 0.01° for every vector the optimiser tries.
* **Cells flagged for the exact engine.** Two checks flag a cell, and an input that falls in a
  flagged cell is evaluated by the exact engine instead (bit for bit the ``fast`` answer):
  (1) from the nodes, at no extra evaluation, each 2 × 2 block of cells is checked: the
  bilinear interpolant of its four corners against the exact values at its five other nodes;
  the fine cells' error is about half of that (first order, as measured), so a block whose
  coarse error exceeds ``2 ×`` :data:`FLAG_TOL` has its four cells flagged; (2) the exact
  engine is evaluated at every cell's centre (another (GRID − 1)² evaluations) and a cell whose
  centre misses the bilinear value by more than :data:`FLAG_TOL` is flagged. Check (1) alone
  left errors of 1.2e-2°–4.3e-2° for sharp random vectors (features narrower than a block);
  with both, the maximum over 10⁵ random inputs per FIS was 6.6e-3° for the worst of 12
  vectors (3.7e-3° for the tuned elevator FIS, of which 4.5 % of cells are flagged; 0 % of the
  tuned TVC FIS's). :data:`FLAG_TOL` = 2.5e-3° leaves a margin to issue 13's 0.01° for what
  the checks miss (a kink that bends inside a cell off its centre); tests/controllers/
  test_surface.py checks it on ≥ 10⁵ random inputs, the min/max crossover curves and the
  edges, for the shipped and random vectors. Sharp vectors (σ ratio near 0.2) have most
  cells flagged and fly nearly at the exact engine's cost.
* **Edges.** The exact engine clips an input to its universe and returns 0.0 for a NaN input;
  the lookup clips the same way (the edge nodes are exact evaluations at the clipped values, so
  beyond the universe the table is exact up to the interpolation along the edge) and returns
  0.0 for NaN.
* **Built lazily, by tiles.** A table is built in tiles of :data:`TILE` × :data:`TILE` cells
  ((TILE + 1)² nodes and TILE² centres, ≈ 0.7 ms), each the first time an input falls in it;
  a whole table of both FIS costs ≈ 4·10⁴ exact evaluations, ≈ 0.13 s quiet (0.22–0.27 s
  measured on the loaded shared machine), a tuning evaluation of the default vector over both
  scenarios builds ≈ 19 % of the tiles. The values do not depend on the order in which tiles
  are built (nodes and centres are pointwise exact evaluations; the 2 × 2 blocks align with
  the tiles), so a lazily built table is bit for bit the whole one (tested).
* **Cache.** A table depends only on (FIS, its 5 parameters, grid): it is built once per
  parameter vector and kept in a small per-process cache (:data:`CACHE_SIZE` entries,
  least-recently used), so the two scenarios of one tuning evaluation share it; the build time
  falls inside the flight that needs it, i.e. inside each tuning evaluation's wall time.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from coland.controllers.fuzzy import engine, spec
from coland.controllers.jit import kernel

GRID = 101
"""Nodes per input of a table (the universes' own sampling)."""
FLAG_TOL = 2.5e-3
"""Estimated bilinear error [deg] above which a cell is left to the exact engine."""
CACHE_SIZE = 16
"""Tables kept per process (FIS, parameters, grid)."""
TILE = 10
"""Cells per side of a tile, the unit in which a table is built (even: 2 × 2 blocks align)."""

_CACHE: OrderedDict[tuple[str, bytes, int], _Table] = OrderedDict()


def _flags(T: np.ndarray, tol: float) -> np.ndarray:
    """Cells (N−1 × N−1, bool) whose estimated bilinear error exceeds ``tol`` (module doc)."""
    n = T.shape[0]
    flag = np.zeros((n - 1, n - 1), dtype=np.bool_)
    m = (n - 1) // 2  # 2 × 2 blocks per side; an odd leftover row/column is flagged whole
    c = T[0:2 * m + 1:2, 0:2 * m + 1:2]  # coarse nodes
    c00, c10, c01, c11 = c[:-1, :-1], c[1:, :-1], c[:-1, 1:], c[1:, 1:]
    f = T[:2 * m + 1, :2 * m + 1]
    err = np.maximum.reduce([
        np.abs(f[1::2, 0:-1:2] - 0.5 * (c00 + c10)),    # edge midpoints, first input
        np.abs(f[1::2, 2::2] - 0.5 * (c01 + c11)),
        np.abs(f[0:-1:2, 1::2] - 0.5 * (c00 + c01)),    # edge midpoints, second input
        np.abs(f[2::2, 1::2] - 0.5 * (c10 + c11)),
        np.abs(f[1::2, 1::2] - 0.25 * (c00 + c10 + c01 + c11)),  # centre
    ])
    bad = np.repeat(np.repeat(err > 2.0 * tol, 2, axis=0), 2, axis=1)
    flag[:2 * m, :2 * m] = bad
    flag[2 * m:, :] = True
    flag[:, 2 * m:] = True
    return flag


class _Table:
    """One FIS's table for one parameter block, built lazily tile by tile (module doc): nodes
    ``T`` (grid × grid, NaN until built), flagged cells ``flag`` (grid−1 × grid−1, True until
    built), ``built`` tiles, and the universes' ``box`` [lo1, hi1, lo2, hi2]."""

    def __init__(self, fis: spec.FisDef, block: np.ndarray, grid: int, tol: float) -> None:
        if (grid - 1) % TILE:
            raise ValueError(f"grid − 1 must be a multiple of {TILE} (got {grid})")
        self.s = spec.sample(fis, block[None, :])
        self.u1 = np.linspace(self.s.u1[0, 0], self.s.u1[0, -1], grid)
        self.u2 = np.linspace(self.s.u2[0, 0], self.s.u2[0, -1], grid)
        self.tol = tol
        self.T = np.full((grid, grid), np.nan)
        self.flag = np.ones((grid - 1, grid - 1), dtype=np.bool_)
        nt = (grid - 1) // TILE
        self.built = np.zeros((nt, nt), dtype=np.bool_)
        self.box = np.array([self.u1[0], self.u1[-1], self.u2[0], self.u2[-1]])

    def build_tile(self, ti: int, tj: int) -> None:
        """Nodes, centres and flags of tile (ti, tj): (TILE + 1)² + TILE² exact evaluations."""
        if self.built[ti, tj]:
            return
        i0, j0 = ti * TILE, tj * TILE
        u1 = self.u1[i0:i0 + TILE + 1]
        u2 = self.u2[j0:j0 + TILE + 1]
        m = TILE + 1
        T = engine.evaluate(self.s, np.repeat(u1, m), np.tile(u2, m), None,
                            np.zeros(m * m, dtype=np.int64)).reshape(m, m)
        flag = _flags(T, self.tol)  # check (1): the 2 × 2 blocks (TILE is even: aligned)
        c1 = 0.5 * (u1[:-1] + u1[1:])  # check (2): the cell centres
        c2 = 0.5 * (u2[:-1] + u2[1:])
        C = engine.evaluate(self.s, np.repeat(c1, TILE), np.tile(c2, TILE), None,
                            np.zeros(TILE * TILE, dtype=np.int64)).reshape(TILE, TILE)
        flag |= np.abs(C - 0.25 * (T[:-1, :-1] + T[1:, :-1] + T[:-1, 1:] + T[1:, 1:])) \
            > self.tol
        self.T[i0:i0 + m, j0:j0 + m] = T
        self.flag[i0:i0 + TILE, j0:j0 + TILE] = flag
        self.built[ti, tj] = True

    def build_all(self) -> None:
        for ti in range(self.built.shape[0]):
            for tj in range(self.built.shape[1]):
                self.build_tile(ti, tj)


def _cached(fis: spec.FisDef, block: np.ndarray, grid: int, tol: float) -> _Table:
    block = np.ascontiguousarray(block, dtype=float).reshape(5)
    key = (f"{fis.name}:{tol!r}", block.tobytes(), grid)
    hit = _CACHE.get(key)
    if hit is None:
        hit = _CACHE[key] = _Table(fis, block, grid, tol)
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return hit


def table(fis: spec.FisDef, block: np.ndarray, grid: int = GRID,
          tol: float = FLAG_TOL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole table of ``fis`` for one parameter block (5 values, ``spec.split``): (nodes T
    of shape grid × grid, flagged cells of shape grid−1 × grid−1, [lo1, hi1, lo2, hi2]); every
    tile built (the loop builds only the tiles its inputs visit); cached."""
    tab = _cached(fis, block, grid, tol)
    tab.build_all()
    return tab.T, tab.flag, tab.box


@kernel
def _lookup(T: np.ndarray, flag: np.ndarray, built: np.ndarray, box: np.ndarray,
            rows: np.ndarray, x1: np.ndarray, x2: np.ndarray, out: np.ndarray,
            need: np.ndarray, cell: np.ndarray) -> int:
    """Bilinear lookup of every input pair in its table ``rows[e]``; the pairs that fall in a
    tile not built yet or in a flagged cell go to ``need`` with their cell (i, j) in ``cell``
    (their ``out`` is left); returns their count."""
    n = T.shape[1]
    k = 0
    for e in range(x1.shape[0]):
        t = rows[e]
        a = x1[e]
        b = x2[e]
        if math.isnan(a) or math.isnan(b):
            out[e] = 0.0
            continue
        lo1 = box[t, 0]
        hi1 = box[t, 1]
        lo2 = box[t, 2]
        hi2 = box[t, 3]
        a = max(min(a, hi1), lo1)
        b = max(min(b, hi2), lo2)
        fa = (a - lo1) / (hi1 - lo1) * (n - 1)
        fb = (b - lo2) / (hi2 - lo2) * (n - 1)
        i = min(int(fa), n - 2)
        j = min(int(fb), n - 2)
        if flag[t, i, j] or not built[t, i // TILE, j // TILE]:
            need[k] = e
            cell[k, 0] = i
            cell[k, 1] = j
            k += 1
            continue
        ta = fa - i
        tb = fb - j
        out[e] = ((1.0 - ta) * ((1.0 - tb) * T[t, i, j] + tb * T[t, i, j + 1])
                  + ta * ((1.0 - tb) * T[t, i + 1, j] + tb * T[t, i + 1, j + 1]))
    return k


class Surface:
    """Tables for the rows of a stacked :class:`spec.Sampled` (one per (FIS, parameter block)
    pair), evaluated like ``engine.evaluate``: a tile is built when an input first falls in it;
    flagged cells go to the exact engine on ``exact``."""

    def __init__(self, systems: list[tuple[spec.FisDef, np.ndarray]], exact: spec.Sampled,
                 grid: int = GRID, tol: float = FLAG_TOL) -> None:
        self._tabs = [_cached(fis, block, grid, tol) for fis, block in systems]
        self.T = np.ascontiguousarray(np.stack([t.T for t in self._tabs]))
        self.flag = np.ascontiguousarray(np.stack([t.flag for t in self._tabs]))
        self.built = np.ascontiguousarray(np.stack([t.built for t in self._tabs]))
        self.box = np.ascontiguousarray(np.stack([t.box for t in self._tabs]))
        self.exact = exact
        self._need = np.empty(0, dtype=np.int64)
        self._cell = np.empty((0, 2), dtype=np.int64)

    def _build(self, t: int, ti: int, tj: int) -> None:
        tab = self._tabs[t]
        tab.build_tile(ti, tj)
        i0, j0 = ti * TILE, tj * TILE
        self.T[t, i0:i0 + TILE + 1, j0:j0 + TILE + 1] = tab.T[i0:i0 + TILE + 1, j0:j0 + TILE + 1]
        self.flag[t, i0:i0 + TILE, j0:j0 + TILE] = tab.flag[i0:i0 + TILE, j0:j0 + TILE]
        self.built[t, ti, tj] = True

    def evaluate(self, x1: np.ndarray, x2: np.ndarray, out: np.ndarray,
                 rows: np.ndarray) -> np.ndarray:
        """Crisp outputs of the input pairs (pair e on table ``rows[e]``) into ``out``."""
        if self._need.shape[0] < x1.shape[0]:
            self._need = np.empty(x1.shape[0], dtype=np.int64)
            self._cell = np.empty((x1.shape[0], 2), dtype=np.int64)
        args = (self.T, self.flag, self.built, self.box, rows, x1, x2, out, self._need,
                self._cell)
        k = _lookup(*args)
        if not k:
            return out
        fresh = False
        for q in range(k):
            t = int(rows[self._need[q]])
            ti, tj = int(self._cell[q, 0]) // TILE, int(self._cell[q, 1]) // TILE
            if not self.built[t, ti, tj]:
                self._build(t, ti, tj)
                fresh = True
        if fresh:  # the new tiles' unflagged cells interpolate
            k = _lookup(*args)
        if k:
            idx = self._need[:k]
            out[idx] = engine.evaluate(self.exact, x1[idx], x2[idx], None, rows[idx])
        return out


def for_sampled(tvc_blocks: np.ndarray, ele_blocks: np.ndarray,
                exact: spec.Sampled) -> Surface:
    """The surface of the allocator's stacked Sampled: TVC rows then elevator rows."""
    systems = [(spec.TVC, b) for b in np.atleast_2d(tvc_blocks)]
    systems += [(spec.ELEVATOR, b) for b in np.atleast_2d(ele_blocks)]
    return Surface(systems, exact)
