"""Coordination: every agent's altitude reference, from consensus or leader–follower laws.

The reference of agent i is a state (r_i altitude [m], v_i vertical speed [m/s]) integrated at
the controller rate; the controllers then track it (``guidance.gamma_command``):
h_ref = r_i, ḣ_ref = v_i, γ_ref = asin((v_i + τ_lead · v̇_i) / V_ref).

γ_ref *leads* the reference's vertical speed by τ_lead (``gamma_lead_s``, our choice; the paper
is silent): the aircraft follows a flight-path command with a lag of about a second, so without
the lead a reference that changes its climb rate at 1 m/s² is followed ≈ 0.9 m/s late in ḣ and
≈ 3.8 m behind in h (scenario1's consensus join); with τ_lead = 1 s, 0.55 m/s and 2.5 m, and
J1 + J2 drops by 7 %. Table 2's γ_ref stays asin(ḣ_ref / V) (:mod:`harness.tuning.constraints`).

* **Leader** (both modes; the paper's eq. 12, unit gains): it tracks the descent profile q_d, the
  3° glide line from its initial condition, r̈_L = q̈_d + (q̇_d − v_L) + (q_d − r_L) + u_o, with
  the obstacle's repulsion u_o = k (q_L − q_o)/ρ² (1/ρ − 1/ρ_a) for ρ ≤ ρ_a, ρ = ‖q_L − q_o‖
  the distance in the x–h plane from the leader to the obstacle's top q_o = (x_o, z_o). Our
  reading (the paper is silent): the leader's reference moves only vertically and a ground
  obstacle can only be passed by climbing, so the whole magnitude k/ρ (1/ρ − 1/ρ_a) of that
  push acts upward, and only until the leader has passed the obstacle (a potential field would
  otherwise keep pushing with the obstacle behind).
* **Consensus** followers (eq. 11): ṙ_i = v_nom + k Σ_j a_ij (r_j − r_i): the nominal glide sink
  plus the agreement term over the communication graph (a_ij > 0: i hears j; the leader hears
  nobody). ``v_i`` is that rate. With a gain fitted to the graph (``consensus_time_s``) the
  agreement term is held within braking reach of the neighbours' mean, √(2 a_b |u|/Σ_j a_ij)
  (as leader–follower's below): a fitted gain of a few /s closes at up to 5 m/s, which the 1 m/s²
  bound cannot stop in the 3 m a P-law brakes from, and a directed chain passes the overshoot on
  agent after agent (20-agent chain, k = 1.9: spread 55 s without, 0.0 s with; 50-agent chain: 29
  agents at the time limit without, all landed with). Off at the paper's fixed gain (it flies
  byte-identically).
* **Leader–follower** followers (eq. 12): r̈_i = λ1 (r_L − r_i − d_i) + λ2 (v_L − v_i), with the
  paper's d_i = −``offset_m``: an agent's ``offset_m`` is how far above the leader it flies.
  Written as r̈_i = λ2 (v_L + Δv − v_i) with Δv = (λ1/λ2) e, e = r_L + d_i − r_i, it is eq. 12
  exactly while the closing speed Δv is within braking reach, |Δv| ≤ √(2 a_b |e|),
  a_b = :data:`BRAKE_SHARE` · max_accel; beyond it Δv is held to that reach. Our choice (the
  paper's laws have no bounds): with the bounds below, plain eq. 12 winds up — a 50 m gap is
  closed at the climb limit, braking starts at e = (λ2/λ1)·Δv ≈ 5 m where ~15 m are needed,
  and the reference overshoots its slot by ~20 % (Table 2 allows 10 %).

Every reference is bounded: vertical speed within [−max_sink, max_climb], acceleration within
±max_accel, and — the **flare** — near the ground the sink may not exceed the flare envelope
(w + h_c)/τ, w the aircraft's own wheel height, which decays the glide sink exponentially to
the touchdown sink: τ = h_flare / (sink_glide − sink_td), h_c = sink_td τ. The flare itself,
once the aircraft's wheels are below the flare height (past the obstacle), is
:mod:`coland.controllers.flare`: the reference restarts from the aircraft at every tick (the same
law for every agent, so an aircraft that lags its reference does not dive after it into the
ground), but a gust cannot carry it upward, it keeps to the clock within a band, the flare is
never left, and a landing that can no longer be completed is reported
(:meth:`Coordinator.missed_approach`). No reference is ever below the ground. The consensus
target
of agent i (telemetry ``h_cons_m``) is r_L + offset_i (leader–follower) or r_L (consensus, where
offsets are not used).

**Jerk limit** (``max_jerk_mps3`` = J > 0; our addition, the paper is silent). Without it the
reference's acceleration jumps between 0 and ±max_accel in one tick (the laws saturate, then
meet a bound or their target), and the path lead turns each jump into a step of γ_ref of
τ · 1 m/s² / 46 m/s = 1.25° (scenario1 at t = 0, 5.5 and 13.5 s: pitch-rate spikes of
4.5 °/s, n = 0.85). With it every agent's reference keeps its acceleration a as a state and
each tick (i) takes the acceleration its law asks for: the leader's eq. 12 as before; a
leader–follower follower closes its velocity gap Δv to v_L + Δv_reach along the jerk curve
(:func:`coland.controllers.glide.approach_accel`, √(2 · 0.5 J |Δv|)) with the leader's
reference acceleration fed forward (without it the follower lags its moving target by
a_L²/J in ḣ and by 6 m in h over scenario2's obstacle: overshoot 8 → 16 %, spread 0.7 → 2 s);
the consensus first-order law closes on its target rate along the same curve; measured
feedback's law keeps its own acceleration (``measured.py`` is unchanged: without the
feed-forward its leader–follower lags over the obstacle, 1.35 s at the ground against 0.72 s
unbounded, kinematic); (ii) treats the
bounds (climb, sink, the flare envelope, the obstacle's floor) as
velocities approached along the same curve (the flare's ṙ ≤ 0 stays a hard clamp); (iii)
slews a by at most J·dt; so γ_ref moves by at most (max_accel + τ J)·dt / (V cos γ) per tick.
The braking reaches (leader–follower's slot, the fitted consensus gain) become the speed
from which a jerk-limited stop (deceleration BRAKE_SHARE · max_accel reached at 0.5 J) fits
in the gap (:func:`coland.controllers.glide.brake_reach`). 0 = off: the code of before, byte
for byte.
Measured on scenario1 / scenario2 (fuzzy, still air): J = 1 m/s³ takes max |q| 4.56 → 2.77 and
5.40 → 3.52 °/s, max |n − 1| 0.148 → 0.123 and 0.178 → 0.166, J1 33.07 → 33.05 and
169.95 → 166.28, J2 4.23 → 4.13 and 21.74 → 20.56, scenario2's spread 0.71 → 0.07 s and its
Table 2 overshoot 8.2 → 4.2 %, SSE 0.040 → 0.019 (feasible; h_dev, the leader's lag over the
obstacle, stays 1.80 m). J = 0.5 lowers q further (2.0 and 2.3 °/s) for 1 % more J1 on
scenario1; J = 1, the acceleration bound reached in 1 s, is the recommended value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.coordination_config import (
    DEFAULT_JERK_MPS3,
    FEEDBACKS,
    MEASURED_ONLY,
    MODES,
    CoordinationConfig,
)
from coland.controllers.flare import (
    FLARING,
    GROUND_SPEED,
    MISSED_CLIMB_M,
    MISSED_LONG_M,
    N_STATE,
    X_LAST,
    X_PLAN,
    flare_enter,
    flare_path_correction,
    flare_reference,
    missed_approach_kernel,
    track_ground_speed,
)
from coland.controllers.glide import (
    BRAKE_SHARE,
    JERK_BRAKE_SHARE,
    GlideConfig,
    approach_accel,
    brake_reach,
    own_glide,
)
from coland.controllers.jit import kernel
from coland.controllers.links import Network
from coland.controllers.measured import TELEMETRY as MEASURED_TELEMETRY
from coland.controllers.measured import MeasuredFeedback, message_width
from coland.controllers.trim_schedule import TrimSchedule, lookup

CONSENSUS = 0
LEADER_FOLLOWER = 1
NONE = 2

FLOOR_BUFFER_M = 5.0
"""Every agent's reference is kept above the obstacle's floor, whatever the law and the graph
(the leader's repulsion of eq. 12 usually climbs well above it; close to the end of the glide it
cannot, and followers would track neighbours still too low): a ramp that
rises at :data:`FLOOR_CLIMB_SHARE` of the climb bound to ``top + clearance_margin +
FLOOR_BUFFER_M`` at the obstacle's near edge and stays there until its far edge. The reference
is steered onto the ramp with the time constant :data:`FLOOR_TAU_S`. Our choice (the paper's
followers simply track the leader): without it, consensus followers whose neighbours are still
low fly into an obstacle the leader climbed over, and a leader near the end of its glide flies
into a tall one. The buffer covers the aircraft's lag behind
its reference (≈2.5 m, README design notes)."""
FLOOR_CLIMB_SHARE = 0.5
FLOOR_TAU_S = 2.0



__all__ = ["DEFAULT_JERK_MPS3", "FEEDBACKS", "MEASURED_ONLY", "MODES", "CoordinationConfig",
           "Coordinator"]


@kernel
def _floor_rate(X: np.ndarray, i: int, r_i: float, ob: np.ndarray, max_climb: float) -> float:
    """The least vertical speed that keeps an agent's reference above the obstacle's floor,
    or −inf past the obstacle (see :data:`FLOOR_BUFFER_M`)."""
    x = X[i, sig.X_]
    if ob[0] <= 0.0 or x > ob[1] + ob[3]:
        return -math.inf
    speed = max(X[i, sig.V], 1.0)
    grad = FLOOR_CLIMB_SHARE * max_climb / speed
    target = ob[2] + ob[4] + FLOOR_BUFFER_M
    ramp = target - grad * max(ob[1] - ob[3] - x, 0.0)
    need = grad * speed + (ramp - r_i) / FLOOR_TAU_S
    return min(need, max_climb)


@kernel
def _row_frozen(X: np.ndarray, X_last: np.ndarray, i: int, dt: float) -> bool:
    """Agent i's row of ``X`` has not changed since the last tick (the agent has ended and the
    harness no longer reads it)."""
    frozen = dt > 0.0
    for k in range(X.shape[1]):
        frozen = frozen and X[i, k] == X_last[i, k]
    return frozen


@kernel
def _coordinate(X: np.ndarray, R: np.ndarray, r: np.ndarray, v: np.ndarray, A: np.ndarray,
                d: np.ndarray, mode: int, leader: int, p: np.ndarray, ob: np.ndarray,
                h0: np.ndarray, x0: np.ndarray, dt: float, lo: np.ndarray, step: np.ndarray,
                count: np.ndarray, elev: np.ndarray, alpha: np.ndarray, fl: np.ndarray,
                flaring: np.ndarray, X_last: np.ndarray, vlaw: np.ndarray,
                hcons: np.ndarray, a: np.ndarray) -> None:
    """One step of every agent's reference; fills R. ``p`` = [k, λ1, λ2, k_o, ρ_a, tan γ,
    V_ref, max_sink, max_climb, max_accel, τ, h_c, gear, sink_glide, h_flare, lead, braked,
    jerk] (braked: a gain fitted to the graph, whose consensus closes within braking reach;
    jerk: the jerk bound, inf = none); ``a``: every agent's reference acceleration at the last
    tick (the jerk bound's state);
    ``ob`` = [present, x_o, z_o, half length, clearance margin]; ``h0``, ``x0``: each agent's
    initial height and along-track position (the start of its glide profile); ``fl``: each
    agent's flare state (:mod:`coland.controllers.flare`); ``flaring``: scratch, one per
    agent; ``X_last``: the snapshot of the last tick. ``vlaw``, ``hcons``: empty, or (measured
    feedback, :mod:`coland.controllers.measured`) every agent's law already evaluated on what it
    hears and its consensus target: only the bounds, the flare and the integration here."""
    n = X.shape[0]
    k_c, lam1, lam2, k_o, rho_a, tan_g, v_ref = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    max_sink, max_climb, max_acc, tau, h_c, gear, sink_g, h_flare, lead = (
        p[7], p[8], p[9], p[10], p[11], p[12], p[13], p[14], p[15])
    jerk = p[17]
    jerky = jerk < math.inf and dt > 0.0  # jerk-limited (off at the reset, dt = 0)
    jb = JERK_BRAKE_SHARE * jerk
    rL, vL = r[leader], v[leader]
    acc_L = own_glide(X, leader, rL, vL, h0[leader], x0[leader], tan_g, k_o, rho_a, ob)
    new_v = np.empty(n)
    measured = vlaw.shape[0] > 0
    for i in range(n):
        a_law = 0.0  # jerk-limited: the acceleration the law asks for
        if measured:
            vi = vlaw[i]
            if jerky:
                a_law = (vi - v[i]) / dt
        elif i == leader or mode == NONE:
            acc = acc_L if i == leader else own_glide(X, i, r[i], v[i], h0[i], x0[i], tan_g,
                                                       k_o, rho_a, ob)
            acc = min(max(acc, -max_acc), max_acc)
            vi = v[i] + acc * dt
            a_law = acc
        elif mode == LEADER_FOLLOWER:
            e = rL + d[i] - r[i]
            if lam2 > 0.0:  # eq. 12 as λ2 (v_L + Δv − v_i), Δv = (λ1/λ2) e within braking reach
                dv = lam1 / lam2 * e
                if jerky:  # braking onto the slot takes a_b / J longer to begin
                    reach = brake_reach(e, BRAKE_SHARE * max_acc, jb)
                else:
                    reach = math.sqrt(BRAKE_SHARE * 2.0 * max_acc * abs(e))
                acc = lam2 * (vL + min(max(dv, -reach), reach) - v[i])
                if jerky:  # the leader's acceleration fed forward, the closing rate approached
                    gap = vL + min(max(dv, -reach), reach) - v[i]  # along the jerk curve
                    ap = approach_accel(gap, max_acc, jerk, dt)
                    if abs(acc) > abs(ap):
                        acc = ap
                    acc += a[leader]
            else:
                acc = lam1 * e + lam2 * (vL - v[i])
            acc = min(max(acc, -max_acc), max_acc)
            vi = v[i] + acc * dt
            a_law = acc
        else:  # consensus: first order on the reference altitude (eq. 11)
            u = 0.0
            deg = 0.0
            for j in range(n):
                u += A[i, j] * (r[j] - r[i])
                deg += A[i, j]
            dv = k_c * u
            if p[16] > 0.0 and deg > 0.0:  # a fitted gain: close within braking reach
                if jerky:
                    reach = brake_reach(u / deg, BRAKE_SHARE * max_acc, jb)
                else:
                    reach = math.sqrt(BRAKE_SHARE * 2.0 * max_acc * abs(u) / deg)
                dv = min(max(dv, -reach), reach)
            vi = -sink_g + dv
            if jerky:
                a_law = approach_accel(vi - v[i], max_acc, jerk, dt)
            vi = min(max(vi, v[i] - max_acc * dt), v[i] + max_acc * dt)
        # bounds: vertical speed, and the flare envelope at the aircraft's own wheel height
        past = ob[0] <= 0.0 or X[i, sig.X_] > ob[1] + ob[3]
        flaring[i] = flare_enter(X, i, fl, gear, h_flare, past, tau, h_c, dt, v_ref)
        track_ground_speed(X, i, fl, dt)
        w = max(X[i, sig.H] - gear, 0.0)
        sink_cap = min(max_sink, (w + h_c) / tau)
        if jerky:  # the bounds as velocities approached along the jerk curve, then the slew
            v_hi = min(max_climb, 0.0) if flaring[i] else max_climb
            v_lo = -sink_cap if flaring[i] else max(-sink_cap,
                                                      _floor_rate(X, i, r[i], ob, max_climb))
            ai = min(a_law, approach_accel(v_hi - v[i], max_acc, jerk, dt))
            ai = max(ai, approach_accel(v_lo - v[i], max_acc, jerk, dt))
            ai = min(max(ai, a[i] - jerk * dt), a[i] + jerk * dt)
            vi = v[i] + ai * dt
            if flaring[i]:  # the flare never climbs, whatever the slew
                vi = min(vi, 0.0)
                if _row_frozen(X, X_last, i, dt):  # an ended agent's reference holds: its
                    vi = min(v[i], 0.0)  # rate too (the slew would move it on)
        else:
            vi = min(max(vi, -sink_cap), max_climb)
            if flaring[i]:  # the flare never climbs
                vi = min(vi, 0.0)
            else:  # whatever the law and the graph: never below the obstacle's floor
                vi = max(vi, _floor_rate(X, i, r[i], ob, max_climb))
        new_v[i] = vi
    for i in range(n):
        acc_i = (new_v[i] - v[i]) / dt if dt > 0.0 else 0.0
        v_old = v[i]
        v[i] = new_v[i]
        if flaring[i]:  # the flare (:mod:`flare`): from the aircraft, never upward
            frozen = _row_frozen(X, X_last, i, dt)
            r[i] = flare_reference(X, i, r[i], v[i], fl, gear, tau, h_c, dt, frozen)
        elif X[i, sig.H] - gear < h_flare:  # low before the obstacle: from the aircraft
            r[i] = X[i, sig.H] + v[i] * dt
        else:
            r[i] = r[i] + v[i] * dt
        grounded = False
        if r[i] < 0.0:  # never below the ground, whatever the law
            r[i] = 0.0
            if not flaring[i]:
                v[i] = max(v[i], 0.0)
                grounded = True
        # the jerk bound's state: the acceleration flown, within the bound (the ground's and the
        # flare's hard clamps may stop v in one tick; an unbounded state would then be slewed
        # back from there: an ended agent's reference on the ground climbed away at 500 m/s).
        # A reference stopped on the ground is at rest there (a = 0): the stop's +max_accel
        # kept as the state bounced it back up (0.64 m, 120 s over a 3° glide gone underground)
        if grounded or dt <= 0.0:
            a[i] = 0.0
        else:
            a[i] = min(max((v[i] - v_old) / dt, -max_acc), max_acc)
        R[i, sig.H_REF] = r[i]
        R[i, sig.HDOT_REF] = v[i]
        # the path reference leads the reference's vertical speed by the aircraft's path lag
        # (and, in the flare, steepens while the aircraft is above it, shallows while it sinks
        # too fast)
        path = v[i] + lead * acc_i
        if flaring[i]:
            path = path + flare_path_correction(X, i, r[i], v[i], gear)
        vr = R[i, sig.SPEED_REF] if measured else v_ref  # its own airspeed command
        R[i, sig.GAMMA_REF] = math.asin(min(max(path / vr, -1.0), 1.0))
        if measured:
            R[i, sig.H_CONS] = hcons[i]
        elif mode == NONE:
            R[i, sig.H_CONS] = math.nan  # no coordination: no consensus target
        else:
            R[i, sig.H_CONS] = r[leader] + (d[i] if mode == LEADER_FOLLOWER else 0.0)
        R[i, sig.ELEV_TRIM] = lookup(lo, step, count, elev, i, X[i, sig.H])
        R[i, sig.ALPHA_TRIM] = lookup(lo, step, count, alpha, i, X[i, sig.H])


class Coordinator:
    """The coordination layer as the fleet's reference: ``reset(X0, schedule)``, then
    ``reference(X, t)`` once per controller tick (it advances the reference states by dt)."""

    def __init__(self, config: CoordinationConfig, glide: GlideConfig, agent_ids: Sequence[str],
                 offsets_m: Sequence[float], dt_s: float,
                 obstacle: tuple[float, float, float, float] | None = None, *,
                 seed: int = 0, along_slots_m: Sequence[float] | None = None,
                 positions: Sequence[Sequence[float]] | None = None) -> None:
        """``offsets_m``: each agent's height above the leader (leader–follower); ``dt_s``: the
        controller step; ``obstacle``: (x, top, length, clearance margin) of the ground
        obstacle, if any. Mode ``none``: every agent guides itself along its own glide (the
        leader's law), with the obstacle's push and the flare. Measured feedback: ``seed``
        seeds the links (one stream per link), ``along_slots_m``: each agent's along-track slot
        behind the leader (leader–follower). ``positions``: each agent's initial (x, lane
        offset, altitude) (``geometric`` graphs)."""
        self.config = config
        self.mode = {"consensus": CONSENSUS, "leader_follower": LEADER_FOLLOWER,
                     "none": NONE}[config.mode]
        self.leader = config.leader_index(agent_ids)
        self.speed_mps = glide.speed_mps
        self.dt = dt_s
        P = config
        sink_g = glide.speed_mps * math.sin(math.radians(-glide.gamma_deg))
        tau = P.flare_height_m / max(sink_g - P.touchdown_sink_mps, 1e-6)
        self._A = np.ascontiguousarray(config.adjacency_matrix(agent_ids, positions),
                                       dtype=float)
        #: the consensus gain flown (fitted to the graph when consensus_time_s > 0)
        self.k_consensus_ps = config.gain(self._A, self.leader, dt_s)
        self._pvec = np.array([self.k_consensus_ps, P.lambda1_ps2, P.lambda2_ps, P.k_obstacle,
                               P.obstacle_radius_m, math.tan(math.radians(glide.gamma_deg)),
                               glide.speed_mps, P.max_sink_mps, P.max_climb_mps,
                               P.max_accel_mps2, tau, P.touchdown_sink_mps * tau,
                               P.gear_height_m, sink_g, P.flare_height_m, P.gamma_lead_s,
                               1.0 if P.consensus_time_s > 0.0 else 0.0,
                               P.jerk_mps3 if P.jerk_mps3 > 0.0 else math.inf])
        self._ob = (np.zeros(5) if obstacle is None
                    else np.array([1.0, obstacle[0], obstacle[1], 0.5 * obstacle[2],
                                   obstacle[3]]))
        self._d = np.ascontiguousarray(offsets_m, dtype=float)
        self._none = np.zeros(0)
        self._ids = list(agent_ids)
        self._mf: MeasuredFeedback | None = None
        self.TELEMETRY: tuple[str, ...] = ()
        if config.feedback == "measured":
            n = len(agent_ids)
            rate = 1.0 / dt_s
            slots = np.zeros(n) if along_slots_m is None else np.asarray(along_slots_m, float)
            net = Network(config.links, agent_ids, self._A, seed, rate, message_width(n))
            self._mf = MeasuredFeedback(net, self._A, self.mode, self.leader, self._d, slots,
                                        rate, config.timeout_s,
                                        (config.k_along_ps, config.speed_min_mps,
                                         config.speed_max_mps))
            self.TELEMETRY = MEASURED_TELEMETRY

    def reset(self, X0: np.ndarray, schedule: TrimSchedule) -> None:
        """Start every reference at its agent's state; the glide profile at the leader's IC."""
        self._s = schedule
        n = len(X0)
        self._r = X0[:, sig.H].copy()
        self._v = X0[:, sig.HDOT].copy()
        self._h0 = X0[:, sig.H].copy()
        self._x0 = X0[:, sig.X_].copy()
        self._R = np.zeros((n, len(sig.REF)))
        self._R[:, sig.SPEED_REF] = self.speed_mps
        self._R[:, sig.Y_REF] = X0[:, sig.Y_]
        self._R[:, sig.PSI_REF] = X0[:, sig.PSI]
        self._fl = np.zeros((n, N_STATE))  # per agent: flare.FLARING, X_PLAN, CLOCK, X_LAST,
        self._fl[:, X_LAST] = X0[:, sig.X_]  # GROUND_SPEED (from the air speed along the path)
        self._fl[:, GROUND_SPEED] = X0[:, sig.V] * np.cos(X0[:, sig.GAMMA])
        self._flaring = np.zeros(n, dtype=np.bool_)
        self._acc = np.zeros(n)  # each reference's acceleration at the last tick
        self._X_last = X0.copy()
        self._missed = np.zeros(n, dtype=np.bool_)
        self._t = 0.0
        if self._mf is not None:
            self._mf.reset()
        self._fill(X0, 0.0)

    def _fill(self, X: np.ndarray, dt: float) -> None:
        s = self._s
        vlaw = hcons = self._none
        mf = self._mf
        if mf is not None:
            mf.law(X, self._fl, self._r, self._v, self._h0, self._x0, self._pvec, self._ob, dt)
            vlaw, hcons = mf.vlaw, mf.hcons
            self._R[:, sig.SPEED_REF] = mf.speed
        _coordinate(X, self._R, self._r, self._v, self._A, self._d, self.mode, self.leader,
                    self._pvec, self._ob, self._h0, self._x0, dt, s.lo_m, s.step_m, s.count,
                    s.elevator_rad, s.alpha_rad, self._fl, self._flaring, self._X_last, vlaw,
                    hcons, self._acc)
        self._X_last[:] = X

    def agent_ended(self, i: int, reason: str) -> None:
        """Agent i's flight has ended (the simulator's hook): with measured feedback a landed
        agent says so and any other falls silent."""
        if self._mf is not None:
            self._mf.ended(i, reason == "landed")

    def telemetry(self) -> np.ndarray:
        """Per agent, the columns of :attr:`TELEMETRY` (measured feedback only)."""
        return self._mf.telemetry() if self._mf is not None else np.zeros((len(self._r), 0))

    def link_stats(self) -> dict[str, dict[str, float | None]]:
        """Per link (measured feedback), keyed ``"A1->A2"``: messages sent and delivered,
        delivered fraction, mean latency and mean age of the held message (None: none was
        delivered); empty otherwise."""
        if self._mf is None:
            return {}
        return {link: {k: (None if isinstance(v, float) and math.isnan(v) else v)
                       for k, v in values.items()}
                for link, values in self._mf.network.stats().by_link(self._ids).items()}

    def reference(self, X: np.ndarray, t_s: float) -> np.ndarray:
        """The reference matrix at time ``t_s``: advanced by one controller step when time has
        moved on since the last call (called once per controller tick)."""
        if t_s > self._t + 1e-9:
            self._fill(X, self.dt)
            self._t = t_s
        return self._R

    def missed_approach(self, X: np.ndarray) -> np.ndarray:
        """Per row of ``X`` (every agent, in scenario order): whether its landing can no longer
        be completed (:mod:`coland.controllers.flare`: in the flare, more than
        ``MISSED_CLIMB_M`` above the flare height or ``MISSED_LONG_M`` past its planned
        touchdown point). Call it after :meth:`reference` on the same snapshot."""
        P = self.config
        missed_approach_kernel(X, self._fl, P.gear_height_m, P.flare_height_m, MISSED_CLIMB_M,
                               MISSED_LONG_M, self._missed)
        return self._missed.copy()

    @property
    def flaring(self) -> np.ndarray:
        """Per agent: whether it has entered the flare (latched)."""
        return self._fl[:, FLARING] > 0.0

    @property
    def planned_touchdown_x_m(self) -> np.ndarray:
        """Per agent: the planned touchdown point along track [m] (NaN before the flare)."""
        return np.where(self.flaring, self._fl[:, X_PLAN], math.nan)
