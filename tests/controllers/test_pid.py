"""The baseline longitudinal PID (``coland.controllers.pid``) and its outer altitude loop
(``coland.controllers.guidance.gamma_command``), checked against the formulas of their docstrings:

    γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit)
    e     = γ_cmd − γ
    ∫e   ← clip(∫e + e·dt, ±10°/k_i)          (anti-windup: the integral share k_i ∫e ≤ 10°)
    δe    = δe_trim(h) − (k_γ e + k_i ∫e) + k_q q,   δ_TVC = trim TVC

δe > 0 is nose down, so a flight path below its command (e > 0) must give a negative increment.
Expected values are computed by hand from those formulas; the kernel evaluates the same handful
of double-precision operations (values of order 1), so they agree to a few ulps: ATOL = 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coland.controllers import signals as sig
from coland.controllers.base import SURFACE_LIMIT_RAD, clip_kernel
from coland.controllers.guidance import gamma_command
from coland.controllers.pid import PidLongitudinal

ATOL = 1e-12
DT = 0.025  # s (120 Hz base rate, controller every 3 ticks)
GAINS = dict(k_h_degpm=0.15, gamma_cmd_limit_deg=4.0, k_gamma=2.0, ki_gamma_ps=1.0, k_q_s=0.5)
GAMMA_REF = math.radians(-3.0)
ELEV_TRIM = math.radians(-2.5)
DEG = math.radians(1.0)


def controller(n: int = 1, trim_tvc=0.0, **gains) -> PidLongitudinal:
    c = PidLongitudinal(**{**GAINS, **gains})
    trim = np.zeros((n, len(sig.CMD)))
    trim[:, sig.TVC] = trim_tvc
    c.reset(trim)
    return c


def on_glide(n: int = 1, h_m: float = 100.0):
    """States exactly on the reference glide path (γ = γ_ref, h = h_ref, q = 0)."""
    X = np.zeros((n, len(sig.STATE)))
    R = np.zeros((n, len(sig.REF)))
    X[:, sig.H] = R[:, sig.H_REF] = h_m
    X[:, sig.GAMMA] = R[:, sig.GAMMA_REF] = GAMMA_REF
    X[:, sig.V] = R[:, sig.SPEED_REF] = 46.0
    R[:, sig.ELEV_TRIM] = ELEV_TRIM
    return X, R


def step(c: PidLongitudinal, X, R, dt: float = DT) -> np.ndarray:
    U = np.full((len(X), len(sig.CMD)), np.nan)
    c.step(X, R, U, dt)
    return U


def test_on_the_glide_path_holds_trim():
    c = controller(trim_tvc=0.01)
    X, R = on_glide()
    for _ in range(5):
        U = step(c, X, R)
        assert U[0, sig.ELEVATOR] == ELEV_TRIM  # e = 0 exactly: no P, no I, no damping
        assert U[0, sig.TVC] == 0.01


@pytest.mark.parametrize("dgamma_deg", [-2.0, -0.5, 0.5, 2.0])
@pytest.mark.parametrize("k_gamma", [0.5, 2.0, 7.0])
def test_proportional_gain_exact(dgamma_deg, k_gamma):
    """γ = γ_cmd − Δγ: e = Δγ, δe − trim = −k_γ e exactly (no integrator, no damper)."""
    c = controller(k_gamma=k_gamma, ki_gamma_ps=0.0, k_q_s=0.0)
    X, R = on_glide()
    e = dgamma_deg * DEG
    X[0, sig.GAMMA] = GAMMA_REF - e
    U = step(c, X, R)
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-k_gamma * e, abs=ATOL)


def test_gamma_below_command_pitches_nose_up():
    """Sign convention: below the commanded flight path → negative δe increment (nose up),
    above it → positive (nose down); the integral acts in the same direction as the P term."""
    c = controller(2)
    X, R = on_glide(2)
    X[0, sig.GAMMA] = GAMMA_REF - 1.0 * DEG  # below
    X[1, sig.GAMMA] = GAMMA_REF + 1.0 * DEG  # above
    U = step(c, X, R)
    k, ki = GAINS["k_gamma"], GAINS["ki_gamma_ps"]
    expected = -(k * DEG + ki * DEG * DT)  # integral after one step: e·dt
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(expected, abs=ATOL)
    assert U[1, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-expected, abs=ATOL)
    assert U[0, sig.ELEVATOR] < ELEV_TRIM < U[1, sig.ELEVATOR]


@pytest.mark.parametrize("dh_m", [-20.0, -5.0, 5.0, 20.0])
def test_altitude_error_commands_flight_path(dh_m):
    """Below the reference altitude (h = h_ref − dh, dh > 0) the γ command steepens up by
    k_h dh (k_h given in deg/m) and the elevator goes nose up by k_γ k_h dh."""
    c = controller(ki_gamma_ps=0.0, k_q_s=0.0)
    X, R = on_glide()
    X[0, sig.H] = R[0, sig.H_REF] - dh_m
    k_h = math.radians(GAINS["k_h_degpm"])
    assert abs(k_h * dh_m) < math.radians(GAINS["gamma_cmd_limit_deg"])  # not clipped
    g_cmd = gamma_command(X, R, 0, k_h, math.radians(GAINS["gamma_cmd_limit_deg"]))
    assert g_cmd == pytest.approx(GAMMA_REF + k_h * dh_m, abs=ATOL)
    U = step(c, X, R)
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-GAINS["k_gamma"] * k_h * dh_m,
                                                           abs=ATOL)
    assert (U[0, sig.ELEVATOR] < ELEV_TRIM) == (dh_m > 0)


@pytest.mark.parametrize("dh_m", [-5000.0, -300.0, -26.0, 0.0, 26.0, 300.0, 5000.0])
def test_gamma_command_clipped_symmetric_about_reference(dh_m):
    """γ_cmd = γ_ref + clip(k_h dh, ±limit): |dh| = 26 m is inside the 4° limit (3.9°),
    300 m and more saturate at exactly γ_ref ± 4° — so does the elevator's P term."""
    lim = math.radians(GAINS["gamma_cmd_limit_deg"])
    k_h = math.radians(GAINS["k_h_degpm"])
    X, R = on_glide()
    X[0, sig.H] = R[0, sig.H_REF] - dh_m
    corr = min(max(k_h * dh_m, -lim), lim)
    assert gamma_command(X, R, 0, k_h, lim) == pytest.approx(GAMMA_REF + corr, abs=ATOL)
    if abs(dh_m) >= 300.0:
        assert abs(corr) == lim
    c = controller(ki_gamma_ps=0.0, k_q_s=0.0)
    U = step(c, X, R)
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-GAINS["k_gamma"] * corr, abs=ATOL)


@pytest.mark.parametrize("q", [-0.3, 0.1, 0.4])
def test_pitch_damper(q):
    """On the commanded path, δe − trim = k_q q: a nose-up rate (q > 0) gets nose-down
    elevator (δe > 0), i.e. the damper opposes the rate."""
    c = controller()
    X, R = on_glide()
    X[0, sig.Q] = q
    U = step(c, X, R)
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(GAINS["k_q_s"] * q, abs=ATOL)
    assert np.sign(U[0, sig.ELEVATOR] - ELEV_TRIM) == np.sign(q)


def test_integrator_accumulates_error_times_dt():
    """With k_γ = k_q = 0 the increment is −k_i Σ e_k dt_k (rectangle rule, the current step
    included), with whatever dt each step is given."""
    ki = 0.8
    c = controller(k_gamma=0.0, k_q_s=0.0, ki_gamma_ps=ki)
    X, R = on_glide()
    rng = np.random.default_rng(3)
    integral = 0.0
    for _ in range(40):
        e = rng.uniform(-0.5, 1.0) * DEG
        dt = rng.uniform(0.005, 0.1)
        X[0, sig.GAMMA] = GAMMA_REF - e
        integral += e * dt
        assert abs(ki * integral) < math.radians(10.0)  # stays below the clamp
        U = step(c, X, R, dt)
        assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-ki * integral, abs=ATOL)


@pytest.mark.parametrize("ki", [0.5, 1.0, 4.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_integrator_clamped_at_10_deg_share_and_unwinds_at_once(ki, sign):
    """A persistent 5° error: the integral share k_i ∫e saturates at exactly ±10° whatever k_i
    (the clamp is 10°/k_i on ∫e), and it is the state that is clamped, so one step of opposite
    error takes e·dt off the clamp value right away (no stored windup)."""
    c = controller(k_gamma=0.0, k_q_s=0.0, ki_gamma_ps=ki)
    X, R = on_glide()
    e = sign * 5.0 * DEG
    X[0, sig.GAMMA] = GAMMA_REF - e
    n_clamp = math.radians(10.0) / ki / (5.0 * DEG * DT)  # steps to reach the clamp
    for _ in range(int(2 * n_clamp) + 10):
        U = step(c, X, R)
    share = math.radians(10.0)
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-sign * share, abs=ATOL)
    X[0, sig.GAMMA] = GAMMA_REF + e  # error reversed
    U = step(c, X, R)
    i_lim = math.radians(10.0) / ki
    assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-sign * ki * (i_lim - 5 * DEG * DT),
                                                           abs=ATOL)


def test_ki_zero_disables_the_integrator():
    c = controller(ki_gamma_ps=0.0, k_q_s=0.0)
    assert c.i_lim == 0.0
    X, R = on_glide()
    X[0, sig.GAMMA] = GAMMA_REF - 2.0 * DEG
    for _ in range(100):
        U = step(c, X, R)
        assert U[0, sig.ELEVATOR] - ELEV_TRIM == pytest.approx(-GAINS["k_gamma"] * 2 * DEG,
                                                               abs=ATOL)


def test_elevator_trim_comes_from_the_reference():
    """The increment is added to the trim the reference carries (δe_trim(h)), 1:1."""
    c = controller(3)
    X, R = on_glide(3)
    R[:, sig.ELEV_TRIM] = [-0.1, 0.0, 0.07]
    X[:, sig.GAMMA] = GAMMA_REF - 1.0 * DEG
    U = step(c, X, R)
    inc = -(GAINS["k_gamma"] * DEG + GAINS["ki_gamma_ps"] * DEG * DT)
    np.testing.assert_allclose(U[:, sig.ELEVATOR], R[:, sig.ELEV_TRIM] + inc, rtol=0, atol=ATOL)


def test_tvc_held_at_each_agents_trim():
    """TVC is not used by the baseline: each agent's TVC stays exactly at its own trim from
    ``reset`` whatever the errors, and follows a new trim after the next reset."""
    c = controller(3, trim_tvc=np.array([0.01, -0.02, 0.0]))
    X, R = on_glide(3)
    X[:, sig.GAMMA] += np.array([-3.0, 0.5, 8.0]) * DEG
    X[:, sig.H] += [50.0, -400.0, 0.0]
    X[:, sig.Q] = [0.2, -0.1, 1.0]
    for _ in range(3):
        U = step(c, X, R)
        assert U[:, sig.TVC].tolist() == [0.01, -0.02, 0.0]
    trim = np.zeros((3, len(sig.CMD)))
    trim[:, sig.TVC] = [0.03, 0.04, 0.05]
    c.reset(trim)
    assert step(c, X, R)[:, sig.TVC].tolist() == [0.03, 0.04, 0.05]


def test_reset_zeroes_integrators():
    c = controller(2, k_gamma=0.0, k_q_s=0.0)
    X, R = on_glide(2)
    X[:, sig.GAMMA] = GAMMA_REF - 3.0 * DEG
    for _ in range(50):
        U = step(c, X, R)
    assert np.all(U[:, sig.ELEVATOR] < ELEV_TRIM)  # the integrators hold something
    c.reset(np.zeros((2, len(sig.CMD))))
    X[:, sig.GAMMA] = GAMMA_REF  # on the commanded path: output = trim iff ∫e = 0
    assert step(c, X, R)[:, sig.ELEVATOR].tolist() == [ELEV_TRIM, ELEV_TRIM]


def test_writes_only_elevator_and_tvc():
    """Throttle, aileron and rudder columns of U are left exactly as they were; X, R untouched."""
    c = controller(2, trim_tvc=0.02)
    X, R = on_glide(2)
    X[:, sig.GAMMA] -= DEG
    X[:, sig.Q] = 0.1
    X0, R0 = X.copy(), R.copy()
    U = 100.0 + np.arange(2 * len(sig.CMD), dtype=float).reshape(2, len(sig.CMD))
    U0 = U.copy()
    c.step(X, R, U, DT)
    others = [k for k in range(len(sig.CMD)) if k not in (sig.ELEVATOR, sig.TVC)]
    np.testing.assert_array_equal(U[:, others], U0[:, others])
    assert np.all(U[:, [sig.ELEVATOR, sig.TVC]] != U0[:, [sig.ELEVATOR, sig.TVC]])
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(R, R0)


def test_saturation_is_left_to_the_harness_clip():
    """The kernel does not saturate the elevator; ``base.clip_kernel`` (applied by the
    simulator after all controllers) clips it to the ±20° of Table 2."""
    c = controller(k_gamma=10.0)
    X, R = on_glide()
    X[0, sig.GAMMA] = GAMMA_REF + 30.0 * DEG  # far above: strong nose-down demand
    U = step(c, X, R)
    U[0, [sig.THROTTLE, sig.AILERON, sig.RUDDER]] = 0.5, 0.0, 0.0
    assert U[0, sig.ELEVATOR] > SURFACE_LIMIT_RAD
    clip_kernel(U)
    assert U[0, sig.ELEVATOR] == SURFACE_LIMIT_RAD


_row = st.tuples(
    st.floats(-500.0, 500.0),  # h − h_ref [m]
    st.floats(-0.3, 0.3),  # γ − γ_ref [rad]
    st.floats(-1.0, 1.0),  # q [rad/s]
    st.floats(-0.3, 0.3),  # elevator trim [rad]
    st.floats(-0.3, 0.3),  # TVC trim [rad]
)


def _states(rows):
    X, R = on_glide(len(rows))
    for i, (dh, dg, q, et, _) in enumerate(rows):
        X[i, sig.H] += dh
        X[i, sig.GAMMA] += dg
        X[i, sig.Q] = q
        R[i, sig.ELEV_TRIM] = et
    trim = np.zeros((len(rows), len(sig.CMD)))
    trim[:, sig.TVC] = [r[4] for r in rows]
    return X, R, trim


@settings(deadline=None, max_examples=60)
@given(st.lists(_row, min_size=2, max_size=5), st.floats(0.001, 0.2))
def test_rows_are_independent(rows, dt):
    """Stepping all agents together gives, bit for bit, what stepping each alone gives (three
    steps, so the per-agent integrators are exercised too)."""
    X, R, trim = _states(rows)
    batch = PidLongitudinal(**GAINS)
    batch.reset(trim)
    alone = [PidLongitudinal(**GAINS) for _ in rows]
    for i, c in enumerate(alone):
        c.reset(trim[i:i + 1])
    for k in range(3):
        X[:, sig.GAMMA] *= 0.5 * (k + 1)  # change the errors between steps
        U = np.zeros((len(rows), len(sig.CMD)))
        batch.step(X, R, U, dt)
        for i, c in enumerate(alone):
            Ui = np.zeros((1, len(sig.CMD)))
            c.step(X[i:i + 1].copy(), R[i:i + 1].copy(), Ui, dt)
            np.testing.assert_array_equal(U[i], Ui[0])


@settings(deadline=None, max_examples=100)
@given(st.floats(0.0, 10.0), st.floats(0.1, 30.0), st.floats(0.0, 100.0), st.floats(0.0, 100.0),
       st.floats(0.0, 100.0), _row, st.floats(0.001, 0.2))
def test_first_step_matches_the_docstring_formula(k_h, lim, k_gamma, ki, k_q, row, dt):
    """Over the configurable gain ranges (deg/m and deg converted to rad inside): one step
    after reset gives δe = trim − (k_γ e + k_i clip(e dt, ±10°/k_i)) + k_q q."""
    gains = dict(k_h_degpm=k_h, gamma_cmd_limit_deg=lim, k_gamma=k_gamma, ki_gamma_ps=ki,
                 k_q_s=k_q)
    dh, dg, q, et, tt = row
    X, R, trim = _states([row])
    c = PidLongitudinal(**gains)
    c.reset(trim)
    U = np.zeros((1, len(sig.CMD)))
    c.step(X, R, U, dt)
    corr = min(max(math.radians(k_h) * -dh, -math.radians(lim)), math.radians(lim))
    e = GAMMA_REF + corr - X[0, sig.GAMMA]
    i_lim = math.radians(10.0) / ki if ki > 0 else 0.0
    integ = min(max(e * dt, -i_lim), i_lim) if ki > 0 else 0.0
    expected = et - (k_gamma * e + ki * integ) + k_q * q
    assert U[0, sig.ELEVATOR] == pytest.approx(expected, rel=1e-12, abs=ATOL)
    assert U[0, sig.TVC] == tt
