"""Large fleets for tests and ``bench/bench_fleet.py``: N agents abreast on parallel lanes 60 m
apart (the separation threshold is 20 m), all at the same along-track start, their altitudes
cycling through scenario 1's 560 / 460 / 510 m (so N = 3 is scenario 1's fleet, and however
large N is only three initial conditions are trimmed); the first agent leads.

``graph = "geometric"`` flies with ``radius_m`` = :data:`GEOMETRIC_RADIUS_M` unless given;
``consensus_time_s`` fits the consensus gain to the graph
(:func:`coland.controllers.graph.fitted_gain`).
"""

from __future__ import annotations

import dataclasses

from coland.harness.scenario import AgentIC, Scenario, load_scenario

LANE_SPACING_M = 60.0
ALTITUDES_M = (560.0, 460.0, 510.0)
GEOMETRIC_RADIUS_M = 130.0
"""Radio range of the geometric fleets: a lane neighbour is 78 m (50 m higher or lower) or
117 m (100 m) away, two lanes over 130 m (50 m), so each agent hears one to three agents on
either side."""


def fleet_agents(n: int) -> tuple[AgentIC, ...]:
    """n agents on lanes 60 m apart, centred on the runway axis, altitudes cycling 560/460/510."""
    return tuple(AgentIC(id=f"A{i + 1}", altitude_m=ALTITUDES_M[i % 3],
                         lane_offset_m=LANE_SPACING_M * (i - (n - 1) / 2.0))
                 for i in range(n))


def positions(agents: tuple[AgentIC, ...]) -> list[tuple[float, float, float]]:
    """Each agent's initial (x, lane offset, altitude) [m]: what a geometric graph is built on."""
    return [(a.x_m, a.lane_offset_m, a.altitude_m) for a in agents]


def fleet_scenario(n: int, graph: str = "ring", *, duration_s: float | None = None,
                   consensus_time_s: float = 0.0, k_consensus_ps: float | None = None,
                   radius_m: float = GEOMETRIC_RADIUS_M, base: str = "scenario1") -> Scenario:
    """``base`` (scenario 1: consensus, no obstacle) with n fleet agents over ``graph``."""
    sc = load_scenario(base)
    agents = fleet_agents(n)
    c = dataclasses.replace(sc.coordination, graph=graph, consensus_time_s=consensus_time_s,
                            radius_m=radius_m if graph == "geometric" else 0.0)
    if k_consensus_ps is not None:
        c = dataclasses.replace(c, k_consensus_ps=k_consensus_ps)
    sc = sc.replace(name=f"fleet{n}-{graph}", agents=agents, coordination=c)
    return sc if duration_s is None else sc.replace(duration_s=duration_s)
