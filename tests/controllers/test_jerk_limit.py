"""The jerk-limited reference (``coordination.max_jerk_mps3``): γ_ref is continuous, the
reference's acceleration stays bounded and slews at most J·dt per tick, and the reference still
reaches its targets (the consensus join, the obstacle climb, the flare).

The coordinator is fed a kinematic fleet that flies its reference exactly (h = h_ref,
ḣ = ḣ_ref, 46 m/s along track), so the bounds below are the reference's own arithmetic.
Numbers: scenario1/2 geometry (560 / 460 / 510 m, obstacle at x = 10333 m, top 50 m, 20 m long,
margin 10 m), defaults (max_accel 1 m/s², path lead τ = 1 s, 46 m/s), controller step 25 ms.
Without the bound the path lead turns the acceleration's jumps 0 ↔ ±1 m/s² into γ_ref steps of
τ·1/46 rad = 1.25°; with it, one tick changes ḣ_ref by ≤ a_max·dt and ḧ_ref by ≤ J·dt, so γ_ref by
≤ (a_max + τ J)·dt / (V cos γ).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coland.controllers import signals as sig
from coland.controllers.coordination import CoordinationConfig, Coordinator
from coland.controllers.glide import (
    JERK_BRAKE_SHARE,
    GlideConfig,
    approach_accel,
    brake_reach,
)
from coland.controllers.trim_schedule import TrimSchedule
from coland.harness.scenario import ScenarioError, load_scenario

DT = 0.025
V = 46.0
LEAD = 1.0  # path lead τ [s], given (the schema's default is tuned2's 1.011 s)
H0 = (560.0, 460.0, 510.0)
OBSTACLE = (10333.0, 50.0, 20.0, 10.0)


def schedule(n: int) -> TrimSchedule:
    z = np.zeros((n, 2))
    return TrimSchedule(lo_m=np.zeros(n), step_m=np.ones(n), count=np.full(n, 2, dtype=np.int64),
                        elevator_rad=z, alpha_rad=z.copy())


def fly(jerk: float, mode: str = "consensus", obstacle=None, seconds: float = 80.0,
        until_ground: bool = False, freeze: tuple[int, float] | None = None,
        feedback: str = "reference") -> dict[str, np.ndarray]:
    """Kinematic agents on their own reference; per tick the reference matrix and x.
    ``freeze`` = (agent, time): that agent's row stops changing then (it has ended: the
    harness no longer reads it) and counts as on the ground for ``until_ground``."""
    n = len(H0)
    ids = [f"A{i + 1}" for i in range(n)]
    c = Coordinator(CoordinationConfig(mode=mode, max_jerk_mps3=jerk, feedback=feedback,
                                       gamma_lead_s=LEAD),
                    GlideConfig(), ids, [0.0] * n, DT, obstacle)
    X = np.zeros((n, len(sig.STATE)))
    X[:, sig.H] = H0
    X[:, sig.V] = V
    X[:, sig.HDOT] = -V * math.sin(math.radians(3.0))
    X[:, sig.GAMMA] = math.radians(-3.0)
    c.reset(X.copy(), schedule(n))
    Rs = [c.reference(X.copy(), 0.0).copy()]  # the reset's reference (t = 0)
    xs, fl = [X[:, sig.X_].copy()], [c.flaring.copy()]
    k = 0
    while True:
        k += 1
        R = c.reference(X.copy(), k * DT).copy()
        Rs.append(R)
        xs.append(X[:, sig.X_].copy())
        fl.append(c.flaring.copy())
        keep = X.copy()
        X[:, sig.H] = R[:, sig.H_REF]
        X[:, sig.HDOT] = R[:, sig.HDOT_REF]
        X[:, sig.GAMMA] = np.arcsin(R[:, sig.HDOT_REF] / V)
        X[:, sig.X_] += V * np.cos(X[:, sig.GAMMA]) * DT
        down = X[:, sig.H] < 0.5
        if freeze is not None and k * DT >= freeze[1]:
            X[freeze[0]] = keep[freeze[0]]
            down[freeze[0]] = True
        if until_ground and down.all() or not until_ground and k * DT >= seconds:
            break
    return {"R": np.array(Rs), "x": np.array(xs), "flaring": np.array(fl)}


def gamma_steps(run: dict[str, np.ndarray]) -> np.ndarray:
    return np.abs(np.diff(run["R"][:, :, sig.GAMMA_REF], axis=0))


def accelerations(run: dict[str, np.ndarray]) -> np.ndarray:
    return np.diff(run["R"][:, :, sig.HDOT_REF], axis=0) / DT


def test_without_the_bound_gamma_ref_steps_by_the_lead_times_the_acceleration():
    # the behaviour the bound removes (and what makes the test below able to fail)
    step = gamma_steps(fly(0.0)).max()
    assert math.degrees(step) == pytest.approx(math.degrees(1.0 * 1.0 / V), rel=0.05)


@pytest.mark.parametrize("jerk", [0.5, 1.0, 4.0])
def test_gamma_ref_is_continuous_within_the_jerk_physics(jerk):
    run = fly(jerk, until_ground=True)
    gmax = np.abs(run["R"][:, :, sig.GAMMA_REF]).max()
    bound = (1.0 + 1.0 * jerk) * DT / (V * math.cos(gmax))
    steps = gamma_steps(run)
    assert steps.max() <= bound * (1 + 1e-9) + 1e-12, (
        f"γ_ref steps by {math.degrees(steps.max()):.4f}° in a tick, bound "
        f"{math.degrees(bound):.4f}°")
    assert math.degrees(steps.max()) < 0.2 * math.degrees(1.0 / V) * (1.0 + jerk), \
        "far below the unbounded step"


@pytest.mark.parametrize(("mode", "obstacle"), [("consensus", None),
                                                ("leader_follower", OBSTACLE)])
def test_acceleration_is_bounded_and_slews_at_the_jerk_bound(mode, obstacle):
    jerk = 1.0
    run = fly(jerk, mode, obstacle, until_ground=True)
    a = accelerations(run)
    # the flare's "never climbs" clamp is the one hard bound left: not reached in the flight
    assert np.abs(a).max() <= 1.0 + 1e-9, f"|ḧ_ref| ≤ max_accel: {np.abs(a).max():.4f}"
    assert np.abs(np.diff(a, axis=0)).max() <= jerk * DT + 1e-9, "|Δḧ_ref| ≤ J·dt per tick"
    assert (run["R"][:, :, sig.HDOT_REF] <= 3.0 + 1e-9).all(), "within the climb bound"
    assert (run["R"][:, :, sig.HDOT_REF] >= -3.0 - 1e-9).all(), "within the sink bound"


def _join_time(run: dict[str, np.ndarray], tol_m: float = 0.5) -> float:
    """First time every follower's reference is within tol of the leader's, for good."""
    R = run["R"]
    err = np.abs(R[:, 1:, sig.H_REF] - R[:, :1, sig.H_REF]).max(axis=1)
    bad = np.nonzero(err > tol_m)[0]
    return (bad[-1] + 1) * DT if bad.size else 0.0


def test_consensus_join_still_reached_and_at_most_a_ramp_later():
    t0, t1 = _join_time(fly(0.0, seconds=120.0)), _join_time(fly(1.0, seconds=120.0))
    assert t0 < 100.0, f"the join without the bound: {t0:.1f} s"
    # ramping the acceleration in and out costs about a_max/J = 1 s at each end
    assert t1 <= t0 + 3.0, f"joined at {t1:.1f} s (unbounded: {t0:.1f} s)"


def test_leader_follower_clears_the_obstacle_joins_and_flares_with_the_bound():
    run = fly(1.0, "leader_follower", OBSTACLE, until_ground=True)
    R, x = run["R"], run["x"]
    x_o, top, length, margin = OBSTACLE
    over = (x >= x_o - length / 2) & (x <= x_o + length / 2)
    assert over.any(axis=0).all(), "every agent passes the obstacle"
    assert (R[:, :, sig.H_REF][over] >= top + margin).all(), "every reference clears it"
    # at each follower's flare entry it is in its slot on the leader (offsets 0)
    for i in (1, 2):
        k = int(np.argmax(run["flaring"][:, i]))
        assert run["flaring"][k, i], f"A{i + 1} flares"
        gap = abs(R[k, i, sig.H_REF] - R[k, 0, sig.H_REF])
        assert gap < 0.5, f"A{i + 1} is {gap:.2f} m off the leader at its flare entry"
    # the flare brings every reference to the ground
    assert (R[-1, :, sig.H_REF] < 0.5).all()


@pytest.mark.parametrize("jerk", [0.5, 1.0, 10.0, math.inf])
@pytest.mark.parametrize("e", [0.5, 5.0, 50.0])
def test_brake_reach_stops_within_the_distance(jerk, e):
    a_b = 0.5
    s = brake_reach(e, a_b, jerk)
    if math.isinf(jerk):
        assert s == math.sqrt(2.0 * a_b * e)
        return
    assert s * s / (2 * a_b) + s * a_b / (2 * jerk) == pytest.approx(e, rel=1e-12)
    # fly the stop: deceleration ramps to a_b at J, holds, ramps out at J (fine step)
    h = 1e-4
    v, d, a = s, 0.0, 0.0
    while v > 0.0:
        ramp_out = a * a / (2 * jerk)  # speed lost while ramping the deceleration out
        a = max(a - jerk * h, 0.0) if v <= ramp_out else min(a + jerk * h, a_b)
        if a == 0.0:
            a = min(jerk * h, a_b)  # still moving: keep braking
        v -= a * h
        d += max(v, 0.0) * h
    assert d <= e * (1 + 1e-3) + 1e-3, f"stopped in {d:.3f} m of {e} m"


@pytest.mark.parametrize("gap", [-2.0, -0.3, 0.05, 1.5])
def test_approach_along_the_jerk_curve_lands_on_the_target_velocity(gap):
    # from rest (a = 0) the slewed approach closes the gap without overshooting it by more
    # than one tick's worth, and keeps every acceleration change within J·dt
    jerk, a_max = 1.0, 1.0
    v, a, target = 0.0, 0.0, gap
    worst = 0.0
    for _ in range(int(20.0 / DT)):
        want = approach_accel(target - v, a_max, jerk, DT)
        new_a = min(max(want, a - jerk * DT), a + jerk * DT)
        assert abs(new_a - a) <= jerk * DT + 1e-15 and abs(new_a) <= a_max
        a = new_a
        v += a * DT
        worst = max(worst, (v - target) * math.copysign(1.0, gap))
    assert abs(v - target) < 1e-6, f"ends at {v:.6f} for {target}"
    assert worst <= 2 * JERK_BRAKE_SHARE * jerk * DT * DT + 1e-9, f"overshoot {worst:.2e}"


def test_bound_is_a_validated_field():
    sc = load_scenario("scenario1")
    assert sc.coordination.max_jerk_mps3 is None, "omitted in the v2 file"
    assert sc.coordination.jerk_mps3 == 1.0, "the issue-13 default: 1 m/s^3 (reference feedback)"
    measured = dataclasses.replace(sc.coordination, feedback="measured")
    assert measured.jerk_mps3 == 0.0, "omitted under measured feedback: off"
    assert dataclasses.replace(measured, max_jerk_mps3=0.5).jerk_mps3 == 0.5, "given: flown"
    assert load_scenario("scenario1.v1").coordination.max_jerk_mps3 == 0.0, "v1 pins it off"
    with pytest.raises(ScenarioError, match="coordination.max_jerk_mps3"):
        sc.replace(coordination=dataclasses.replace(sc.coordination, max_jerk_mps3=-1.0))
    with pytest.raises(ScenarioError, match="coordination.max_jerk_mps3"):
        sc.replace(coordination=dataclasses.replace(sc.coordination, max_jerk_mps3=math.nan))


def test_an_ended_agents_reference_stays_bounded_and_the_others_land_together():
    # A3 ends at 20 s, 300 m up (its row frozen, never flaring): its reference glides on to the
    # ground, where the ground's clamp stops it in one tick; the jerk bound's state must stay
    # within max_accel, or the slew drives that reference up at hundreds of m/s and the
    # consensus pulls the others off their flare (measured before the fix: 574 m/s, A2 7 s late)
    run = fly(1.0, freeze=(2, 20.0), until_ground=True)
    R = run["R"]
    assert (R[:, :, sig.HDOT_REF] <= 3.0 + 1e-9).all(), "no reference climbs beyond the bound"
    a = accelerations(run)
    assert np.abs(a[:, :2]).max() <= 1.0 + 1e-9
    assert np.abs(np.diff(a[:, :2], axis=0)).max() <= 1.0 * DT + 1e-9
    assert R[-1, 2, sig.H_REF] <= 1.0, "the ended agent's reference rests on the ground"
    k1 = int(np.argmax(R[:, 0, sig.H_REF] < 0.5))
    k2 = int(np.argmax(R[:, 1, sig.H_REF] < 0.5))
    assert abs(k1 - k2) * DT < 0.5, f"A1 and A2 reach the ground {abs(k1 - k2) * DT:.1f} s apart"


def test_a_fitted_gain_chain_still_closes_within_its_jerk_aware_braking_reach():
    # 20 agents on a directed chain, gain fitted to 10 s (k = 1.9/s): without the braking reach
    # it overshoots agent after agent (55 s of spread, tests/harness/test_fleet_scale.py); with
    # the jerk bound the chain still lands together and every acceleration stays within the
    # bounds (the reach's jerk correction, a_b²/2J = 0.125 m/s here, is small: measured, the
    # plain √(2 a_b |e|) passes this too; BRAKE_SHARE's other half is the margin)
    n, jerk = 20, 1.0
    ids = [f"A{i + 1}" for i in range(n)]
    cfg = CoordinationConfig(mode="consensus", graph="chain", consensus_time_s=10.0,
                             max_jerk_mps3=jerk)
    c = Coordinator(cfg, GlideConfig(), ids, [0.0] * n, DT, None)
    assert c.k_consensus_ps == pytest.approx(1.9)
    X = np.zeros((n, len(sig.STATE)))
    X[:, sig.H] = np.linspace(460.0, 560.0, n)[::-1]  # the leader highest, the chain below
    X[:, sig.V] = V
    X[:, sig.HDOT] = -V * math.sin(math.radians(3.0))
    c.reset(X.copy(), schedule(n))
    land = np.full(n, np.nan)
    v_prev, a_prev = X[:, sig.HDOT].copy(), np.zeros(n)
    k = 0
    while np.isnan(land).any() and k < 16000:
        k += 1
        R = c.reference(X.copy(), k * DT).copy()
        a = (R[:, sig.HDOT_REF] - v_prev) / DT
        assert np.abs(a).max() <= 1.0 + 1e-9 and np.abs(a - a_prev).max() <= jerk * DT + 1e-9
        v_prev, a_prev = R[:, sig.HDOT_REF].copy(), a
        X[:, sig.H] = R[:, sig.H_REF]
        X[:, sig.HDOT] = R[:, sig.HDOT_REF]
        X[:, sig.X_] += V * DT
        land[np.isnan(land) & (X[:, sig.H] < 0.5)] = k * DT
    assert not np.isnan(land).any(), "every reference reaches the ground"
    assert land.max() - land.min() < 0.5, f"spread {land.max() - land.min():.2f} s"


@pytest.mark.parametrize(("mode", "obstacle"), [("consensus", None),
                                                ("leader_follower", OBSTACLE)])
def test_measured_feedback_is_slewed_and_still_lands(mode, obstacle):
    # measured feedback's laws (controllers/measured.py) are unchanged: their acceleration is
    # only slewed at J·dt, within the bounds, and the references still reach the ground. Its
    # leader-follower law has no feed-forward of the leader's acceleration, so the slew adds a
    # lag over the obstacle: measured 0.72 s between leader and followers unbounded, 1.35 s at
    # J = 1 (consensus: 0.0 s both); bound 2 s
    run = fly(1.0, mode, obstacle, until_ground=True, feedback="measured")
    a = accelerations(run)
    assert np.abs(a).max() <= 1.0 + 1e-9
    assert np.abs(np.diff(a, axis=0)).max() <= 1.0 * DT + 1e-9
    R = run["R"]
    ground = [int(np.argmax(R[:, i, sig.H_REF] < 0.5)) for i in range(R.shape[1])]
    assert all(R[g, i, sig.H_REF] < 0.5 for i, g in enumerate(ground)), "every one lands"
    assert (max(ground) - min(ground)) * DT < (0.5 if mode == "consensus" else 2.0), ground
