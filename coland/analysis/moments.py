"""Effort weighted by pitching moment, and each actuator's share of it, from a telemetry table.

The paper's J1, J2 count degrees, but a degree of nozzle is worth 0.134 N·m at glide thrust and
1.1 N·m at 80 N while a degree of elevator is worth ≈ 1.1 N·m in the glide (aircraft README §9):
they say nothing about which actuator does the work. Per agent, over its rows (table order,
each row's value held until its next row, the last row weighted 0: a left Riemann sum at the
logging rate; J1/J2 are integrated in the FCS at the full rate):

* ΔM_e = M_δe · (δe − δe_trim) [N·m], the elevator's incremental pitching moment about the
  equilibrium at the agent's height, M_δe = q̄ S c |Cm_δe|, q̄ = ½ ρ V², ρ the ISA troposphere at
  ``h_m`` (a sea-level runway: the table does not carry the runway's elevation), V =
  ``speed_mps`` (true airspeed), δe = ``elevator_deg``, δe_trim = ``elevator_trim_deg``; S, c,
  Cm_δe from the aircraft file (``controllers/fuzzy/moment.py``). The CLδe lift is left out.
* ΔM_T = l · T · sin δT [N·m], the nozzle's, l = 0.8 m, T = ``thrust_n``, δT = ``tvc_deg``
  (the trim nozzle angle is 0: the harness trims with the nozzle at 0, so this is the
  increment). Both positive nose down.
* ``J1_moment`` = ∫ ΔM_e² dt, ``J2_moment`` = ∫ ΔM_T² dt [N²·m²·s].
* ``tvc_moment_share`` = ∫|ΔM_T| dt / (∫|ΔM_T| dt + ∫|ΔM_e| dt) [-]: the nozzle's share of the
  incremental pitching moment; None when both integrals are 0 (or the agent has < 2 rows).

Fleet: ``J1_moment_total``, ``J2_moment_total`` the sums over agents; ``tvc_moment_share`` the
same ratio with both integrals summed over agents (the fleet's moment, not a mean of ratios).
NaN samples count as 0 in the integrals. A table without ``thrust_n`` or ``speed_mps`` (a
hand-made one) gives None for all of them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from coland.controllers.fuzzy.moment import ARM_M, CHORD_M, CMDE_PER_RAD, S_M2

COLUMNS: tuple[str, ...] = ("time_s", "agent", "h_m", "speed_mps", "elevator_deg",
                            "elevator_trim_deg", "tvc_deg", "thrust_n")
"""Telemetry columns the moment metrics read."""

_RHO0, _T0, _LAPSE, _EXP = 1.225, 288.15, 0.0065, 4.255876  # ISA troposphere (as moment.py)


def isa_density(h_m: np.ndarray) -> np.ndarray:
    """ISA troposphere density [kg/m³] at heights ``h_m`` (clipped to 0..11 km)."""
    h = np.clip(h_m, 0.0, 11000.0)
    return _RHO0 * (1.0 - _LAPSE * h / _T0) ** _EXP


def incremental_moments(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(ΔM_e, ΔM_T) per row [N·m] (module docstring)."""
    h = df["h_m"].to_numpy(dtype=np.float64)
    v = df["speed_mps"].to_numpy(dtype=np.float64)
    m_de = 0.5 * isa_density(h) * v * v * S_M2 * CHORD_M * abs(CMDE_PER_RAD)
    de = np.radians(df["elevator_deg"].to_numpy(dtype=np.float64)
                    - df["elevator_trim_deg"].to_numpy(dtype=np.float64))
    dm_t = ARM_M * df["thrust_n"].to_numpy(dtype=np.float64) * np.sin(
        np.radians(df["tvc_deg"].to_numpy(dtype=np.float64)))
    return m_de * de, dm_t


def moment_metrics(df: pd.DataFrame, agent_ids: list[str]) -> tuple[dict[str, dict], dict]:
    """Per agent {tvc_moment_share, J1_moment, J2_moment} and the fleet's {tvc_moment_share,
    J1_moment_total, J2_moment_total} (module docstring). ``df`` indexed 0..n−1."""
    empty = {"tvc_moment_share": None, "J1_moment": None, "J2_moment": None}
    if any(c not in df.columns for c in COLUMNS):
        return ({a: dict(empty) for a in agent_ids},
                {"tvc_moment_share": None, "J1_moment_total": None, "J2_moment_total": None})
    dm_e, dm_t = incremental_moments(df)
    dm_e, dm_t = np.nan_to_num(dm_e), np.nan_to_num(dm_t)
    t = df["time_s"].to_numpy(dtype=np.float64)
    rows = df["agent"].astype(str).groupby(df["agent"].astype(str), sort=False).indices
    out: dict[str, dict] = {}
    sums = np.zeros(4)  # ∫|ΔM_e|, ∫|ΔM_T|, ∫ΔM_e², ∫ΔM_T² over the fleet
    for agent in agent_ids:
        r = rows.get(agent, np.zeros(0, dtype=np.intp))
        if len(r) < 2:
            out[agent] = dict(empty)
            continue
        dt = np.nan_to_num(np.diff(t[r]))
        e, m = dm_e[r][:-1], dm_t[r][:-1]
        s = np.array([np.dot(np.abs(e), dt), np.dot(np.abs(m), dt), np.dot(e * e, dt),
                      np.dot(m * m, dt)])
        sums += s
        out[agent] = {"tvc_moment_share": _share(s[0], s[1]), "J1_moment": float(s[2]),
                      "J2_moment": float(s[3])}
    complete = all(out[a]["J1_moment"] is not None for a in agent_ids) and bool(agent_ids)
    fleet = {"tvc_moment_share": _share(sums[0], sums[1]) if complete else None,
             "J1_moment_total": float(sums[2]) if complete else None,
             "J2_moment_total": float(sums[3]) if complete else None}
    return out, fleet


def _share(elevator: float, nozzle: float) -> float | None:
    total = elevator + nozzle
    return float(nozzle / total) if total > 0.0 else None
