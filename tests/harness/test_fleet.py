"""Closed-loop behaviour of the lockstep fleet with the baseline controller stack.

Tolerances come from the physics: on a −3° glide at 46 m/s the sink rate is 46 sin 3° = 2.41 m/s,
so from h0 the touchdown comes after ≈ (h0 − 0.32 m gear height) / 2.41 s at x ≈ h0 / tan 3°.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from coland.api import run_scenario
from coland.controllers.coordination import CoordinationConfig
from coland.harness.scenario import Limits, load_scenario
from coland.harness.simulator import Fleet, Simulator
from coland.records.telemetry_csv import write_csv

SINK = 46.0 * math.sin(math.radians(3.0))
GEAR_M = 0.32  # CG height above the wheels when they touch (aircraft README)


def _pid(sc):
    """The scenario flown by the baseline PID, each agent on its own glide (the shipped
    scenarios fly the fuzzy allocator with coordination)."""
    return sc.replace(controller=dataclasses.replace(sc.controller, longitudinal="pid"),
                      coordination=CoordinationConfig())


def _fly(sc, fleet=None):
    sim = Simulator(sc, fleet=fleet)
    out = sim.run()
    return out, sim.telemetry()


@pytest.fixture(scope="module")
def full_scenario1():
    return run_scenario(_pid(load_scenario("scenario1")), write=False)


@pytest.mark.parametrize("controller", ["pid", "fuzzy"])
def test_sixty_second_glide_holds_gamma_and_speed(controller):
    sc = load_scenario("scenario1").replace(duration_s=60.0, coordination=CoordinationConfig())
    sc = sc.replace(controller=dataclasses.replace(sc.controller, longitudinal=controller))
    out, df = _fly(sc)
    assert out.termination == ["time_limit"] * 3, "60 s from 460-560 m: nobody lands"
    assert np.abs(df["gamma_deg"] + 3.0).max() <= 0.5, "gamma within ±0.5° of −3° throughout"
    assert np.abs(df["speed_mps"] - 46.0).max() <= 1.0, "speed within ±1 m/s of 46 m/s"
    assert np.abs(df["h_m"] - df["h_ref_m"]).max() < 1.0, "altitude tracks the glide slope"
    if controller == "pid":
        assert df["tvc_deg"].abs().max() == 0.0, "the baseline leaves the TVC at trim (0°)"


@pytest.mark.parametrize("divisor", [1, 2, 4])
def test_glide_holds_at_other_controller_rates(divisor):
    sc = _pid(load_scenario("scenario1")).replace(duration_s=30.0)
    sc = sc.replace(controller=dataclasses.replace(sc.controller, rate_divisor=divisor))
    _, df = _fly(sc)
    assert np.abs(df["gamma_deg"] + 3.0).max() <= 0.5, f"gamma held with divisor {divisor}"
    assert df["phi_deg"].abs().max() < 1.0, f"wings stay level with divisor {divisor}"


def test_scenario1_lands_every_agent_where_the_glide_meets_the_ground(full_scenario1):
    m = full_scenario1.metrics
    assert m["fleet"]["landed_all"], "all three agents land"
    for a in full_scenario1.scenario.agents:
        am = m["agents"][a.id]
        t_expected = (a.altitude_m - GEAR_M) / SINK
        x_expected = (a.altitude_m - GEAR_M) / math.tan(math.radians(3.0))
        assert am["touchdown_time_s"] == pytest.approx(t_expected, rel=0.01), (
            f"{a.id}: touchdown after (h0 - gear)/(V sin 3°)")
        assert am["touchdown_x_m"] == pytest.approx(x_expected, rel=0.01), (
            f"{a.id}: touchdown where the 3° glide meets the ground")
        assert am["touchdown_sink_rate_mps"] == pytest.approx(SINK, abs=0.8), (
            f"{a.id}: no flare yet, so the sink rate is about the glide's 2.4 m/s")
        assert am["J2"] == 0.0, f"{a.id}: TVC never moves with the baseline"
        assert am["J1"] > 0.0, f"{a.id}: the elevator works"
    spread = m["fleet"]["touchdown_spread_s"]
    assert spread == pytest.approx(100.0 / SINK, rel=0.02), (
        "no coordination yet: touchdowns spread by the 100 m height difference / sink rate")


def test_agent_flies_the_same_alone_or_with_others():
    # without coordination: this checks that the FDM instances do not interact
    sc = load_scenario("scenario1").replace(duration_s=20.0, coordination=CoordinationConfig())
    alone = sc.replace(agents=(sc.agents[2],))
    _, df3 = _fly(sc)
    _, df1 = _fly(alone)
    a3 = df3[df3["agent"] == "A3"].drop(columns=["agent"]).reset_index(drop=True)
    a1 = df1.drop(columns=["agent"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(a3, a1, check_exact=True, obj="A3 alone vs in the fleet")


def test_same_scenario_twice_gives_byte_identical_telemetry(tmp_path):
    sc = load_scenario("scenario1").replace(duration_s=15.0)
    fleet = Fleet(sc.aircraft, len(sc.agents), sc.dt_s)
    paths = []
    for k, f in enumerate([fleet, fleet, None]):  # reused fleet twice, then a fresh one
        _, df = _fly(sc, f)
        p = tmp_path / f"run{k}.csv"
        write_csv(df, p)
        paths.append(p.read_bytes())
    assert paths[0] == paths[1], "a reused fleet reruns byte-identically"
    assert paths[0] == paths[2], "a fresh fleet gives the same bytes as a reused one"


def test_other_ic_on_a_reused_fleet_does_not_leak_into_the_next_run(tmp_path):
    sc = load_scenario("scenario1").replace(duration_s=10.0)
    other = sc.replace(agents=tuple(dataclasses.replace(a, altitude_m=a.altitude_m + 37.0)
                                    for a in sc.agents))
    fleet = Fleet(sc.aircraft, 3, sc.dt_s)
    _, first = _fly(sc, fleet)
    _fly(other, fleet)
    _, again = _fly(sc, fleet)
    pd.testing.assert_frame_equal(first, again, check_exact=True,
                                  obj="same IC after flying another IC")


def test_effort_is_the_full_rate_integral_of_the_deviation_from_trim_squared():
    sc = _pid(load_scenario("scenario1")).replace(duration_s=8.0, log_divisor=1)
    sc = sc.replace(agents=(dataclasses.replace(sc.agents[0], theta_deg=7.0),))  # a transient
    _, df = _fly(sc)
    # FCS step k integrates f_k = (de_k - trim written at tick k-1)^2 by the trapezoid rule
    el = df["elevator_deg"].to_numpy()
    trim = df["elevator_trim_deg"].to_numpy()
    f = np.empty_like(el)
    f[0] = (el[0] - trim[0]) ** 2
    f[1:] = (el[1:] - trim[:-1]) ** 2
    j1 = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * sc.dt_s)])
    assert df["J1_cum"].iloc[-1] > 1.0, "the 1.8° pitch-up transient costs elevator effort"
    np.testing.assert_allclose(df["J1_cum"].to_numpy(), j1, rtol=1e-9, atol=1e-12,
                               err_msg="J1 = trapezoid of (de - de_trim)^2 at 120 Hz, deg^2 s")
    assert abs(trim[-1] - trim[0]) > 1e-4, "the trim follows the height (it is scheduled)"


def test_obstacle_without_avoidance_is_hit_by_the_leader():
    sc = _pid(load_scenario("scenario2"))
    out, df = _fly(sc)
    term = dict(zip(sc.agent_ids, out.termination, strict=True))
    # A1 from 560 m is at 560 − 10333·tan 3° ≈ 18.5 m at the obstacle (top 50 m): it hits it.
    assert term["A1"] == "crash_obstacle", "the baseline does not avoid the obstacle"
    assert term["A2"] == term["A3"] == "landed", "A2/A3 touch down before the obstacle"
    last = df[df["agent"] == "A1"].iloc[-1]
    ob = sc.obstacle
    assert abs(last["x_m"] - ob.x_m) <= ob.length_m / 2, "the crash row is over the obstacle"
    assert last["h_m"] < ob.top_m, "below the obstacle's top"
    assert out.min_obstacle_clearance_m[0] < 0.0, "negative clearance recorded"


def test_envelope_exit_ends_the_run_with_its_reason():
    sc = load_scenario("scenario1").replace(duration_s=5.0, limits=Limits(max_alpha_deg=5.0))
    out, df = _fly(sc)
    assert out.termination == ["diverged_alpha"] * 3, "alpha 8.2° > 5° limit"
    assert (df.groupby("agent")["tick"].max() == 0).all(), "ended at the first check"


def test_time_limit_is_recorded_per_agent():
    sc = load_scenario("scenario1").replace(duration_s=1.0)
    out, df = _fly(sc)
    assert out.termination == ["time_limit"] * 3, "still flying after 1 s"
    last = df.groupby("agent").tail(1)
    assert (last["status"] == "time_limit").all(), "the last row holds the reason"
    assert (last["tick"] == sc.n_ticks).all(), "at the final tick"
