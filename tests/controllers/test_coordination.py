"""Coordinated landing: the paper's two scenarios meet their landing requirements, other
graphs and agent counts land, and bad coordination settings are clear configuration errors."""

from __future__ import annotations

import dataclasses

import pytest

from coland.api import run_scenario
from coland.controllers.coordination import CoordinationConfig
from coland.harness.scenario import AgentIC, ScenarioError, load_scenario


@pytest.fixture(scope="module")
def runs(shipped_flights):
    return {name: shipped_flights[name] for name in ("scenario1", "scenario2")}


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_scenarios_land_together_gently(runs, name):
    m = runs[name].metrics
    f = m["fleet"]
    assert f["landed_all"], f"{name}: every agent lands"
    assert f["touchdown_spread_s"] <= 1.0, f"{name}: touchdowns within 1 s of each other"
    for aid, a in m["agents"].items():
        assert a["touchdown_sink_rate_mps"] <= 1.0, f"{name} {aid}: the flare: sink <= 1 m/s"
        assert a["max_abs_tvc_deg"] <= 15.0, f"{name} {aid}: |δT| within ±15° (Figure 4)"
        assert 0.0 <= a["min_load_factor_g"] and a["max_load_factor_g"] <= 2.0, (
            f"{name} {aid}: load factor within [0, 2] g")
        assert a["max_alpha_dev_deg"] <= 5.0, f"{name} {aid}: α within 5° of its trim"


def test_scenario1_reaches_altitude_consensus(runs):
    df = runs["scenario1"].telemetry
    first_td = df[df["status"] == "landed"]["time_s"].min()
    late = df[(df["status"] == "flying") & (df["time_s"] > first_td - 60.0)
              & (df["time_s"] < first_td - 30.0)]
    spread = late.groupby("tick")["h_m"].agg(lambda h: h.max() - h.min()).max()
    assert spread < 3.0, "a minute before touchdown the 100 m height spread has closed to < 3 m"


def test_scenario2_clears_the_obstacle_by_the_margin(runs):
    sc = runs["scenario2"].scenario
    m = runs["scenario2"].metrics
    for aid, a in m["agents"].items():
        assert a["min_obstacle_clearance_m"] >= sc.obstacle.clearance_margin_m, (
            f"{aid}: passes {sc.obstacle.top_m} m obstacle with >= the scenario's margin")
    assert m["fleet"]["obstacle_cleared_all"] is True


def test_four_agents_on_a_chain_graph_land():
    sc = load_scenario("scenario1")
    agents = sc.agents + (AgentIC(id="A4", altitude_m=490.0, lane_offset_m=120.0),)
    sc = sc.replace(agents=agents,
                    coordination=dataclasses.replace(sc.coordination, graph="chain",
                                                     leader="A3"))
    res = run_scenario(sc, write=False)
    f = res.metrics["fleet"]
    assert f["landed_all"], "four agents over a chain graph, led by A3, all land"
    assert f["touchdown_spread_s"] <= 2.0, "and land close together"


def test_leader_follower_offsets_are_kept():
    sc = load_scenario("scenario2").replace(obstacle=None, duration_s=150.0)
    agents = tuple(dataclasses.replace(a, offset_m=d) for a, d in zip(sc.agents,
                                                                        (0.0, 20.0, -20.0),
                                                                        strict=True))
    df = run_scenario(sc.replace(agents=agents), write=False).telemetry
    late = df[(df["time_s"] > 120.0) & (df["time_s"] < 150.0)]
    h = late.pivot_table(index="tick", columns="agent", values="h_m")
    assert abs((h["A2"] - h["A1"]).mean() - 20.0) < 1.5, "A2 keeps 20 m above the leader"
    assert abs((h["A3"] - h["A1"]).mean() + 20.0) < 1.5, "A3 keeps 20 m below the leader"


@pytest.mark.parametrize(("coordination", "message"), [
    (CoordinationConfig(mode="consensus", leader="A9"), "coordination.leader: 'A9' is not"),
    (CoordinationConfig(mode="consensus", graph="custom",
                        adjacency=((0, 0, 0), (1, 0, 0), (0, 0, 0))),
     "coordination.graph: not connected: A3 cannot hear the leader"),
    (CoordinationConfig(mode="consensus", graph="custom", adjacency=((0, 1), (1, 0))),
     "coordination.adjacency: expected a 3 × 3 matrix"),
    (CoordinationConfig(mode="consensus", graph="custom",
                        adjacency=((0, 0, 0), (1, 0, -1), (1, 0, 0))),
     r"coordination.adjacency\[1\]\[2\]: must be a finite number >= 0"),
    (CoordinationConfig(mode="consensus", adjacency=((0, 0, 0),) * 3),
     "coordination.adjacency: given, but graph is not 'custom'"),
    (CoordinationConfig(mode="swarm"), "coordination.mode: must be one of"),
])
def test_bad_coordination_is_a_clear_configuration_error(coordination, message):
    sc = load_scenario("scenario1")
    with pytest.raises(ScenarioError, match=message):
        sc.replace(coordination=coordination)


def _join_lag(sc) -> tuple[float, float]:
    """Max |ḣ − ḣ_ref| and |h − h_ref| over the first 40 s (the consensus join)."""
    df = run_scenario(sc, write=False, duration_s=40.0).telemetry
    return (float((df["hdot_mps"] - df["hdot_ref_mps"]).abs().max()),
            float((df["h_m"] - df["h_ref_m"]).abs().max()))


def test_path_lead_shortens_the_lag_behind_a_manoeuvring_reference():
    # scenario1.v2: guidance k_h 0.3 deg/m (tuned2's 0.85 halves the unled lag: 0.53 m/s)
    sc = load_scenario("scenario1.v2")
    lead = sc.coordination.gamma_lead_s
    assert lead > 0.0, "the shipped scenario leads its path reference"
    no_lead = sc.replace(coordination=dataclasses.replace(sc.coordination, gamma_lead_s=0.0))
    hd0, h0 = _join_lag(no_lead)
    hd1, h1 = _join_lag(sc)
    # without the lead, ḣ lags a reference accelerating at 1 m/s² by ≈ τ_path · 1 m/s² with
    # τ_path ≈ 0.9 s; a lead of about τ_path removes a first-order lag's share of it
    assert hd0 > 0.6, f"the unled join lags by the path lag: {hd0:.2f} m/s"
    assert hd1 <= 0.75 * hd0, f"the lead cuts the ḣ lag: {hd0:.2f} → {hd1:.2f} m/s"
    assert h1 <= 0.8 * h0, f"and the altitude lag: {h0:.2f} → {h1:.2f} m"


def test_leader_follower_join_meets_table2_step_rows_without_the_obstacle():
    # the obstacle passage is a second excitation; the join alone is the step response
    sc = load_scenario("scenario2").replace(obstacle=None)
    m = run_scenario(sc, write=False).metrics
    followers = [a for a in m["agents"].values() if a["overshoot_pct"] is not None]
    assert len(followers) == 2, "A2 and A3 join the leader"
    for a in followers:
        # plain eq. 12 under the ±1 m/s² bound overshot the 50 m join by ~20 %
        assert a["overshoot_pct"] <= 10.0, "Table 2: PO <= 10 %"
        assert a["steady_state_error"] <= 0.02, "Table 2: SSE <= 0.02"
        assert a["rise_time_s"] <= 30.0, "Table 2: TR <= 30 s"
