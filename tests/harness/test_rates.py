"""The simulation rate (``rate_hz``) changes results only by the discretisation error.

JSBSim's FCS components take their time step when the model is loaded (see
``coland/harness/fdm.py``); before that was fixed, a 240 Hz run had servos twice as fast in
simulated time and J1, J2 doubled. These tests fly the FCS and scenario1 at several rates and
bound the differences by what the numerical schemes allow. Every tolerance below is derived here.

**FCS (servo and effort integrator).** The aircraft XML
(``coland/aircraft/aerosonde_tvc/aerosonde_tvc.xml``) gives each servo a first-order lag
``a`` = 30 rad/s followed by a rate limit ``r`` = 120 deg/s. JSBSim discretises the lag with
Tustin, y_k = ca (u_k + u_{k-1}) + cb y_{k-1}, h = a dt, ca = h/(2+h), cb = (2-h)/(2+h), so a
step of size Δ written before the first of the steps gives y_k = Δ [1 - 2/(2+h) · cb^(k-1)].
Expanding in h, 2/(2+h) · cb^(k-1) = e^(-a (t_k - dt/2)) · exp(h²/8 - k h³/12 + ...): the
sampled response is the continuous one delayed by **half a step** (Tustin sees the step as a
ramp across its first step), with a residual of order h².

* Crossing time t_p of a fraction p of a small step (rate limit inactive: Δ = r/(2a) keeps every
  Tustin increment below r dt). Continuous: t_p = -ln(1 - p)/a. Sampled, by linear
  interpolation: t_p + dt/2 + e with |e| <= a dt²/8 (interpolating an exponential, |y''/y'| = a)
  + (h²/8 + h² a t_p/12)/a (the residual above as a time shift) = h dt (1/4 + a t_p/12). For
  p <= 0.9 (a t_p <= ln 10 + h/2) and h <= 1/2 (rates >= 60 Hz) that is <= 0.24 dt, so the
  tolerance is **dt/2** around t_p + dt/2. (The rate bug moved t_50 by 11-24 ms, 1.4-2.7 dt.)
* A large step (Δ = 3 r/a: the first Tustin increment ca Δ >= r dt for h <= 1, so the limit
  binds from the first step) ramps at exactly r: the steepest sampled slope is r and the
  50 % crossing is Δ/(2 r) after the command, with no half-step delay (the limiter adds r dt to
  its last output each step, and a ramp is interpolated exactly). Tolerance: rounding (1e-9).
* J = ∫ (δ - δ_trim)² dt over T = 1 s of the small step. Continuous: J_c(T) = Δ² g(T),
  g(s) = s - 2 (1 - e^(-a s))/a + (1 - e^(-2 a s))/(2 a). Sampled: J_c(T - dt/2) (the
  half-step delay) plus two second-order residuals: the Tustin residual, |ΔJ| <=
  2 Δ² (h²/8) ∫ e^(-a t) dt = Δ² h²/(4 a), and the trapezoidal rule of the FCS integrator,
  <= dt²/12 ∫ |f''| dt <= Δ² a dt²/12 = Δ² h²/(12 a) (f = y², ∫ |f''| <= twice the largest
  |f'|, f' <= Δ² a/2). Tolerance: **Δ² h²/(3 a)**, about 1 % of J at 60 Hz; the rate bug
  halved or doubled J.

**Scenario1 metrics.** Rates are compared with the controllers at one rate (so the commands
are sampled at the same instants and only the FDM step differs) and telemetry at 20 Hz. The
shipped 40 Hz controller rate divides 120, 240, 480 Hz but not 60 Hz, so two trios are flown:
60/120/240 Hz with the controllers at 60 Hz, and 120/240/480 Hz at the shipped 40 Hz.

To first order every first-order stage of the discretisation acts as a delay of dt/2: the
Tustin servo (measured above), and JSBSim's rectangular-Euler integration of the rotational
rates and of the attitude (``simulation/integrator/*/rotational`` = 1; Euler evaluates the
derivative at t_k instead of t_k + dt/2). The translational rates and positions use
Adams-Bashforth 2 and 3, second order and higher, and add no first-order delay (checked below).
So between steps dt_a and dt_b the pitch loop differs by a delay Δτ = (3/2) |dt_a - dt_b|.
A delay Δτ changes a closed loop's response at frequency ω by at most M ω Δτ, M the loop's
sensitivity peak; we take **M = 2**, the classical robustness limit (gain margin >= 2, phase
margin >= 29°) that a tuned loop meets. Hence, with dt_max = max(dt_a, dt_b):

* touchdown time: the harness reports the last tick before contact, so a run can read up to
  dt_max early; the trajectory moves by the delay: |Δt_td| <= **dt_max + M Δτ**.
* touchdown sink rate: the same time shift acting on ḣ: |Δsink| <= **|ḧ|max (dt_max + M Δτ)**,
  |ḧ|max the largest vertical acceleration over the last second before touchdown of the finest
  run (measured from its telemetry; the window is far wider than the shift).
* J1, J2 = ‖e‖² (L2 norm over the flight, e the deviation from trim). A shift by Δτ changes e
  by at most Δτ ‖ė‖ (‖e(t) - e(t - Δτ)‖ = ‖∫ ė‖ <= Δτ ‖ė‖), so with ω = ‖ė‖/‖e‖ (measured on the
  finest run, logged at every controller tick: the 30 rad/s servo lag filters the commands,
  far below that logging's Nyquist frequency of 126 rad/s or more) and x = M ω Δτ:
  |ΔJ|/J <= **2 x + x²**. (The touchdown shift adds e_td² |Δt_td|, below 1e-4 deg²·s here; it
  is covered by the margin of M.)

Measured (after the fix, controllers at 60 Hz): J1 of A2 26.896 / 26.775 / 26.718 deg²·s at
60/120/240 Hz (0.7 %, bound 21 % for 60 vs 240 Hz), touchdown 245.533 / 245.525 / 245.521 s,
sink 0.2907 / 0.2911 / 0.2912 m/s: touchdown and sink within their bounds by a factor 3.5-5,
J by a factor 30 (the bound takes the whole delay as a shift of e; the loop absorbs most of
it). The module flies eight 245 s flights of 1-3 s each, 17-25 s of wall time in all (well
under 40 s), so no variant is marked slow.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from coland.api import run_scenario
from coland.controllers import signals as sig
from coland.harness.fdm import AIRCRAFT_ROOT, Aircraft, new_fdm
from coland.harness.scenario import load_scenario
from coland.harness.trim import trim_point

NAME = "aerosonde_tvc"
XML = AIRCRAFT_ROOT / "aircraft" / NAME / f"{NAME}.xml"
RATES_HZ = (60, 120, 240)
LOG_HZ = 20
M_SENSITIVITY = 2.0  # sensitivity peak of a robust loop (module docstring)
EULER_DELAYS = 3  # first-order stages in the pitch loop, dt/2 each: servo, q, attitude
ROUNDING = 1e-9

CHANNELS = {  # command column, servo, position and effort properties
    "elevator": (sig.ELEVATOR, "fcs/elevator-servo", "fcs/elevator-pos-rad", "fcs/J1-rad2s"),
    "tvc": (sig.TVC, "fcs/tvc-servo", "fcs/tvc-pos-rad", "fcs/J2-rad2s"),
}


def _servo(name: str) -> tuple[float, float]:
    """(lag [rad/s], rate limit [rad/s]) of the actuator ``name`` in the aircraft XML."""
    for act in ET.parse(XML).getroot().iter("actuator"):
        if act.get("name") == name:
            return float(act.findtext("lag")), float(act.findtext("rate_limit"))
    raise LookupError(f"{name} not in {XML}")


def _step(hz: int, channel: str, delta_rad: float, duration_s: float):
    """Step ``channel`` by ``delta_rad`` from trim on an agent trimmed at the paper's IC and
    return (simulated time since the command, deflection change, effort integral) per tick."""
    col, _, pos, effort = CHANNELS[channel]
    tp = trim_point(NAME, 510.0, 46.0, -3.0)
    trim = np.zeros(len(sig.CMD))
    trim[sig.ELEVATOR], trim[sig.THROTTLE] = tp.elevator_rad, tp.throttle
    ac = Aircraft(NAME, 1.0 / hz)
    ac.reset(("paper IC",), dict(altitude_m=510.0, ground_elevation_m=0.0, speed_mps=46.0,
                                 alpha_deg=tp.alpha_deg, theta_deg=tp.theta_deg),
             0.0, 0.0, trim, 0)
    fdm = ac.fdm
    t0, y0, j0 = fdm.get_sim_time(), fdm[pos], fdm[effort]
    cmd = trim.copy()
    cmd[col] += delta_rad
    ac.write(cmd)
    rows = [(0.0, 0.0, 0.0)]
    for _ in range(round(duration_s * hz)):
        ac.step()
        rows.append((fdm.get_sim_time() - t0, fdm[pos] - y0, fdm[effort] - j0))
    return tuple(np.array(c) for c in zip(*rows, strict=True))


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time ``y`` reaches ``level``, linearly interpolated between the bracketing ticks."""
    i = int(np.argmax(y >= level))
    assert i > 0 and y[i] >= level, f"never reaches {level}"
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


# --- FCS: servo step response and effort integral ----------------------------------------------

@pytest.mark.parametrize("hz", RATES_HZ)
@pytest.mark.parametrize("channel", list(CHANNELS))
def test_servo_small_step_is_the_continuous_lag_delayed_half_a_step(channel, hz):
    a, r = _servo(CHANNELS[channel][1])
    dt, delta = 1.0 / hz, r / (2.0 * a)  # below the rate limit (module docstring)
    t, y, _ = _step(hz, channel, delta, 0.3)
    assert np.max(np.diff(y)) <= r * dt * (1 + ROUNDING), "the rate limit must not bind"
    for p in (0.5, 1.0 - math.exp(-1.0), 0.9):
        want = -math.log(1.0 - p) / a + dt / 2.0
        got = _crossing(t, y, p * delta)
        assert abs(got - want) <= dt / 2.0, (
            f"{channel} at {hz} Hz: {p:.0%} of a {math.degrees(delta):.1f}° step after "
            f"{got * 1e3:.2f} ms, the {a:g} rad/s lag gives {want * 1e3:.2f} ms (incl. the "
            f"half-step {dt / 2 * 1e3:.2f} ms) ± {dt / 2 * 1e3:.2f} ms")


@pytest.mark.parametrize("hz", RATES_HZ)
@pytest.mark.parametrize("channel", list(CHANNELS))
def test_servo_large_step_slews_at_the_rate_limit(channel, hz):
    a, r = _servo(CHANNELS[channel][1])
    delta = 3.0 * r / a  # the limit binds from the first step (module docstring)
    t, y, _ = _step(hz, channel, delta, 0.3)
    slew = float(np.max(np.diff(y) / np.diff(t)))
    assert math.isclose(slew, r, rel_tol=1e-6), (
        f"{channel} at {hz} Hz slews at {math.degrees(slew):.3f}°/s, the XML's rate limit is "
        f"{math.degrees(r):.3f}°/s in simulated time")
    t50 = _crossing(t, y, delta / 2.0)
    assert abs(t50 - delta / (2.0 * r)) <= ROUNDING, (
        f"{channel} at {hz} Hz: half of a {math.degrees(delta):.0f}° step after "
        f"{t50 * 1e3:.3f} ms, the rate limit gives {delta / (2 * r) * 1e3:.3f} ms")


@pytest.mark.parametrize("hz", RATES_HZ)
@pytest.mark.parametrize("channel", list(CHANNELS))
def test_effort_integral_over_one_second_is_rate_independent(channel, hz):
    a, r = _servo(CHANNELS[channel][1])
    dt, delta, span = 1.0 / hz, r / (2.0 * a), 1.0
    t, _, j = _step(hz, channel, delta, span)
    assert abs(t[-1] - span) <= ROUNDING, "the steps span the interval in simulated time"

    def g(s: float) -> float:
        return s - 2.0 * (1.0 - math.exp(-a * s)) / a + (1.0 - math.exp(-2.0 * a * s)) / (2 * a)

    want, tol = delta**2 * g(span - dt / 2.0), delta**2 * (a * dt) ** 2 / (3.0 * a)
    assert abs(j[-1] - want) <= tol, (
        f"{channel} at {hz} Hz: effort over {span:g} s after a {math.degrees(delta):.1f}° step "
        f"is {j[-1]:.6e} rad²s, the continuous servo gives {want:.6e} ± {tol:.1e} "
        f"(undelayed {delta**2 * g(span):.6e})")


def test_integrators_are_as_the_derivation_assumes():
    fdm = new_fdm(NAME, 1.0 / 120.0)
    rect_euler, ab2 = 1, 3  # JSBSim FGPropagate::eIntegrateType
    first_order = [fdm[f"simulation/integrator/{k}/rotational"] for k in ("rate", "position")]
    assert first_order == [rect_euler] * 2, "rotational rate and attitude: rectangular Euler"
    higher = [fdm[f"simulation/integrator/{k}/translational"] for k in ("rate", "position")]
    assert min(higher) >= ab2, "translational rate and position: Adams-Bashforth 2 or higher"


# --- scenario1 at several rates ----------------------------------------------------------------

TRIOS = {"controllers 60 Hz": (60, (60, 120, 240)), "controllers 40 Hz": (40, (120, 240, 480))}


@functools.cache
def _flight(hz: int, ctl_hz: int, log_hz: int):
    sc = load_scenario("scenario1")
    sc = sc.replace(rate_hz=hz, log_divisor=hz // log_hz,
                    controller=dataclasses.replace(sc.controller, rate_divisor=hz // ctl_hz))
    assert sc.dt_s * sc.controller.rate_divisor == pytest.approx(1.0 / ctl_hz)
    return run_scenario(sc, write=False)


def _scales(res, agent: str) -> dict[str, float]:
    """ω = ‖ė‖/‖e‖ of the elevator and TVC deviations and |ḧ|max over the last second."""
    df = res.telemetry
    g = df[(df["agent"] == agent) & (df["status"] == "flying")]
    t = g["time_s"].to_numpy()
    out = {}
    for key, e in (("J1", g["elevator_deg"] - g["elevator_trim_deg"]), ("J2", g["tvc_deg"])):
        e = e.to_numpy()
        de = np.diff(e) / np.diff(t)
        out[key] = math.sqrt(np.trapezoid(de**2, t[1:]) / np.trapezoid(e**2, t))
    hdd = np.abs(np.diff(g["hdot_mps"].to_numpy()) / np.diff(t))
    out["hddot"] = float(hdd[t[1:] >= t[-1] - 1.0].max())
    return out


@pytest.mark.slow  # three full scenario1 flights per trio (~10 s each trio on 2 cores)
@pytest.mark.parametrize("trio", list(TRIOS))
def test_scenario1_metrics_agree_across_rates(trio):
    ctl_hz, rates = TRIOS[trio]
    runs = {hz: _flight(hz, ctl_hz, LOG_HZ) for hz in rates}
    finest = _flight(max(rates), ctl_hz, ctl_hz)  # logged at every controller tick, for ω
    tick_resolved = ("termination", "touchdown_time_s", "touchdown_sink_rate_mps", "J1", "J2")
    for agent, m in finest.metrics["agents"].items():
        assert [m[k] for k in tick_resolved] == [
            runs[max(rates)].metrics["agents"][agent][k] for k in tick_resolved], (
            "the logging rate does not change a flight")
    failures = []
    for agent in finest.scenario.agent_ids:
        sc_ = _scales(finest, agent)
        for a, b in itertools.combinations(rates, 2):
            ma, mb = runs[a].metrics["agents"][agent], runs[b].metrics["agents"][agent]
            assert ma["termination"] == mb["termination"] == "landed", f"{agent} lands"
            dt_max, dtau = 1.0 / a, EULER_DELAYS * abs(1.0 / a - 1.0 / b) / 2.0
            shift = dt_max + M_SENSITIVITY * dtau
            checks = [("touchdown_time_s", shift),
                      ("touchdown_sink_rate_mps", sc_["hddot"] * shift)]
            for j in ("J1", "J2"):
                x = M_SENSITIVITY * sc_[j] * dtau
                checks.append((j, (2 * x + x * x) * max(abs(ma[j]), abs(mb[j]))))
            for key, tol in checks:
                diff = abs(ma[key] - mb[key])
                if not diff <= tol:
                    failures.append(f"{agent} {key} {a} vs {b} Hz: {ma[key]:.6g} vs "
                                    f"{mb[key]:.6g}, |Δ| {diff:.3g} > {tol:.3g}")
    assert not failures, f"{trio}: rate dependence beyond the discretisation error:\n" + (
        "\n".join(failures))
