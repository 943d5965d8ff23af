"""Communication graphs of the coordination layer: who hears whom, whether every follower's
information reaches the leader, how fast consensus over the graph is, and a gain that fits it.

A graph is an n × n "hears" matrix A: a_ij > 0 means agent i hears agent j (row i is what agent
i's consensus law sums over); the leader's row is zero (the leader hears nobody). Shapes:
``complete`` (every follower hears every other agent), ``star`` (followers hear the leader),
``chain`` (each follower hears the agent before it, the leader first), ``ring`` (each follower
hears its two neighbours in a ring through the leader), ``geometric`` (a radio's range: i hears
j when their initial positions (x, lane offset, altitude) are at most ``radius_m`` apart; a
random geometric graph when the positions are drawn, e.g. by a dispersion), ``custom`` (a given
matrix).

**Which eigenvalue governs consensus** (:func:`algebraic_connectivity`). The consensus branch of
``coordination._coordinate`` integrates every follower's reference altitude as
r_i ← r_i + dt (−s + k Σ_j a_ij (r_j − r_i)), while the leader flies its own glide, deaf to
the others (its row of A is zero). With e = r_F − r_L 1 (the followers' errors to the leader)
and L = diag(A 1) − A, the rows of L summing to zero give ė = −k L_FF e − (s + ṙ_L) 1: the
followers' error decays through the *grounded* Laplacian L_FF (L without the leader's row and
column), not through the symmetrised graph's λ2. L's own spectrum is {0} ∪ spec(L_FF) (the
leader's row is zero), so the slowest mode is the smallest real part of L's non-zero
eigenvalues, exactly what is returned. It differs from the symmetric λ2 a lot: a 20-agent ring
has λ2 = 2 − 2 cos(2π/20) = 0.098 (the issue's number), but its grounded Laplacian, a path of 19
followers tied to the leader at both ends, has 2 − 2 cos(π/20) = 0.0246: four times slower
(1/(0.1 · 0.0246) = 41 s at k = 0.1/s, not 10 s). A follower cut off from the leader gives L a
second zero eigenvalue and a connectivity of 0.

**A chain is slower than its eigenvalue.** A directed chain's L_FF is triangular with a unit
diagonal: every eigenvalue is 1, but it is one Jordan block, and the last of m followers
answers a step of the leader like an Erlang of order m, mean m/k, not 1/k. So the time a graph
needs per unit gain is taken as τ₁ = max(1/Re λ_min, ‖L_FF⁻¹ 1‖_∞): the second term is the
largest follower's ∫ e_i dt / e(0) after a common step e(0) = 1 (L_FF is a non-singular
M-matrix when every follower reaches the leader, so L_FF⁻¹ ≥ 0 and the response's integral is
L_FF⁻¹ 1 / k), its mean response time. Both agree on a complete graph or a star (1); a chain of
m followers gives m, a 20-agent ring 50 against 1/λ_min = 40.6.

**The fitted gain** (:func:`fitted_gain`). Time constant τ₁/k ≤ T (:func:`consensus_time_s`),
so 1/(k Re λ_min) ≤ T as well, needs k ≥ τ₁/T. The Euler step is e ← (I − k dt L_FF) e; every
mode contracts without changing sign while 0 < k dt λ < 1 (real λ; undirected graphs have a
symmetric L_FF). We keep half of that: k dt ρ ≤ :data:`STEP_MARGIN` = 0.5, ρ = max(max |λ|,
d_max), d_max the largest in-degree Σ_j a_ij. The d_max term covers directed graphs, whose λ
can be complex: with k dt d_max ≤ 1 each follower's update is a convex combination of its own
and its neighbours' references (weight 1 − k dt d_i ≥ 0 on its own), which never overshoots,
whatever the eigenvalues. So k = min(τ₁/T, STEP_MARGIN/(dt ρ), max_gain); when a cap binds,
the time constant τ₁/k exceeds T (:func:`consensus_time_s` says by how much). The reference's
own bounds (sink/climb ±3 m/s, acceleration 1 m/s²) still saturate a large error: the linear
modes describe the last tens of metres, where the fleet's timing is decided. Numbers at
T = 10 s, dt = 1/40 s (the shipped 40 Hz controller): complete/star k = 0.1/s; a 20-agent
ring 5.0/s (τ₁ = 50; k dt ρ = 0.497, just inside the step cap); a 50-agent ring is capped at
5.0/s where it would need 31/s (τ = 62 s: no 40 Hz Euler consensus over a 50-ring is fast).

**Large gains need a braking reach.** The linear modes hold once the reference's bounds let go;
from far away a P-law closing at up to 5.4 m/s (3 m/s climb against the 2.4 m/s glide) needs
v²/(2a) = 14.6 m to stop at the 1 m/s² acceleration bound, but starts braking at v/k (2.8 m at
k = 1.9/s): it overshoots by ~12 m, and a directed chain passes the overshoot on, growing, from
agent to agent. Measured with reference feedback, still air, the fleet of
``tests/harness/fleet_support.py``, T = 10 s: 20 agents on a chain (k = 1.9) land 55 s apart
(k = 0.1: 3.8 s, k = 0.38: 0.0 s), 50 on a chain leave 29 agents in the air at 320 s, 50 on a
ring land 3.6 s apart, 50 geometric 7.3 s; rings and stars of 20 land together (0.0 s).
Limiting the consensus closing speed to its braking reach √(2 a_b |u_i| / d_i), as eq. 12's
followers already are, gives 0.0 s (chain 20 and 50), 0.24 s (ring 50) and 1.3 s (geometric
50) on a patched copy; it is the coordination layer's to add (requested with the fitted gain).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

SHAPES = ("complete", "star", "chain", "ring", "geometric", "custom")
"""Every graph :func:`adjacency` builds."""
GRAPHS = tuple(g for g in SHAPES if g != "geometric")
"""The graphs the scenario schema offers until ``coordination.radius_m`` exists (the
coordination layer then offers :data:`SHAPES`)."""

STEP_MARGIN = 0.5
"""Largest k · dt · ρ the fitted gain allows (half the no-overshoot limit 1 of the Euler step;
module note)."""


def adjacency(graph: str, n: int, leader: int, custom: Sequence[Sequence[float]] = (),
              positions: Sequence[Sequence[float]] | np.ndarray | None = None,
              radius_m: float | None = None) -> np.ndarray:
    """The n × n "hears" matrix of ``graph`` (the leader's row all zero).

    ``positions`` (n × 3: each agent's initial x, lane offset, altitude [m]) and ``radius_m``
    are needed by ``geometric`` only: i hears j (i ≠ j, i not the leader) when
    ‖p_i − p_j‖ ≤ radius_m.
    """
    if graph not in SHAPES:
        raise ValueError(f"unknown graph {graph!r} (expected one of {', '.join(SHAPES)})")
    A = np.zeros((n, n))
    if graph == "geometric":
        if positions is None or radius_m is None:
            raise ValueError("graph 'geometric' needs the agents' positions and a radius_m")
        D = distances(positions)
        if D.shape != (n, n):
            raise ValueError(f"graph 'geometric': expected {n} positions, got {len(D)}")
        A[(D <= radius_m) & ~np.eye(n, dtype=bool)] = 1.0
        A[leader] = 0.0
        return A
    order = [leader] + [i for i in range(n) if i != leader]
    for i in range(n):
        if i == leader:
            continue
        if graph == "complete":
            A[i] = [0.0 if j == i else 1.0 for j in range(n)]
        elif graph == "star":
            A[i, leader] = 1.0
        elif graph == "chain":
            A[i, order[order.index(i) - 1]] = 1.0
        elif graph == "ring":
            k = order.index(i)
            A[i, order[k - 1]] = 1.0
            A[i, order[(k + 1) % n]] = 1.0
        else:
            A[i] = [float(v) for v in custom[i]]
    return A


def distances(positions: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """The n × n matrix of Euclidean distances between the rows of ``positions`` [m]."""
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    return np.sqrt(((P[:, None, :] - P[None, :, :]) ** 2).sum(axis=2))


def geometric_errors(positions: Sequence[Sequence[float]] | np.ndarray, radius_m: float,
                     ids: Sequence[str], leader: int,
                     prefix: str = "coordination.") -> list[str]:
    """One message per follower that no agent is within ``radius_m`` of (it would hear
    nobody), naming its nearest agent and that distance; empty when every follower hears
    someone (whether they all reach the leader is :func:`cut_off`'s question)."""
    D = distances(positions)
    n = len(D)
    out = []
    for i in range(n):
        if i == leader or n < 2:
            continue
        d = np.where(np.arange(n) == i, math.inf, D[i])
        j = int(np.argmin(d))
        if d[j] > radius_m:
            out.append(f"{prefix}radius_m: {ids[i]} is out of range of every agent (nearest "
                       f"{ids[j]} at {d[j]:.1f} m > radius_m {radius_m:g} m)")
    return out


def cut_off(A: np.ndarray, leader: int) -> list[int]:
    """The agents whose information cannot reach the leader through ``A`` (i hears j, j in
    reach ⇒ i in reach), in index order; empty when the graph is connected to the leader."""
    n = len(A)
    reach = {leader}
    changed = True
    while changed:
        changed = False
        for i in range(n):
            if i not in reach and any(A[i, j] > 0 for j in reach):
                reach.add(i)
                changed = True
    return [i for i in range(n) if i not in reach]


def laplacian(A: np.ndarray) -> np.ndarray:
    """L = diag(A 1) − A of the "hears" matrix (rows sum to zero; the leader's row is zero)."""
    A = np.asarray(A, dtype=float)
    return np.diag(A.sum(axis=1)) - A


def _spectrum(A: np.ndarray) -> np.ndarray:
    """L's eigenvalues sorted by real part, the leader's zero (the smallest) dropped."""
    lam = np.linalg.eigvals(laplacian(A))
    return lam[np.argsort(lam.real, kind="stable")][1:]


def algebraic_connectivity(A: np.ndarray) -> float:
    """The rate of the slowest consensus mode per unit gain: the smallest real part of the
    non-zero eigenvalues of L = diag(A 1) − A, i.e. of the followers' grounded Laplacian with
    the leader as root (module note: why this one and not the symmetrised λ2). 0 when a
    follower cannot reach the leader; inf for a single agent (nothing to agree on)."""
    lam = _spectrum(A)
    if lam.size == 0:
        return math.inf
    return max(float(lam[0].real), 0.0) if abs(lam[0]) > 1e-9 else 0.0


def _grounded(A: np.ndarray, leader: int) -> np.ndarray:
    keep = [i for i in range(len(A)) if i != leader]
    return laplacian(A)[np.ix_(keep, keep)]


def time_per_gain(A: np.ndarray, leader: int) -> float:
    """τ₁ [s · 1/s]: the slowest consensus response's time constant at unit gain,
    max(1/Re λ_min, ‖L_FF⁻¹ 1‖_∞) (module note); inf when a follower cannot reach the leader,
    0 for a single agent."""
    A = np.asarray(A, dtype=float)
    lam = algebraic_connectivity(A)
    if lam == math.inf:
        return 0.0
    if lam <= 0.0:
        return math.inf
    mean = float(np.abs(np.linalg.solve(_grounded(A, leader), np.ones(len(A) - 1))).max())
    return max(1.0 / lam, mean)


def fitted_gain(A: np.ndarray, leader: int, time_constant_s: float, dt_s: float,
                max_gain: float) -> float:
    """The consensus gain k [1/s] whose slowest response has time constant τ₁/k ≤
    ``time_constant_s`` (so 1/(k λ_min) ≤ it too), capped so that the Euler step of ``dt_s``
    keeps k dt ρ ≤ :data:`STEP_MARGIN`, and by ``max_gain`` (module note: the derivation).

    Raises:
        ValueError: a follower cannot reach the leader, or a non-positive time constant/step.
    """
    A = np.array(A, dtype=float)
    if not time_constant_s > 0.0 or not dt_s > 0.0:
        raise ValueError(f"time constant and step must be > 0 (got {time_constant_s}, {dt_s})")
    A[leader] = 0.0  # the leader hears nobody (its row is ignored, as in the coordinator)
    tau1 = time_per_gain(A, leader)
    if tau1 == 0.0:
        return float(max_gain)
    if tau1 == math.inf:
        raise ValueError(f"agents {cut_off(A, leader)} cannot reach the leader: no consensus "
                         "gain fits a graph that is not connected to it")
    rho = max(float(np.abs(_spectrum(A)).max()), float(A.sum(axis=1).max()))
    return float(min(tau1 / time_constant_s, STEP_MARGIN / (dt_s * rho), max_gain))


def consensus_time_s(A: np.ndarray, leader: int, k_ps: float) -> float:
    """Time constant [s] of the slowest consensus response at gain ``k_ps``: τ₁/k."""
    tau1 = time_per_gain(A, leader)
    return 0.0 if tau1 == 0.0 else (math.inf if k_ps <= 0.0 else tau1 / k_ps)
