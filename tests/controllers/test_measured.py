"""Measured feedback (``coordination.feedback = "measured"``, issue 12 §1, §3): the laws act on
the agents' actual states as they hear them, not on references that agree by construction.

Flights are scenario 1 / 2 in still air (as shipped), ideal links (40 Hz, no delay, no loss)
unless said; each flight takes 2–5 s. Where every tolerance comes from is said next to it.
Numbers measured when these tests were written (scenario 1, measured, ideal links): altitude
spread 12.2 m at 20 s, 1.36 m at 30 s, 0.85 m at 40 s, 0.14 m at 60 s, 0.03 m at 100 s;
touchdown spread 0.008 s.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "harness"))
from measured_support import Trace, edge, fly, measured_scenario  # noqa: E402

from coland.api import simulate  # noqa: E402
from coland.harness.scenario import ScenarioError, load_scenario  # noqa: E402
from coland.harness.simulator import Simulator  # noqa: E402

SINK_MPS = 46.0 * math.sin(math.radians(3.0))
"""The glide's sink: 46 m/s on a 3° path, 2.41 m/s."""
JOIN_S = 40.0
"""When the consensus join is over (scenario 1's fleet: A2 100 m below A1). The reference's
vertical speed is bounded absolutely (climb 3 m/s) while the leader sinks at 2.41 m/s, so the
gap closes at ≤ 5.4 m/s: 100 m ≥ 18.5 s, plus the two ramps of ±5.4 m/s at the 1 m/s²
acceleration bound (≈ 5.4 s); then the slowest consensus mode of a complete graph of 3 with
k = 0.1 /s decays with 1/(3k) ≈ 3.3 s: 4 time constants (a 50 m residual → 1 m) ≈ 13 s. 24 + 13
≈ 37 s, rounded up."""
FLARE_H_M = 25.0
"""``coordination.flare_height_m``: below it the flare, not the coordination, shapes the path."""


def glide_rows(tr: Trace, start_s: float) -> np.ndarray:
    """The rows from ``start_s`` until the first agent is below the flare height."""
    low = np.flatnonzero(tr.h_m.min(axis=1) < FLARE_H_M)
    return np.arange(tr.at(start_s), low[0] if len(low) else len(tr.t_s))


# -- 1. consensus on actual states ----------------------------------------------------------


@pytest.fixture(scope="module")
def consensus() -> Trace:
    return fly(measured_scenario())


def test_consensus_converges_on_actual_altitudes(consensus):
    tr = consensus
    assert tr.outcome.termination == ["landed"] * 3
    spread = np.ptp(tr.h_m, axis=1)  # the true altitudes, not the references
    assert spread[0] == pytest.approx(100.0, abs=0.5)  # Table 4: 560 / 460 / 510 m
    glide = glide_rows(tr, JOIN_S)
    assert len(glide) > 150 * 40, "the glide after the join lasts ~180 s"
    # 1 m: the brief's bound after the join (JOIN_S); measured 0.85 m at 40 s
    assert spread[glide].max() < 1.0
    # and it keeps shrinking: the 3k mode has decayed ~6 more time constants by 60 s
    assert spread[glide_rows(tr, 60.0)].max() < 0.3
    # landing together: vertical agreement at a common glide means a common touchdown; one
    # second is issue 12's goal for the fleet (measured 0.008 s)
    assert tr.metrics["fleet"]["touchdown_spread_s"] < 1.0


def test_consensus_target_is_the_leaders_measured_altitude(consensus):
    """h_cons_m of a consensus follower is the leader's altitude as it heard it: over ideal
    links (age 0, nothing to dead-reckon) exactly the leader's altitude at that controller
    tick, whatever the leader's reference says. Rows between controller ticks (an agent's
    termination row) hold the last tick's target against the FDM's newer altitude: with the
    issue-13 defaults the three agents land in the same FDM tick, one past a controller tick
    (the leader sank 2.5 mm in it)."""
    T = consensus.telemetry
    divisor = load_scenario("scenario1").controller.rate_divisor
    T = T[T.tick % divisor == 0]  # the rows at which the laws ran
    h = T.pivot(index="tick", columns="agent", values="h_m")
    cons = T.pivot(index="tick", columns="agent", values="h_cons_m")
    for f in ("A2", "A3"):
        gap = (cons[f] - h["A1"]).dropna()
        assert len(gap) > 4000
        assert gap.abs().max() < 1e-9
    assert cons["A1"].isna().all(), "the leader has no consensus target"


def test_reference_feedback_is_untouched():
    """feedback = "reference" (the paper's figures) runs none of it: no measured feedback in
    the Coordinator, no link columns in the telemetry, no link metrics; and a measured-only
    field set under it is a one-line error naming the field (the code would ignore it)."""
    sc = load_scenario("scenario1").replace(duration_s=20.0)
    sim = Simulator(sc)
    sim.reset()
    assert sim.stack.reference._mf is None
    f = simulate(sc)
    assert not {"link_age_max_s", "neighbours_heard", "leader_index"} & set(f.telemetry.columns)
    assert "links" not in f.metrics
    for field, value in (("timeout_s", 0.5), ("k_along_ps", 0.5), ("speed_min_mps", 44.0)):
        with pytest.raises(ScenarioError) as err:
            sc.replace(coordination=dataclasses.replace(sc.coordination, **{field: value}))
        msg = str(err.value)
        assert "\n" not in msg and f"coordination.{field}" in msg, msg


def test_measured_differs_from_reference():
    """The measured laws are really flown: the same fleet's altitudes in the join differ (the
    reference consensus joins on references, the measured one on the aircraft, which lag
    theirs by ~1 s)."""
    sc = load_scenario("scenario1").replace(duration_s=30.0)
    ref = simulate(sc).telemetry
    mea = simulate(measured_scenario(duration_s=30.0)).telemetry
    gap = (ref.h_m - mea.h_m).abs().max()
    assert gap > 0.1, f"measured and reference feedback flew the same ({gap} m)"


# -- 2. leader-follower on the leader's broadcast state -------------------------------------

OBSTACLE_REACH_M = 1000.0
"""``coordination.obstacle_radius_m``: the leader's repulsion starts this far before the
obstacle; beyond the obstacle the leader dives back to its glide (the 'obstacle climb')."""


@pytest.fixture(scope="module")
def leader_follower() -> tuple[Trace, object]:
    # scenario2.v1: the numbers below were measured without the jerk bound, which the issue-13
    # defaults add; measured.py's law has no feed-forward of the leader's acceleration, so
    # under J = 1 m/s³ a follower lags: 6.45 m on the glide after the obstacle
    # (coordination.py's docstring; test_jerk_limit.py flies measured feedback with the bound)
    sc = measured_scenario("scenario2.v1")
    agents = list(sc.agents)
    agents[2] = dataclasses.replace(agents[2], offset_m=10.0)  # A3 flies 10 m above A1
    sc = sc.replace(agents=tuple(agents))
    return fly(sc), sc


def test_leader_follower_tracks_leader_plus_offset(leader_follower):
    tr, sc = leader_follower
    ob = sc.obstacle
    e = tr.h_m[:, 1:] - tr.h_m[:, [0]] - np.array([0.0, 10.0])  # h_i - (h_L + offset_i)
    assert np.abs(e[0]).max() == pytest.approx(100.0, abs=1e-6)  # A2 starts 100 m below A1
    xL = tr.x_m[:, 0]
    before = np.zeros(len(tr.t_s), dtype=bool)
    before[glide_rows(tr, JOIN_S)] = True
    climb = (xL >= ob.x_m - OBSTACLE_REACH_M) & (xL <= ob.x_m + ob.length_m)
    # A few metres: the leader-follower law is second order (λ1 = λ2 = 4) on the follower's
    # reference, and the aircraft lag their references by ~1 s; on the glide the leader's
    # vertical speed is constant, so what is left is the join's tail: measured 1.12 m at
    # 40 s. 2 m is that with margin, 10x below the 20 m of a follower that ignored the offset.
    assert np.abs(e[before & ~climb]).max() < 2.0
    # past the obstacle, back on the descent (above the flare): measured 1.9 m
    after = (xL > ob.x_m + ob.length_m) & (tr.h_m.min(axis=1) > FLARE_H_M + 10.0)
    assert after.sum() > 20 * 40
    assert np.abs(e[after]).max() < 3.0
    # in the obstacle climb the followers go over with the leader (measured 1.74 m)
    assert np.abs(e[climb]).max() < 5.0


def test_leader_follower_lands_everyone_clear_of_the_obstacle(leader_follower):
    tr, sc = leader_follower
    assert tr.outcome.termination == ["landed"] * 3
    fleet = tr.metrics["fleet"]
    assert fleet["obstacle_cleared_all"] is True
    assert fleet["min_obstacle_clearance_m"] > sc.obstacle.clearance_margin_m
    assert fleet["verdict"]["passed"], fleet["verdict"]["failures"]


# -- 3. along-track timing -------------------------------------------------------------------

ALONG_STARTS_M = (0.0, -300.0, 300.0)
AUTOTHROTTLE_SLACK_MPS = 3.0
"""How far the airspeed may leave its command: the autothrottle (a PI, τ ≈ 5 s) lets it
deviate by up to 2.89 m/s in still air (controllers/autothrottle.py: the flare), and a
climb or descent of a few m/s in the join trades speed the same way. Measured here: 40.93
and 51.63 m/s against the 42–50 m/s band."""


@pytest.fixture(scope="module")
def along() -> Trace:
    return fly(measured_scenario(x_m=ALONG_STARTS_M))


def test_along_track_spread_closes_before_the_flare(along):
    tr = along
    sc_band = measured_scenario().coordination
    spread = np.ptp(tr.x_m, axis=1)
    assert spread[0] == pytest.approx(600.0, abs=0.5)
    glide = glide_rows(tr, 0.0)
    # 30 m: the brief's bound (a second of ground speed is 46 m); measured 2.9 m at the flare
    assert spread[glide[-1]] < 30.0
    # and the law is what closes it: by half-way (120 s) below 30 m too (measured 17.6 m),
    # with k_x = 0.03 /s the 600 m gap is a 4-8 m/s speed difference, clamped by the band
    assert spread[tr.at(120.0)] < 30.0
    # the commands stay within the band, exactly (the law clamps them)
    Vr = tr.speed_ref_mps[glide]
    assert Vr.min() >= sc_band.speed_min_mps - 1e-12
    assert Vr.max() <= sc_band.speed_max_mps + 1e-12
    assert Vr[:, 1].max() == pytest.approx(sc_band.speed_max_mps), "A2 (300 m behind) speeds up"
    assert Vr[:, 2].min() == pytest.approx(sc_band.speed_min_mps), "A3 (300 m ahead) slows"
    V = tr.telemetry.speed_mps
    assert V.min() > sc_band.speed_min_mps - AUTOTHROTTLE_SLACK_MPS
    assert V.max() < sc_band.speed_max_mps + AUTOTHROTTLE_SLACK_MPS
    fleet = tr.metrics["fleet"]
    assert tr.outcome.termination == ["landed"] * 3
    assert fleet["separation_events"] == []
    assert fleet["min_separation_m"] > measured_scenario().limits.separation_threshold_m
    assert fleet["touchdown_spread_s"] < 1.0


def test_without_the_along_track_law_the_spread_stays():
    tr = fly(measured_scenario(x_m=ALONG_STARTS_M, k_along_ps=0.0))
    spread = np.ptp(tr.x_m, axis=1)
    glide = glide_rows(tr, 0.0)
    # ≈ 600 m: only the join's speed changes move the agents along track (the climbing A2
    # slows, ±3 m/s for ~20 s: up to ~30 m; measured 591-615 m)
    assert np.abs(spread[glide] - 600.0).max() < 30.0
    assert np.all(tr.speed_ref_mps[glide] == 46.0), "every agent flies V_glide"


# -- 5. the age of what the laws used ----------------------------------------------------------


def test_age_used_is_latency_plus_broadcast_period():
    """With 10 Hz broadcasts at 0.3 s latency on clean links, every message a follower uses is
    between 0.3 s old (just arrived) and 0.3 s + one broadcast period (4 controller ticks of
    40 Hz, less one tick: the next message arrives then) = 0.375 s old; the leader uses none.
    The telemetry columns link_age_max_s, neighbours_heard and leader_index are these."""
    tr = fly(measured_scenario(duration_s=30.0, rate_hz=10.0, latency_s=0.3))
    rows = slice(tr.at(1.0), None)  # the first message arrives at 0.3 s
    age = tr.age_s[rows, 1:]
    assert np.all(np.isnan(tr.age_s[:, 0]))
    assert age.min() == pytest.approx(0.3, abs=1e-9)
    assert age.max() == pytest.approx(0.375, abs=1e-9)
    assert set(np.unique(np.round(age * 40.0))) == {12.0, 13.0, 14.0, 15.0}
    # The telemetry (a row every 6 FDM ticks = every 2nd controller tick) shows the same
    # values at its ticks: ages 12 and 14 ticks only (in phase with the 4-tick broadcasts).
    T = tr.telemetry
    row = {round(t * 40.0): k for k, t in enumerate(tr.t_s)}
    T = T[(T.tick % 3 == 0) & (T.tick // 3).isin(list(row))]
    assert len(T) > 3 * 29 * 20
    k = np.array([row[t] for t in T.tick // 3])
    i = T.agent.str[1:].astype(int).to_numpy() - 1
    np.testing.assert_array_equal(T.link_age_max_s.to_numpy(), tr.age_s[k, i])
    np.testing.assert_array_equal(T.neighbours_heard.to_numpy(), tr.heard[k, i])
    np.testing.assert_array_equal(T.leader_index.to_numpy(), tr.leader[k, i])
    a = T[(T.agent != "A1") & (T.time_s >= 1.0)].link_age_max_s
    assert set(np.round(a * 40.0)) == {12.0, 14.0}


def test_dead_reckoning_carries_the_leader_over_the_latency():
    """With 0.3 s latency the leader's altitude reaches a follower 0.3-0.375 s old, 0.72-0.9 m
    high at the glide's 2.41 m/s sink; extrapolated with the reference vertical speed it
    carried (ĥ = h + v·age), the follower's target is the leader's altitude *now* within the
    change of the leader's vertical speed over the age (≈ 0 on a glide): measured 0.027 m.
    0.1 m is well above that and well below the 0.72 m an undead-reckoned target would be off."""
    tr = fly(measured_scenario("scenario1.v1", rate_hz=10.0, latency_s=0.3))  # measured on v1
    T = tr.telemetry
    h = T.pivot(index="tick", columns="agent", values="h_m")
    cons = T.pivot(index="tick", columns="agent", values="h_cons_m")
    for f in ("A2", "A3"):
        gap = (cons[f] - h["A1"])[h.index >= 120].dropna()  # from 1 s: the first message
        assert len(gap) > 4000
        assert gap.abs().max() < 0.1
    assert tr.metrics["fleet"]["touchdown_spread_s"] < 1.0  # measured 0.008 s


def test_dead_reckoned_consensus_lands_together_with_the_issue13_defaults():
    """The same flight with the shipped defaults (scenario1 = v2): dead reckoning holds (0.1 m,
    as above) and the agents land within issue 12's 1 s. Under measured feedback an omitted
    jerk bound is off (``CoordinationConfig.jerk_mps3``): with J = 1 m/s³ this flight landed
    1.34 s apart, since measured.py's law only slews its acceleration."""
    sc = measured_scenario(rate_hz=10.0, latency_s=0.3)
    assert sc.coordination.max_jerk_mps3 is None and sc.coordination.jerk_mps3 == 0.0
    tr = fly(sc)
    T = tr.telemetry
    h = T.pivot(index="tick", columns="agent", values="h_m")
    cons = T.pivot(index="tick", columns="agent", values="h_cons_m")
    for f in ("A2", "A3"):
        assert (cons[f] - h["A1"])[h.index >= 120].dropna().abs().max() < 0.1
    assert tr.metrics["fleet"]["touchdown_spread_s"] < 1.0


def test_leader_follower_keeps_its_along_track_slots():
    """Leader-follower along track: x_i → x_L − along_slot_i. From 0 / −300 / +300 m with
    slots 0 / 150 / −150 m (A2 150 m behind the leader, A3 150 m ahead) the 150 m gaps close
    to a few metres before the flare (k_x = 0.03 /s, τ ≈ 33 s: 150 m decays to 1 m in ~5 τ;
    measured 0.4 / 0.7 m at 200 s)."""
    sc = measured_scenario(mode="leader_follower", x_m=ALONG_STARTS_M)
    agents = [dataclasses.replace(a, along_slot_m=s)
              for a, s in zip(sc.agents, (0.0, 150.0, -150.0), strict=True)]
    tr = fly(sc.replace(agents=tuple(agents)))
    k = glide_rows(tr, 0.0)[-1]
    rel = tr.x_m[k] - tr.x_m[k, 0]
    assert rel[1] == pytest.approx(-150.0, abs=5.0)
    assert rel[2] == pytest.approx(150.0, abs=5.0)
    assert tr.outcome.termination == ["landed"] * 3
    assert tr.metrics["fleet"]["touchdown_spread_s"] < 1.0


def test_lossy_links_fly_the_same_bytes_twice():
    """Same scenario, same seed ⇒ same telemetry, with every link's loss and jitter drawn:
    20 % bursty loss, 0.3 s + 0.1 s jitter (the shipped scenario1-links' links). A different
    seed draws other losses, and the flight differs."""
    links = dataclasses.replace(load_scenario("scenario1-links").coordination.links)
    sc = measured_scenario(duration_s=40.0)
    sc = sc.replace(coordination=dataclasses.replace(sc.coordination, links=links))
    a, b = simulate(sc).telemetry, simulate(sc).telemetry
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    c = simulate(sc.replace(seed=1)).telemetry
    assert not a.h_m.equals(c.h_m)


def test_link_metrics_of_a_flight():
    """metrics["links"] per link ("sender->receiver"; the consensus leader hears nobody) on
    clean 10 Hz links at 0.3 s latency for 100 s, with A1 → A3 dead from 50 s:
    * sent: a message every 4 controller ticks from tick 0 to 4000: 1001 (500 before 50 s);
    * delivered: all but the ≤ 3 still in the air at the end (0.3 s at 10 Hz);
    * mean latency: 12 ticks = 0.3 s exactly (no jitter);
    * mean age of the held message: it cycles 12, 13, 14, 15 ticks: 13.5/40 = 0.3375 s; on
      the dead link it grows from 50.3 s to ~50 s at the end: mean ≈ (50 · 0.3375 + 50 · 25)
      / 100 ≈ 12.7 s."""
    f = simulate(measured_scenario(duration_s=100.0, rate_hz=10.0, latency_s=0.3,
                                   edges=[edge("A1", "A3", 50.0)]))
    links = f.metrics["links"]
    assert set(links) == {"A1->A2", "A3->A2", "A1->A3", "A2->A3"}
    for name, m in links.items():
        dead = name == "A1->A3"
        assert m["sent"] == (500 if dead else 1001)
        assert m["sent"] - 3 <= m["delivered"] <= m["sent"]
        assert m["mean_latency_s"] == pytest.approx(0.3, abs=1e-9)
        if dead:
            assert m["mean_age_s"] == pytest.approx(12.7, abs=0.3)
        else:
            assert m["mean_age_s"] == pytest.approx(0.3375, abs=1e-3)
