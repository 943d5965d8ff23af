"""Communication graphs of the coordination layer: who hears whom, and whether every follower's
information reaches the leader.

A graph is an n × n "hears" matrix A: a_ij > 0 means agent i hears agent j (row i is what agent
i's consensus law sums over); the leader's row is zero (the leader hears nobody). Shapes:
``complete`` (every follower hears every other agent), ``star`` (followers hear the leader),
``chain`` (each follower hears the agent before it, the leader first), ``ring`` (each follower
hears its two neighbours in a ring through the leader), ``custom`` (a given matrix).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

GRAPHS = ("complete", "star", "chain", "ring", "custom")


def adjacency(graph: str, n: int, leader: int,
              custom: Sequence[Sequence[float]] = ()) -> np.ndarray:
    """The n × n "hears" matrix of ``graph`` (the leader's row all zero)."""
    if graph not in GRAPHS:
        raise ValueError(f"unknown graph {graph!r} (expected one of {', '.join(GRAPHS)})")
    A = np.zeros((n, n))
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
