"""The fleet's separation metrics (``min_separation_m`` and ``separation_events``, defined in
:mod:`coland.analysis.metrics`), computed in chunks of ticks so memory stays bounded.

Design: positions are scattered into per-axis (tick, agent) arrays (NaN where an agent has no
row) and every pair's distance sqrt(dx² + dy² + dz²) is evaluated by numpy, in that order, over
a chunk of ticks at a time. The floats are therefore exactly those of the former all-at-once
version (which held ticks × pairs × 3 floats, 542 MiB peak for 50 agents over 320 s at 20 Hz
logging; now 18.5 MiB, 6× faster). A k-d tree per tick (scipy's cKDTree) was measured slower:
163 ms against 3.4 ms at N = 3 and 334 ms against 105 ms at N = 50 for 320 s (a Python call per
tick), and it computes its distances in its own order. The chunk size was measured too:
2^14 … 2^18 distances per chunk are within 20 % at N = 50, 2^12 and 2^20 are slower.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

SEPARATION_CHUNK_DISTANCES = 1 << 16
"""Pair distances computed at once by :func:`separation` (ticks per chunk × pairs): five
float64 arrays of this many elements (0.5 MiB each) live at a time, whatever the fleet or the
flight's length; the chunk fits the L2 cache, which is also what makes it fastest."""


def separation(
    df: pd.DataFrame, agent_ids: list[str], threshold_m: float | None
) -> tuple[float | None, list[dict]]:
    """Minimum pairwise 3-D distance and first-below-threshold events, in chunks of ticks.

    Positions are scattered into per-axis (tick, agent) arrays with NaN where an agent has no
    row; every pair's distance is sqrt(dx² + dy² + dz²) evaluated by numpy in that order over a
    chunk of :data:`SEPARATION_CHUNK_DISTANCES` // pairs ticks (at least one), so memory stays
    bounded and every distance is the same float as when all ticks were done at once. NaN
    distances are ignored; a pair's event is its first tick below the threshold, over the
    chunks in tick order.
    """
    n_agents = len(agent_ids)
    if n_agents < 2:
        return None, []
    if df.duplicated(["tick", "agent"]).any():
        first = df.loc[df.duplicated(["tick", "agent"]), ["tick", "agent"]].iloc[0]
        raise ValueError(
            f"agent {first['agent']!r} has more than one row at tick {int(first['tick'])}"
        )
    ticks, tick_idx = np.unique(df["tick"].to_numpy(), return_inverse=True)
    agent_idx = pd.Categorical(df["agent"].astype(str), categories=agent_ids).codes
    time_s = df["time_s"].to_numpy(dtype=np.float64)
    tick_time = np.full(ticks.size, np.nan)
    tick_time[tick_idx] = time_s
    if not np.array_equal(tick_time[tick_idx], time_s, equal_nan=True):
        raise ValueError("rows of the same tick disagree on time_s")
    axes = []
    for column in ("x_m", "y_m", "h_m"):
        a = np.full((ticks.size, n_agents), np.nan)
        a[tick_idx, agent_idx] = df[column].to_numpy(dtype=np.float64)
        axes.append(a)
    i, j = np.triu_indices(n_agents, k=1)
    n_pairs = i.size
    min_sep = math.inf
    first_tick = np.full(n_pairs, -1, dtype=np.int64)
    first_dist = np.full(n_pairs, np.nan)
    step = max(1, SEPARATION_CHUNK_DISTANCES // n_pairs)
    for t0 in range(0, ticks.size, step):
        dist = _pair_distances([a[t0:t0 + step] for a in axes], i, j)
        chunk_min = np.fmin.reduce(dist, axis=None)  # NaN only if every distance is NaN
        if chunk_min < min_sep:
            min_sep = float(chunk_min)
        if threshold_m is None:
            continue
        below = dist < threshold_m  # False for NaN
        new = (first_tick < 0) & below.any(axis=0)
        if new.any():
            at = below[:, new].argmax(axis=0)
            first_tick[new] = t0 + at
            first_dist[new] = dist[at, np.flatnonzero(new)]
    min_out = None if math.isinf(min_sep) else min_sep
    if threshold_m is None:
        return min_out, []
    pairs = np.flatnonzero(first_tick >= 0)
    order = pairs[np.lexsort((pairs, first_tick[pairs]))]
    events = [
        {
            "agents": [agent_ids[i[p]], agent_ids[j[p]]],
            "time_s": float(tick_time[first_tick[p]]),
            "distance_m": float(first_dist[p]),
        }
        for p in order
    ]
    return min_out, events


def _pair_distances(axes: list[np.ndarray], i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(tick, pair) distances sqrt(dx² + dy² + dz²) between agents i[p] and j[p] (NaN where
    either has no row), summed in that order so each float is the unchunked one."""
    total = None
    for a in axes:
        d = a[:, i]
        np.subtract(d, a[:, j], out=d)
        np.multiply(d, d, out=d)
        if total is None:
            total = d
        else:
            np.add(total, d, out=total)
    assert total is not None
    return np.sqrt(total, out=total)
