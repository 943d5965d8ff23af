"""The paper's Table 2 as pymoo inequality constraints: one documented table, one G column a row.

Each row of :data:`ROWS` is one constraint of eq. (10). Its *raw value* is a non-negative
quantity in the row's unit, taken as the **maximum over every agent and every scenario** of the
evaluation; its G column is the raw value normalised by the row's limit::

    G = value / limit − 1        (G ≤ 0 ⇔ feasible; G = 1 means "twice the limit")

so the columns are dimensionless and of comparable size, and pymoo's constraint violation
(Σ max(0, G)) weighs every row alike.

State deviations "around the equilibrium point" (the paper's x_i) are deviations from the
agent's reference and its trim along the descent, i.e. from where the controller is asked to
be, over the agent's **airborne rows** (telemetry ``status == "flying"``; the final contact row
is left out: its load factor is the gear's impact). No initial transient is skipped: every agent
starts at its trim point on the reference, so any deviation is the controller's doing.
With γ_ref = asin(ḣ_ref / V) (the flight-path angle that flies the reference's vertical speed)
and θ_ref = α_trim + γ_ref (the equilibrium attitude on it):

=============  =================================  ======  =====  ==============================
row            raw value                          unit    limit  source column(s)
=============  =================================  ======  =====  ==============================
theta_dev      max |θ − θ_ref|                    rad     0.5    theta_deg, alpha_trim_deg,
                                                                 hdot_ref_mps, speed_mps
gamma_dev      max |γ − γ_ref|                    rad     0.5    gamma_deg, hdot_ref_mps,
                                                                 speed_mps
nz_dev         max |n_z − 1|                      g       1.0    nz_g
q_dev          max |q|                            rad/s   0.5    q_degps
hdot_dev       max |ḣ − ḣ_ref| in regulation      m/s     0.5    hdot_mps, hdot_ref_mps
h_dev          max |h − h_ref| in regulation      m       0.5    h_m, h_ref_m
alpha_dev      max |α − α_trim|                   deg     5.0    alpha_deg, alpha_trim_deg
elevator_dev   max |δe − δe_trim|                 deg     20.0   elevator_deg, elevator_trim_deg
tvc_dev        max |δT − δT_trim| (δT_trim = 0)   deg     20.0   tvc_deg
overshoot      overshoot_pct (metrics)            %       10.0   h_m, h_cons_m
sse            steady_state_error (metrics)       \\-      0.02   h_m, h_cons_m
rise_time      rise_time_s (metrics)              s       30.0   h_m, h_cons_m
=============  =================================  ======  =====  ==============================

**The tracking rows X_ḣ and X_h are judged in regulation.** Their deviations are taken only
over the rows on which the agent's reference has been steady (|ḧ_ref| ≤
:data:`STEADY_REF_ACCEL_MPS2`) for at least :data:`SETTLE_S` seconds
(:func:`regulation_rows`), i.e. "around the equilibrium point" in the paper's words; the
transients the coordination layer commands (the consensus join, the obstacle climb, the flare)
are judged by the step-response rows PO, SSE, TR instead. Read over the whole flight these two
rows are infeasible for *any* controller of this structure: a reference that changes its climb
rate at 1 m/s² is followed with the aircraft's path lag (τ ≈ 0.9 s), i.e. ḣ lags by ≈ τ·ḧ_ref ≈
0.9 m/s and h by ≈ τ·ḧ_ref / k_h ≈ 3 m, while the consensus steps of scenario1 (50 and 100 m)
cannot rise inside TR = 30 s without such accelerations. An agent whose reference is never
steady is judged over all its airborne rows.

Units of θ, γ and q: Table 2 prints "[−0.5, 0.5]" without a unit for X_θ, X_γ and X_q, while it
writes "deg" for α and the actuators and "m" for h and ḣ. We read the unmarked ones in the SI
units of the equations of motion, **rad and rad/s**: θ − θ_ref ≈ (α − α_trim) + (γ − γ_ref), so
a 0.5° bound on θ next to a 5° bound on α would be contradictory. ḣ's "m" is read as m/s.
The actuator rows bound the *deviation from trim* ("the maximum deviation of the angles of the
elevator and thrust vector", section 2.3), the same Δδ that J1 and J2 integrate.

The step-response rows (PO, SSE, TR) are the metrics of :mod:`coland.analysis.metrics`: each
follower's altitude response to its consensus target. They apply only to agents that have a
step to respond to (the metric's ``overshoot_pct`` is not None); the leader has none. A rise
time that does not exist although there is a step (the response never came within 10 % of the
target) violates its row with G = :data:`G_FAIL`. A row that applies to no agent has G = −1
(raw value NaN).

A **failed flight** — an agent that did not land (crash of any kind, divergence, time limit) or
a NaN anywhere in a row's inputs — makes the evaluation infeasible whatever the rows say: every
G column becomes G_FAIL + max(0, G_row) (G_row = 0 where it cannot be computed), so failures
are always worse than any flown solution, yet still ranked by how badly they flew. The reason
names the agents and their termination.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from coland.analysis.metrics import LANDED

G_FAIL = 1000.0
"""G of every column of a failed evaluation (added to the row's own positive violation)."""


@dataclass(frozen=True)
class Row:
    """One constraint of Table 2: name, symbol, unit, limit and how its raw value is read."""

    name: str
    symbol: str
    unit: str
    limit: float
    doc: str


ROWS: tuple[Row, ...] = (
    Row("theta_dev", "X_θ", "rad", 0.5, "max |θ − (α_trim + γ_ref)| over airborne rows"),
    Row("gamma_dev", "X_γ", "rad", 0.5, "max |γ − γ_ref|, γ_ref = asin(ḣ_ref / V)"),
    Row("nz_dev", "X_nz", "g", 1.0, "max |n_z − 1| over airborne rows"),
    Row("q_dev", "X_q", "rad/s", 0.5, "max |q| over airborne rows"),
    Row("hdot_dev", "X_ḣ", "m/s", 0.5, "max |ḣ − ḣ_ref| over airborne rows in regulation"),
    Row("h_dev", "X_h", "m", 0.5, "max |h − h_ref| over airborne rows in regulation"),
    Row("alpha_dev", "X_α", "deg", 5.0, "max |α − α_trim| over airborne rows"),
    Row("elevator_dev", "δ_ELE", "deg", 20.0, "max |δe − δe_trim| over airborne rows"),
    Row("tvc_dev", "δ_TB", "deg", 20.0, "max |δT| over airborne rows (TVC trim is 0)"),
    Row("overshoot", "PO", "%", 10.0, "overshoot_pct of the consensus step response"),
    Row("sse", "SSE", "-", 0.02, "steady_state_error of the consensus step response"),
    Row("rise_time", "TR", "s", 30.0, "rise_time_s (t10 − t90) of the consensus step response"),
)
"""Table 2 in G-column order (the module docstring is its readable form)."""

NAMES: tuple[str, ...] = tuple(r.name for r in ROWS)
LIMITS: np.ndarray = np.array([r.limit for r in ROWS])
N_CONSTR = len(ROWS)

_DEG = math.pi / 180.0
_STATE_ROWS = NAMES[:9]
_TRACKING_ROWS = ("hdot_dev", "h_dev")

STEADY_REF_ACCEL_MPS2 = 0.05
"""|ḧ_ref| at or below which an agent's reference counts as steady [m/s²] (5 % of the
shipped scenarios' reference acceleration bound, 1 m/s²)."""

SETTLE_S = 10.0
"""How long the reference must have been steady before a row is in regulation [s]: three
time constants of the altitude loop (1/k_h = 3.3 s with the shipped k_h = 0.3 /s)."""
_RESPONSE_KEYS = {"overshoot": "overshoot_pct", "sse": "steady_state_error",
                  "rise_time": "rise_time_s"}


@dataclass(frozen=True)
class Assessment:
    """The constraint side of one evaluation.

    Attributes:
        raw: Raw value per row name, in the row's unit (NaN where it does not apply).
        G: The G columns (len :data:`N_CONSTR`), G ≤ 0 feasible.
        failure: Why the flight failed ("" when it did not); non-empty ⇒ infeasible.
    """

    raw: dict[str, float]
    G: np.ndarray
    failure: str

    @property
    def feasible(self) -> bool:
        """Every G ≤ 0 and no failure."""
        return not self.failure and bool(np.all(self.G <= 0.0))

    @property
    def reason(self) -> str:
        """The failure, else the violated rows (``"violated: h_dev, rise_time"``), else ""."""
        if self.failure:
            return self.failure
        bad = [n for n, g in zip(NAMES, self.G, strict=True) if not g <= 0.0]
        return f"violated: {', '.join(bad)}" if bad else ""


def state_deviations(df: pd.DataFrame) -> dict[str, float]:
    """Raw values of the state and actuator rows (max over agents and airborne rows).

    NaN when there is no airborne row or an input is NaN on one (such a value is a failure).
    """
    air = df[df["status"].astype(str) == "flying"]
    if air.empty:
        return dict.fromkeys(_STATE_ROWS, math.nan)
    v = air["speed_mps"].to_numpy(float)
    hdot_ref = air["hdot_ref_mps"].to_numpy(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        gamma_ref = np.arcsin(np.clip(hdot_ref / v, -1.0, 1.0))  # rad
    alpha_trim = air["alpha_trim_deg"].to_numpy(float) * _DEG
    col = {c: air[c].to_numpy(float) for c in (
        "theta_deg", "gamma_deg", "nz_g", "q_degps", "hdot_mps", "h_m", "h_ref_m",
        "alpha_deg", "alpha_trim_deg", "elevator_deg", "elevator_trim_deg", "tvc_deg")}
    dev = {
        "theta_dev": col["theta_deg"] * _DEG - (alpha_trim + gamma_ref),
        "gamma_dev": col["gamma_deg"] * _DEG - gamma_ref,
        "nz_dev": col["nz_g"] - 1.0,
        "q_dev": col["q_degps"] * _DEG,
        "hdot_dev": col["hdot_mps"] - hdot_ref,
        "h_dev": col["h_m"] - col["h_ref_m"],
        "alpha_dev": col["alpha_deg"] - col["alpha_trim_deg"],
        "elevator_dev": col["elevator_deg"] - col["elevator_trim_deg"],
        "tvc_dev": col["tvc_deg"],
    }
    out = {k: _max_abs(a) for k, a in dev.items()}
    steady = regulation_rows(air)
    for k in _TRACKING_ROWS:  # tracking rows: where the reference has been steady, if ever
        if not math.isnan(out[k]) and steady.any():
            out[k] = _max_abs(dev[k][steady])
    return out


def regulation_rows(air: pd.DataFrame) -> np.ndarray:
    """Mask of the airborne rows on which an agent *regulates* around a steady reference.

    A row is in regulation when the agent's reference vertical speed ``hdot_ref_mps`` has not
    changed faster than :data:`STEADY_REF_ACCEL_MPS2` during the preceding
    :data:`SETTLE_S` seconds (ḧ_ref by central differences of the logged column, per agent).
    ``air`` holds airborne rows in table order; the mask is aligned with it.
    """
    mask = np.zeros(len(air), dtype=bool)
    agents = air["agent"].astype(str).to_numpy()
    t_all = air["time_s"].to_numpy(float)
    hd_all = air["hdot_ref_mps"].to_numpy(float)
    for agent in dict.fromkeys(agents):
        idx = np.flatnonzero(agents == agent)
        t, hd = t_all[idx], hd_all[idx]
        if len(t) < 2:
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            busy = ~(np.abs(np.gradient(hd, t)) <= STEADY_REF_ACCEL_MPS2)  # NaN counts as busy
        # time of the latest busy row at or before each row (−inf before the first)
        last_busy = np.maximum.accumulate(np.where(busy, t, -np.inf))
        mask[idx] = t - last_busy >= SETTLE_S
    return mask


def _max_abs(a: np.ndarray) -> float:
    if a.size == 0 or not np.all(np.isfinite(a)):
        return math.nan
    return float(np.max(np.abs(a)))


def response_values(metrics: Mapping[str, Any]) -> tuple[dict[str, float], bool]:
    """Raw PO, SSE, TR (max over agents with a step) and whether a rise time is missing.

    Returns:
        (raw values, NaN where no agent has a step; True if an agent with a step has no rise
        time, i.e. its response never came within 10 % of its target).
    """
    out = dict.fromkeys(_RESPONSE_KEYS, math.nan)
    missing_rise = False
    for m in metrics["agents"].values():
        if m.get("overshoot_pct") is None:  # no step to respond to (the leader)
            continue
        for row, key in _RESPONSE_KEYS.items():
            val = m.get(key)
            if val is None:
                missing_rise |= row == "rise_time"
                continue
            out[row] = float(val) if math.isnan(out[row]) else max(out[row], float(val))
    return out, missing_rise


def failure_of(metrics: Mapping[str, Any]) -> str:
    """"" when every agent landed, else ``"not landed: A2 crash_sink_rate, A3 time_limit"``."""
    bad = [f"{a} {m['termination']}" for a, m in metrics["agents"].items()
           if m["termination"] != LANDED]
    if not metrics["agents"]:
        return "not landed: no agent flew"
    return f"not landed: {', '.join(bad)}" if bad else ""


def assess(flights: Sequence[tuple[str, pd.DataFrame, Mapping[str, Any]]]) -> Assessment:
    """The G columns of one evaluation from its flights (scenario name, telemetry, metrics).

    Raw values are the max over flights; a failure in any flight fails the evaluation (its
    reason is prefixed with the scenario name when there is more than one flight).
    """
    raw = dict.fromkeys(NAMES, math.nan)
    failures: list[str] = []
    missing_rise = False
    for name, df, metrics in flights:
        vals = state_deviations(df)
        resp, miss = response_values(metrics)
        vals.update(resp)
        missing_rise |= miss
        why = failure_of(metrics)
        nan_rows = [k for k in _STATE_ROWS if math.isnan(vals[k])]
        if not why and nan_rows:
            why = f"not a number: {', '.join(nan_rows)}"
        if why:
            failures.append(f"{name}: {why}" if len(flights) > 1 else why)
        for k, v in vals.items():
            if not math.isnan(v):
                raw[k] = v if math.isnan(raw[k]) else max(raw[k], v)
    return Assessment(raw=raw, G=g_columns(raw, missing_rise, bool(failures)),
                      failure="; ".join(failures))


def g_columns(raw: Mapping[str, float], missing_rise: bool = False, failed: bool = False
              ) -> np.ndarray:
    """G = value/limit − 1 per row (−1 where NaN); see the module docstring for failures."""
    vals = np.array([raw[n] for n in NAMES], dtype=float)
    G = np.where(np.isnan(vals), -1.0, vals / LIMITS - 1.0)
    if failed:  # a failed flight need not have risen: its rise row is judged on what it did
        return G_FAIL + np.maximum(G, 0.0)
    if missing_rise:
        G[NAMES.index("rise_time")] = G_FAIL
    return G


def failed_assessment(reason: str) -> Assessment:
    """An evaluation that produced no flight at all (an exception): every G = G_FAIL."""
    return Assessment(raw=dict.fromkeys(NAMES, math.nan), G=np.full(N_CONSTR, G_FAIL),
                      failure=reason)


__all__ = ["G_FAIL", "LIMITS", "NAMES", "N_CONSTR", "ROWS", "Assessment", "Row", "assess",
           "failed_assessment", "failure_of", "g_columns", "response_values",
           "regulation_rows", "state_deviations"]
