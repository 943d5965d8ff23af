"""The fast FIS engine equals scikit-fuzzy, and properties of the paper's two FIS.

Equality (``engine.evaluate`` against ``reference.evaluate_reference``, which runs
``skfuzzy.control`` 0.5.0 itself) is checked to **1e-9 absolute** — a replica that copies
skfuzzy's cut-crossing upsampling and piecewise-linear centroid agrees to ~1e-15; a plain Σxμ/Σμ
centroid would be off by up to 5e-3 (measured; README, design notes). Counts, per FIS (TVC and
elevator), seed 20240:

* ``test_engine_equals_reference``: 5 parameter vectors (4 drawn uniformly within
  ``spec.LOWER``/``spec.UPPER`` + ``spec.DEFAULT``) × 110 inputs = 550 inputs, 1100 in all, in one
  engine call whose rows interleave the 5 parameter vectors. Per vector: 50 uniform within 1.2×
  the spans, 20 at ±1.5× span, 8 at ±1e6 / ±inf, 14 exactly on set centers, 10 on universe end
  points, 8 on universe grid points;
* ``test_per_row_parameters``: 6 more vectors, 6 rows with different parameters per engine call,
  3 calls, each row checked against the reference built for that row alone (18 inputs);
* ``test_tiny_sigma_rows``: 3 out-of-bounds rows (σ ratio 0.01/0.03/0.05) × 8 inputs reach the
  no-rule-fires path and skfuzzy's ``max(area, eps)`` centroid branch.

The reference caches skfuzzy's rule order (``_CachedOrderSystem``); ``test_cached_rule_order``
shows it gives the same numbers as the plain ``ControlSystem``. Runtime ≈ 15–25 s, dominated by
skfuzzy (≈0.5 s to build a system, ≈2 ms per ``compute()`` with the cached order).
"""

import dataclasses
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from coland.controllers.fuzzy import engine, spec
from coland.controllers.fuzzy.reference import build_system, evaluate_reference

SEED = 20240
ATOL = 1e-9
N_RANDOM = 4
N_PER_VECTOR = 110
SYSTEMS = {"tvc": spec.TVC, "elevator": spec.ELEVATOR}


def _block(fis: spec.FisDef, x: np.ndarray) -> np.ndarray:
    """The (n × 5) parameter block of ``fis`` from (n × 10) decision vectors."""
    return spec.split(np.atleast_2d(x))[fis.name]


def _inputs_for_row(s: spec.Sampled, r: int, rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The 110 test inputs for row r of ``s`` (composition in the module docstring)."""
    u1, u2 = s.u1[r], s.u2[r]
    sp1, sp2 = u1[-1], u2[-1]
    c1, c2 = s.centers1[r], s.centers2[r]
    x1, x2 = [], []

    def add(a: np.ndarray, b: np.ndarray) -> None:
        x1.extend(np.asarray(a, dtype=float).tolist())
        x2.extend(np.asarray(b, dtype=float).tolist())

    add(rng.uniform(-1.2, 1.2, 50) * sp1, rng.uniform(-1.2, 1.2, 50) * sp2)
    sign = rng.choice([-1.0, 1.0], 10)
    add(1.5 * sp1 * sign, rng.uniform(-1.0, 1.0, 10) * sp2)
    add(rng.uniform(-1.0, 1.0, 10) * sp1, 1.5 * sp2 * sign[::-1])
    big = 1e6
    add([big, -big, big, -big, np.inf, -np.inf, rng.uniform(-sp1, sp1), 0.0],
        [big, -big, -big, big, rng.uniform(-sp2, sp2), 0.0, big, -np.inf])
    k = np.r_[3, 0, 6, 0, 6, rng.integers(0, 7, 9)]
    m = np.r_[3, 0, 6, 6, 0, rng.integers(0, 7, 9)]
    add(c1[k], c2[m])
    add([u1[0], u1[-1], u1[0], u1[-1], u1[0], u1[-1], c1[2], c1[5],
         rng.uniform(-sp1, sp1), rng.uniform(-sp1, sp1)],
        [u2[0], u2[-1], u2[-1], u2[0], rng.uniform(-sp2, sp2), rng.uniform(-sp2, sp2),
         u2[0], u2[-1], u2[0], u2[-1]])
    add(u1[rng.integers(0, u1.size, 8)], u2[rng.integers(0, u2.size, 8)])
    assert len(x1) == N_PER_VECTOR
    return np.array(x1), np.array(x2)


@pytest.fixture(scope="module", params=list(SYSTEMS))
def cases(request: pytest.FixtureRequest) -> dict:
    """Inputs, per-row sets and both backends' outputs for one FIS (computed once)."""
    fis = SYSTEMS[request.param]
    rng = np.random.default_rng([SEED, list(SYSTEMS).index(request.param)])
    vectors = np.vstack([rng.uniform(spec.LOWER, spec.UPPER, (N_RANDOM, spec.LOWER.size)),
                         spec.DEFAULT])
    single = spec.sample(fis, _block(fis, vectors))
    which, x1, x2 = [], [], []
    for v in range(len(vectors)):
        a, b = _inputs_for_row(single, v, rng)
        which.extend([v] * a.size)
        x1.append(a)
        x2.append(b)
    order = rng.permutation(len(which))  # interleave parameter vectors across the rows
    which = np.array(which)[order]
    x1 = np.concatenate(x1)[order]
    x2 = np.concatenate(x2)[order]
    s = spec.sample(fis, _block(fis, vectors[which]))
    return {"fis": fis, "s": s, "x1": x1, "x2": x2, "rows": vectors[which],
            "fast": engine.evaluate(s, x1, x2), "ref": evaluate_reference(s, x1, x2)}


def test_engine_equals_reference(cases: dict) -> None:
    """engine.evaluate == skfuzzy to 1e-9 on 550 inputs per FIS, including clipped inputs,
    set centers, universe ends and grid points, with per-row parameters in one call."""
    fast, ref = cases["fast"], cases["ref"]
    assert fast.shape == ref.shape == (N_PER_VECTOR * (N_RANDOM + 1),)
    assert np.all(np.isfinite(fast)) and np.all(np.isfinite(ref))
    diff = np.abs(fast - ref)
    worst = int(np.argmax(diff))
    assert diff[worst] <= ATOL, (
        f"{cases['fis'].name}: |engine − skfuzzy| = {diff[worst]:.3e} at "
        f"x1={cases['x1'][worst]!r}, x2={cases['x2'][worst]!r}, parameters "
        f"{cases['rows'][worst].tolist()} (row {worst})")
    # the answers are not trivial: most rows give a nonzero, distinct output
    assert np.count_nonzero(np.abs(ref) > 1e-6) > 0.8 * ref.size


def test_outputs_within_output_universe(cases: dict) -> None:
    """Both backends' outputs lie in each row's output universe [−span_out, span_out]."""
    uo = cases["s"].uo
    for name in ("fast", "ref"):
        y = cases[name]
        assert np.all(y >= uo[:, 0]) and np.all(y <= uo[:, -1]), name


def test_clipping_matches_universe_end(cases: dict) -> None:
    """An input beyond the universe (1.5× span, 1e6, inf) gives the output at the universe end:
    f(1e6, x2) == f(span1, x2) exactly, in both backends."""
    x2 = cases["x2"][:20]
    sub = spec.sample(cases["fis"], _block(cases["fis"], cases["rows"][:20]))
    end = sub.u1[:, -1]
    for backend in (engine.evaluate, evaluate_reference):
        far = backend(sub, np.full(20, 1e6), x2)
        at_end = backend(sub, end, x2)
        assert np.array_equal(far, at_end), backend.__name__
        assert np.array_equal(backend(sub, np.full(20, -np.inf), x2),
                              backend(sub, sub.u1[:, 0], x2)), backend.__name__


def test_symmetry(cases: dict) -> None:
    """f(−x1, −x2) = −f(x1, x2) to 1e-12 (symmetric sets, diagonal rule): all 550 inputs in the
    engine, the first 30 in skfuzzy."""
    s, x1, x2 = cases["s"], cases["x1"], cases["x2"]
    np.testing.assert_allclose(engine.evaluate(s, -x1, -x2), -cases["fast"], rtol=0, atol=1e-12)
    n = 30
    head = spec.sample(s.fis, _block(s.fis, cases["rows"][:n]))
    np.testing.assert_allclose(evaluate_reference(head, -x1[:n], -x2[:n]), -cases["ref"][:n],
                               rtol=0, atol=1e-12)


@pytest.mark.slow  # ~7.5 s; the default suite keeps the engine-vs-reference equality
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_per_row_parameters(name: str) -> None:
    """One engine call over 6 rows with 6 different parameter vectors equals, row by row, the
    reference built for that row alone (3 calls, 18 inputs per FIS)."""
    fis = SYSTEMS[name]
    rng = np.random.default_rng([SEED, 7, list(SYSTEMS).index(name)])
    block = _block(fis, rng.uniform(spec.LOWER, spec.UPPER, (6, spec.LOWER.size)))
    s = spec.sample(fis, block)
    for _ in range(3):
        x1 = rng.uniform(-1.3, 1.3, 6) * block[:, 0]
        x2 = rng.uniform(-1.3, 1.3, 6) * block[:, 1]
        fast = engine.evaluate(s, x1, x2)
        for r in range(6):
            one = spec.sample(fis, block[r:r + 1])
            ref = evaluate_reference(one, x1[r:r + 1], x2[r:r + 1])[0]
            assert abs(fast[r] - ref) <= ATOL, (name, r, x1[r], x2[r], fast[r], ref)


def test_tiny_sigma_rows() -> None:
    """Rows with σ ratio far below the decision bounds: no rule fires → 0.0 in both backends
    (never NaN), and tiny-but-nonzero firing (output area < eps, skfuzzy divides by
    max(area, eps)) still agrees to 1e-9 absolute and 1e-9 relative.

    Within the bounds (ratio ≥ 0.2) some rule always fires, since every clipped input is within
    half a spacing of a center (μ ≥ exp(−1/(8·0.2²)) ≈ 0.04); ``spec.sample`` itself does not
    check bounds, which is what makes these rows constructible.
    """
    block = np.array([[3.0, 3.0, 10.0, 0.01, 0.6],   # memberships underflow to exactly 0
                      [3.0, 3.0, 10.0, 0.03, 0.6],   # firing ~1e-58: sub-eps area branch
                      [3.0, 3.0, 10.0, 0.05, 0.6]])  # firing ~1e-21: sub-eps area branch
    with pytest.raises(ValueError, match="tvc_in_sigma_ratio"):
        spec.check_vector(np.r_[block[0], spec.DEFAULT[5:]])
    mid = np.array([0.5, -0.5, 1.5, -2.5, 0.5, 1.5, 0.5, -1.5])  # midway between centers …
    other = np.array([0.5, 0.5, -1.5, 2.5, 0.0, 3.0, 5.0, -1e6])  # … or on a center / clipped
    rows = np.repeat(block, mid.size, axis=0)
    s = spec.sample(spec.TVC, rows)
    x1, x2 = np.tile(mid, 3), np.tile(other, 3)
    fast = engine.evaluate(s, x1, x2)
    ref = evaluate_reference(s, x1, x2)
    assert np.all(np.isfinite(fast)) and np.all(np.isfinite(ref))
    assert np.all(fast[:mid.size] == 0.0) and np.all(ref[:mid.size] == 0.0)
    assert np.any(ref[mid.size:] != 0.0)  # the sub-eps rows do fire
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=ATOL)


def test_nan_input_gives_zero() -> None:
    """A NaN input gives 0.0 in both backends (engine contract: the allocator holds trim)."""
    s = spec.sample(spec.TVC, _block(spec.TVC, np.tile(spec.DEFAULT, (2, 1))))
    x1, x2 = np.array([np.nan, 1.0]), np.array([1.0, np.nan])
    assert np.array_equal(engine.evaluate(s, x1, x2), [0.0, 0.0])
    assert np.array_equal(evaluate_reference(s, x1, x2), [0.0, 0.0])


def test_reference_rejects_wrong_shape() -> None:
    """One input per parameter row: a (3,) input for 2 rows is a ValueError naming the shapes."""
    s = spec.sample(spec.TVC, _block(spec.TVC, np.tile(spec.DEFAULT, (2, 1))))
    with pytest.raises(ValueError, match=r"\(2,\)"):
        evaluate_reference(s, np.zeros(3), np.zeros(2))


@pytest.mark.filterwarnings("ignore:Passing more than 2 positional arguments:DeprecationWarning")
def test_cached_rule_order() -> None:
    """The reference's cached-rule-order system gives exactly the plain ControlSystem's outputs
    (15 inputs, in and out of the universe, default parameters)."""
    from skfuzzy import control as ctrl

    fis = spec.ELEVATOR
    s1 = spec.sample(fis, _block(fis, spec.DEFAULT))
    sim = ctrl.ControlSystemSimulation(build_system(s1, 0))
    rng = np.random.default_rng([SEED, 3])
    x1, x2 = rng.uniform(-4.5, 4.5, 15), rng.uniform(-4.5, 4.5, 15)
    plain = []
    for a, b in zip(x1, x2, strict=True):
        sim.input[fis.inputs[0]] = a
        sim.input[fis.inputs[1]] = b
        sim.compute()
        plain.append(sim.output[fis.output])
    s = spec.sample(fis, _block(fis, np.tile(spec.DEFAULT, (15, 1))))
    assert np.array_equal(evaluate_reference(s, x1, x2), plain)


#: A fixed parameter block inside the monotone region (not spec.DEFAULT, which may be retuned).
MONOTONE_ROW = np.array([[3.0, 3.0, 15.0, 0.6, 0.6]])


def _monotone_rows(fis: spec.FisDef, rng: np.random.Generator, n: int) -> np.ndarray:
    """n parameter blocks with r_in ∈ [0.5, 1.5] and r_out/r_in ∈ [0.7, 1.15] (in bounds)."""
    lo, hi = _block(fis, spec.LOWER)[0], _block(fis, spec.UPPER)[0]
    rows = rng.uniform(lo, hi, (n, 5))
    rows[:, 3] = rng.uniform(0.5, 1.5, n)
    rows[:, 4] = np.clip(rows[:, 3] * rng.uniform(0.7, 1.15, n), lo[4], hi[4])
    return rows


@pytest.mark.slow  # ~5 s
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_monotone_along_input_1(name: str) -> None:
    """Increasing x1 with x2 fixed never decreases the output, for input σ ratio ≥ 0.5 and
    output ratio within [0.7, 1.15]× the input ratio (and the fixed row 3/3/15/0.6/0.6).

    Empirically (8000 random rows per FIS, 7 x2 lines each) this region is monotone; outside it
    — e.g. r_in = 0.5 with r_out = 1.5, or r_out < 0.7 r_in — it is not (see
    ``test_not_monotone_for_all_ratios_above_half``). 26 rows × 7 lines × 400 points here, with
    a 1e-12·span_out allowance for rounding.
    """
    fis = SYSTEMS[name]
    rng = np.random.default_rng([SEED, 11, list(SYSTEMS).index(name)])
    rows = np.vstack([_monotone_rows(fis, rng, 25), MONOTONE_ROW])
    n = 400
    for row in rows:
        s = spec.sample(fis, np.repeat(row[None], n, axis=0))
        x1 = np.linspace(-1.1 * row[0], 1.1 * row[0], n)
        for x2 in np.r_[rng.uniform(-1.0, 1.0, 4), -1.0, 1.0, 0.0] * row[1]:
            y = engine.evaluate(s, x1, np.full(n, x2))
            step = np.diff(y)
            assert step.min() >= -1e-12 * row[2], (name, row.tolist(), x2, step.min())
            assert y[-1] > y[0]  # not flat
    # the same on skfuzzy itself, the fixed row, 40 points of one line
    s = spec.sample(fis, np.repeat(MONOTONE_ROW, 40, axis=0))
    y = evaluate_reference(s, np.linspace(-3.3, 3.3, 40), np.full(40, 1.0))
    assert np.all(np.diff(y) >= 0.0)


def test_not_monotone_for_all_ratios_above_half() -> None:
    """Ratios ≥ 0.5 alone do not make the FIS monotone: TVC with spans 3/3/15, r_in = 0.5,
    r_out = 1.5, x2 = −3 decreases by ≈0.023 from x1 = −2.5 to −2.49 — in skfuzzy itself too
    (on 201-point universes)."""
    fis = dataclasses.replace(spec.TVC, n_points_in=201, n_points_out=201)
    s = spec.sample(fis, np.repeat([[3.0, 3.0, 15.0, 0.5, 1.5]], 2, axis=0))
    x1, x2 = np.array([-2.5, -2.49]), np.full(2, -3.0)
    for backend in (engine.evaluate, evaluate_reference):
        y = backend(s, x1, x2)
        assert y[1] - y[0] == pytest.approx(-0.02315, abs=1e-4), backend.__name__


def test_tvc_rules_contain_table1() -> None:
    """The TVC rule table holds the paper's 20 Table 1 rules exactly, is the diagonal rule
    (output index = index1 + index2 over −3…3 / −6…6, 49 rules, all 13 output sets used), and
    the elevator table is the same rule."""
    rules = spec.TVC.rules
    assert rules.shape == (7, 7)
    for a, b, c in spec.TABLE1:
        got = spec.OUT_LABELS[rules[spec.IN_LABELS.index(a), spec.IN_LABELS.index(b)]]
        assert got == c, f"Table 1: if ḣ is {a} and γ is {b} then {c}; table has {got}"
    assert len(spec.TABLE1) == 20 and len(set((a, b) for a, b, _ in spec.TABLE1)) == 20
    i = np.arange(7) - 3
    np.testing.assert_array_equal(rules - 6, i[:, None] + i[None, :])
    assert set(rules.ravel().tolist()) == set(range(13))
    np.testing.assert_array_equal(spec.ELEVATOR.rules, rules)


def test_no_matplotlib_at_import_and_mplconfigdir() -> None:
    """Importing the backends does not import matplotlib; the first skfuzzy use points an unset
    MPLCONFIGDIR at a temporary directory (nothing written into the home directory)."""
    code = textwrap.dedent("""
        import os, sys, tempfile
        import numpy as np
        from coland.controllers.fuzzy import engine, reference, spec
        assert "matplotlib" not in sys.modules and "skfuzzy" not in sys.modules
        s = spec.sample(spec.TVC, spec.split(spec.DEFAULT[None])["tvc"])
        y = reference.evaluate_reference(s, np.array([1.0]), np.array([-0.5]))
        assert np.isfinite(y[0])
        d = os.environ["MPLCONFIGDIR"]
        assert d.startswith(tempfile.gettempdir()) and os.path.isdir(d), d
    """)
    env = {k: v for k, v in os.environ.items() if k != "MPLCONFIGDIR"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
