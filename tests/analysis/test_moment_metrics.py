"""Moment metrics (``coland/analysis/moments.py``): ΔM_e = q̄ S c |Cm_δe| (δe − δe_trim),
ΔM_T = l T sin δT, J1_moment = ∫ΔM_e² dt, J2_moment = ∫ΔM_T² dt, tvc_moment_share =
∫|ΔM_T| / (∫|ΔM_T| + ∫|ΔM_e|), on hand-made tables whose values the aircraft README gives
(1.125 N·m per degree of elevator at 510 m and 46 m/s, §9; the nozzle's −5.578 N·m at 80 N and
5°, §9's table), and through compute_metrics into metrics.json's keys.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from coland.analysis.metrics import compute_metrics
from coland.analysis.moments import isa_density, moment_metrics
from coland.harness.telemetry import COLUMNS

M_DE_PER_DEG = 1.125  # aircraft README §9 (q̄S c |Cm_δe| at 510 m, 46 m/s, per degree)
NOZZLE_80N_5DEG = 5.578  # aircraft README §9: |M| at 80 N, δT = 5°


def _agent(agent: str, n: int = 201, dt: float = 0.05, *, de: float = 0.0, tvc: float = 0.0,
           thrust: float = 0.0) -> pd.DataFrame:
    """n rows dt apart at 510 m, 46 m/s: elevator de degrees off trim, nozzle tvc degrees."""
    data = {c: np.zeros(n) for c in COLUMNS}
    data.update(tick=np.arange(n) * 6, time_s=np.arange(n) * dt, agent=[agent] * n,
                h_m=np.full(n, 510.0), speed_mps=np.full(n, 46.0),
                elevator_trim_deg=np.full(n, -8.9), elevator_deg=np.full(n, -8.9 + de),
                tvc_deg=np.full(n, tvc), thrust_n=np.full(n, thrust),
                h_cons_m=np.full(n, np.nan), wow=np.zeros(n, dtype=np.int64),
                status=["flying"] * (n - 1) + ["landed"])
    return pd.DataFrame(data, columns=list(COLUMNS))


def test_isa_density_at_the_trim_height():
    """Aircraft README §3: ρ(510 m) = 1.1661 kg/m³; 1.225 at sea level."""
    assert isa_density(np.array([0.0, 510.0])) == pytest.approx([1.225, 1.1661], abs=2e-4)


def test_elevator_only_effort_and_share():
    """1° of elevator for 10 s (the last row counts 0): J1_moment = 1.125² · 10, share 0."""
    per, fleet = moment_metrics(_agent("A", de=1.0), ["A"])
    assert per["A"]["J1_moment"] == pytest.approx(M_DE_PER_DEG ** 2 * 10.0, rel=2e-3)
    assert per["A"]["J2_moment"] == 0.0
    assert per["A"]["tvc_moment_share"] == 0.0
    assert fleet["J1_moment_total"] == per["A"]["J1_moment"]


def test_nozzle_only_effort_and_share():
    """80 N at 5° for 10 s: J2_moment = 5.578² · 10, share 1 (README's measured moment)."""
    per, _ = moment_metrics(_agent("A", tvc=5.0, thrust=80.0), ["A"])
    assert per["A"]["J2_moment"] == pytest.approx(NOZZLE_80N_5DEG ** 2 * 10.0, rel=1e-3)
    assert per["A"]["tvc_moment_share"] == 1.0


def test_share_weighs_moments_not_degrees_and_the_fleet_sums_integrals():
    """A: 1° elevator and 5° nozzle at 9.6 N (0.670 N·m): share = 0.670 / (0.670 + 1.125),
    though the nozzle moves 5× more degrees. B: 5° nozzle at 80 N only. Fleet: the ratio of
    summed integrals, not a mean of the agents' ratios."""
    a = _agent("A", de=1.0, tvc=5.0, thrust=9.6)
    b = _agent("B", tvc=5.0, thrust=80.0)
    df = pd.concat([a, b], ignore_index=True)
    per, fleet = moment_metrics(df, ["A", "B"])
    m_t = 0.8 * 9.6 * math.sin(math.radians(5.0))
    assert per["A"]["tvc_moment_share"] == pytest.approx(m_t / (m_t + M_DE_PER_DEG), rel=2e-3)
    want = (m_t + NOZZLE_80N_5DEG) / (m_t + NOZZLE_80N_5DEG + M_DE_PER_DEG)
    assert fleet["tvc_moment_share"] == pytest.approx(want, rel=2e-3)
    assert fleet["J2_moment_total"] == pytest.approx(per["A"]["J2_moment"]
                                                     + per["B"]["J2_moment"], rel=1e-12)


def test_rows_are_held_until_the_next_one():
    """Uneven spacing: each row's value counts for the time to its next row."""
    df = _agent("A", n=3, de=0.0)
    df["time_s"] = [0.0, 1.0, 4.0]
    df["elevator_deg"] = df["elevator_trim_deg"] + np.array([1.0, 2.0, 50.0])
    per, _ = moment_metrics(df, ["A"])
    assert per["A"]["J1_moment"] == pytest.approx(M_DE_PER_DEG ** 2 * (1.0 + 4.0 * 3.0),
                                                  rel=2e-3)


def test_no_deflection_and_missing_columns_give_none():
    per, fleet = moment_metrics(_agent("A"), ["A"])
    assert per["A"]["tvc_moment_share"] is None and per["A"]["J1_moment"] == 0.0
    per, fleet = moment_metrics(_agent("A", de=1.0).drop(columns=["thrust_n"]), ["A"])
    assert per["A"] == {"tvc_moment_share": None, "J1_moment": None, "J2_moment": None}
    assert fleet == {"tvc_moment_share": None, "J1_moment_total": None, "J2_moment_total": None}


def test_compute_metrics_carries_the_keys():
    df = pd.concat([_agent("A", de=1.0), _agent("B", tvc=5.0, thrust=80.0)], ignore_index=True)
    m = compute_metrics(df)
    assert m["agents"]["A"]["tvc_moment_share"] == 0.0
    assert m["agents"]["B"]["tvc_moment_share"] == 1.0
    assert 0.0 < m["fleet"]["tvc_moment_share"] < 1.0
    assert m["fleet"]["J1_moment_total"] == pytest.approx(M_DE_PER_DEG ** 2 * 10.0, rel=2e-3)
