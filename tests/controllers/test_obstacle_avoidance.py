"""Every agent avoids every obstacle, whatever the coordination mode and the graph, with the
clearance margin (``controllers/coordination.py``: the repulsion of eq. 12 and the floor that
every agent's reference keeps, ``FLOOR_BUFFER_M``).

Found by a user, from the README alone: five aircraft on a ring in consensus, an obstacle
taller than scenario2's and nearer the threshold — before the floor, the followers (and, near
the end of its glide, the leader) ended ``crash_obstacle`` with exit code 0.
"""

from __future__ import annotations

import dataclasses

import pytest

from coland.api import simulate
from coland.harness.scenario import AgentIC, Obstacle, Scenario

HEIGHTS = (560.0, 460.0, 510.0, 600.0, 480.0)


def five(mode: str, graph: str, x_m: float, top_m: float) -> Scenario:
    agents = tuple(AgentIC(id=f"A{k + 1}", altitude_m=h, lane_offset_m=60.0 * (k - 2))
                   for k, h in enumerate(HEIGHTS))
    sc = Scenario(name="five", agents=agents, duration_s=400.0,
                  obstacle=Obstacle(x_m=x_m, top_m=top_m))
    return sc.replace(coordination=dataclasses.replace(sc.coordination, mode=mode, graph=graph),
                      controller=dataclasses.replace(sc.controller, longitudinal="fuzzy"))


def _check(sc: Scenario) -> None:
    m = simulate(sc).metrics
    margin = sc.obstacle.clearance_margin_m
    for a, am in m["agents"].items():
        assert am["termination"] == "landed", f"{a}: {am['termination']}"
        assert am["min_obstacle_clearance_m"] >= margin, (
            f"{a}: cleared by {am['min_obstacle_clearance_m']:.1f} m < margin {margin} m")
        assert am["touchdown_sink_rate_mps"] <= 1.0, f"{a}: gentle touchdown"
    assert m["fleet"]["obstacle_cleared_all"] is True


def test_five_on_a_ring_clear_a_tall_obstacle_near_the_threshold():
    # the leader's glide is at ≈ 560 − 11000 tan 3° ≈ -16 m there: it must climb 86 m
    _check(five("consensus", "ring", 11000.0, 70.0))


@pytest.mark.slow
@pytest.mark.parametrize(("mode", "graph"), [
    ("none", "complete"), ("leader_follower", "complete"), ("consensus", "complete"),
    ("consensus", "star"), ("consensus", "chain"), ("consensus", "ring")])
@pytest.mark.parametrize(("x_m", "top_m"), [(9000.0, 80.0), (11000.0, 70.0), (6000.0, 150.0)])
def test_every_mode_and_graph_clears_every_obstacle(mode, graph, x_m, top_m):
    _check(five(mode, graph, x_m, top_m))
