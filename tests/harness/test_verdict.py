"""The run's verdict fails on a crash, a strike, an obstacle hit, an obstacle passed below the
margin, a loss of separation or an agent that did not land — and passes the shipped scenarios.

Found by a user: three aircraft on one lane reached 0.0 m separation and the run still reported
``landed_all`` yes with exit code 0.
"""

from __future__ import annotations

import pytest

from coland.analysis.verdict import verdict
from coland.api import simulate
from coland.harness.scenario import AgentIC, Scenario


def _agents(**terms):
    return {a: {"termination": t, "min_obstacle_clearance_m": None} for a, t in terms.items()}


def test_all_landed_and_apart_passes():
    assert verdict(_agents(A1="landed", A2="landed"), {"separation_events": []}, None) == {
        "passed": True, "failures": []}


@pytest.mark.parametrize("reason", ["crash_sink_rate", "nose_gear_first", "tail_strike",
                                    "nose_strike", "crash_obstacle", "diverged_alpha",
                                    "time_limit"])
def test_any_other_ending_fails_naming_the_agent(reason):
    v = verdict(_agents(A1="landed", A2=reason), {"separation_events": []}, None)
    assert not v["passed"] and len(v["failures"]) == 1
    assert v["failures"][0].startswith("A2: ") and reason in v["failures"][0]


def test_loss_of_separation_fails_even_when_every_agent_landed():
    ev = [{"agents": ["A1", "A2"], "time_s": 12.0, "distance_m": 0.0}]
    v = verdict(_agents(A1="landed", A2="landed"), {"separation_events": ev}, None)
    assert v == {"passed": False,
                 "failures": ["A1-A2: loss of separation (0.0 m at 12.0 s)"]}


def test_an_obstacle_passed_below_the_margin_fails():
    agents = _agents(A1="landed", A2="landed")
    agents["A2"]["min_obstacle_clearance_m"] = 4.0
    v = verdict(agents, {"separation_events": []}, 10.0)
    assert v["failures"] == ["A2: cleared the obstacle by 4.0 m, less than the margin 10 m"]


def test_three_on_one_lane_fail_for_their_separation():
    agents = tuple(AgentIC(id=f"A{k + 1}", altitude_m=500.0 - 50.0 * k) for k in range(3))
    m = simulate(Scenario(name="one_lane", agents=agents, duration_s=40.0)).metrics
    v = m["fleet"]["verdict"]
    assert not v["passed"]
    lost = [f for f in v["failures"] if "loss of separation" in f]
    assert len(lost) == 3, "every pair came closer than 20 m"


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_the_shipped_scenarios_pass(shipped_flights, name):
    assert shipped_flights[name].metrics["fleet"]["verdict"] == {"passed": True, "failures": []}


def test_run_check_makes_the_exit_code_follow_the_verdict(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    coland = Path(sys.executable).with_name("coland")
    lane = tmp_path / "lane.toml"
    lane.write_text('name = "one_lane"\nduration_s = 40.0\n' + "".join(
        f'[[agents]]\nid = "A{k + 1}"\naltitude_m = {500.0 - 50.0 * k}\n' for k in range(3)))
    for args, code in (([], 0), (["--check"], 1)):
        res = subprocess.run([str(coland), "run", str(lane), "--no-figures", "--out",
                              str(tmp_path / f"r{code}"), *args], capture_output=True,
                             text=True, timeout=300, check=False)
        assert res.returncode == code, (args, res.stderr)
        assert res.stdout.splitlines()[-1].startswith("verdict: FAILED — "), res.stdout
        assert (tmp_path / f"r{code}" / "metrics.json").is_file(), "the run is kept"
