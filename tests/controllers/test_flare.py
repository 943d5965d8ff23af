"""The flare and the missed approach (``coland.controllers.flare``) on arrays: one agent (or a
few) guided by the coordination layer, fed hand-made snapshots tick by tick.

Numbers: defaults (flare height 25 m, gear 0.32 m, touchdown sink 0.3 m/s, 46 m/s on 3°, so
τ = 25/(2.4075 − 0.3) = 11.86 s and h_c = 3.56 m), controller step 25 ms. Comparisons of the
reference's own arithmetic are exact (the kernel's operations are the ones written here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coland.controllers import signals as sig
from coland.controllers.coordination import CoordinationConfig, Coordinator
from coland.controllers.flare import (
    BAND_M,
    CATCH_UP_TAU_S,
    CLIMB_GUARD_DEADBAND_MPS,
    CLIMB_GUARD_GAIN,
    CLIMB_GUARD_MAX_MPS,
    HOLD_BELOW_M,
    MIN_DESCENT_SHARE,
    MISSED_CLIMB_M,
    MISSED_LONG_M,
    flare_duration_s,
    flare_path_correction,
)
from coland.controllers.glide import GlideConfig
from coland.controllers.trim_schedule import TrimSchedule

DT = 0.025
GEAR = 0.32
H_FLARE = 25.0
SINK_G = 46.0 * math.sin(math.radians(3.0))
TAU = H_FLARE / (SINK_G - 0.3)
H_C = 0.3 * TAU
ENTRY_H = GEAR + H_FLARE  # the CG height below which the wheels are under the flare height


def schedule(n: int) -> TrimSchedule:
    z = np.zeros((n, 2))
    return TrimSchedule(lo_m=np.zeros(n), step_m=np.ones(n), count=np.full(n, 2, dtype=np.int64),
                        elevator_rad=z, alpha_rad=z.copy())


class Flight:
    """A coordinator in mode ``none`` (every agent on its own glide and flare) and the state
    snapshot it is fed: ``tick(h=..., x=...)`` advances one controller step. ``jerk``: the
    reference's jerk bound (None: the default, 1 m/s³; 0: off)."""

    def __init__(self, n: int = 1, h0: float = 30.0, mode: str = "none",
                 obstacle: tuple[float, float, float, float] | None = None,
                 jerk: float | None = None) -> None:
        ids = [f"A{i + 1}" for i in range(n)]
        cfg = (CoordinationConfig(mode=mode) if jerk is None
               else CoordinationConfig(mode=mode, max_jerk_mps3=jerk))
        self.c = Coordinator(cfg, GlideConfig(), ids, [0.0] * n, DT, obstacle)
        self.X = np.zeros((n, len(sig.STATE)))
        self.X[:, sig.H] = h0
        self.X[:, sig.V] = 46.0
        self.X[:, sig.HDOT] = -SINK_G
        self.k = 0
        self.c.reset(self.X.copy(), schedule(n))

    def tick(self, h=None, x=None, hdot=None) -> np.ndarray:
        """One controller step: the aircraft at h, x (default: 46 m/s on), then the reference."""
        self.k += 1
        self.X[:, sig.X_] = self.X[:, sig.X_] + 46.0 * DT if x is None else x
        if h is not None:
            self.X[:, sig.H] = h
        if hdot is not None:
            self.X[:, sig.HDOT] = hdot
        return self.c.reference(self.X.copy(), self.k * DT).copy()

    def descend_into_flare(self) -> np.ndarray:
        """Fly the aircraft down along its own reference until it flares; the last reference."""
        R = self.tick()
        while not self.c.flaring.all():
            R = self.tick(h=R[:, sig.H_REF])
        return R


def test_the_flare_latches_at_the_flare_height_and_is_never_left():
    f = Flight()
    R = f.descend_into_flare()
    assert f.X[0, sig.H] - GEAR < H_FLARE <= f.X[0, sig.H] - GEAR + SINK_G * DT * 1.01
    for _ in range(40):  # lifted 10 m back above the flare height (missed approach apart)
        R = f.tick(h=f.X[0, sig.H] + 0.25)
    assert f.X[0, sig.H] - GEAR > H_FLARE + 5.0
    assert f.c.flaring[0], "back above the flare height, still flaring"
    assert R[0, sig.HDOT_REF] <= 0.0


def test_a_gust_under_the_flare_cannot_raise_the_reference():
    """An updraft lifts the aircraft 2 m in 0.5 s under the flare: the old law (reference = the
    aircraft + ṙ dt) went up with it; this one keeps descending at least β of its sink (the
    gap stays under HOLD_BELOW_M), then holds once it is HOLD_BELOW_M under the aircraft."""
    f = Flight()
    R = f.descend_into_flare()
    for _ in range(40):  # a second on the flare first
        R = f.tick(h=R[0, sig.H_REF])
    h_gust, r_gust = f.X[0, sig.H], R[0, sig.H_REF]
    refs = [r_gust]
    for _ in range(20):  # +0.1 m per 25 ms tick: 4 m/s up
        R = f.tick(h=f.X[0, sig.H] + 0.1)
        refs.append(R[0, sig.H_REF])
        assert R[0, sig.H_REF] <= refs[-2] + MIN_DESCENT_SHARE * R[0, sig.HDOT_REF] * DT
        assert R[0, sig.HDOT_REF] <= 0.0
    assert f.X[0, sig.H] == pytest.approx(h_gust + 2.0)
    assert refs[-1] < r_gust - 0.4, "the reference went on down while the aircraft went up"
    for _ in range(40):  # on up, 4 m more: the reference stops 5 m under the aircraft
        R = f.tick(h=f.X[0, sig.H] + 0.1)
        refs.append(R[0, sig.H_REF])
    assert np.all(np.diff(refs) <= 0.0)
    assert refs[-1] == refs[-2] and f.X[0, sig.H] - refs[-1] >= HOLD_BELOW_M


def test_in_still_air_the_flare_is_exactly_the_old_law():
    """An aircraft that follows its reference (at or below it, as in still air) gets
    r = h + ṙ dt bit for bit, the law before issue 11: the reason the shipped scenarios fly
    byte-identically."""
    f = Flight()
    R = f.descend_into_flare()
    for k in range(600):
        h = R[0, sig.H_REF] - 0.001 * (k % 3)  # on its reference or a little below it
        R = f.tick(h=h)
        if h - GEAR <= 0.0:
            break
        assert R[0, sig.H_REF] == h + R[0, sig.HDOT_REF] * DT


def test_the_reference_keeps_to_the_clock_within_the_band():
    """An aircraft floating level at 20 m: the reference follows the law of the module
    docstring exactly, r = max(min(h + ṙ dt, r_prev + β ṙ dt, q + M), min(r_prev, h − D)) with
    q the flare exponential flown from the entry by the clock: it comes down with the clock
    (at most M above it) until it is D under the aircraft, then holds."""
    f = Flight()
    R = f.descend_into_flare()
    q = f.X[0, sig.H]
    band_bound = False
    for _ in range(400):  # 10 s at 20 m
        r_prev = R[0, sig.H_REF]
        R = f.tick(h=20.0)
        q = q - (q - GEAR + H_C) / TAU * DT
        v = R[0, sig.HDOT_REF]
        c = min(20.0 + v * DT, min(r_prev + MIN_DESCENT_SHARE * v * DT, q + BAND_M))
        assert R[0, sig.H_REF] == max(c, min(r_prev, 20.0 - HOLD_BELOW_M))
        band_bound |= R[0, sig.H_REF] == q + BAND_M
    assert band_bound, "the clock's band bound on the way down"
    assert R[0, sig.H_REF] == 20.0 - HOLD_BELOW_M, "10 s on, it holds D under the aircraft"


@pytest.mark.parametrize("jerk", [0.0, 1.0])
@pytest.mark.parametrize("mode", ["none", "consensus", "leader_follower"])
def test_no_reference_ever_goes_below_the_ground(mode, jerk):
    """Flaring agents held 2 m up for 2 min, and non-flaring ones held 100 m up long after
    their glide line has gone through the ground: every reference stops at 0 and stays there
    (with the jerk bound, the ground's stop once left +max_accel as the bound's state and the
    reference bounced back up, to 0.64 m)."""
    f = Flight(n=3, h0=30.0, mode=mode, jerk=jerk)
    f.descend_into_flare()
    for _ in range(4800):
        R = f.tick(h=2.0)
        assert np.all(R[:, sig.H_REF] >= 0.0)
    assert np.all(R[:, sig.H_REF] == 0.0)
    high = Flight(n=3, h0=100.0, mode=mode, jerk=jerk)
    grounded = np.zeros(3, dtype=bool)
    for _ in range(4800):  # 120 s at 100 m from x = 15 km: the 3° glide line is at −690 m
        R = high.tick(h=100.0, x=15000.0 + 46.0 * DT * high.k)
        assert np.all(R[:, sig.H_REF] >= 0.0)
        assert np.all(R[grounded, sig.H_REF] == 0.0), "a reference left the ground again"
        grounded |= R[:, sig.H_REF] == 0.0
    assert not high.c.flaring.any()
    assert np.all(R[:, sig.H_REF] == 0.0) and np.all(R[:, sig.HDOT_REF] >= 0.0)


@settings(deadline=None, max_examples=40)
@given(st.lists(st.floats(-0.15, 0.15), min_size=50, max_size=400))
def test_any_gusts_in_the_flare_give_a_monotone_reference_above_ground(steps):
    """Random vertical motion of the aircraft in the flare (±6 m/s per tick): the reference
    never rises, never commands a climb, never goes below the ground."""
    f = Flight()
    R = f.descend_into_flare()
    last = R[0, sig.H_REF]
    h = f.X[0, sig.H]
    for dh in steps:
        h = max(h + dh, GEAR)
        R = f.tick(h=h)
        assert R[0, sig.H_REF] <= last
        assert R[0, sig.H_REF] >= 0.0 and R[0, sig.HDOT_REF] <= 0.0
        last = R[0, sig.H_REF]


def test_missed_approach_back_above_the_flare_height():
    f = Flight(n=2)
    f.descend_into_flare()
    X = f.X.copy()
    X[0, sig.H] = GEAR + H_FLARE + MISSED_CLIMB_M + 0.01
    X[1, sig.H] = GEAR + H_FLARE + MISSED_CLIMB_M - 0.01
    assert f.c.missed_approach(X).tolist() == [True, False]


def test_missed_approach_past_the_planned_touchdown_point():
    """Planned point: the entry x + the ground-speed estimate × the flare law's duration from
    the entry height; more than MISSED_LONG_M beyond it is a missed approach."""
    f = Flight(h0=60.0)
    for _ in range(round(16.0 / DT)):  # 16 s level at 41 m/s over the ground: settled estimate
        f.tick(h=60.0, x=f.X[0, sig.X_] + 41.0 * DT)
    R = f.tick(h=f.X[0, sig.H])
    while not f.c.flaring[0]:
        R = f.tick(h=R[0, sig.H_REF], x=f.X[0, sig.X_] + 41.0 * DT)
    w = f.X[0, sig.H] - GEAR
    plan = f.c.planned_touchdown_x_m[0]
    assert plan - f.X[0, sig.X_] == pytest.approx(41.0 * flare_duration_s(w, TAU, H_C),
                                                  rel=5e-3)  # the estimate settles as e^(-t/4 s)
    X = f.X.copy()
    X[0, sig.X_] = plan + MISSED_LONG_M - 1.0
    assert not f.c.missed_approach(X)[0]
    X[0, sig.X_] = plan + MISSED_LONG_M + 1.0
    assert f.c.missed_approach(X)[0]


def test_the_plan_uses_the_ground_speed_of_a_held_noisy_position():
    """A 10 Hz GNSS position held over four 40 Hz ticks, with σ 1.5 m of noise: one tick's
    difference is 0 or four ticks' travel; the plan must use the ground speed (41 m/s) all the
    same, within the estimate's ripple and noise (≈1.5 m/s on the speed)."""
    rng = np.random.default_rng(7)
    f = Flight(h0=60.0)
    x_true, held = 0.0, 0.0
    k = 0
    R = f.tick(h=60.0)
    while not f.c.flaring[0]:
        k += 1
        x_true += 41.0 * DT
        if k % 4 == 0:
            held = x_true + 1.5 * rng.standard_normal()
        h = 60.0 if k * DT < 16.0 else R[0, sig.H_REF]
        R = f.tick(h=h, x=held)
    w = f.X[0, sig.H] - GEAR
    length = f.c.planned_touchdown_x_m[0] - f.X[0, sig.X_]
    duration = flare_duration_s(w, TAU, H_C)
    assert abs(length / duration - 41.0) < 2.5, length / duration


def test_no_missed_approach_before_the_flare():
    f = Flight(h0=200.0)
    f.tick()
    X = f.X.copy()
    X[0, sig.X_] = 1e6  # far along, high: not flaring, so not a missed approach
    assert not f.c.flaring[0]
    assert f.c.missed_approach(X).tolist() == [False]
    assert math.isnan(f.c.planned_touchdown_x_m[0])


def test_no_flare_before_the_obstacle_is_passed():
    """Below the flare height short of the obstacle the old law (following the aircraft, which
    may climb over it) flies; the flare latches only past the obstacle's far edge."""
    f = Flight(h0=30.0, obstacle=(2000.0, 10.0, 20.0, 5.0))
    for _ in range(100):
        f.tick(h=20.0)
    assert f.X[0, sig.X_] < 2010.0 and not f.c.flaring[0]
    f.tick(h=20.0, x=2010.5)
    assert f.c.flaring[0]


def test_the_path_reference_catches_up_from_above_and_guards_the_sink():
    """In the flare γ_ref steepens while the aircraft is > 0.25 m above its reference and
    shallows while it sinks > 0.5 m/s faster than it; inside both deadbands it is the lead law
    asin((ṙ + τ r̈)/V)."""
    f = Flight()
    R = f.descend_into_flare()
    R = f.tick(h=R[0, sig.H_REF])
    base = f.tick(h=R[0, sig.H_REF], hdot=R[0, sig.HDOT_REF])
    lifted = Flight()
    R = lifted.descend_into_flare()
    R = lifted.tick(h=R[0, sig.H_REF])
    up = lifted.tick(h=R[0, sig.H_REF] + 3.0, hdot=R[0, sig.HDOT_REF])
    assert up[0, sig.GAMMA_REF] < base[0, sig.GAMMA_REF] - math.radians(1.0)
    sinking = Flight()
    R = sinking.descend_into_flare()
    R = sinking.tick(h=R[0, sig.H_REF])
    fast = sinking.tick(h=R[0, sig.H_REF], hdot=R[0, sig.HDOT_REF] - 1.5)
    assert fast[0, sig.GAMMA_REF] > base[0, sig.GAMMA_REF] + math.radians(0.5)


def _correction(h: float, hdot: float, r: float, v: float = -0.3) -> float:
    X = np.zeros((1, len(sig.STATE)))
    X[0, sig.H], X[0, sig.HDOT] = h, hdot
    return flare_path_correction(X, 0, r, v, GEAR)


@pytest.mark.parametrize("hdot", [0.05, 0.4, 1.0, 3.0])
def test_the_climb_guard_asks_for_sink_while_the_flaring_aircraft_climbs(hdot):
    """A flaring aircraft on its reference (no catch-up) that a gust makes climb at ḣ > 0 gets
    −min(k_l ḣ, l_max) on its path's vertical speed (2 m/s per m/s, at most 2.5 m/s)."""
    assert (CLIMB_GUARD_GAIN, CLIMB_GUARD_DEADBAND_MPS, CLIMB_GUARD_MAX_MPS) == (2.0, 0.0, 2.5)
    out = _correction(h=0.6, hdot=hdot, r=0.6)
    assert out == pytest.approx(-min(2.0 * hdot, 2.5), abs=1e-12)


@settings(deadline=None, max_examples=100)
@given(st.floats(0.0, 25.0), st.floats(-3.0, -0.29), st.floats(-0.06, 0.25))
def test_in_the_still_air_envelope_the_path_correction_is_zero(w, hdot, above):
    """Still air's flare (ḣ ≤ −0.29 m/s, within 0.06 m of its reference, never sinking 0.5 m/s
    faster than it): no guard and no catch-up acts, exactly 0."""
    r = max(w + GEAR - above, 0.0)
    v = min(hdot + 0.49, 0.0)
    assert _correction(h=w + GEAR, hdot=hdot, r=r, v=v) == 0.0


def test_the_catch_up_fades_with_the_wheel_height_over_tau_c():
    """At a wheel height of 0.8 m, 1.12 m above its reference on the floor: the extra sink is
    min(k_c (1.12 − 0.25), s_max, w/τ_c) = w/τ_c, 0.8 m/s with τ_c = 1 s (0.4 with 2 s)."""
    assert CATCH_UP_TAU_S == 1.0
    assert _correction(h=0.8 + GEAR, hdot=-0.3, r=0.0) == pytest.approx(-0.8, abs=1e-12)


@pytest.mark.parametrize("jerk", [0.0, 1.0])
def test_an_ended_agents_frozen_row_keeps_its_reference(jerk):
    """The harness stops reading an agent that has ended: its row no longer changes, and its
    reference must then hold (as it did before) instead of running on down the clock — its
    neighbours hear it. With the jerk bound its rate holds too (the slew moved it on, 0.5 mm
    in 5 s)."""
    f = Flight(n=2, jerk=jerk)
    R = f.descend_into_flare()
    for _ in range(20):
        R = f.tick(h=R[:, sig.H_REF])
    frozen = f.X[0].copy()
    held = []
    for _ in range(200):
        f.X[0] = frozen
        f.k += 1
        f.X[1, sig.X_] += 46.0 * DT
        f.X[1, sig.H] = R[1, sig.H_REF]
        R = f.c.reference(f.X.copy(), f.k * DT).copy()
        held.append(R[0, sig.H_REF])
    assert max(held[1:]) == min(held[1:])
    assert held[-1] == frozen[sig.H] + R[0, sig.HDOT_REF] * DT
