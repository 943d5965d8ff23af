"""Table 2 → G columns: normalisation, maxima over agents and flights, failures, the table."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from coland.analysis import requirements as cons
from coland.api import run_scenario
from coland.controllers.fuzzy import spec


def test_table_has_one_row_per_table2_entry_with_its_limit():
    limits = dict(zip(cons.NAMES, cons.LIMITS, strict=True))
    assert limits == {"theta_dev": 0.5, "gamma_dev": 0.5, "nz_dev": 1.0, "q_dev": 0.5,
                      "hdot_dev": 0.5, "h_dev": 0.5, "alpha_dev": 5.0, "elevator_dev": 20.0,
                      "tvc_dev": 20.0, "overshoot": 10.0, "sse": 0.02, "rise_time": 30.0}
    for row in cons.ROWS:
        assert row.name in cons.__doc__, f"{row.name} is documented in the module table"


def test_g_is_value_over_limit_minus_one_and_nan_is_inactive():
    raw = dict.fromkeys(cons.NAMES, math.nan)
    raw.update(h_dev=1.0, alpha_dev=2.5, rise_time=30.0)
    G = cons.g_columns(raw)
    g = dict(zip(cons.NAMES, G, strict=True))
    assert g["h_dev"] == 1.0, "twice the 0.5 m limit is G = 1"
    assert g["alpha_dev"] == -0.5, "half the 5 deg limit is G = -0.5"
    assert g["rise_time"] == 0.0, "on the limit is G = 0 (feasible)"
    assert g["sse"] == -1.0, "a row that applies to no agent is G = -1"


def test_failure_adds_g_fail_to_the_positive_part():
    raw = dict.fromkeys(cons.NAMES, 0.0)
    raw["h_dev"] = 1.0
    G = cons.g_columns(raw, failed=True)
    assert G[cons.NAMES.index("h_dev")] == cons.G_FAIL + 1.0
    assert np.all(G >= cons.G_FAIL), "a failed flight is worse than any flown one on every row"


def test_missing_rise_time_with_a_step_violates_the_row():
    metrics = {"agents": {
        "A1": {"overshoot_pct": None, "rise_time_s": None, "steady_state_error": None},
        "A2": {"overshoot_pct": 3.0, "rise_time_s": None, "steady_state_error": 0.01},
        "A3": {"overshoot_pct": 5.0, "rise_time_s": 12.0, "steady_state_error": 0.03}}}
    raw, missing = cons.response_values(metrics)
    assert missing, "A2 has a step but no rise time"
    assert raw == {"overshoot": 5.0, "sse": 0.03, "rise_time": 12.0}, "max over agents"


def test_state_deviations_from_a_synthetic_table():
    n = 4
    df = pd.DataFrame({
        "agent": ["A1"] * n, "time_s": [0.0, 0.05, 0.1, 0.15],
        "speed_mps": [40.0] * n, "hdot_ref_mps": [-2.0] * n, "alpha_trim_deg": [8.0] * n,
        "theta_deg": [8.0 + math.degrees(math.asin(-0.05))] * 3 + [30.0],
        "gamma_deg": [math.degrees(math.asin(-0.05))] * n, "nz_g": [1.0, 1.2, 0.9, 5.0],
        "q_degps": [0.0, -5.0, 1.0, 0.0], "hdot_mps": [-2.0, -2.3, -1.9, 0.0],
        "h_m": [10.0, 9.0, 8.0, 0.5], "h_ref_m": [10.0, 9.4, 8.0, 0.5],
        "alpha_deg": [8.0, 9.0, 7.5, 8.0], "elevator_deg": [-9.0, -8.0, -10.0, 0.0],
        "elevator_trim_deg": [-9.0] * n, "tvc_deg": [0.0, 0.5, -1.5, 0.0],
        "status": ["flying"] * 3 + ["landed"]})
    d = cons.state_deviations(df)
    assert d["theta_dev"] == pytest.approx(0.0, abs=1e-12), "on the equilibrium attitude"
    assert d["gamma_dev"] == pytest.approx(0.0, abs=1e-12), "on the reference path"
    assert d["nz_dev"] == pytest.approx(0.2), "the landed row's impact spike is left out"
    assert d["q_dev"] == pytest.approx(math.radians(5.0)), "q in rad/s"
    assert d["hdot_dev"] == pytest.approx(0.3)
    assert d["h_dev"] == pytest.approx(0.4)
    assert d["alpha_dev"] == pytest.approx(1.0)
    assert d["elevator_dev"] == pytest.approx(1.0)
    assert d["tvc_dev"] == pytest.approx(1.5)


def _manoeuvre_table(agent: str, t0_steady: float) -> pd.DataFrame:
    """One agent at 20 Hz: reference accelerating at 1 m/s² until t0_steady, then steady."""
    t = np.arange(0.0, t0_steady + 30.0, 0.05)
    hd_ref = np.where(t < t0_steady, -2.0 + t, -2.0 + t0_steady)
    err = np.where(t < t0_steady + 5.0, 3.0, 0.2)  # 3 m lag in the transient, 0.2 m after it
    return pd.DataFrame({"agent": agent, "time_s": t, "hdot_ref_mps": hd_ref,
                         "h_ref_m": 100.0, "h_m": 100.0 + err, "status": "flying"})


def test_regulation_rows_start_settle_time_after_the_reference_stops_changing():
    df = pd.concat([_manoeuvre_table("A1", 4.0), _manoeuvre_table("A2", 8.0)],
                   ignore_index=True)
    steady = cons.regulation_rows(df)
    for agent, t0 in (("A1", 4.0), ("A2", 8.0)):
        own = (df["agent"] == agent).to_numpy()
        t = df["time_s"].to_numpy()[own & steady]
        # the last busy row is the one straddling t0 (central difference), so regulation
        # begins SETTLE_S after it, within one row spacing
        assert t.min() == pytest.approx(t0 + cons.SETTLE_S, abs=0.051), agent
        assert np.all(steady[own & (df["time_s"].to_numpy() >= t0 + cons.SETTLE_S + 0.1)])
    err = (df["h_m"] - df["h_ref_m"]).to_numpy()
    assert np.max(np.abs(err[steady])) == pytest.approx(0.2), "the 3 m transient is left out"


def test_a_reference_that_never_settles_has_no_regulation_row():
    t = np.arange(0.0, 5.0, 0.05)
    df = pd.DataFrame({"agent": "A1", "time_s": t, "hdot_ref_mps": -2.0 + t,
                       "status": "flying"})
    assert not cons.regulation_rows(df).any()


def test_assess_a_real_flight_landed_and_crashed(low):
    res = run_scenario(low, write=False, params=spec.DEFAULT)
    a = cons.assess([(low.name, res.telemetry, res.metrics)])
    assert a.failure == "", f"every agent lands from the low heights: {a.failure}"
    assert np.all(a.G[:9] < 0.0), "the hand-tuned vector keeps every state row feasible"
    assert a.raw["alpha_dev"] == pytest.approx(
        max(m["max_alpha_dev_deg"] for m in res.metrics["agents"].values()), rel=1e-12), \
        "X_α reads the same deviation as the metrics"
    strict = low.replace(limits=dataclasses.replace(low.limits, max_sink_rate_mps=0.01))
    res = run_scenario(strict, write=False, params=spec.DEFAULT)
    a = cons.assess([(strict.name, res.telemetry, res.metrics)])
    assert not a.feasible and "crash_sink_rate" in a.reason, a.reason
    assert np.all(a.G >= cons.G_FAIL)
