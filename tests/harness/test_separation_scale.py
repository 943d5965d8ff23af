"""The fleet's separation metrics in chunks of ticks (coland/analysis/separation.py) give exactly
the floats of the former all-at-once computation (copied below as the reference), on random
and on flown telemetry, whatever the chunk size, and their memory no longer grows with
ticks × pairs (the reference peaked at 542 MiB for 50 agents over 320 s at 20 Hz logging)."""

from __future__ import annotations

import json
import time
import tracemalloc

import numpy as np
import pandas as pd
import pytest
from fleet_support import fleet_scenario

import coland.analysis.metrics as metrics
import coland.analysis.separation as sep
from coland.analysis.metrics import compute_metrics
from coland.api import simulate
from coland.harness.scenario import AgentIC, Scenario


def reference_separation(
    df: pd.DataFrame, agent_ids: list[str], threshold_m: float | None
) -> tuple[float | None, list[dict]]:
    """``coland.analysis.metrics._separation`` as it was before chunking (verbatim)."""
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
    pos = np.full((ticks.size, n_agents, 3), np.nan)
    pos[tick_idx, agent_idx] = df[["x_m", "y_m", "h_m"]].to_numpy(dtype=np.float64)
    i, j = np.triu_indices(n_agents, k=1)
    delta = pos[:, i, :] - pos[:, j, :]  # (tick, pair, xyz)
    dist = np.sqrt(delta[..., 0] ** 2 + delta[..., 1] ** 2 + delta[..., 2] ** 2)
    valid = ~np.isnan(dist)
    min_sep = float(dist[valid].min()) if valid.any() else None
    if threshold_m is None:
        return min_sep, []
    below = valid & (dist < threshold_m)
    hit = below.any(axis=0)
    first_tick = below.argmax(axis=0)
    pairs = np.flatnonzero(hit)
    order = pairs[np.lexsort((pairs, first_tick[pairs]))]
    events = [
        {
            "agents": [agent_ids[i[p]], agent_ids[j[p]]],
            "time_s": float(tick_time[first_tick[p]]),
            "distance_m": float(dist[first_tick[p], p]),
        }
        for p in order
    ]
    return min_sep, events


def same(df: pd.DataFrame, ids: list[str], threshold_m: float | None) -> tuple:
    """Both results, checked equal to the last bit (repr tells 0.0 from -0.0 and 1 ulp)."""
    new = sep.separation(df, ids, threshold_m)
    ref = reference_separation(df, ids, threshold_m)
    assert repr(new) == repr(ref), (threshold_m, new, ref)
    return new


def synthetic(n: int, duration_s: float, *, hz: float = 20.0, seed: int = 0) -> pd.DataFrame:
    """n agents abreast 60 m apart descending with noise, logged at ``hz``, each ending (its
    rows stop) somewhere in the last quarter: telemetry's shape at fleet size."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration_s * hz)) / hz
    parts = []
    for a in range(n):
        end = int(rng.integers(len(t) * 3 // 4, len(t) + 1))
        tt = t[:end]
        parts.append(pd.DataFrame({
            "tick": np.arange(end) * 6, "time_s": tt, "agent": f"A{a + 1}",
            "x_m": 46.0 * tt + rng.normal(0.0, 5.0),
            "y_m": 60.0 * (a - (n - 1) / 2) + np.cumsum(rng.normal(0.0, 0.05, end)),
            "h_m": 500.0 - 2.4 * tt + rng.normal(0.0, 1.0, end)}))
    return pd.concat(parts).sort_values("tick", kind="stable").reset_index(drop=True)


def scrambled(n: int, n_ticks: int, rng: np.random.Generator) -> pd.DataFrame:
    """Random telemetry: rows missing at random, NaN coordinates, agents meeting (coincident
    points, distance 0.0), rows in random order, agent ids not in id order."""
    tick, agent = np.meshgrid(np.arange(n_ticks) * 3, np.arange(n), indexing="ij")
    keep = rng.random(tick.shape) < 0.8
    tick, agent = tick[keep], agent[keep]
    xyz = rng.normal(0.0, 30.0, (tick.size, 3)) * rng.choice([1e-3, 1.0, 1e3], (tick.size, 1))
    xyz[rng.random(xyz.shape) < 0.03] = np.nan
    meet = rng.random(tick.size) < 0.05
    xyz[meet] = 0.0
    df = pd.DataFrame({"tick": tick, "time_s": tick / 120.0,
                       "agent": [f"B{k:02d}" for k in (n - 1 - agent)],
                       "x_m": xyz[:, 0], "y_m": xyz[:, 1], "h_m": xyz[:, 2]})
    return df.sample(frac=1.0, random_state=int(rng.integers(1 << 31))).reset_index(drop=True)


@pytest.mark.parametrize("chunk", [1, 7, 64, sep.SEPARATION_CHUNK_DISTANCES])
@pytest.mark.parametrize("seed", range(6))
def test_random_telemetry_gives_the_reference_floats(monkeypatch, seed, chunk):
    """Chunk boundaries anywhere (one tick per chunk when chunk < pairs): the minimum, and every
    event's first tick and distance, are the reference's to the bit."""
    monkeypatch.setattr(sep, "SEPARATION_CHUNK_DISTANCES", chunk)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 13))
    df = scrambled(n, int(rng.integers(1, 300)), rng)
    ids = sorted(set(df["agent"]), key=list(df["agent"]).index)
    events = 0
    for threshold in (None, 0.0, 1e-3, 5.0, 40.0, 1e9):
        events += len(same(df, ids, threshold)[1])
    assert events > 0, "some threshold sees events"


def test_all_nan_and_single_agent_cases(monkeypatch):
    monkeypatch.setattr(sep, "SEPARATION_CHUNK_DISTANCES", 2)
    df = pd.DataFrame({"tick": [0, 0, 1, 2], "time_s": [0.0, 0.0, 0.1, 0.2],
                       "agent": ["A", "B", "A", "B"], "x_m": [np.nan, 0.0, 1.0, 2.0],
                       "y_m": 0.0, "h_m": 0.0})
    assert same(df, ["A", "B"], 10.0) == (None, []), "no tick with both: no distance"
    assert same(df, ["A"], 10.0) == (None, [])
    assert same(df, ["A", "B", "C"], 10.0) == (None, []), "an id without rows"


@pytest.mark.parametrize("chunk", [5, sep.SEPARATION_CHUNK_DISTANCES])
def test_flown_telemetry_gives_the_reference_floats(shipped_flights, monkeypatch, chunk):
    """Scenario 1 and 2 (agents ending at different ticks), 20 agents on a ring, three on one
    lane (every pair below 20 m): the same minimum and events, so the same metrics.json."""
    monkeypatch.setattr(sep, "SEPARATION_CHUNK_DISTANCES", chunk)
    one_lane = Scenario(name="one_lane", duration_s=40.0, agents=tuple(
        AgentIC(id=f"A{k + 1}", altitude_m=500.0 - 50.0 * k) for k in range(3)))
    flights = [shipped_flights["scenario1"], shipped_flights["scenario2"],
               simulate(fleet_scenario(20, "ring", duration_s=15.0)), simulate(one_lane)]
    n_events = []
    for f in flights:
        df, ids = f.telemetry, list(f.scenario.agent_ids)
        for threshold in (None, 20.0, 60.0, 100.0, 1e4):
            same(df, ids, threshold)
        n_events.append(len(f.metrics["fleet"]["separation_events"]))
        kw = {"separation_threshold_m": f.scenario.limits.separation_threshold_m,
              "obstacle": f.scenario.obstacle}
        new = json.dumps(compute_metrics(df, **kw))
        monkeypatch.setattr(metrics, "_separation", reference_separation)
        assert json.dumps(compute_metrics(df, **kw)) == new
        monkeypatch.undo()
        monkeypatch.setattr(sep, "SEPARATION_CHUNK_DISTANCES", chunk)
    assert n_events == [0, 0, 0, 3]


def test_memory_stays_bounded_at_fifty_agents():
    """50 agents over 320 s at 20 Hz: the reference held ticks × pairs × 3 floats (6400 × 1225 ×
    24 B = 188 MB, peak 542 MiB measured); the chunks' peak is the three (tick, agent) arrays
    (3 × 2.6 MB), a few 0.5 MiB chunks and the table's own copies: 18.5 MiB measured."""
    df = synthetic(50, 320.0)
    ids = [f"A{k + 1}" for k in range(50)]
    tracemalloc.start()
    try:
        min_sep, events = sep.separation(df, ids, 20.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 * 2**20, f"peak {peak / 2**20:.1f} MiB"
    assert 20.0 < min_sep < 60.0 and events == []


def _measure(f, df: pd.DataFrame, ids: list[str]) -> tuple[float, int, tuple]:
    """Best of three wall times [s] and the tracemalloc peak [B] of one more call."""
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = f(df, ids, 20.0)
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    try:
        f(df, ids, 20.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return min(times), peak, out


@pytest.mark.slow
def test_time_and_memory_against_the_reference():
    """The table in the README's notes: ``pytest tests/harness/test_separation_scale.py -m slow
    -s``. 320 s at 20 Hz for N = 3, 20, 50; the same result, a fraction of the memory from
    N = 20 on (ticks × pairs floats against a bounded chunk) and no slower."""
    print("\nN   ticks  reference [ms / MiB]  chunked [ms / MiB]")
    for n in (3, 20, 50):
        df = synthetic(n, 320.0)
        ids = [f"A{k + 1}" for k in range(n)]
        t_ref, m_ref, out_ref = _measure(reference_separation, df, ids)
        t_new, m_new, out_new = _measure(sep.separation, df, ids)
        assert repr(out_new) == repr(out_ref)
        print(f"{n:<3d} {df['tick'].nunique():5d}  {1e3 * t_ref:8.1f} / {m_ref / 2**20:6.1f}"
              f"      {1e3 * t_new:8.1f} / {m_new / 2**20:6.1f}")
        if n >= 20:
            assert m_new < m_ref / 4 and t_new < t_ref
