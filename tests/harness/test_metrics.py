"""Landing metrics on small hand-built telemetry tables with answers computed by hand."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from coland.analysis.metrics import compute_metrics
from coland.harness.scenario import Obstacle
from coland.harness.telemetry import COLUMNS
from coland.records.rundir import write_json
from coland.records.telemetry_csv import read_telemetry, write_csv

DT = 0.5


def _table(rows: list[dict]) -> pd.DataFrame:
    """Telemetry frame from partial rows: time_s = tick * DT, unspecified floats 0, wow 0."""
    filled = []
    for r in rows:
        row = {c: 0.0 for c in COLUMNS}
        row.update(wow=0, status="flying", time_s=r["tick"] * DT)
        row.update(r)
        filled.append(row)
    df = pd.DataFrame(filled, columns=list(COLUMNS))
    return df.astype({"tick": np.int64, "wow": np.int64, "agent": str, "status": str})


def _pair_table() -> pd.DataFrame:
    """Two agents on lanes 30 m apart for ticks 0-2, then B converges on A.

    Distances by tick: 30, 30, 30, 20 (dy 20), 13 (dx 3, dy 4, dh 12). A lands at tick 4; B
    lands at tick 5, 1 m from where A stopped -- A has no row then, so that must not count.
    """
    a = [
        dict(tick=0, agent="A", x_m=0.0, h_m=100.0, elevator_deg=-3.0, tvc_deg=1.0, nz_g=1.0),
        dict(tick=1, agent="A", x_m=20.0, h_m=90.0, elevator_deg=5.0, tvc_deg=-4.0, nz_g=1.25),
        dict(tick=2, agent="A", x_m=40.0, h_m=80.0, elevator_deg=-7.5, tvc_deg=2.0, nz_g=0.75),
        dict(tick=3, agent="A", x_m=60.0, h_m=70.0, elevator_deg=2.0, tvc_deg=0.5, nz_g=1.0),
        dict(
            tick=4, agent="A", x_m=80.0, h_m=0.5, hdot_mps=-1.25, nz_g=1.5,
            J1_cum=12.5, J2_cum=3.0, wow=1, status="landed",
        ),
    ]  # fmt: skip
    b = [
        dict(tick=0, agent="B", x_m=0.0, y_m=30.0, h_m=100.0, nz_g=1.0, elevator_deg=4.0),
        dict(tick=1, agent="B", x_m=20.0, y_m=30.0, h_m=90.0, nz_g=1.0),
        dict(tick=2, agent="B", x_m=40.0, y_m=30.0, h_m=80.0, nz_g=1.0),
        dict(tick=3, agent="B", x_m=60.0, y_m=20.0, h_m=70.0, nz_g=0.5),
        dict(tick=4, agent="B", x_m=83.0, y_m=4.0, h_m=12.5, nz_g=1.0),
        dict(
            tick=5, agent="B", x_m=81.0, y_m=0.0, h_m=0.5, hdot_mps=-0.75, nz_g=1.0,
            J1_cum=2.0, J2_cum=7.25, wow=1, status="landed",
        ),
    ]  # fmt: skip
    rows = [r for pair in zip(a, b[:5], strict=True) for r in pair] + b[5:]
    return _table(rows)


def test_per_agent_touchdown_costs_and_extremes():
    m = compute_metrics(_pair_table())["agents"]
    assert list(m) == ["A", "B"], "agents in order of first appearance"
    a = m["A"]
    assert a["touchdown_time_s"] == 4 * DT, "touchdown time = time of the landed row"
    assert a["touchdown_x_m"] == 80.0, "touchdown x = x of the landed row"
    assert a["touchdown_sink_rate_mps"] == 1.25, "sink rate = -hdot, positive down"
    assert (a["J1"], a["J2"]) == (12.5, 3.0), "J1/J2 = last cumulative values"
    assert a["max_abs_elevator_deg"] == 7.5, "max |elevator| picks the negative -7.5"
    assert a["max_abs_tvc_deg"] == 4.0, "max |tvc| picks the negative -4"
    assert (a["min_load_factor_g"], a["max_load_factor_g"]) == (0.75, 1.25), (
        "nz extremes over airborne rows only: the landed row's 1.5 g gear impact is left out")
    assert a["termination"] == "landed" and a["duration_s"] == 4 * DT, "termination, duration"
    assert m["B"]["touchdown_time_s"] == 5 * DT and m["B"]["duration_s"] == 5 * DT, "B lands last"


def test_fleet_min_separation_spread_and_totals():
    f = compute_metrics(_pair_table())["fleet"]
    assert f["min_separation_m"] == 13.0, "min over common ticks: 3-4-12 triangle = 13 m"
    assert f["touchdown_spread_s"] == DT, "touchdowns at ticks 4 and 5: spread one dt"
    assert f["landed_all"] is True, "both agents landed"
    assert (f["J1_total"], f["J2_total"]) == (14.5, 10.25), "totals are sums over agents"
    assert f["separation_events"] == [], "no threshold => no events"


@pytest.mark.parametrize(
    ("threshold", "time_s", "distance"),
    [(25.0, 3 * DT, 20.0), (15.0, 4 * DT, 13.0), (30.0, 3 * DT, 20.0)],
)
def test_separation_event_at_first_tick_strictly_below_threshold(threshold, time_s, distance):
    events = compute_metrics(_pair_table(), separation_threshold_m=threshold)["fleet"][
        "separation_events"
    ]
    expected = [{"agents": ["A", "B"], "time_s": time_s, "distance_m": distance}]
    assert events == expected, f"first tick with distance < {threshold} m"


def test_no_event_when_never_below_threshold():
    f = compute_metrics(_pair_table(), separation_threshold_m=13.0)["fleet"]
    assert f["separation_events"] == [], "13 m is not below a 13 m threshold"


def test_crashed_agent_means_not_all_landed_and_no_spread():
    df = _table(
        [
            dict(tick=0, agent="A", y_m=0.0),
            dict(tick=0, agent="B", y_m=40.0),
            dict(tick=0, agent="C", y_m=80.0),
            dict(tick=1, agent="A", x_m=5.0, hdot_mps=-2.0, status="landed"),
            dict(tick=1, agent="B", y_m=40.0, status="crashed: obstacle"),
            dict(tick=1, agent="C", y_m=80.0),
            dict(tick=2, agent="C", y_m=80.0, status="landed"),
        ]
    )
    m = compute_metrics(df)
    assert m["fleet"]["landed_all"] is False, "one crash => not all landed"
    assert m["fleet"]["touchdown_spread_s"] is None, "spread needs every agent landed"
    b = m["agents"]["B"]
    assert b["termination"] == "crashed: obstacle", "termination = last status"
    assert [b[k] for k in ("touchdown_time_s", "touchdown_x_m", "touchdown_sink_rate_mps")] == [
        None,
        None,
        None,
    ], "no touchdown values for an agent that did not land"
    assert m["agents"]["A"]["touchdown_sink_rate_mps"] == 2.0, "landed agents keep theirs"
    assert m["fleet"]["min_separation_m"] == 40.0, "closest lanes are 40 m apart"


def test_events_ordered_by_time_with_pairs_in_appearance_order():
    # Agents appear as z, y, x; z-x close at tick 1 (then apart), z-y at tick 2, x-y never.
    df = _table(
        [
            dict(tick=0, agent="z", y_m=0.0),
            dict(tick=0, agent="y", y_m=100.0),
            dict(tick=0, agent="x", y_m=-100.0),
            dict(tick=1, agent="z", y_m=0.0),
            dict(tick=1, agent="y", y_m=100.0),
            dict(tick=1, agent="x", y_m=-5.0),
            dict(tick=2, agent="z", y_m=0.0),
            dict(tick=2, agent="y", y_m=2.0),
            dict(tick=2, agent="x", y_m=-50.0),
        ]
    )
    events = compute_metrics(df, separation_threshold_m=10.0)["fleet"]["separation_events"]
    assert events == [
        {"agents": ["z", "x"], "time_s": 1 * DT, "distance_m": 5.0},
        {"agents": ["z", "y"], "time_s": 2 * DT, "distance_m": 2.0},
    ], "one event per pair at its first close tick, sorted by time"
    assert compute_metrics(df)["fleet"]["min_separation_m"] == 2.0, "min over all pairs"


def test_single_agent_has_no_separation_and_zero_spread():
    df = _table([dict(tick=0, agent="solo"), dict(tick=3, agent="solo", status="landed")])
    f = compute_metrics(df, separation_threshold_m=5.0)["fleet"]
    assert f["min_separation_m"] is None, "no pair with one agent"
    assert f["touchdown_spread_s"] == 0.0 and f["landed_all"] is True, "one landing: spread 0"
    assert f["separation_events"] == [], "no pair, no event"


def test_nan_values_become_none_and_output_is_strict_json(tmp_path: Path):
    df = _pair_table()
    df.loc[df["agent"] == "A", "elevator_deg"] = np.nan
    df.loc[df.index[0], "nz_g"] = np.nan
    df.loc[df.index[-1], "J1_cum"] = np.nan
    m = compute_metrics(df)
    assert m["agents"]["A"]["max_abs_elevator_deg"] is None, "all-NaN statistic => None"
    assert m["agents"]["A"]["max_load_factor_g"] == 1.25, "NaN samples are skipped"
    assert m["agents"]["B"]["J1"] is None and m["fleet"]["J1_total"] is None, "NaN J1 => None"
    write_json(m, tmp_path / "metrics.json")  # allow_nan=False: raises on any NaN
    assert json.loads((tmp_path / "metrics.json").read_text()) == m, "JSON round trip"
    floats = [v for a in m["agents"].values() for v in a.values() if isinstance(v, float)]
    assert all(type(v) is float for v in floats), "plain Python floats, not numpy scalars"
    assert type(m["fleet"]["landed_all"]) is bool, "plain bool"


def test_replayed_csv_gives_identical_metrics(tmp_path: Path):
    rng = np.random.default_rng(11)
    df = _pair_table()
    for c in ("x_m", "y_m", "h_m", "nz_g", "elevator_deg", "J1_cum"):
        df[c] = df[c] + rng.standard_normal(len(df)) * math.pi  # non-round floats
    write_csv(df, tmp_path / "t.csv")
    live = compute_metrics(df, separation_threshold_m=25.0)
    replay = compute_metrics(read_telemetry(tmp_path / "t.csv"), separation_threshold_m=25.0)
    assert replay == live, "metrics of the replayed file equal the live metrics exactly"


def test_input_validation():
    df = _pair_table()
    with pytest.raises(ValueError, match="h_m"):
        compute_metrics(df.drop(columns=["h_m"]))
    with pytest.raises(ValueError, match="separation_threshold_m"):
        compute_metrics(df, separation_threshold_m=-1.0)
    with pytest.raises(ValueError, match=r"'A'.*tick 0"):
        compute_metrics(pd.concat([df.iloc[:1], df]))


def test_empty_table():
    m = compute_metrics(_table([]))
    assert m["agents"] == {}, "no agents"
    assert m["fleet"]["landed_all"] is False and m["fleet"]["touchdown_spread_s"] is None, (
        "nothing landed in an empty run"
    )
    assert m["fleet"]["min_separation_m"] is None and m["fleet"]["J1_total"] == 0.0, "empty sums"


# --- consensus response, angle of attack and obstacle clearance ---------------------------------

DT_LOG = 0.05  # the harness logs at 20 Hz


def _series(agent: str, n: int, *, last: str = "landed", **cols: object) -> pd.DataFrame:
    """One agent's telemetry over ticks 0..n-1 at DT_LOG; its last row's status is ``last``."""
    tick = np.arange(n)
    data = {c: np.zeros(n) for c in COLUMNS}
    data.update(tick=tick, time_s=tick * DT_LOG, agent=[agent] * n, wow=np.zeros(n, np.int64))
    data.update({c: np.broadcast_to(np.asarray(v, dtype=float), n) for c, v in cols.items()})
    data["status"] = ["flying"] * (n - 1) + [last]
    return pd.DataFrame(data, columns=list(COLUMNS))


def _fleet(*agents: pd.DataFrame) -> pd.DataFrame:
    """Interleave agents' tables in tick order, as the telemetry log writes them."""
    df = pd.concat(agents, ignore_index=True)
    return df.sort_values("tick", kind="stable").reset_index(drop=True)


def _exponential_pair(e0: float = 40.0, tau: float = 8.0, t_follow: float = 60.0,
                      t_lead: float = 50.0) -> pd.DataFrame:
    """Leader L on its own reference (e = 0) landing at t_lead; follower F with
    e(t) = e0 exp(-t/tau) towards a target 100 m up, landing at t_follow."""
    n_l, n_f = round(t_lead / DT_LOG) + 1, round(t_follow / DT_LOG) + 1
    t_f = np.arange(n_f) * DT_LOG
    lead = _series("L", n_l, h_m=50.0, h_cons_m=50.0)
    follow = _series("F", n_f, h_m=100.0 + e0 * np.exp(-t_f / tau), h_cons_m=100.0)
    return _fleet(lead, follow)


def test_exponential_approach_rise_time_overshoot_and_sse():
    tau = 8.0
    m = compute_metrics(_exponential_pair(tau=tau))
    f = m["agents"]["F"]
    assert f["rise_time_s"] == pytest.approx(tau * math.log(9.0), abs=DT_LOG), (
        "first-order rise time 90 % -> 10 % = tau ln 9, within one logging step")
    assert f["overshoot_pct"] == 0.0, "a monotone exponential approach never overshoots"
    # SSE window: the last 20 % of [0, t_end], t_end = 50 s = the leader's touchdown (the first
    # touchdown of any agent), i.e. the time average of |y| = exp(-t/tau) over [40 s, 50 s].
    t0, t1 = 40.0, 50.0
    mean_y = tau / (t1 - t0) * (math.exp(-t0 / tau) - math.exp(-t1 / tau))
    assert f["steady_state_error"] == pytest.approx(mean_y, rel=DT_LOG / (t1 - t0)), (
        "SSE = time-average of exp(-t/tau) over the last 20 % before the first touchdown, "
        "to one row in the window")


def test_exponential_approach_that_never_reaches_ten_percent_has_no_rise_time():
    f = compute_metrics(_exponential_pair(tau=8.0, t_follow=15.0, t_lead=20.0))["agents"]["F"]
    assert f["rise_time_s"] is None, "y = exp(-15/8) = 0.15 at the end: never below 0.1"
    # The follower lands first (15 s): its window ends at its last airborne row, t_end = 14.95 s.
    t1 = 15.0 - DT_LOG
    t0 = 0.8 * t1
    mean_y = 8.0 / (t1 - t0) * (math.exp(-t0 / 8.0) - math.exp(-t1 / 8.0))
    assert f["steady_state_error"] == pytest.approx(mean_y, rel=DT_LOG / (t1 - t0)), (
        "SSE window = last 20 % of the agent's own airborne time when it lands first")


def test_leader_with_zero_initial_gap_has_no_step_response():
    lead = compute_metrics(_exponential_pair())["agents"]["L"]
    assert [lead[k] for k in ("overshoot_pct", "rise_time_s", "steady_state_error")] == [
        None, None, None
    ], "leader starts on its own reference: e(t0) = 0, the normalised response is undefined"


def test_underdamped_second_order_overshoot():
    zeta, wn, e0 = 0.3, 0.5, -30.0  # starts 30 m below its target
    wd, phi = wn * math.sqrt(1 - zeta**2), math.acos(zeta)
    t = np.arange(round(60.0 / DT_LOG) + 1) * DT_LOG
    y = np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)  # 1 - step resp.
    m = compute_metrics(_series("F", t.size, h_m=200.0 + e0 * y, h_cons_m=200.0))
    peak = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    # nearest row within DT_LOG/2 of the peak, where |y''| = wn^2 * peak: error <= that * dt^2/8
    tol_pct = 100.0 * wn**2 * peak * DT_LOG**2 / 8.0
    assert m["agents"]["F"]["overshoot_pct"] == pytest.approx(100.0 * peak, abs=tol_pct), (
        "overshoot = exp(-pi zeta / sqrt(1 - zeta^2)) of the initial gap, whatever its sign")


def test_without_coordination_response_metrics_and_consensus_rms_are_none():
    df = _exponential_pair()
    df["h_cons_m"] = np.nan  # the glide baseline flies no consensus
    m = compute_metrics(df)
    for agent in ("L", "F"):
        got = [m["agents"][agent][k] for k in ("overshoot_pct", "rise_time_s",
                                                "steady_state_error")]
        assert got == [None, None, None], f"{agent}: no consensus target, no step response"
    assert m["fleet"]["consensus_error_rms_m"] is None, "no consensus target, no consensus error"


def test_consensus_rms_over_second_half_before_first_touchdown():
    e0, tau = 40.0, 8.0
    m = compute_metrics(_exponential_pair(e0=e0, tau=tau))
    # First touchdown at 50 s (leader): window [25 s, 50 s]. Leader airborne rows there have
    # e = 0 (ticks 500..999), the follower's e0 exp(-t/tau) (ticks 500..1000).
    t_f = np.arange(500, 1001) * DT_LOG
    sq = np.concatenate([np.zeros(500), (e0 * np.exp(-t_f / tau)) ** 2])
    assert m["fleet"]["consensus_error_rms_m"] == pytest.approx(math.sqrt(sq.mean()), rel=1e-12), (
        "RMS of h - h_cons over all agents' airborne rows in [25 s, 50 s]")


def test_max_alpha_deviation_over_airborne_rows():
    df = _table(
        [
            dict(tick=0, agent="A", alpha_deg=5.0, alpha_trim_deg=4.0),
            dict(tick=1, agent="A", alpha_deg=1.5, alpha_trim_deg=4.0),
            dict(tick=2, agent="A", alpha_deg=np.nan, alpha_trim_deg=4.0),
            dict(tick=3, agent="A", alpha_deg=14.0, alpha_trim_deg=4.0, status="landed"),
        ]
    )
    assert compute_metrics(df)["agents"]["A"]["max_alpha_dev_deg"] == 2.5, (
        "max |alpha - alpha_trim| picks the 2.5 deg below trim; NaN skipped, the contact row's "
        "10 deg left out")


OBSTACLE = Obstacle(x_m=1000.0, top_m=50.0, length_m=20.0, clearance_margin_m=10.0)


def _descent(agent: str, dx: float, x_start: float = 900.0, x_stop: float = 1200.0,
             h0: float = 80.0, slope: float = 0.05) -> pd.DataFrame:
    """Straight descent h = h0 - slope (x - x_start), rows every dx metres."""
    x = np.arange(x_start, x_stop + dx / 2, dx)
    return _series(agent, x.size, last="flying", x_m=x, h_m=h0 - slope * (x - x_start))


def test_obstacle_clearance_exact_on_a_straight_descent():
    far_edge = 80.0 - 0.05 * (1010.0 - 900.0) - 50.0  # lowest point over the wall: 24.5 m
    fine = _descent("fine", dx=46.0 * DT_LOG)  # 2.3 m spacing: rows inside the wall
    coarse = _descent("coarse", dx=60.0)  # rows at 960 and 1020 straddle the 990-1010 m wall
    assert not ((coarse["x_m"] >= 990.0) & (coarse["x_m"] <= 1010.0)).any(), "test setup"
    m = compute_metrics(_fleet(fine, coarse), obstacle=OBSTACLE)
    for agent in ("fine", "coarse"):
        assert m["agents"][agent]["min_obstacle_clearance_m"] == pytest.approx(
            far_edge, abs=1e-9
        ), f"{agent}: clearance = h at the wall's far end minus its top, interpolated"
    assert m["fleet"]["min_obstacle_clearance_m"] == pytest.approx(far_edge, abs=1e-9), "fleet min"
    assert m["fleet"]["obstacle_cleared_all"] is True, "24.5 m >= 10 m margin"


def test_obstacle_clearance_at_a_low_row_inside_and_the_fleet_verdict():
    x = np.array([900.0, 1000.0, 1100.0])  # dips to 55 m right over the wall's centre
    dip = _series("dip", 3, last="flying", x_m=x, h_m=[80.0, 55.0, 80.0])
    short = _descent("short", dx=10.0, x_stop=980.0)  # stops before the wall
    m = compute_metrics(_fleet(dip, short), obstacle=OBSTACLE)
    assert m["agents"]["dip"]["min_obstacle_clearance_m"] == 5.0, "the row at x = 1000 m: 55 - 50"
    assert m["agents"]["short"]["min_obstacle_clearance_m"] is None, "never reached the wall"
    assert m["fleet"]["min_obstacle_clearance_m"] == 5.0, "min over agents that reached it"
    assert m["fleet"]["obstacle_cleared_all"] is False, "5 m < 10 m margin"
    none = compute_metrics(_fleet(dip, short))
    assert none["agents"]["dip"]["min_obstacle_clearance_m"] is None, "no obstacle given"
    assert (none["fleet"]["min_obstacle_clearance_m"], none["fleet"]["obstacle_cleared_all"]) == (
        None, None), "no obstacle: fleet clearance and verdict undefined"


def test_new_metrics_are_strict_json():
    df = _fleet(_exponential_pair(), _descent("D", dx=2.3))
    df["alpha_trim_deg"] = 3.0
    m = compute_metrics(df, obstacle=OBSTACLE, separation_threshold_m=5.0)
    assert json.loads(json.dumps(m, allow_nan=False)) == m, "no NaN/inf, survives a JSON trip"
    values = [v for a in m["agents"].values() for v in a.values()] + list(m["fleet"].values())
    assert not any(isinstance(v, np.generic) for v in values), "plain Python types, not numpy"


def test_obstacle_validation():
    df = _exponential_pair()
    with pytest.raises(ValueError, match="obstacle.top_m"):
        compute_metrics(df, obstacle=SimpleNamespace(x_m=0.0, top_m=np.nan, length_m=20.0,
                                                     clearance_margin_m=10.0))
    with pytest.raises(ValueError, match="obstacle.clearance_margin_m"):
        compute_metrics(df, obstacle=SimpleNamespace(x_m=0.0, top_m=50.0, length_m=20.0))
