"""Landing metrics computed from a telemetry table — the one place where they are defined.

:func:`compute_metrics` reads nothing but the table (see :mod:`coland.harness.telemetry` for
the columns), so a live run and a replay of its CSV give identical metrics. Every value is a
plain JSON type: floats are Python ``float``; a value that does not exist, or is NaN or
infinite, is ``None``.

"Last row" of an agent means its last row in table order (telemetry is appended in tick order);
it holds the agent's termination reason in ``status``. An agent has *landed* when that status
is ``"landed"``.

Per agent (``result["agents"][agent_id]``, agents in order of first appearance):

* ``touchdown_time_s`` [s]: ``time_s`` of the last row if landed, else ``None``.
* ``touchdown_x_m`` [m]: ``x_m`` of the last row if landed, else ``None``.
* ``touchdown_sink_rate_mps`` [m/s]: ``-hdot_mps`` of the last row if landed (positive
  descending), else ``None``.
* ``J1`` [deg²·s]: ``J1_cum`` of the last row, ∫(δe − δe_trim)² dt over the run.
* ``J2`` [deg²·s]: ``J2_cum`` of the last row, ∫(δT − δT_trim)² dt over the run.
* ``max_abs_elevator_deg`` [deg]: max |``elevator_deg``| over the agent's rows.
* ``max_abs_tvc_deg`` [deg]: max |``tvc_deg``| over the agent's rows.
* ``max_load_factor_g`` / ``min_load_factor_g`` [g]: max / min of ``nz_g`` over its airborne
  rows (status ``flying``): the final contact row is left out, its ``nz_g`` is the gear's impact
  spike, not the flight's load factor (None when the agent has no airborne row).
* ``termination`` [-]: ``status`` of the last row.
* ``duration_s`` [s]: ``time_s`` of the last row.

NaN samples are skipped by the max/min statistics; a statistic with no valid sample is ``None``.

Fleet (``result["fleet"]``):

* ``touchdown_spread_s`` [s]: max − min ``touchdown_time_s`` over agents; ``None`` unless there
  is at least one agent and every agent landed.
* ``min_separation_m`` [m]: minimum, over ticks and over pairs of agents that both have a row at
  that tick, of the 3-D distance sqrt(Δx_m² + Δy_m² + Δh_m²); ``None`` with fewer than two
  agents or no such tick.
* ``landed_all`` [bool]: at least one agent and every agent landed.
* ``J1_total`` / ``J2_total`` [deg²·s]: sum of the agents' ``J1`` / ``J2`` (``None`` if any is
  ``None``; 0.0 for an empty table).
* ``separation_events``: for each pair whose distance is ever below ``separation_threshold_m``,
  one entry ``{"agents": [a, b], "time_s": t, "distance_m": d}`` for the first tick at which it
  is below (a before b in first-appearance order), sorted by time then pair; ``[]`` when no
  threshold is given.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

LANDED = "landed"
"""Termination status of an agent that touched down normally."""

REQUIRED_COLUMNS: tuple[str, ...] = (
    "tick",
    "time_s",
    "agent",
    "x_m",
    "y_m",
    "h_m",
    "hdot_mps",
    "nz_g",
    "elevator_deg",
    "tvc_deg",
    "J1_cum",
    "J2_cum",
    "status",
)
"""Telemetry columns that :func:`compute_metrics` reads."""


def compute_metrics(df: pd.DataFrame, *, separation_threshold_m: float | None = None) -> dict:
    """Compute per-agent and fleet landing metrics from a telemetry table.

    Definitions and units are in the module docstring.

    Args:
        df: Telemetry table (at least :data:`REQUIRED_COLUMNS`), one row per agent and tick.
        separation_threshold_m: Distance below which a pair's first approach is reported in
            ``separation_events`` [m]; ``None`` reports none.

    Returns:
        ``{"agents": {agent_id: {...}}, "fleet": {...}}`` of plain JSON-serialisable types.

    Raises:
        ValueError: If columns are missing, an agent has two rows at one tick, rows of one tick
            disagree on ``time_s``, or the threshold is not a positive finite number.
    """
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"telemetry table lacks columns needed for metrics: {missing}")
    if separation_threshold_m is not None and not (
        math.isfinite(separation_threshold_m) and separation_threshold_m > 0
    ):
        raise ValueError(
            f"separation_threshold_m must be a positive finite distance [m], "
            f"got {separation_threshold_m!r}"
        )
    df = df.reset_index(drop=True)  # positional alignment below, whatever the caller's index
    agent_ids = [str(a) for a in pd.unique(df["agent"].astype(str))]
    agents = _agent_metrics(df, agent_ids)
    fleet = _fleet_metrics(df, agent_ids, agents, separation_threshold_m)
    return {"agents": agents, "fleet": fleet}


def _agent_metrics(df: pd.DataFrame, agent_ids: list[str]) -> dict[str, dict]:
    """Per-agent metrics, keyed by agent id in first-appearance order."""
    key = df["agent"].astype(str)
    is_last = ~key.duplicated(keep="last").to_numpy()
    last = df[is_last].set_index(key[is_last].to_numpy())
    max_elev = df["elevator_deg"].abs().groupby(key, sort=False).max()
    max_tvc = df["tvc_deg"].abs().groupby(key, sort=False).max()
    airborne = df["status"].astype(str) == "flying"  # the contact row's nz is the gear impact
    nz_air = df["nz_g"].where(airborne)
    nz_max = nz_air.groupby(key, sort=False).max()
    nz_min = nz_air.groupby(key, sort=False).min()
    out: dict[str, dict] = {}
    for agent in agent_ids:
        row = last.loc[agent]
        landed = row["status"] == LANDED
        out[agent] = {
            "touchdown_time_s": _num(row["time_s"]) if landed else None,
            "touchdown_x_m": _num(row["x_m"]) if landed else None,
            "touchdown_sink_rate_mps": _num(-row["hdot_mps"]) if landed else None,
            "J1": _num(row["J1_cum"]),
            "J2": _num(row["J2_cum"]),
            "max_abs_elevator_deg": _num(max_elev[agent]),
            "max_abs_tvc_deg": _num(max_tvc[agent]),
            "max_load_factor_g": _num(nz_max[agent]),
            "min_load_factor_g": _num(nz_min[agent]),
            "termination": str(row["status"]),
            "duration_s": _num(row["time_s"]),
        }
    return out


def _fleet_metrics(
    df: pd.DataFrame,
    agent_ids: list[str],
    agents: dict[str, dict],
    threshold_m: float | None,
) -> dict:
    """Fleet metrics from the table and the per-agent results."""
    landed_all = bool(agent_ids) and all(a["termination"] == LANDED for a in agents.values())
    spread = None
    if landed_all:
        times = [a["touchdown_time_s"] for a in agents.values()]
        if all(t is not None for t in times):
            spread = float(max(times) - min(times))
    min_sep, events = _separation(df, agent_ids, threshold_m)
    return {
        "touchdown_spread_s": spread,
        "min_separation_m": min_sep,
        "landed_all": landed_all,
        "J1_total": _total(a["J1"] for a in agents.values()),
        "J2_total": _total(a["J2"] for a in agents.values()),
        "separation_events": events,
    }


def _separation(
    df: pd.DataFrame, agent_ids: list[str], threshold_m: float | None
) -> tuple[float | None, list[dict]]:
    """Minimum pairwise 3-D distance and first-below-threshold events, vectorised over ticks.

    Positions are scattered into a (tick, agent, xyz) array with NaN where an agent has no row,
    so every pair's distance series is one array operation; NaN distances are ignored.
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


def _num(value: object) -> float | None:
    """A finite number as Python float; NaN, ±inf or missing as None (JSON has neither)."""
    if value is None or pd.isna(value):
        return None
    out = float(value)
    return out if math.isfinite(out) else None


def _total(values: object) -> float | None:
    """Sum of floats; None if any term is None."""
    terms = list(values)
    if any(v is None for v in terms):
        return None
    return float(sum(terms))
