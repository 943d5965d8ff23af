"""scenario3 (issue 13 §2): the paper's scenario 1 with A3's elevator jammed at trim at 300 m.

The allocator works in pitching moment and flies pitch on the nozzle once the fault is
detected, the managed speed brake gives the nozzle glide thrust (≈ 80 N, the nozzle then about as
strong per degree as the elevator), and the jammed agent lands with the others. Without moment
allocation (the paper's angle allocation, brake off: the configuration before issue 13) the
jammed agent does not land. The hard-over variant (the same file, kind = "hardover"): to the
nose-up stop it lands (late); to the nose-down stop it is beyond the nozzle's authority.

Numbers: the touchdown sink goal (≤ 1 m/s) is the issue's; the spread goal (1 s, 46 m along
track) is the README's; "lands with the others" is asserted at 3 s and the spread goal at 1 s
(measured with the issue-13 defaults, T_ref 120 N and the surface backend: 0.09 s; 0.09 s with
the fast engine; jammed at 480 / 200 / 20 m: 0.10 / 0.10 / 0.025 s, A3 at 0.29 m/s; it was
2.25 s at T_ref 80 N since 203ceb0, when this test was a strict xfail);
"at trim": the jam's angle is within 0.1° of the trim elevator at the strike height (the trim
changes by 0.26° over the whole descent).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coland.api import simulate
from coland.harness.scenario import load_scenario

JAM_HEIGHT_M = 300.0


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario3")


@pytest.fixture(scope="module")
def flight(shipped_flights):
    return shipped_flights["scenario3"]


def test_the_file_flies_the_issue_13_features(scenario):
    assert scenario.name == "scenario3"
    assert scenario.controller.fuzzy.allocation == "moment"
    assert scenario.controller.energy.mode == "managed"
    assert scenario.coordination.mode == "consensus"
    assert scenario.coordination.max_jerk_mps3 > 0.0
    (fault,) = scenario.faults
    assert (fault.agent, fault.actuator, fault.kind) == ("A3", "elevator", "stuck")
    assert fault.angle_deg is None and fault.below_height_m == JAM_HEIGHT_M


def test_the_elevator_jams_at_trim_at_the_given_height(flight):
    df = flight.telemetry
    a3 = df[df.agent == "A3"]
    (tick,) = flight.outcome.fault_ticks
    assert tick is not None, "the fault struck"
    after = a3[a3.tick > tick + 120]  # a second after the strike: the servo has stopped
    assert len(after) > 100
    jam = after.elevator_deg.iloc[0]
    assert np.abs(after.elevator_deg - jam).max() < 1e-3, "the elevator stays where it jammed"
    at = a3.iloc[(a3.tick - tick).abs().argmin()]
    assert JAM_HEIGHT_M - 1.0 < at.h_m <= JAM_HEIGHT_M + 0.5, f"struck at {at.h_m:.1f} m"
    assert abs(jam - at.elevator_trim_deg) < 0.1, "jammed at trim"


def test_the_jammed_agent_lands_with_the_others(flight):
    fleet = flight.metrics["fleet"]
    agents = flight.metrics["agents"]
    assert fleet["landed_all"], {a: m["termination"] for a, m in agents.items()}
    assert agents["A3"]["touchdown_sink_rate_mps"] <= 1.0
    assert fleet["touchdown_spread_s"] <= 3.0, fleet["touchdown_spread_s"]
    assert fleet["verdict"]["passed"], fleet["verdict"]
    # the nozzle flies A3's pitch after the jam: on the approach (above the 30 m below which
    # the moment trim is held; the flare starts at 25 m) it moves, the others' hardly (measured:
    # 0.27 deg against 0.0). In the flare the healthy agents' nozzles take their moment share
    # too at T_ref 120 N (0.15 deg; A3's 0.27 deg)
    df = flight.telemetry
    late = df[(df.time_s > 120.0) & (df.status == "flying")]
    approach = late[late.h_m > 30.0]
    tvc = approach.groupby("agent").tvc_deg.apply(lambda s: s.abs().max())
    assert tvc["A3"] > 0.1 and tvc["A3"] > 2.0 * tvc["A1"], dict(tvc)
    whole = late.groupby("agent").tvc_deg.apply(lambda s: s.abs().max())
    assert whole["A3"] > whole["A1"] and whole["A3"] > whole["A2"], dict(whole)


def test_the_jammed_agent_lands_within_the_spread_goal(flight):
    # the README's touchdown-spread goal, 1 s (46 m along track)
    assert flight.metrics["fleet"]["touchdown_spread_s"] <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize("height_m", [480.0, 20.0])
def test_a_jam_during_the_join_or_in_the_flare_also_lands(scenario, height_m):
    # 480 m: A3 (from 510 m) is still joining the consensus, its elevator off trim; 20 m: in
    # the flare (measured before 203ceb0: spread 0.26 s and 0.05 s, A3 at 0.31 and 0.30 m/s;
    # since, at T_ref 80 N: 2.24 and 2.19 s, 0.24 m/s; issue-13 defaults, T_ref 120 N: 0.10 and
    # 0.025 s, A3 at 0.29 m/s)
    (fault,) = scenario.faults
    m = simulate(scenario.replace(faults=(dataclasses.replace(fault, below_height_m=height_m),
                                          ))).metrics
    assert m["fleet"]["landed_all"], {a: v["termination"] for a, v in m["agents"].items()}
    assert m["agents"]["A3"]["touchdown_sink_rate_mps"] <= 1.0
    assert m["fleet"]["touchdown_spread_s"] <= 3.0


@pytest.mark.slow
def test_without_moment_allocation_and_brake_the_jammed_agent_does_not_land(scenario):
    # the configuration before issue 13: angle allocation, no speed brake (measured: A3 floats
    # 0.7 m up and ends as missed_approach at 277 s, with or without the jerk bound; with the
    # managed brake but angle allocation, missed_approach at 257 s)
    from coland.controllers.fuzzy.moment import TVC_REF_THRUST_N

    c = scenario.controller
    # angle allocation ignores T_ref, which the file pins (120 N): back to the default, or the
    # scenario is refused for a field it would ignore
    old = scenario.replace(controller=dataclasses.replace(
        c, fuzzy=dataclasses.replace(c.fuzzy, allocation="angle",
                                     tvc_ref_thrust_n=TVC_REF_THRUST_N),
        energy=dataclasses.replace(c.energy, mode="off")))
    m = simulate(old).metrics
    assert m["agents"]["A3"]["termination"] != "landed"
    assert m["agents"]["A1"]["termination"] == "landed"


def _hardover(scenario, direction):
    (fault,) = scenario.faults
    return simulate(scenario.replace(faults=(dataclasses.replace(fault, kind="hardover",
                                                                 direction=direction),))).metrics


def test_hardover_variant_lands(scenario):
    # to the nose-up stop (the side of the command in force, -8.6°): 11.4° of elevator from trim,
    # 12.9 N·m, which the nozzle holds at ~12° of its 20° at the braked glide thrust (~80 N,
    # 1.12 N·m/deg). Measured since 203ceb0 (0.1 s detection): A3 lands at 0.18 m/s, 4.9 s after
    # the others (before it: missed_approach at 257 s, floating 0.7 m up)
    m = _hardover(scenario, "command")
    assert m["fleet"]["landed_all"], {a: v["termination"] for a, v in m["agents"].items()}
    assert m["agents"]["A3"]["touchdown_sink_rate_mps"] <= 1.0
    assert m["fleet"]["touchdown_spread_s"] <= 6.0


def test_a_nose_down_hardover_is_beyond_the_nozzles_authority(scenario):
    # to +20°: 28.6° of elevator from trim, 32 N·m nose down, against 20° x 1.12 N·m/deg = 22 N·m
    # of nozzle at ~80 N: no allocation holds it at this thrust (about 115 N would be needed);
    # this test fails, as it should, once the approach carries that authority
    m = _hardover(scenario, "positive")
    assert m["agents"]["A3"]["termination"] in ("diverged_alpha", "diverged_attitude", "crashed")
    assert m["agents"]["A1"]["termination"] == "landed"
    assert m["agents"]["A2"]["termination"] == "landed"
