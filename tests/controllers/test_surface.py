"""The ``surface`` backend stays within 0.01° of the exact engine (issue 13 §5).

Counts, per FIS (TVC and elevator), seed 1313:

* ``test_shipped_vectors_random_inputs``: the tuned and hand-tuned vectors, 10⁵ inputs each,
  uniform over 1.2× the universes (so ~30 % of them beyond an edge);
* ``test_random_vectors_random_inputs``: 8 vectors uniform within the bounds, the two bound
  corners and two σ-ratio extremes (0.2, the sharpest sets allowed), 2·10⁴ inputs each
  (2.4·10⁵ per FIS);
* ``test_kinks``: inputs on the min/max kinks — input-set crossover points (midpoints of
  neighbouring centres, where max over rules switches), the curves μ1[i](a) = μ2[j](b) where a
  rule's min switches input (b solved from the Gaussian), and the grid lines of the universes;
* ``test_edges_and_beyond``: the universe end points, 1.5× and 10⁶× the spans, ±inf (clipped as
  the exact engine clips: the same value as at the edge) and NaN (0.0, as the engine).

The bound 0.01° is issue 13's acceptance tolerance; the measured maxima are ≈ 4e-3°
(surface.py's docstring). Runtime ≈ 15 s (≈ 3 µs per exact evaluation, ≈ 3·10⁶ of them,
tables included).
"""

from __future__ import annotations

import numpy as np
import pytest

from coland.controllers import signals as sig
from coland.controllers.fuzzy import engine, spec, surface
from coland.controllers.fuzzy.allocator import BACKENDS, FuzzyAllocator

TOL_DEG = 0.01
SEED = 1313
SYSTEMS = (spec.TVC, spec.ELEVATOR)


def _pair(x: np.ndarray, fis: spec.FisDef) -> tuple[spec.Sampled, surface.Surface]:
    block = spec.split(np.atleast_2d(x))[fis.name]
    s = spec.sample(fis, block)
    return s, surface.Surface([(fis, block[0])], s)


def _err(x: np.ndarray, fis: spec.FisDef, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    s, surf = _pair(x, fis)
    rows = np.zeros(len(a), dtype=np.int64)
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    exact = engine.evaluate(s, a, b, None, rows)
    got = surf.evaluate(a, b, np.empty(len(a)), rows)
    return np.abs(got - exact)


def _uniform(x: np.ndarray, fis: spec.FisDef, n: int, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]:
    block = spec.split(np.atleast_2d(x))[fis.name][0]
    return (rng.uniform(-1.2, 1.2, n) * block[0], rng.uniform(-1.2, 1.2, n) * block[1])


@pytest.mark.parametrize("fis", SYSTEMS, ids=lambda f: f.name)
@pytest.mark.parametrize("name", ["tuned", "hand-tuned"])
def test_shipped_vectors_random_inputs(name: str, fis: spec.FisDef) -> None:
    rng = np.random.default_rng(SEED)
    x = spec.shipped_vector(name)
    e = _err(x, fis, *_uniform(x, fis, 100_000, rng))
    assert e.max() <= TOL_DEG, f"{name} {fis.name}: max error {e.max():.3e}°"
    assert e.max() > 0.0  # the table does interpolate (a test that can fail)


def _vectors() -> list[np.ndarray]:
    rng = np.random.default_rng(SEED)
    out = [spec.LOWER + rng.random(10) * (spec.UPPER - spec.LOWER) for _ in range(8)]
    out += [spec.LOWER.copy(), spec.UPPER.copy()]
    for ratio in (0.2, 1.5):
        v = spec.HAND_TUNED.copy()
        v[[3, 4, 8, 9]] = ratio
        v[[2, 7]] = (15.0, 20.0)
        out.append(v)
    return out


@pytest.mark.parametrize("fis", SYSTEMS, ids=lambda f: f.name)
def test_random_vectors_random_inputs(fis: spec.FisDef) -> None:
    rng = np.random.default_rng(SEED + 1)
    worst = 0.0
    for k, x in enumerate(_vectors()):
        e = _err(x, fis, *_uniform(x, fis, 20_000, rng))
        assert e.max() <= TOL_DEG, f"vector {k} {np.round(x, 3)}: max error {e.max():.3e}°"
        worst = max(worst, e.max())
    assert worst > 0.0


def _kink_inputs(x: np.ndarray, fis: spec.FisDef, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray]:
    s = spec.sample(fis, spec.split(np.atleast_2d(x))[fis.name])
    c1, c2, s1, s2 = s.centers1[0], s.centers2[0], s.sigma1[0], s.sigma2[0]
    sp1, sp2 = s.u1[0, -1], s.u2[0, -1]
    a, b = [], []
    # crossover points of neighbouring input sets (max over rules switches), on both inputs
    m1, m2 = 0.5 * (c1[1:] + c1[:-1]), 0.5 * (c2[1:] + c2[:-1])
    A, B = np.meshgrid(np.concatenate([m1, c1]), np.concatenate([m2, c2]))
    a += A.ravel().tolist()
    b += B.ravel().tolist()
    # min(μ1[i](a), μ2[j](b)) switches where μ1[i](a) = μ2[j](b): b = c_j ± σ2 √(−2 ln μ)
    for _ in range(20_000):
        i, j = rng.integers(0, spec.N_IN, 2)
        ai = rng.uniform(-sp1, sp1)
        mu = np.exp(-((ai - c1[i]) ** 2) / (2 * s1 ** 2))
        if not 1e-12 < mu < 1.0:
            continue
        bj = c2[j] + rng.choice([-1.0, 1.0]) * s2 * np.sqrt(-2.0 * np.log(mu))
        if abs(bj) <= sp2:
            a.append(ai)
            b.append(bj)
    # the universes' grid lines (the memberships' own kinks), crossed at random
    g1, g2 = s.u1[0], s.u2[0]
    a += g1.tolist() + rng.uniform(-sp1, sp1, len(g2)).tolist()
    b += rng.uniform(-sp2, sp2, len(g1)).tolist() + g2.tolist()
    return np.array(a), np.array(b)


@pytest.mark.parametrize("fis", SYSTEMS, ids=lambda f: f.name)
def test_kinks(fis: spec.FisDef) -> None:
    rng = np.random.default_rng(SEED + 2)
    for x in [spec.shipped_vector("tuned"), spec.HAND_TUNED, *_vectors()[:4]]:
        a, b = _kink_inputs(x, fis, rng)
        assert len(a) > 5_000
        e = _err(x, fis, a, b)
        assert e.max() <= TOL_DEG, f"{np.round(x, 3)}: max error {e.max():.3e}° on the kinks"


@pytest.mark.parametrize("fis", SYSTEMS, ids=lambda f: f.name)
def test_edges_and_beyond(fis: spec.FisDef) -> None:
    for x in (spec.shipped_vector("tuned"), spec.HAND_TUNED, spec.LOWER, spec.UPPER):
        s, surf = _pair(x, fis)
        sp1, sp2 = s.u1[0, -1], s.u2[0, -1]
        t = np.linspace(-1.0, 1.0, 41)
        edge_a = np.concatenate([np.full(41, -sp1), np.full(41, sp1), t * sp1, t * sp1])
        edge_b = np.concatenate([t * sp2, t * sp2, np.full(41, -sp2), np.full(41, sp2)])
        rows = np.zeros(len(edge_a), dtype=np.int64)
        at_edge = surf.evaluate(edge_a, edge_b, np.empty(len(edge_a)), rows)
        exact = engine.evaluate(s, edge_a, edge_b, None, rows)
        assert np.abs(at_edge - exact).max() <= TOL_DEG
        # the corners are table nodes: exact there
        corners = (np.array([-sp1, -sp1, sp1, sp1]), np.array([-sp2, sp2, -sp2, sp2]))
        r4 = np.zeros(4, dtype=np.int64)
        assert np.array_equal(surf.evaluate(*corners, np.empty(4), r4),
                              engine.evaluate(s, *corners, None, r4))
        for far in (1.5, 1e6, np.inf):  # clipped to the universe, as the exact engine does
            fa = np.where(np.abs(edge_a) == sp1, np.copysign(far * sp1, edge_a), edge_a)
            fb = np.where(np.abs(edge_b) == sp2, np.copysign(far * sp2, edge_b), edge_b)
            beyond = surf.evaluate(fa, fb, np.empty(len(fa)), rows)
            assert np.array_equal(beyond, at_edge), far
            assert np.abs(beyond - engine.evaluate(s, fa, fb, None, rows)).max() <= TOL_DEG
        nan = surf.evaluate(np.array([np.nan, 0.0, np.nan]), np.array([0.0, np.nan, np.nan]),
                            np.ones(3), np.zeros(3, dtype=np.int64))
        assert np.array_equal(nan, np.zeros(3))  # the engine's NaN answer: hold trim


def test_flagged_cells_are_exact_and_tables_are_cached() -> None:
    fis = spec.ELEVATOR
    x = spec.shipped_vector("tuned")
    block = spec.split(x[None])[fis.name][0]
    T, flag, box = surface.table(fis, block)
    assert surface.table(fis, block)[0] is T  # built once per vector
    assert 0.0 < flag.mean() < 0.2  # some cells go to the exact engine, most do not
    i, j = np.argwhere(flag)[0]
    h1 = (box[1] - box[0]) / (surface.GRID - 1)
    h2 = (box[3] - box[2]) / (surface.GRID - 1)
    a = box[0] + (i + np.array([0.3, 0.5, 0.7])) * h1
    b = box[2] + (j + np.array([0.6, 0.5, 0.2])) * h2
    s, surf = _pair(x, fis)
    r = np.zeros(3, dtype=np.int64)
    assert np.array_equal(surf.evaluate(a, b, np.empty(3), r), engine.evaluate(s, a, b, None, r))
    # the table's nodes are the exact engine's values there
    n = surface.GRID
    u1, u2 = np.linspace(box[0], box[1], n), np.linspace(box[2], box[3], n)
    k = np.random.default_rng(SEED).integers(0, n, (50, 2))
    ex = engine.evaluate(s, u1[k[:, 0]], u2[k[:, 1]], None, np.zeros(50, dtype=np.int64))
    assert np.array_equal(T[k[:, 0], k[:, 1]], ex)


def test_deterministic_whatever_the_cache_and_the_row_order() -> None:
    rng = np.random.default_rng(SEED + 3)
    xs = np.stack([spec.shipped_vector("tuned"), spec.HAND_TUNED])
    bl = spec.split(xs)
    both = spec.stack(spec.sample(spec.TVC, bl["tvc"]), spec.sample(spec.ELEVATOR, bl["elevator"]))
    a, b = rng.uniform(-6, 6, 4000), rng.uniform(-6, 6, 4000)
    rows = rng.integers(0, 4, 4000).astype(np.int64)

    def run(a: np.ndarray, b: np.ndarray, rows: np.ndarray) -> np.ndarray:
        surf = surface.for_sampled(bl["tvc"], bl["elevator"], both)
        return surf.evaluate(a, b, np.empty(len(a)), rows)

    first = run(a, b, rows)
    surface._CACHE.clear()  # rebuilt from scratch: the same bytes
    again = run(a, b, rows)
    assert first.tobytes() == again.tobytes()
    perm = rng.permutation(4000)  # each pair alone of its neighbours
    shuffled = run(a[perm], b[perm], rows[perm])
    assert shuffled.tobytes() == first[perm].tobytes()
    # built lazily (only the tiles the inputs visit, in their order) = built whole beforehand
    surface._CACHE.clear()
    lazy = surface.for_sampled(bl["tvc"], bl["elevator"], both)
    near = [lazy.evaluate(a[q:q + 1] / 8, b[q:q + 1] / 8, np.empty(1), rows[q:q + 1])[0]
            for q in range(300)]
    assert 0 < lazy.built.mean() < 0.5  # a few tiles only
    for k in range(4):
        fis = spec.TVC if k < 2 else spec.ELEVATOR
        surface.table(fis, bl[fis.name][k % 2])
    whole = run(a[:300] / 8, b[:300] / 8, rows[:300])
    assert np.array(near).tobytes() == whole.tobytes()
    assert lazy.evaluate(a, b, np.empty(4000), rows).tobytes() == first.tobytes()


def test_allocator_surface_backend_matches_fast() -> None:
    assert "surface" in BACKENDS
    n = 3
    params = np.stack([spec.shipped_vector("tuned"), spec.HAND_TUNED, spec.shipped_vector("tuned")])
    trim = np.zeros((n, len(sig.CMD)))
    trim[:, sig.TVC] = np.radians([0.5, -0.3, 0.0])
    out = {}
    for backend in ("fast", "surface"):
        alloc = FuzzyAllocator(params, 0.3, 4.0, backend=backend, k_q_s=0.5,
                               allocation="angle")
        alloc.reset(trim)
        rs = np.random.default_rng(SEED + 5)
        us = []
        for _ in range(200):
            X = rs.normal(0.0, 0.05, (n, len(sig.STATE)))
            X[:, sig.V] = 46.0
            X[:, sig.HDOT] = rs.normal(0.0, 2.0, n)
            R = rs.normal(0.0, 0.05, (n, len(sig.REF)))
            U = np.zeros((n, len(sig.CMD)))
            alloc.step(X, R, U, 0.025)
            us.append(U[:, [sig.ELEVATOR, sig.TVC]].copy())
        out[backend] = np.degrees(np.array(us))
    d = np.abs(out["surface"] - out["fast"])
    assert d.max() <= TOL_DEG, d.max()
    assert np.abs(out["fast"]).max() > 0.1  # the inputs exercised the FIS
