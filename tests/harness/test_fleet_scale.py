"""Large fleets: the agent-major tick loop (coland/harness/period.py) flies exactly what the
tick-by-tick loop flies, and a 20-agent ring with a gain fitted to its graph lands together."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from fleet_support import fleet_agents, fleet_scenario, positions

from coland.analysis.metrics import compute_metrics
from coland.api import simulate
from coland.controllers.graph import adjacency, consensus_time_s, cut_off, fitted_gain
from coland.harness.faults import FaultConfig
from coland.harness.scenario import Scenario, ScenarioError, load_scenario
from coland.harness.sensors import SensorsConfig
from coland.harness.simulator import Simulator

# five agents a few metres up: they flare and touch down at different ticks (two of them from
# the same height, on different lanes), with every tick near the ground kept
LOW_M = (30.0, 18.0, 24.0, 18.0, 12.0)


def low_fleet(duration_s: float, **changes: object) -> Scenario:
    sc = fleet_scenario(5, "ring")
    agents = tuple(dataclasses.replace(a, altitude_m=h)
                   for a, h in zip(sc.agents, LOW_M, strict=True))
    return sc.replace(agents=agents, duration_s=duration_s, **changes)


def fly(sc: Scenario, tick_major: bool) -> tuple[pd.DataFrame, object, list, list]:
    """Telemetry, outcome, the reference's agent_ended calls and the snapshot after every
    controller period, flown through ``step()`` (agent-major) or tick by tick (``_advance``)."""
    sim = Simulator(sc)
    sim.reset()
    calls: list[tuple[int, str]] = []
    told = sim._ended
    sim._ended = lambda i, reason: (calls.append((i, reason)), told and told(i, reason))
    snaps = []
    if tick_major:
        tick, cdiv = 0, sc.controller.rate_divisor
        while True:
            stop = sim._advance(tick)
            if stop or tick >= sc.n_ticks:
                break
            tick += 1
            if tick % cdiv == 0:
                snaps.append(sim.state.copy())
        sim._tick = tick + 1
        sim._close()
    else:
        while not sim.step().done:
            snaps.append(sim.state.copy())
    return sim.telemetry(), sim.outcome(), calls, snaps


CASES = {
    # every tick logged (rows between controller ticks), the time limit inside a period
    "contacts, log every tick": lambda: low_fleet(24.0 + 1 / 120, log_divisor=1),
    "all land": lambda: low_fleet(40.0, log_divisor=2),
    "sensors": lambda: low_fleet(40.0, log_divisor=2, sensors=SensorsConfig()),
    "turbulence and shear": lambda: low_fleet(
        40.0, atmosphere=load_scenario("scenario1-turbulence").atmosphere),
    # the reference hears of every agent that ends (agent_ended) over lossy links
    "measured feedback over links": lambda: low_fleet(
        40.0, log_divisor=2, coordination=load_scenario("scenario1-links").coordination),
    # tick by tick while the fault waits and while it jams, agent by agent in between
    "fault": lambda: low_fleet(40.0, log_divisor=1, faults=(FaultConfig(
        agent="A3", actuator="elevator", kind="stuck", at_time_s=2.0, angle_deg=-2.0),)),
}


@pytest.mark.parametrize("case", CASES)
def test_agent_major_flies_exactly_as_tick_by_tick(case):
    sc = CASES[case]()
    t_a, out_a, calls_a, snaps_a = fly(sc, tick_major=False)
    t_b, out_b, calls_b, snaps_b = fly(sc, tick_major=True)
    pd.testing.assert_frame_equal(t_a, t_b, check_exact=True)
    assert out_a == out_b
    assert calls_a == calls_b and len(calls_a) == 5
    assert len(snaps_a) == len(snaps_b)
    for a, b in zip(snaps_a, snaps_b, strict=True):
        np.testing.assert_array_equal(a, b)
    if case != "contacts, log every tick":
        # every agent ends on a contact (the fault makes one a nose strike)
        assert "landed" in out_a.termination and "time_limit" not in out_a.termination
    else:
        assert {"landed", "time_limit"} <= set(out_a.termination)
        assert sc.n_ticks % sc.controller.rate_divisor != 0


def test_fleet_layout():
    agents = fleet_agents(20)
    lanes = [a.lane_offset_m for a in agents]
    assert np.allclose(np.diff(lanes), 60.0) and lanes[0] == -lanes[-1]
    assert {a.altitude_m for a in agents} == {460.0, 510.0, 560.0}
    sc = load_scenario("scenario1")
    assert [(a.altitude_m, a.lane_offset_m) for a in fleet_agents(3)] == [
        (a.altitude_m, a.lane_offset_m) for a in sc.agents], "N = 3 is scenario 1's fleet"
    # a geometric fleet's graph reaches the leader at its radius, not at a shorter range
    A = adjacency("geometric", 20, 0, positions=positions(agents), radius_m=130.0)
    assert cut_off(A, 0) == []
    assert cut_off(adjacency("geometric", 20, 0, positions=positions(agents), radius_m=70.0),
                   0) != []
    sc = fleet_scenario(20, "geometric")
    assert np.array_equal(sc.coordination.adjacency_matrix(sc.agent_ids, positions(agents)), A)


def test_a_follower_out_of_radio_range_is_a_scenario_error():
    sc = fleet_scenario(5, "geometric")
    far = dataclasses.replace(sc.agents[4], lane_offset_m=400.0)  # 340 m across, 100 m lower
    with pytest.raises(ScenarioError, match=r"coordination\.radius_m: A5 is out of range of "
                       r"every agent \(nearest A4 at 354\.4 m > radius_m 130 m\)$"):
        sc.replace(agents=(*sc.agents[:4], far))
    # in range of somebody, but the cluster cannot reach the leader: the graph's message
    cut = tuple(dataclasses.replace(a, lane_offset_m=a.lane_offset_m + 1000.0 * (i >= 3))
                for i, a in enumerate(sc.agents))
    with pytest.raises(ScenarioError, match="coordination.graph: not connected: A4, A5 cannot "
                       "hear the leader A1"):
        sc.replace(agents=cut)


# the gain fitted to a 10 s consensus time, k = max(1/λ_min, ‖L_FF⁻¹1‖∞)/T: a ring's slowest
# grounded mode has λ_min = 0.0246 (1/λ_min = 40.6), but its middle follower, 10 hops from the
# leader either way, lags by ‖L_FF⁻¹1‖∞ / k = 50/k, so k = 5.0/s; a directed chain of 19
# followers lags like an Erlang of order 19 (‖L_FF⁻¹1‖∞ = 19, λ_min = 1), so k = 1.9/s
FITTED_K = {"ring": 5.0, "chain": 1.9}


@pytest.mark.parametrize("graph", FITTED_K)
def test_the_gain_is_fitted_to_the_graph(graph):
    sc = fleet_scenario(20, graph, consensus_time_s=10.0)
    A = sc.coordination.adjacency_matrix(sc.agent_ids)
    dt = sc.dt_s * sc.controller.rate_divisor
    k = fitted_gain(A, 0, 10.0, dt, 10.0)
    assert consensus_time_s(A, 0, k) <= 10.0 + 1e-9
    sim = Simulator(sc, record=False)
    sim.reset()
    assert sim.stack.reference.k_consensus_ps == k == pytest.approx(FITTED_K[graph])
    assert sim.stack.reference._pvec[16] == 1.0, "a fitted gain closes within braking reach"


@pytest.mark.parametrize("graph", [
    # the case: at k = 0.1/s a 20-agent ring lands ~6 s apart (its slowest consensus
    # mode takes 500 s); 7 s of flight, in the slow suite to keep this file's default part short
    pytest.param("ring", marks=pytest.mark.slow),
    # the worst of the four graphs (every follower a hop further from the leader): at k = 0.1/s
    # it lands 3.8 s apart; at the fitted 1.9/s without the braking reach of 98bf3af, 55 s
    "chain",
])
@pytest.mark.slow
def test_twenty_agents_land_together_with_the_fitted_gain(graph):
    """20 agents in still air, reference feedback, consensus_time_s = 10 s: every agent lands,
    within 1 s of each other (0.0 s measured on both graphs), with no separation event."""
    sc = fleet_scenario(20, graph, consensus_time_s=10.0)
    f = simulate(sc)
    fleet = f.metrics["fleet"]
    assert fleet["landed_all"], {a: m["termination"] for a, m in f.metrics["agents"].items()}
    assert fleet["touchdown_spread_s"] <= 1.0
    assert fleet["separation_events"] == []
    assert fleet["min_separation_m"] > sc.limits.separation_threshold_m


@pytest.mark.slow
def test_a_chain_without_the_braking_reach_does_not_land_together():
    """Why the fitted gain needs the braking reach: the same chain with it switched off (the
    reference's parameter 16) overshoots at the 1 m/s² bound agent after agent."""
    sc = fleet_scenario(20, "chain", consensus_time_s=10.0)
    sim = Simulator(sc)
    sim.reset()
    sim.stack.reference._pvec[16] = 0.0
    while not sim.step().done:
        pass
    spread = compute_metrics(sim.telemetry())["fleet"]["touchdown_spread_s"]
    assert spread is None or spread > 10.0
