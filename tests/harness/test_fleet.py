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
from coland.controllers import signals as sig
from coland.controllers.coordination import CoordinationConfig
from coland.harness.atmosphere import AtmosphereConfig, TurbulenceConfig, WindConfig
from coland.harness.scenario import Limits, load_scenario
from coland.harness.simulator import Fleet, Simulator
from coland.records.telemetry_csv import write_csv

SINK = 46.0 * math.sin(math.radians(3.0))
GEAR_M = 0.32  # CG height above the wheels when they touch (aircraft README)


def _pid(sc):
    """The scenario flown by the baseline PID, each agent on its own glide (the shipped
    scenarios fly the fuzzy allocator with coordination)."""
    return sc.replace(controller=dataclasses.replace(sc.controller, longitudinal="pid"),
                      coordination=CoordinationConfig(mode="none"))


def _fly(sc, fleet=None):
    sim = Simulator(sc, fleet=fleet)
    out = sim.run()
    return out, sim.telemetry()


@pytest.fixture(scope="module")
def full_scenario1():
    return run_scenario(_pid(load_scenario("scenario1")), write=False)


@pytest.mark.parametrize("controller", ["pid", "fuzzy"])
def test_sixty_second_glide_holds_gamma_and_speed(controller):
    sc = load_scenario("scenario1").replace(duration_s=60.0,
                                            coordination=CoordinationConfig(mode="none"))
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


def test_scenario1_without_coordination_lands_each_agent_after_its_glide_and_flare(
        full_scenario1):
    """Each agent flies its own 3° glide down to the flare height (25 m of wheel height), then
    the flare envelope w + h_c = (25 + h_c) e^(−t/τ) with τ = 25 / (sink − 0.3) and h_c = 0.3 τ
    takes it to a 0.3 m/s touchdown after t_f = τ ln((25 + h_c)/h_c) ≈ 24.7 s. The aircraft
    lags its reference by about a second and its sink at the IC is not yet the glide's, so the
    times are checked to 3 s (one lag plus the start) and positions to V · 3 s."""
    m = full_scenario1.metrics
    assert m["fleet"]["landed_all"], "all three agents land"
    tau = 25.0 / (SINK - 0.3)
    h_c = 0.3 * tau
    t_flare = tau * math.log((25.0 + h_c) / h_c)
    for a in full_scenario1.scenario.agents:
        am = m["agents"][a.id]
        t_glide = (a.altitude_m - GEAR_M - 25.0) / SINK
        x_expected = (a.altitude_m - GEAR_M - 25.0) / math.tan(math.radians(3.0)) + \
            46.0 * t_flare
        assert am["touchdown_time_s"] == pytest.approx(t_glide + t_flare, abs=3.0), (
            f"{a.id}: touchdown after its glide and the flare")
        assert am["touchdown_x_m"] == pytest.approx(x_expected, abs=46.0 * 3.0), (
            f"{a.id}: touchdown where its glide and flare meet the ground")
        assert am["touchdown_sink_rate_mps"] == pytest.approx(0.3, abs=0.2), (
            f"{a.id}: the flare always flies: a gentle 0.3 m/s touchdown")
        assert am["J2"] == 0.0, f"{a.id}: TVC never moves with the baseline"
        assert am["J1"] > 0.0, f"{a.id}: the elevator works"
    spread = m["fleet"]["touchdown_spread_s"]
    assert spread == pytest.approx(100.0 / SINK, rel=0.02), (
        "no coordination: touchdowns spread by the 100 m height difference / sink rate")


def test_agent_flies_the_same_alone_or_with_others():
    # without coordination: this checks that the FDM instances do not interact
    sc = load_scenario("scenario1").replace(duration_s=20.0,
                                            coordination=CoordinationConfig(mode="none"))
    alone = sc.replace(agents=(sc.agents[2],))
    _, df3 = _fly(sc)
    _, df1 = _fly(alone)
    a3 = df3[df3["agent"] == "A3"].drop(columns=["agent"]).reset_index(drop=True)
    a1 = df1.drop(columns=["agent"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(a3, a1, check_exact=True, obj="A3 alone vs in the fleet")


TURBULENT = AtmosphereConfig(turbulence=TurbulenceConfig(model="milspec", intensity="severe"),
                             wind=WindConfig(speed_mps=6.0, from_deg=20.0))


@pytest.mark.parametrize("atmosphere", [AtmosphereConfig(), TURBULENT], ids=["still", "turbulent"])
def test_same_scenario_twice_gives_byte_identical_telemetry(tmp_path, atmosphere):
    """Also in turbulence and sheared wind: JSBSim does not re-seed at a reset, so the harness
    writes every agent's seed before it (harness/atmosphere.py)."""
    sc = load_scenario("scenario1").replace(duration_s=15.0, atmosphere=atmosphere)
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


class _TrimHold:
    """An open-loop longitudinal controller: the elevator at the trim of the current height,
    the nozzle at 0 — the aircraft flies its trim glide and ignores its reference."""

    def reset(self, trim):
        pass

    def step(self, X, R, U, dt_s):
        U[:, sig.ELEVATOR] = R[:, sig.ELEV_TRIM]
        U[:, sig.TVC] = 0.0


def test_an_aircraft_that_ignores_its_reference_hits_the_obstacle():
    # v1: brake off, the throttle near idle, the open-loop glide stays at -3.03 deg. With v2's
    # managed brake out (throttle ~0.48) the same open loop steepens to -3.48 deg by 210 s (the
    # autothrottle holds the speed, nothing holds gamma) and A1 lands short of the obstacle.
    sc = load_scenario("scenario2.v1")
    sim = Simulator(sc, longitudinal=_TrimHold())
    out = sim.run()
    df = sim.telemetry()
    term = dict(zip(sc.agent_ids, out.termination, strict=True))
    # A1 from 560 m is at 560 − 10333·tan 3° ≈ 18.5 m at the obstacle (top 50 m): it hits it.
    assert term["A1"] == "crash_obstacle", "flying the trim glide, A1 hits the obstacle"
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


def test_aero_scale_scales_the_pitching_moment_by_its_factors():
    """At the IC (same state, same controls) the aircraft file's pitching moment
    qS c̄ (Cm0 + Cmα α + Cmq q̂ + Cmδe δe) differs by exactly qS c̄ ((f_α − 1) Cmα α +
    (f_δe − 1) Cmδe δe): the factors scale those two terms and nothing else."""
    sc = load_scenario("scenario1")
    nominal = Simulator(sc)
    nominal.reset()
    scaled = Simulator(sc.replace(aero_scale={"Cmalpha": 1.08, "Cmde": 0.9}))
    scaled.reset()
    for a0, a1 in zip(nominal.fleet.agents, scaled.fleet.agents, strict=True):
        f0, f1 = a0.fdm, a1.fdm
        assert f1["aero/coef/Cmalpha"] == 1.08 * -0.38 and f1["aero/coef/Cmde"] == 0.9 * -0.5
        assert f1["aero/coef/Cm0"] == f0["aero/coef/Cm0"], "unscaled terms as loaded"
        alpha, de = f0["aero/alpha-rad"], f0["fcs/elevator-pos-rad"]
        assert (f1["aero/alpha-rad"], f1["fcs/elevator-pos-rad"]) == (alpha, de), "same IC"
        qsc = f0["aero/qbar-area"] * f0["metrics/cbarw-ft"]
        want = qsc * (0.08 * -0.38 * alpha + (0.9 - 1.0) * -0.5 * de)
        got = f1["aero/moment/pitch_lbsft"] - f0["aero/moment/pitch_lbsft"]
        assert abs(want) > 0.01 * abs(f0["aero/moment/pitch_lbsft"] - qsc * f0["aero/coef/Cm0"])
        assert got == pytest.approx(want, rel=1e-9)


def test_scaled_aerodynamics_are_restored_at_the_next_reset(tmp_path):
    """A reused fleet flies the next sample exactly as a fresh one; an empty aero_scale writes
    no property at all."""
    sc = load_scenario("scenario1").replace(duration_s=6.0)
    a = sc.replace(aero_scale={"Cmalpha": 1.1, "CD0": 0.9})
    b = sc.replace(aero_scale={"Cmalpha": 0.95})
    fleet = Fleet(sc.aircraft, 3, sc.dt_s)
    _, flown_a = _fly(a, fleet)
    _, reused = _fly(b, fleet)
    assert fleet.agents[0].fdm["aero/coef/CD0"] == pytest.approx(0.0455189, rel=1e-12), \
        "a factor of the previous run is gone"
    _, fresh = _fly(b)
    pd.testing.assert_frame_equal(reused, fresh, check_exact=True, obj="b after a vs b fresh")
    _, nominal_reused = _fly(sc, fleet)
    assert all(not ag._sticky for ag in fleet.agents), "empty aero_scale: nothing written"
    _, nominal = _fly(sc)
    pd.testing.assert_frame_equal(nominal_reused, nominal, check_exact=True)
    de = (flown_a["elevator_deg"] - nominal["elevator_deg"]).abs().max()
    assert de > 0.01, "a 10 % stiffer pitch and 10 % less drag move the elevator"
