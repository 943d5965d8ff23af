"""Issue 12 §5: 20 agents coordinating on what they hear land together in still air.

Measured feedback feeds the neighbours' broadcast rates forward (controllers/measured.py), so at
the paper's k = 0.1 /s the fleet agrees whatever the graph; the goal is the issue's: touchdown
spread <= 1 s, every agent landed, no loss of separation (lanes 60 m apart, threshold 20 m).
"""

from __future__ import annotations

import dataclasses

import pytest
from fleet_support import fleet_scenario

from coland.api import simulate

SPREAD_GOAL_S = 1.0  # issue 12 §5


def _fly(graph: str, n: int = 20):
    sc = fleet_scenario(n, graph)
    sc = sc.replace(coordination=dataclasses.replace(sc.coordination, feedback="measured"))
    return simulate(sc).metrics


def _check(m) -> None:
    fleet = m["fleet"]
    terms = {a: v["termination"] for a, v in m["agents"].items()}
    assert set(terms.values()) == {"landed"}, terms
    assert fleet["touchdown_spread_s"] <= SPREAD_GOAL_S, fleet["touchdown_spread_s"]
    assert fleet["separation_events"] == []
    # parallel lanes 60 m apart: nobody leaves its lane by more than a third of the spacing
    assert fleet["min_separation_m"] >= 40.0


@pytest.mark.slow
def test_twenty_agents_on_a_ring_land_together():
    """A 20-ring, whose first-order consensus at k = 0.1 /s needs ~400 s (graph.py)."""
    _check(_fly("ring"))


@pytest.mark.slow
@pytest.mark.parametrize("graph", ["geometric", "chain", "star", "complete"])
def test_twenty_agents_land_together_on_every_graph(graph):
    _check(_fly(graph))


def test_a_gain_fitted_for_reference_feedback_is_refused_in_measured_feedback():
    from coland.harness.scenario import ScenarioError

    sc = fleet_scenario(5, "ring")
    with pytest.raises(ScenarioError, match="coordination.consensus_time_s: fits the gain"):
        sc.replace(coordination=dataclasses.replace(sc.coordination, feedback="measured",
                                                    consensus_time_s=10.0))


def test_a_leader_follower_file_may_name_its_graph_only_in_measured_feedback(tmp_path):
    """In measured feedback the graph carries the links, so a leader-follower file names it;
    in reference feedback every follower tracks the leader's reference and a graph would be
    ignored (one line naming the field)."""
    from coland.harness.scenario import ScenarioError, load_scenario

    text = (load_path("scenario2").read_text(encoding="utf-8")
            .replace('mode = "leader_follower"', 'mode = "leader_follower"\ngraph = "chain"'))
    ref = tmp_path / "ref.toml"
    ref.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError, match="coordination.graph: has no effect"):
        load_scenario(ref)
    measured = tmp_path / "measured.toml"
    measured.write_text(text.replace('graph = "chain"', 'graph = "chain"\nfeedback = "measured"'),
                        encoding="utf-8")
    sc = load_scenario(measured)
    assert sc.coordination.graph == "chain" and sc.coordination.feedback == "measured"


def load_path(name: str):
    """The file of a shipped scenario's latest version."""
    from pathlib import Path

    import coland.scenarios
    from coland.harness.scenario.load import resolve_shipped

    return Path(coland.scenarios.__file__).parent / f"{resolve_shipped(name)}.toml"
