"""Communication graphs: the geometric (radio range) graph, the connectivity that governs the
consensus of eq. 11 as coordination.py integrates it, and the gain rule that fits a graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coland.controllers.graph import (
    STEP_MARGIN,
    adjacency,
    algebraic_connectivity,
    consensus_time_s,
    cut_off,
    fitted_gain,
    geometric_errors,
    laplacian,
    time_per_gain,
)

DT = 1.0 / 40.0  # the shipped controller period


def lanes(n: int, spacing: float = 60.0) -> np.ndarray:
    """n agents abreast on lanes ``spacing`` apart, same x and altitude."""
    return np.array([[0.0, spacing * i, 500.0] for i in range(n)])


def test_old_call_is_unchanged():
    A = adjacency("ring", 4, 1)
    assert A[1].sum() == 0.0  # the leader hears nobody
    # the ring runs through the leader first: 1, 0, 2, 3
    assert A.tolist() == [[0, 1, 1, 0], [0, 0, 0, 0], [1, 0, 0, 1], [0, 1, 1, 0]]


def test_geometric_graph_hears_within_the_radius():
    P = lanes(5)
    A = adjacency("geometric", 5, 0, positions=P, radius_m=130.0)
    for i in range(1, 5):
        for j in range(5):
            expect = i != j and abs(i - j) * 60.0 <= 130.0
            assert A[i, j] == float(expect), (i, j)
    assert A[0].sum() == 0.0
    # the radius is a closed bound and altitude counts in the distance
    P[1, 2] += 80.0  # agent 1 is now 100 m from agent 0, hypot(60, 80) from agent 2
    A = adjacency("geometric", 5, 0, positions=P, radius_m=100.0)
    assert A[1, 0] == 1.0 and A[1, 2] == 1.0 and A[2, 1] == 1.0
    A = adjacency("geometric", 5, 0, positions=P, radius_m=99.9)
    assert A[1, 0] == 0.0 and A[1, 2] == 0.0


def test_geometric_graph_needs_positions_and_radius():
    with pytest.raises(ValueError, match="positions and a radius_m"):
        adjacency("geometric", 3, 0)
    with pytest.raises(ValueError, match="expected 3 positions"):
        adjacency("geometric", 3, 0, positions=lanes(4), radius_m=100.0)


def test_follower_out_of_range_of_everybody_is_named():
    P = lanes(4)
    P[3, 1] = 400.0  # agent 3 is 220 m from its nearest (agent 2 at 120 m)
    ids = ["A1", "A2", "A3", "A4"]
    errs = geometric_errors(P, 100.0, ids, 0)
    assert errs == ["coordination.radius_m: A4 is out of range of every agent (nearest A3 at "
                    "280.0 m > radius_m 100 m)"]
    assert geometric_errors(P, 300.0, ids, 0) == []
    # the leader may be alone (it hears nobody anyway); its followers then cannot reach it
    A = adjacency("geometric", 4, 3, positions=P, radius_m=100.0)
    assert geometric_errors(P, 100.0, ids, 3) == []
    assert cut_off(A, 3) == [0, 1, 2]


@pytest.mark.parametrize(("graph", "n", "expected"), [
    ("ring", 20, 2.0 - 2.0 * math.cos(math.pi / 20)),  # a path of 19 tied at both ends
    ("ring", 5, 2.0 - 2.0 * math.cos(math.pi / 5)),
    ("complete", 10, 1.0),   # n I − J on the followers: the common mode has rate 1
    ("star", 7, 1.0),
    ("chain", 6, 1.0),
])
def test_connectivity_is_the_grounded_laplacians(graph, n, expected):
    assert algebraic_connectivity(adjacency(graph, n, 0)) == pytest.approx(expected, rel=1e-9)


def test_connectivity_governs_the_coded_consensus():
    """The Euler consensus of coordination.py (followers r_i += dt k Σ a_ij (r_j − r_i), the
    leader held) decays at exactly exp(−k λ t) once the faster modes are gone."""
    A = adjacency("ring", 20, 0)
    k, dt = 1.0, DT  # the next mode (k · 0.098) is gone after 100 s: e^-7.3
    lam = algebraic_connectivity(A)
    L = laplacian(A)
    r = np.random.default_rng(1).normal(0.0, 30.0, 20)
    r[0] = 0.0
    steps = 4000  # 100 s
    for _ in range(steps):
        r = r - dt * k * (L @ r)
    e1 = np.abs(r).max()
    for _ in range(steps):
        r = r - dt * k * (L @ r)
    rate = math.log(e1 / np.abs(r).max()) / (steps * dt)
    # the discrete rate −ln(1 − k dt λ)/dt is k λ (1 + k dt λ/2 + …): 0.03 % here
    assert rate == pytest.approx(k * lam, rel=2e-3)
    # and the symmetrised λ2 (0.098) is not what governs it
    sym = np.sort(np.linalg.eigvalsh(laplacian(_ring_sym(20))))[1]
    assert sym == pytest.approx(2 - 2 * math.cos(2 * math.pi / 20), rel=1e-9)
    assert rate < 0.3 * k * sym


def _ring_sym(n: int) -> np.ndarray:
    """The symmetric ring (the leader hearing its neighbours too)."""
    S = np.zeros((n, n))
    for i in range(n):
        S[i, (i + 1) % n] = S[(i + 1) % n, i] = 1.0
    return S


def test_disconnected_or_single_agent():
    A = adjacency("custom", 3, 0, ((0, 0, 0), (1, 0, 0), (0, 0, 0)))
    assert algebraic_connectivity(A) == 0.0
    with pytest.raises(ValueError, match=r"agents \[2\] cannot reach the leader"):
        fitted_gain(A, 0, 10.0, DT, 10.0)
    assert algebraic_connectivity(np.zeros((1, 1))) == math.inf
    assert fitted_gain(np.zeros((1, 1)), 0, 10.0, DT, 3.0) == 3.0


def test_chain_needs_its_length_not_its_eigenvalue():
    """Every eigenvalue of a chain is 1, but the last of m followers lags like an Erlang of
    order m: its mean response time is m / k, and τ₁ says so."""
    m = 9
    A = adjacency("chain", m + 1, 0)
    assert time_per_gain(A, 0) == pytest.approx(m)
    k, dt = 1.0, 1e-3
    L = laplacian(A)
    e = np.ones(m + 1)
    e[0] = 0.0
    area = np.zeros(m + 1)
    for _ in range(int(60 / dt)):
        area += e * dt
        e = e - dt * k * (L @ e)
    assert area[-1] == pytest.approx(m / k, rel=2e-3)


@pytest.mark.parametrize(("graph", "n"), [("ring", 20), ("ring", 10), ("chain", 20),
                                          ("complete", 20), ("star", 50)])
def test_fitted_gain_meets_the_time_constant(graph, n):
    A = adjacency(graph, n, 0)
    k = fitted_gain(A, 0, 10.0, DT, 10.0)
    assert consensus_time_s(A, 0, k) <= 10.0 + 1e-9
    assert 1.0 / (k * algebraic_connectivity(A)) <= 10.0 + 1e-9
    lam_max = np.abs(np.linalg.eigvals(laplacian(A))).max()
    assert k * DT * lam_max <= STEP_MARGIN + 1e-12


def test_fitted_gain_for_the_issues_ring():
    """The issue's 20-agent ring: k = 0.1/s needs 500 s; the fitted gain needs 10 s."""
    A = adjacency("ring", 20, 0)
    assert consensus_time_s(A, 0, 0.1) == pytest.approx(500.0)
    k = fitted_gain(A, 0, 10.0, DT, 10.0)
    assert k == pytest.approx(5.0)


def test_fitted_gain_caps():
    A = adjacency("ring", 50, 0)
    k = fitted_gain(A, 0, 10.0, DT, 10.0)
    lam_max = np.abs(np.linalg.eigvals(laplacian(A))).max()
    assert k == pytest.approx(STEP_MARGIN / (DT * lam_max))  # the step cap binds
    assert consensus_time_s(A, 0, k) > 10.0
    # the Euler consensus at that gain contracts every mode without a sign change
    z = 1.0 - k * DT * np.linalg.eigvals(laplacian(A)[1:, 1:])
    assert np.all((z.real > 0.0) & (np.abs(z) < 1.0))
    assert fitted_gain(A, 0, 10.0, DT, 2.0) == 2.0  # max_gain binds
    assert fitted_gain(adjacency("ring", 20, 0), 0, 10.0, 0.1, 10.0) == pytest.approx(
        STEP_MARGIN / (0.1 * np.abs(np.linalg.eigvals(laplacian(adjacency("ring", 20, 0))))
                       .max()))
    with pytest.raises(ValueError, match="must be > 0"):
        fitted_gain(A, 0, 0.0, DT, 10.0)


def test_directed_graph_with_complex_spectrum_stays_convex():
    """A directed cycle among followers has complex eigenvalues; the in-degree cap keeps each
    Euler update a convex combination (no overshoot of the neighbours' references)."""
    n = 6
    A = np.zeros((n, n))
    for i in range(1, n):
        A[i, i % (n - 1) + 1] = 1.0  # 1 → 2 → … → 5 → 1
    A[1, 0] = 1.0
    A[3, 0] = 0.2
    assert np.abs(np.linalg.eigvals(laplacian(A)).imag).max() > 0.1
    k = fitted_gain(A, 0, 0.01, DT, 1e3)  # ask for far too fast: the step cap binds
    assert k * DT * A.sum(axis=1).max() <= STEP_MARGIN + 1e-12
