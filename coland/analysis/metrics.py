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
* ``touchdown_y_m`` [m]: ``y_m`` of the last row if landed (cross-track, the lane offset
  included), else ``None``.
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
* ``max_alpha_dev_deg`` [deg]: max |``alpha_deg`` − ``alpha_trim_deg``| over airborne rows (the
  X_α bound of the paper's Table 2; the trim α is that of the agent's current height).
* ``overshoot_pct`` [%], ``rise_time_s`` [s], ``steady_state_error`` [-]: the agent's altitude
  response to its consensus target (Table 2's PO, TR, SSE). Over the agent's airborne rows with
  a finite error e(t) = ``h_m`` − ``h_cons_m``, t0 the first of them (the agent's first row when
  coordination flies from the start), the normalised response is y(t) = e(t)/e(t0): 1 at t0,
  0 on the target, negative past it.

  - ``overshoot_pct`` = 100·max(0, max(−y)): how far the agent goes past its target, in % of the
    initial gap.
  - ``rise_time_s`` = t10 − t90, t_c the first time y ≤ c, linearly interpolated between the
    two rows that bracket the crossing; ``None`` if y never reaches 0.1.
  - ``steady_state_error`` = mean |y| over the rows of the last 20 % of the window [t0, t_end],
    t_end = min(first touchdown time of any agent, the agent's last airborne time). A mean over
    a window (rows are logged at a fixed rate, so it is the time average) rather than the last
    sample, so one noisy row cannot decide it; a window proportional to the flight, so it reads
    the settled part whatever the run's length; ending at the first touchdown, after which an
    agent on the ground has left the formation and the targets r_L + d_i no longer describe a
    flight to agree on. Dimensionless: Table 2's SSE ≤ 0.02 is 2 % of the initial gap.

  All three are ``None`` when ``h_cons_m`` is NaN on every airborne row (no coordination) or
  |e(t0)| < 1 m: a response normalised by a gap that is nearly zero is meaningless. That is the
  leader's case: its target is its own reference, which starts at its own height, so it has no
  step to respond to (its tracking shows in the fleet's ``consensus_error_rms_m``).
* ``min_obstacle_clearance_m`` [m]: min of ``h_m`` − ``top_m`` along the agent's track over the
  wall, |x − ``obstacle.x_m``| ≤ ``length_m``/2. The track is all the agent's rows (the last
  included: a strike ends the flight inside the wall) joined by straight lines in (``x_m``,
  ``h_m``), so the minimum is taken over the rows inside the wall and over the heights
  interpolated where the track crosses either end of the wall. This is exact for a straight
  segment (rows inside alone would miss up to one row spacing of descent at the far end) and is
  defined even when no row falls inside. ``None`` without an obstacle or when the agent never
  reached the wall.

* ``tvc_moment_share`` [-], ``J1_moment``, ``J2_moment`` [N²·m²·s]: the nozzle's share of the
  incremental pitching moment, ∫|ΔM_T| / (∫|ΔM_T| + ∫|ΔM_e|), and ∫ΔM_e² dt, ∫ΔM_T² dt, from
  ``elevator_deg``, ``elevator_trim_deg``, ``tvc_deg``, ``thrust_n``, ``speed_mps`` and ``h_m``
  (exact definitions: :mod:`coland.analysis.moments`); the fleet's ``tvc_moment_share``,
  ``J1_moment_total``, ``J2_moment_total`` from the sums over agents.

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
* ``consensus_error_rms_m`` [m]: RMS of ``h_m`` − ``h_cons_m`` over all agents' airborne rows
  (finite values, leader included) with ``time_s`` in the second half of [first ``time_s`` of
  the table, t_end], t_end the first touchdown time of any agent (the last airborne time if none
  landed); ``None`` when no such row has a finite error (no coordination).
* ``min_obstacle_clearance_m`` [m]: min of the agents' ``min_obstacle_clearance_m`` over agents
  that reached the wall; ``None`` without an obstacle or if none reached it.
* ``verdict``: ``{"passed": bool, "failures": [...]}``, whether the fleet landed safely
  (:mod:`coland.analysis.verdict` defines it).
* ``obstacle_cleared_all`` [bool]: every agent that reached the wall passed it with clearance
  ≥ ``clearance_margin_m`` (an agent that stopped short of it neither cleared nor struck it; a
  strike ends the flight inside the wall, so it is counted); ``None`` when the fleet
  ``min_obstacle_clearance_m`` is ``None``.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import pandas as pd

from coland.analysis.metric_types import Metrics
from coland.analysis.moments import moment_metrics
from coland.analysis.separation import separation as _separation
from coland.analysis.verdict import verdict

LANDED = "landed"
"""Termination status of an agent that touched down normally."""

REQUIRED_COLUMNS: tuple[str, ...] = (
    "tick",
    "time_s",
    "agent",
    "x_m",
    "y_m",
    "h_m",
    "alpha_deg",
    "alpha_trim_deg",
    "hdot_mps",
    "nz_g",
    "elevator_deg",
    "tvc_deg",
    "J1_cum",
    "J2_cum",
    "h_cons_m",
    "status",
)
"""Telemetry columns that :func:`compute_metrics` reads."""

MIN_RESPONSE_GAP_M = 1.0
"""Initial consensus gap |e(t0)| below which the step-response metrics are undefined [m]."""

SSE_WINDOW_FRACTION = 0.2
"""Final fraction of the pre-touchdown airborne time over which the SSE is averaged [-]."""


class ObstacleLike(Protocol):
    """What :func:`compute_metrics` reads of an obstacle (e.g. ``scenario.Obstacle``)."""

    x_m: float
    top_m: float
    length_m: float
    clearance_margin_m: float


def compute_metrics(
    df: pd.DataFrame,
    *,
    separation_threshold_m: float | None = None,
    obstacle: ObstacleLike | None = None,
) -> Metrics:
    """Compute per-agent and fleet landing metrics from a telemetry table.

    Definitions and units are in the module docstring.

    Args:
        df: Telemetry table (at least :data:`REQUIRED_COLUMNS`), one row per agent and tick.
        separation_threshold_m: Distance below which a pair's first approach is reported in
            ``separation_events`` [m]; ``None`` reports none.
        obstacle: The ground obstacle the agents fly over (``x_m``, ``top_m``, ``length_m``,
            ``clearance_margin_m``, all in m); ``None`` leaves the clearance metrics ``None``.

    Returns:
        ``{"agents": {agent_id: {...}}, "fleet": {...}}`` of plain JSON-serialisable types.

    Raises:
        ValueError: If columns are missing, an agent has two rows at one tick, rows of one tick
            disagree on ``time_s``, the threshold is not a positive finite number, or an
            obstacle field is missing or not finite (``length_m`` negative).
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
    if obstacle is not None:
        _check_obstacle(obstacle)
    df = df.reset_index(drop=True)  # positional alignment below, whatever the caller's index
    agent_ids = [str(a) for a in pd.unique(df["agent"].astype(str))]
    agents = _agent_metrics(df, agent_ids)
    fleet = _fleet_metrics(df, agent_ids, agents, separation_threshold_m)
    fleet.update(_response_and_clearance(df, agent_ids, agents, obstacle))
    per_agent, fleet_moments = moment_metrics(df, agent_ids)
    for agent in agent_ids:
        agents[agent].update(per_agent[agent])
    fleet.update(fleet_moments)
    fleet["verdict"] = verdict(agents, fleet, None if obstacle is None
                               else float(obstacle.clearance_margin_m))
    return {"agents": agents, "fleet": fleet}  # type: ignore[return-value, typeddict-item]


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
            "touchdown_y_m": _num(row["y_m"]) if landed else None,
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


def _response_and_clearance(
    df: pd.DataFrame,
    agent_ids: list[str],
    agents: dict[str, dict],
    obstacle: ObstacleLike | None,
) -> dict:
    """Add α deviation, consensus response and clearance to ``agents``; return the fleet's."""
    key = df["agent"].astype(str)
    airborne = (df["status"].astype(str) == "flying").to_numpy()
    alpha_dev = (df["alpha_deg"] - df["alpha_trim_deg"]).abs().where(airborne)
    max_alpha_dev = alpha_dev.groupby(key, sort=False).max()
    t_land = _first_touchdown(agents)
    time_s = df["time_s"].to_numpy(dtype=np.float64)
    err = (df["h_m"] - df["h_cons_m"]).to_numpy(dtype=np.float64)
    x_m, h_m = df["x_m"].to_numpy(dtype=np.float64), df["h_m"].to_numpy(dtype=np.float64)
    rows = key.groupby(key, sort=False).indices  # positions of each agent's rows, in table order
    for agent in agent_ids:
        r = rows[agent]
        air = r[airborne[r]]
        overshoot, rise, sse = _response(time_s[air], err[air], t_land)
        agents[agent].update(
            max_alpha_dev_deg=_num(max_alpha_dev[agent]),
            overshoot_pct=overshoot,
            rise_time_s=rise,
            steady_state_error=sse,
            min_obstacle_clearance_m=(
                None if obstacle is None else _clearance(x_m[r], h_m[r], obstacle)
            ),
        )
    reached = [a["min_obstacle_clearance_m"] for a in agents.values()]
    reached = [c for c in reached if c is not None]
    min_clear = min(reached) if reached else None
    return {
        "consensus_error_rms_m": _consensus_rms(time_s, err, airborne, t_land),
        "min_obstacle_clearance_m": min_clear,
        "obstacle_cleared_all": (
            None if min_clear is None else bool(min_clear >= obstacle.clearance_margin_m)
        ),
    }


def _first_touchdown(agents: dict[str, dict]) -> float | None:
    """Earliest touchdown time over agents [s]; None if no agent landed."""
    times = [a["touchdown_time_s"] for a in agents.values() if a["touchdown_time_s"] is not None]
    return min(times) if times else None


def _response(
    t: np.ndarray, e: np.ndarray, t_land: float | None
) -> tuple[float | None, float | None, float | None]:
    """Overshoot [%], rise time [s] and SSE [-] of y = e/e(t0) over one agent's airborne rows."""
    ok = np.isfinite(t) & np.isfinite(e)
    t, e = t[ok], e[ok]
    if e.size == 0 or abs(e[0]) < MIN_RESPONSE_GAP_M:
        return None, None, None
    y = e / e[0]
    overshoot = 100.0 * max(0.0, float(np.max(-y)))
    t10 = _first_crossing(t, y, 0.1)
    rise = None if t10 is None else t10 - _first_crossing(t, y, 0.9)
    t_end = t[-1] if t_land is None else min(t_land, t[-1])
    window = (t >= t_end - SSE_WINDOW_FRACTION * (t_end - t[0])) & (t <= t_end)
    sse = float(np.mean(np.abs(y[window]))) if window.any() else None
    return overshoot, _num(rise), sse


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """First time y ≤ level, linearly interpolated from the previous row; None if never."""
    below = y <= level
    if not below.any():
        return None
    k = int(below.argmax())
    if k == 0:
        return float(t[0])
    frac = (y[k - 1] - level) / (y[k - 1] - y[k])  # y[k-1] > level >= y[k]
    return float(t[k - 1] + frac * (t[k] - t[k - 1]))


def _consensus_rms(
    t: np.ndarray, e: np.ndarray, airborne: np.ndarray, t_land: float | None
) -> float | None:
    """RMS consensus error over airborne rows in the second half of the pre-touchdown time."""
    ok = airborne & np.isfinite(e) & np.isfinite(t)
    if not ok.any():
        return None
    t_start = float(np.nanmin(t))
    t_end = float(t[ok].max()) if t_land is None else t_land
    window = ok & (t >= t_start + 0.5 * (t_end - t_start)) & (t <= t_end)
    return _num(np.sqrt(np.mean(e[window] ** 2))) if window.any() else None


def _clearance(x: np.ndarray, h: np.ndarray, obstacle: ObstacleLike) -> float | None:
    """Min height above the wall's top along one agent's piecewise-linear track over the wall."""
    lo = obstacle.x_m - 0.5 * obstacle.length_m
    hi = obstacle.x_m + 0.5 * obstacle.length_m
    heights = [h[(x >= lo) & (x <= hi)]]
    x0, x1, h0, h1 = x[:-1], x[1:], h[:-1], h[1:]
    for edge in (lo, hi):
        cross = (x0 - edge) * (x1 - edge) < 0  # strictly across; a row on the edge is inside
        frac = (edge - x0[cross]) / (x1[cross] - x0[cross])
        heights.append(h0[cross] + frac * (h1[cross] - h0[cross]))
    gap = np.concatenate(heights) - obstacle.top_m
    gap = gap[np.isfinite(gap)]
    return float(gap.min()) if gap.size else None


def _check_obstacle(obstacle: object) -> None:
    """Raise ValueError unless the obstacle has finite x_m, top_m, length_m ≥ 0, margin."""
    for name in ("x_m", "top_m", "length_m", "clearance_margin_m"):
        value = getattr(obstacle, name, None)
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise ValueError(f"obstacle.{name} must be a finite number [m], got {value!r}")
    if obstacle.length_m < 0:
        raise ValueError(f"obstacle.length_m must be >= 0 [m], got {obstacle.length_m!r}")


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
