"""Landing metrics on small hand-built telemetry tables with answers computed by hand."""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from coland.harness.metrics import compute_metrics
from coland.harness.rundir import write_json
from coland.harness.telemetry import COLUMNS, read_telemetry, write_csv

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
