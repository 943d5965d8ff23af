"""The simulator's step contract: reset(), step() per controller period, terminated apart from
truncated per agent (as Gymnasium), and the same flight whether stepped or run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coland.api import simulate
from coland.harness.scenario import Limits, ScenarioError, load_scenario
from coland.harness.simulator import Fleet, Simulator

SC1 = load_scenario("scenario1")


def test_step_advances_one_controller_period_and_reports_every_agent():
    sc = SC1.replace(duration_s=2.0)
    sim = Simulator(sc)
    first = sim.reset()
    assert first.tick == 0 and first.status == ("flying",) * 3 and not first.done
    ticks = [sim.step().tick for _ in range(4)]
    div = sc.controller.rate_divisor
    assert ticks == [div, 2 * div, 3 * div, 4 * div], "one controller period per step"
    res = first
    while not res.done:
        res = sim.step()
    assert res.status == ("time_limit",) * 3
    assert res.truncated.all() and not res.terminated.any(), "a time limit truncates"
    assert res.time_s == pytest.approx(sc.duration_s + sc.dt_s), "stopped after the last tick"
    with pytest.raises(RuntimeError, match="over"):
        sim.step()


def test_a_landing_terminates_and_the_others_fly_on():
    # A2 starts lowest; flown without coordination it lands first, the others still fly
    sc = SC1.replace(coordination=dataclasses.replace(SC1.coordination, mode="none"),
                     duration_s=400.0)
    sim = Simulator(sc, record=False)
    res = sim.reset()
    seen_partial = False
    while not res.done:
        res = sim.step()
        if res.terminated.any() and not res.terminated.all():
            seen_partial = True
            i = int(np.flatnonzero(res.terminated)[0])
            assert res.status[i] == "landed" and not res.truncated.any()
            assert all(s == "flying" for k, s in enumerate(res.status) if not res.terminated[k])
    assert seen_partial, "one agent ended while the others kept flying"
    assert res.terminated.all() and not res.truncated.any()


def test_a_crash_is_terminated_not_truncated():
    # a sink-rate limit below any touchdown turns the landing into a crash
    sc = SC1.replace(limits=Limits(max_sink_rate_mps=0.01), duration_s=400.0)
    out = Simulator(sc, record=False)
    res = out.reset()
    while not res.done:
        res = out.step()
    assert set(res.status) == {"crash_sink_rate"} and res.terminated.all()


def test_stepping_equals_running_and_simulate(tmp_path):
    sc = SC1.replace(duration_s=30.0)
    a = Simulator(sc)
    res = a.reset()
    while not res.done:
        res = a.step()
    b = simulate(sc)
    pd_a = a.telemetry()
    assert pd_a.equals(b.telemetry), "the stepped flight is the simulated one"
    assert a.outcome().termination == b.outcome.termination
    assert {k: v.truncated for k, v in b.agents.items()} == {"A1": True, "A2": True, "A3": True}


def test_step_before_reset_and_telemetry_before_the_end_are_errors():
    sim = Simulator(SC1.replace(duration_s=1.0))
    with pytest.raises(RuntimeError, match="reset"):
        sim.step()
    sim.reset()
    with pytest.raises(RuntimeError, match="not over"):
        sim.telemetry()


def test_reused_fdms_must_fit_aircraft_agents_and_step():
    sc = SC1.replace(duration_s=1.0)
    fleet = Fleet(sc.aircraft, 3, sc.dt_s)
    assert Fleet.for_scenario(sc, fleet) is fleet, "fits: reused"
    two = sc.replace(agents=sc.agents[:2], coordination=dataclasses.replace(
        sc.coordination, mode="none", leader=""))
    assert Fleet.for_scenario(two, fleet) is not fleet, "agent count differs: new FDMs"
    assert Fleet.for_scenario(sc.replace(rate_hz=60, log_divisor=3), fleet) is not fleet
    other = Fleet(sc.aircraft, 3, sc.dt_s)
    other.aircraft = "another_aircraft"  # as if built for another aircraft
    assert not other.fits(sc), "another aircraft's FDMs are not reused"


def test_unknown_aircraft_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="aircraft"):
        Simulator(SC1.replace(aircraft="c172"))


def test_reset_refuses_a_seed_the_scenario_does_not_hold():
    sim = Simulator(SC1.replace(duration_s=1.0))
    sim.reset(seed=SC1.seed)  # the scenario's own seed is fine
    with pytest.raises(ValueError, match="scenario"):
        sim.reset(seed=SC1.seed + 1)
