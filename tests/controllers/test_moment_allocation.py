"""Allocation by moment (``controllers/fuzzy/moment.py``): the nozzle command is the FIS moment
over l·T, saturated, with what the nozzle cannot give moved to the elevator; below the thrust
threshold the nozzle holds trim; a lost elevator hands the whole moment (the damper's too, less
the jammed surface's) to the nozzle. Kernel checks on hand-made rows, then flights: an elevator
stuck at trim at 300 m lands with moment allocation and not with the paper's angle allocation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coland.controllers import signals as sig
from coland.controllers.coordination import CoordinationConfig
from coland.controllers.fuzzy.config import FuzzyConfig
from coland.controllers.fuzzy.moment import (
    ARM_M,
    SPAN_RAD,
    TRIM_HOLD_M,
    TRIM_TIME_S,
    MomentAllocation,
    elevator_power,
    isa_density,
)
from coland.harness.faults import FaultConfig
from coland.harness.scenario import AgentIC, ScenarioError, load_scenario

D = math.pi / 180.0
K_Q = 0.5
DT = 0.025  # the controller period (40 Hz)
T_REF = 9.6


def _rows(throttle, fis_t_deg, fis_e_deg, q=0.0, h=510.0, v=46.0, n=None):
    """X, R, U, B for agents with the given throttle settings and FIS outputs."""
    throttle = np.atleast_1d(np.asarray(throttle, dtype=float))
    n = len(throttle) if n is None else n
    X = np.zeros((n, len(sig.STATE)))
    X[:, sig.H], X[:, sig.V], X[:, sig.Q] = h, v, q
    R = np.zeros((n, len(sig.REF)))
    R[:, sig.ELEV_TRIM] = math.radians(-8.9)
    U = np.zeros((n, len(sig.CMD)))
    U[:, sig.THROTTLE] = throttle
    B = np.zeros((3, 2 * n))
    B[2, :n], B[2, n:] = fis_t_deg, fis_e_deg
    return X, R, U, B


def _alloc(*lost):
    a = MomentAllocation(T_REF, 160.0, 0.02)
    a.reset(1 if not lost else len(lost))
    for i, pos in enumerate(lost):
        if pos is not None:
            a.elevator_failed(i, pos)
    return a


def test_isa_and_elevator_power_match_the_aircraft_readme():
    """Aircraft README §3/§9: ρ(510 m) = 1.1661 kg/m³, 1.125 N·m per degree of elevator."""
    assert isa_density(510.0) == pytest.approx(1.1661, abs=2e-4)
    assert elevator_power(510.0, 46.0) * D == pytest.approx(1.125, abs=2e-3)


def test_at_the_reference_thrust_moment_gives_the_angle_allocation():
    """T = T_ref: δT = trim + ΔδT_fis, δe = trim + Δδe_fis + k_q q (the paper's angles)."""
    X, R, U, B = _rows(T_REF / 160.0, 0.7, -1.3, q=0.02)
    _alloc().apply(U, B, X, R, np.zeros(1), K_Q, DT)
    assert U[0, sig.TVC] == pytest.approx(0.7 * D, rel=1e-12)
    assert U[0, sig.ELEVATOR] == pytest.approx(R[0, sig.ELEV_TRIM] - 1.3 * D + K_Q * 0.02,
                                               rel=1e-12)


@pytest.mark.parametrize("thrust", [19.2, 48.0, 160.0])
def test_the_nozzle_angle_scales_so_the_moment_stays(thrust):
    """l·T·Δδ = l·T_ref·ΔδT_fis at any thrust above the threshold (no saturation)."""
    X, R, U, B = _rows(thrust / 160.0, 2.0, 0.0)
    trim_t = np.array([0.01])
    _alloc().apply(U, B, X, R, trim_t, K_Q, DT)
    moment = ARM_M * thrust * (U[0, sig.TVC] - trim_t[0])
    assert moment == pytest.approx(ARM_M * T_REF * 2.0 * D, rel=1e-12)
    assert U[0, sig.ELEVATOR] == pytest.approx(R[0, sig.ELEV_TRIM], abs=1e-15)


def test_below_the_threshold_the_elevator_takes_the_nozzle_moment():
    """l·T < 2 % of M_δe (T < 1.6 N at 510 m, 46 m/s): nozzle at trim, Δδe += M / M_δe."""
    m_e = elevator_power(510.0, 46.0)
    t_low = 0.019 * m_e / ARM_M
    X, R, U, B = _rows(t_low / 160.0, 3.0, 0.5)
    _alloc().apply(U, B, X, R, np.array([0.002]), K_Q, DT)
    assert U[0, sig.TVC] == 0.002
    extra = ARM_M * T_REF * 3.0 * D / m_e
    assert U[0, sig.ELEVATOR] == pytest.approx(R[0, sig.ELEV_TRIM] + 0.5 * D + extra, rel=1e-12)
    X, R, U, B = _rows(0.021 * m_e / ARM_M / 160.0, 3.0, 0.5)  # just above: the nozzle moves
    _alloc().apply(U, B, X, R, np.zeros(1), K_Q, DT)
    assert U[0, sig.TVC] != 0.0


def test_saturation_moves_the_rest_to_the_elevator_and_keeps_the_moment():
    """A moment beyond the span: nozzle at +20°, nozzle + elevator moments = the asked one."""
    X, R, U, B = _rows(5.0 / 160.0, 15.0, 0.0)  # 5 N: 15° at 9.6 N ≈ 29° at 5 N
    _alloc().apply(U, B, X, R, np.zeros(1), K_Q, DT)
    assert U[0, sig.TVC] == SPAN_RAD
    m_e = elevator_power(510.0, 46.0)
    given = ARM_M * 5.0 * SPAN_RAD + m_e * (U[0, sig.ELEVATOR] - R[0, sig.ELEV_TRIM])
    assert given == pytest.approx(ARM_M * T_REF * 15.0 * D, rel=1e-12)


def test_a_lost_elevator_hands_all_the_moment_and_the_damping_to_the_nozzle():
    """Agent 0 has lost its elevator, stuck 1° above its trim; agent 1 has not."""
    jam = math.radians(-8.9 + 1.0)
    X, R, U, B = _rows([80.0 / 160.0, 80.0 / 160.0], [0.5, 0.5], [-1.0, -1.0], q=0.03)
    a = _alloc(jam, None)
    a.apply(U, B, X, R, np.zeros(2), K_Q, DT)
    m_e = elevator_power(510.0, 46.0)
    fis = ARM_M * T_REF * 0.5 * D + m_e * (-1.0 * D + K_Q * 0.03)
    want = fis * (1.0 + DT / TRIM_TIME_S) - m_e * 1.0 * D  # the trim's first step: dt/τ · fis
    assert ARM_M * 80.0 * U[0, sig.TVC] == pytest.approx(want, rel=1e-12)
    assert U[0, sig.ELEVATOR] == jam
    assert ARM_M * 80.0 * U[1, sig.TVC] == pytest.approx(ARM_M * T_REF * 0.5 * D, rel=1e-12)
    a.reset(2)
    assert not a.lost.any(), "a new flight starts with every elevator working"


def test_the_lost_elevator_trim_integrates_the_fis_moment_and_is_bounded():
    """A standing FIS request is integrated into the nozzle's trim at 1/τ (τ = TRIM_TIME_S:
    after τ the trim equals the request), and never beyond what the nozzle can push,
    l T · 20°."""
    X, R, U, B = _rows(0.5, 0.5, 0.0)
    a = _alloc(math.radians(-8.9))
    fis = ARM_M * T_REF * 0.5 * D
    for _ in range(round(TRIM_TIME_S / DT)):
        a.apply(U, B, X, R, np.zeros(1), 0.0, DT)
    assert a.bias[0] == pytest.approx(fis, rel=1e-9)
    B[2, 0] = 20.0  # a request far beyond the nozzle
    for _ in range(round(10 * TRIM_TIME_S / DT)):
        a.apply(U, B, X, R, np.zeros(1), 0.0, DT)
    assert a.bias[0] == pytest.approx(ARM_M * 80.0 * SPAN_RAD, rel=1e-12)
    assert U[0, sig.TVC] == SPAN_RAD
    X[0, sig.H] = TRIM_HOLD_M - 1.0  # in the flare: the trim holds
    held = a.bias[0]
    B[2, 0] = -20.0
    a.apply(U, B, X, R, np.zeros(1), 0.0, DT)
    assert a.bias[0] == held


def test_a_lost_elevator_moves_the_alpha_input_by_the_jam_lift():
    """Jammed 11.1° nose up of trim: the trim α moves by CL_δe · Δδe / CL_α = −1.16°, so the
    elevator FIS sees α − α_trim 1.16° higher; the TVC FIS's inputs and working agents keep
    theirs."""
    R = np.zeros((2, len(sig.REF)))
    R[:, sig.ELEV_TRIM] = math.radians(-8.9)
    B = np.ones((3, 4))
    a = _alloc(math.radians(-20.0), None)
    a.inputs(B, R)
    shift = 0.36 * math.radians(-11.1) / 3.45
    assert B[1, 2] == pytest.approx(1.0 - math.degrees(shift), rel=1e-12)
    assert math.degrees(shift) == pytest.approx(-1.16, abs=0.01)
    assert (B[:, [0, 1, 3]] == 1.0).all() and B[0, 2] == 1.0


def test_angle_allocation_refuses_the_moment_fields():
    """A moment field set under allocation = 'angle' would be ignored: one message naming it."""
    assert FuzzyConfig().errors("controller.fuzzy.") == []
    assert FuzzyConfig(allocation="angle").errors("controller.fuzzy.") == []
    assert FuzzyConfig(allocation="moment", tvc_ref_thrust_n=80.0).errors("c.") == []
    assert FuzzyConfig(tvc_min_ratio=0.05).errors("c.") == []  # the default is moment
    msgs = FuzzyConfig(allocation="angle", tvc_min_ratio=0.05).errors("controller.fuzzy.")
    assert msgs == ["controller.fuzzy.tvc_min_ratio: only allocation = 'moment' uses it "
                    "(allocation is 'angle'); remove it"]


def test_a_bad_allocation_is_one_line(tmp_path):
    """An unknown allocation: one line naming the file and the field."""
    path = tmp_path / "s.toml"
    path.write_text('name = "t"\naircraft = "aerosonde_tvc"\nduration_s = 5.0\n'
                    '[[agents]]\nid = "A1"\naltitude_m = 300.0\n'
                    '[controller.fuzzy]\nallocation = "torque"\n', encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: controller.fuzzy.allocation: ") and "\n" not in msg, msg
    assert "torque" in msg


def _stuck_flight(allocation: str):
    from coland import simulate

    # scenario1.v2: tuned and its gains (with tuned2's stiffer guidance, k_h 0.85 deg/m, and
    # lighter damper the angle allocation lands this one too: measured)
    sc = load_scenario("scenario1.v2")
    ctl = sc.controller
    sc = sc.replace(agents=(AgentIC(id="A1", altitude_m=510.0),),
                    coordination=CoordinationConfig(mode="none"),
                    faults=(FaultConfig(agent="A1", actuator="elevator", kind="stuck",
                                        below_height_m=300.0),),
                    controller=dataclasses.replace(
                        ctl, fuzzy=dataclasses.replace(ctl.fuzzy, **_allocation(allocation))))
    return simulate(sc)


def _allocation(allocation: str) -> dict:
    """The fuzzy fields of ``allocation``: angle drops the moment allocation's T_ref (v2 pins
    120 N, which angle allocation would ignore: refused)."""
    from coland.controllers.fuzzy.moment import TVC_REF_THRUST_N

    return {"allocation": allocation} if allocation == "moment" else \
        {"allocation": "angle", "tvc_ref_thrust_n": TVC_REF_THRUST_N}


def test_an_elevator_stuck_at_trim_lands_on_the_nozzle_with_moment_allocation():
    """Stuck where it is (≈ trim) at 300 m, detected 0.5 s later: the nozzle alone flies the
    rest of the approach (no speed brake, glide thrust ≈ 10 N) and lands below the 1 m/s goal;
    the paper's angle allocation does not (missed approach at the flare, measured)."""
    flight = _stuck_flight("moment")
    a = flight.metrics["agents"]["A1"]
    assert a["termination"] == "landed"
    assert a["touchdown_sink_rate_mps"] < 1.0
    assert a["tvc_moment_share"] > 0.3, "the nozzle did a large part of the work"
    assert _stuck_flight("angle").metrics["agents"]["A1"]["termination"] != "landed"


class _Spy:
    """The scenario's allocator, recording the fault detection's calls (tick, agent, what)."""

    def __init__(self, inner) -> None:
        self.inner, self.calls, self.ticks = inner, [], 0
        self.TELEMETRY = inner.TELEMETRY

    def reset(self, trim) -> None:
        self.inner.reset(trim)

    def step(self, X, R, U, dt_s) -> None:
        self.inner.step(X, R, U, dt_s)
        self.ticks += 1

    def telemetry(self):
        return self.inner.telemetry()

    def actuator_failed(self, i, actuator, position_rad) -> None:
        self.calls.append((self.ticks, i, actuator, position_rad))
        self.inner.actuator_failed(i, actuator, position_rad)


@pytest.mark.parametrize("detect_s", [0.0, 0.1, 0.3])
def test_fault_detection_reports_once_after_its_latency_with_the_position(detect_s):
    """A hard-over at 3 s (tick 360) is reported once, at the first controller tick (40 Hz)
    after the strike and at least detect_after_s later, before that tick's step, with the
    elevator's position then; a loss of effectiveness is not reported."""
    from coland.harness.simulator import Simulator

    sc = load_scenario("scenario1")
    sc = sc.replace(agents=(AgentIC(id="A1", altitude_m=200.0),), duration_s=4.0,
                    coordination=CoordinationConfig(mode="none"),
                    faults=(FaultConfig(agent="A1", actuator="elevator", kind="hardover",
                                        at_time_s=3.0, direction="negative",
                                        detect_after_s=detect_s),
                            FaultConfig(agent="A1", actuator="tvc",
                                        kind="loss_of_effectiveness", at_time_s=1.0,
                                        loss_fraction=0.5)))
    spy = _Spy(sc.controller.fuzzy.build())
    sim = Simulator(sc, longitudinal=spy)
    sim.run()
    tel = sim.telemetry().set_index("tick")
    assert len(spy.calls) == 1
    steps_before, i, actuator, pos = spy.calls[0]
    detect_tick = 360 + round(detect_s * 120)
    # the fault strikes in tick 360's FDM step, after that tick's controllers: 363 at the earliest
    first_control_tick = max(-(-detect_tick // 3) * 3, 363)
    assert (i, actuator) == (0, "elevator")
    assert steps_before == first_control_tick // 3  # controller steps 0 .. that tick − 1
    if detect_s >= 0.3:  # the servo has reached its stop (11° at 120°/s, lag 1/30 s)
        assert pos == pytest.approx(math.radians(-20.0), abs=1e-3)
    else:
        assert math.radians(-20.0) < pos < math.radians(20.0)
    row = tel.loc[first_control_tick - first_control_tick % 6]
    assert row["elevator_deg"] >= math.degrees(pos) - 1e-9, "the position then, not later"


def _braked(sc, allocation: str):
    """``sc`` with the managed speed brake and the given allocation (T_ref 80 N for moment:
    the glide thrust with the brake out)."""
    c = sc.controller
    fz = (_allocation("angle") if allocation == "angle" else
          {"allocation": "moment", "tvc_ref_thrust_n": 80.0})
    return sc.replace(controller=dataclasses.replace(
        c, fuzzy=dataclasses.replace(c.fuzzy, **fz),
        energy=dataclasses.replace(c.energy, mode="managed")))


def test_a_nose_up_hardover_lands_on_the_nozzle_with_the_brake_out():
    """Elevator hard-over to −20° (12 N·m nose up) at 300 m, detected after 0.1 s: with moment
    allocation and the managed brake (≈ 80 N, the nozzle's 20° is worth 22 N·m) the agent
    lands below 1 m/s (0.27 measured; without the nozzle's moment trim and the α shift it
    floated past the flare's limit); the paper's angle allocation diverges in α."""
    from coland import simulate

    sc = load_scenario("scenario1").replace(
        agents=(AgentIC(id="A1", altitude_m=510.0),),
        coordination=CoordinationConfig(mode="none"),
        faults=(FaultConfig(agent="A1", actuator="elevator", kind="hardover",
                            direction="negative", below_height_m=300.0),))
    a = simulate(_braked(sc, "moment")).metrics["agents"]["A1"]
    assert a["termination"] == "landed"
    assert a["touchdown_sink_rate_mps"] < 1.0
    assert a["max_abs_tvc_deg"] > 15.0, "the nozzle holds the jam near its stop"
    assert simulate(_braked(sc, "angle")).metrics["agents"]["A1"]["termination"] != "landed"


def test_the_stuck_agent_lands_with_the_fleet():
    """scenario1, A2's elevator stuck at 300 m, managed brake: with moment allocation all three
    land within a second (A2 at 0.30 m/s, spread 0.13 s, measured; 2.0 s when the moment trim
    integrated through the flare), the verdict passes; with angle allocation A2 does not land."""
    from coland import simulate

    sc = load_scenario("scenario1.v2").replace(  # tuned and its gains, as _stuck_flight
        faults=(FaultConfig(agent="A2", actuator="elevator", kind="stuck",
                            below_height_m=300.0),))
    m = simulate(_braked(sc, "moment")).metrics
    assert m["fleet"]["landed_all"] and m["fleet"]["verdict"]["passed"]
    assert m["agents"]["A2"]["touchdown_sink_rate_mps"] < 1.0
    assert m["fleet"]["touchdown_spread_s"] <= 1.0
    assert simulate(_braked(sc, "angle")).metrics["agents"]["A2"]["termination"] != "landed"


def test_detect_after_s_on_an_unreported_fault_is_one_line():
    """A loss of effectiveness is not reported: its detect_after_s would be ignored."""
    f = FaultConfig(agent="A1", actuator="tvc", kind="loss_of_effectiveness", at_time_s=1.0,
                    loss_fraction=0.5, detect_after_s=0.3)
    assert f.errors("faults[0].", ["A1"]) == [
        "faults[0].detect_after_s: a loss_of_effectiveness fault is not reported by the fault "
        "detection; remove it"]
    assert FaultConfig(agent="A1", actuator="elevator", kind="zero", at_time_s=1.0,
                       detect_after_s=0.3).errors("faults[0].", ["A1"]) == []
