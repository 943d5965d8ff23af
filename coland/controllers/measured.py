"""Coordination on what the agents hear (``coordination.feedback = "measured"``).

In ``feedback = "reference"`` (the paper's figures) one function integrates every agent's
reference, so the fleet agrees by construction. Here each agent runs its own law on its own
*measured* state and on the last messages its neighbours broadcast over the links
(:mod:`coland.controllers.links`): eqs. 11 and 12 act on the agents' states, as the paper writes
them. Every reading where the paper is silent:

* **Messages.** Each agent broadcasts its measured along-track position, altitude, vertical
  speed, ground speed, its reference's vertical speed, whether it flares or has landed, and —
  for each of the first :data:`SUCCESSION` agents of the succession order — the send time of
  the freshest message of that agent it knows of (its own: now). That is a heartbeat gossip:
  agent i knows how old its freshest news of the leader and its successors is, relayed or not,
  which is how it rechecks its connectivity to the leader online.
* **Dead reckoning.** A neighbour's altitude and position are extrapolated over the message's
  age with the vertical and ground speed it carried (ĥ_j = h_j + ḣ_j·age): with 0.3 s latency
  at 2.4 m/s of sink that is 0.7 m of altitude, worth more than the noise it adds.
* **Consensus (eq. 11).** ṙ_i = v̄_i + k Σ_j a_ij (ĥ_j − h_i) over the neighbours i hears
  whose last message is younger than ``timeout_s`` and who have not landed; h_i is the agent's
  own measured altitude, v̄_i = Σ_j a_ij v_j / Σ_j a_ij the mean of those neighbours' broadcast
  reference vertical speeds (−sink_glide when it hears nobody); the agent's reference
  integrates ṙ_i within the same bounds as in reference feedback
  (:mod:`coland.controllers.coordination`). Why v̄ and not the nominal sink of reference
  feedback: the leader's geometric glide sinks at its *ground* speed times tan γ (2.15 m/s in a
  5 m/s headwind against the nominal 2.41), and a fixed nominal term needs a standing error
  (k · Δh = 0.26 m/s, Δh ≈ 2.6 m) to follow it; measured on the nominal sample of
  ``scenario1-measured``: consensus error RMS 5.08 m with the nominal term, 1.57 m with v̄.
  The feed-forward also makes the fleet's agreement second order, so the gain need not fit the
  graph as in reference feedback (``consensus_time_s``, :func:`coland.controllers.graph.
  fitted_gain`): 20 agents in still air at k = 0.1 /s land within 0.025 s on a ring, a chain,
  a star, a complete and a geometric graph (reference feedback: 5.7 s on the geometric graph),
  and the gain fitted to a 20-ring for the first-order law (5 /s) makes it unstable through the
  aircraft's path lag (spread 32 s), so ``consensus_time_s`` is an error here.
  Dead reckoning uses the same broadcast reference vertical speed (smooth; the measured ḣ
  carries the turbulence). A neighbour that flares counts in v̄ with the glide's sink: its
  flare is slowing *its* descent, and followers that slowed with it floated into their own
  flare late (30 paired runs of ``scenario1-measured``: followers touched down 2.3–2.9 s after
  the leader on average).
* **Leader–follower (eq. 12).** r̈_i = λ2 (v_L + Δv − v_i), Δv = (λ1/λ2) e within braking
  reach, e = ĥ_L + d_i − d_L − r_i: the follower's reference is pulled onto the leader's
  measured (broadcast, dead-reckoned) altitude; v_L is the leader's broadcast reference vertical
  speed and v_i the follower's own. Closing this second-order loop through the follower's own
  measured altitude instead (e = ĥ_L + … − h_i) puts the aircraft's ≈1 s path lag inside it:
  on the nominal sample of ``scenario2-measured`` the followers lagged the leader's obstacle
  climb by 13 m and overshot it by 16 m (consensus error RMS 6.2 m, spread 4.8 s; 4.1 m and
  0.9 s with r_i; λ1 = 1…2, λ2 = 2…4 did not help). The consensus law is first order and keeps
  h_i (with r_i its RMS error rose from 1.6 to 3.6 m on ``scenario1-measured``).
* **Along-track timing (issue 12 §3).** Vertical agreement makes agents touch down at the same
  time but, from dispersed along-track starts, at different points of the runway, and the
  flare plans its touchdown from the ground track. Each follower therefore commands its
  airspeed V_i = V_glide + clamp(k_x e_x, band): e_x = Σ_j a_ij ((x̂_j + s_j) − (x_i + s_i)) /
  Σ_j a_ij over the same neighbours (consensus), or x̂_L − s_i + s_L − x_i (leader–follower,
  s_i = ``along_slot_m`` behind the leader); the leader and self-guided agents fly V_glide.
  k_x = ``k_along_ps`` (0.03 /s: with the autothrottle's ≈5 s speed lag the loop is
  overdamped, ζ = 1/(2√(τ k_x)) ≈ 1.3) and the band ``speed_min_mps``..``speed_max_mps`` (42..50
  m/s: 46 ± 4; at 42 m/s the aircraft needs CL × 1.20 of the 46 m/s glide, α ≈ 10.4° against
  the 20° divergence limit and the aerodynamic stall near 15–16°: README, aircraft notes). In
  the flare the command returns to V_glide (a speed change there moves the touchdown itself).
  Energy first: the speed change fades out (from 2 m to 10 m of height error) while the agent
  is above its reference and would speed up, or below it and would slow down: a faster
  aircraft cannot also sink at 3 m/s near the idle glide (−3.9°, issue 13's measurements). In
  the first 30-run campaign of ``scenario1-measured`` without it, a follower that fell 180 m
  behind while climbing to the fleet was commanded 50 m/s and never descended (sample 20: two
  agents at the time limit, 200 m up, pulling the consensus with them). Within the obstacle's
  repulsion range ahead of it (``obstacle_radius_m``) and until its far edge an agent flies no
  slower than the glide: a follower 150 m ahead of its leader, slowed to 42 m/s, could not
  follow the climb and flew into the wall (``scenario2-measured`` sample 277, 300-run campaign:
  the aircraft 32 m below its reference at the wall).
* **Whom a follower follows (leader–follower).** The leader when it hears it in time; else
  the neighbour it hears in time that comes first in the succession order (the leader's state
  relayed one hop per agent, with the slot difference d_i − d_j: a platoon along a chain, a
  ring or a geometric graph); else (nobody heard) its own glide.
* **Lost agents.** A neighbour whose last message is older than ``timeout_s`` (a dead link, a
  crash, a radio fault, a run of lost messages) is left out of i's law until it is heard
  again. An agent k is *lost* to i when i's freshest news of it, relayed or not, is older than
  ``timeout_s``. Each agent's leader is the first of the succession order — the scenario's
  leader, then the agents in scenario order, the first :data:`SUCCESSION` of it — that is not
  lost to it, or itself. A
  lost leader therefore hands over to the next agent; a follower cut off from the leader
  (every path broken) is its own leader and holds its own glide; a group cut off together
  follows the first of them. An agent that begins to fly its own glide anchors its 3° glide
  profile at its reference and position at that tick (the paper's profile starts at the leader's
  initial condition; a follower that took over at 200 m would otherwise dive to its own).
* **Ended agents.** A crashed agent's radio goes silent; a landed agent says so and is left
  out of its neighbours' laws (its altitude, zero, is no longer a target).
"""

from __future__ import annotations

import math

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.flare import FLARING, GROUND_SPEED
from coland.controllers.glide import BRAKE_SHARE, own_glide
from coland.controllers.jit import kernel
from coland.controllers.links import Network

#: the message each agent broadcasts, then one heartbeat column per agent of the fleet
MSG = ("x_m", "h_m", "hdot_mps", "ground_speed_mps", "status", "hdot_ref_mps")
M_X, M_H, M_HDOT, M_GS, M_STATUS, M_VREF = range(len(MSG))
N_MSG = len(MSG)
#: ``status`` values
ST_FLYING, ST_FLARING, ST_LANDED = 0.0, 1.0, 2.0

ENERGY_DEADBAND_M = 2.0
"""Along-track timing yields to the vertical (module note): beyond this height error [m] in
the direction the speed change would worsen, the change fades out over :data:`ENERGY_FADE_M`."""
ENERGY_FADE_M = 8.0

SUCCESSION = 4
"""How many agents of the succession order (the leader first) carry a heartbeat in every message:
a fixed width, so a message costs the same at 50 agents as at 3 (n heartbeats made the links'
copy grow as n³: 120 µs per tick at 50 agents); a fleet that has lost all four follows nobody:
each agent flies its own glide."""


def message_width(n: int) -> int:
    """Columns of a message in a fleet of ``n``: :data:`MSG` and the succession's heartbeats."""
    return N_MSG + min(n, SUCCESSION)


#: the telemetry columns of measured feedback, per agent
TELEMETRY = ("link_age_max_s", "neighbours_heard", "leader_index")


@kernel
def pack_messages(X: np.ndarray, fl: np.ndarray, landed: np.ndarray, fresh: np.ndarray,
                  v: np.ndarray, order: np.ndarray, payload: np.ndarray) -> None:
    """Every agent's broadcast (layout :data:`MSG` + the heartbeats of the first agents of the
    succession ``order``) from its measured state and its reference's vertical speed ``v``."""
    n = X.shape[0]
    K = payload.shape[1] - N_MSG
    for j in range(n):
        payload[j, M_X] = X[j, sig.X_]
        payload[j, M_H] = X[j, sig.H]
        payload[j, M_HDOT] = X[j, sig.HDOT]
        payload[j, M_GS] = fl[j, GROUND_SPEED]
        payload[j, M_VREF] = v[j]
        payload[j, M_STATUS] = (ST_LANDED if landed[j] else
                                ST_FLARING if fl[j, FLARING] > 0.0 else ST_FLYING)
        for m in range(K):
            payload[j, N_MSG + m] = fresh[j, order[m]]


@kernel
def update_fresh(held: np.ndarray, sent: np.ndarray, fresh: np.ndarray, alive: np.ndarray,
                 order: np.ndarray, tick: int) -> None:
    """Each agent's freshest news (a send tick) of itself and of the first agents of the
    succession ``order``, from its own clock and the heartbeats of the messages it holds."""
    n = fresh.shape[0]
    K = held.shape[2] - N_MSG
    for i in range(n):
        if alive[i]:
            fresh[i, i] = tick
        for j in range(n):
            if sent[i, j] < 0:
                continue
            for m in range(K):
                h = held[i, j, N_MSG + m]
                if h > fresh[i, order[m]]:
                    fresh[i, order[m]] = h


@kernel
def choose_leaders(fresh: np.ndarray, order: np.ndarray, K: int, tick: int, rate_hz: float,
                   timeout_s: float, leader_of: np.ndarray) -> None:
    """``leader_of[i]``: the first of the first ``K`` agents of the succession ``order`` not
    lost to i, or i itself (it never is lost to itself)."""
    n = fresh.shape[0]
    for i in range(n):
        leader_of[i] = i
        for m in range(K):
            k = order[m]
            if k == i or (tick - fresh[i, k]) / rate_hz <= timeout_s:
                leader_of[i] = k
                break


@kernel
def measured_law(X: np.ndarray, held: np.ndarray, sent: np.ndarray, A: np.ndarray,
                 leader_of: np.ndarray, tick: int, rate_hz: float, timeout_s: float,
                 mode: int, d: np.ndarray, s_along: np.ndarray, r: np.ndarray, v: np.ndarray,
                 h0: np.ndarray, x0: np.ndarray, p: np.ndarray, ob: np.ndarray, dt: float,
                 along: np.ndarray, vlaw: np.ndarray, speed: np.ndarray, hcons: np.ndarray,
                 age_used: np.ndarray, n_used: np.ndarray, fl: np.ndarray, order: np.ndarray,
                 holding: np.ndarray) -> None:
    """Every agent's law on what it hears: the new vertical speed of its reference before the
    bounds (``vlaw``), its airspeed command (``speed``), its consensus target (``hcons``), and
    for the telemetry the age of the oldest message it used and how many it used.
    ``p``: :class:`Coordinator`'s parameter vector; ``along`` = [k_x, v_min, v_max]; mode 0
    consensus, 1 leader–follower; ``fl``: the flare states (no along-track term in the flare);
    ``order``: the succession; ``holding``: per agent, whether it flies its own glide (updated;
    an agent that starts to anchors its glide profile at its reference and position)."""
    n = X.shape[0]
    k_c, lam1, lam2, k_o, rho_a, tan_g = p[0], p[1], p[2], p[3], p[4], p[5]
    v_glide, max_acc, sink_g = p[6], p[9], p[13]
    k_x, v_lo, v_hi = along[0], along[1], along[2]
    for i in range(n):
        L = leader_of[i]
        speed[i] = v_glide
        age_used[i] = math.nan
        n_used[i] = 0.0
        hcons[i] = math.nan
        T = i  # whom i follows (leader-follower); i itself: its own glide
        if L != i and mode == 1:  # the leader if i hears it, else the neighbour nearest it
            for m in range(n):
                k = order[m] if m > 0 else L
                if k == i or (k != L and A[i, k] <= 0.0) or sent[i, k] < 0:
                    continue
                if (tick - sent[i, k]) / rate_hz <= timeout_s and \
                        held[i, k, M_STATUS] != ST_LANDED:
                    T = k
                    break
        if L == i or (mode == 1 and T == i):
            # the leader, a handed-over leader, a cut-off follower, a follower who hears
            # nobody to follow: its own glide, from where it was when it began to hold
            if not holding[i]:
                holding[i] = True
                h0[i], x0[i] = r[i], X[i, sig.X_]
            acc = own_glide(X, i, r[i], v[i], h0[i], x0[i], tan_g, k_o, rho_a, ob)
            acc = min(max(acc, -max_acc), max_acc)
            vlaw[i] = v[i] + acc * dt
            continue
        holding[i] = False
        h_i, x_i = X[i, sig.H], X[i, sig.X_]
        if mode == 1:  # leader-follower: on the broadcast state of whom it follows
            age = (tick - sent[i, T]) / rate_hz
            hT = held[i, T, M_H] + held[i, T, M_VREF] * age
            xT = held[i, T, M_X] + held[i, T, M_GS] * age
            hcons[i] = hT + d[i] - d[T]
            e = hcons[i] - r[i]
            if lam2 > 0.0:
                dv = lam1 / lam2 * e
                reach = math.sqrt(BRAKE_SHARE * 2.0 * max_acc * abs(e))
                acc = lam2 * (held[i, T, M_VREF] + min(max(dv, -reach), reach) - v[i])
            else:
                acc = lam1 * e + lam2 * (held[i, T, M_VREF] - v[i])
            acc = min(max(acc, -max_acc), max_acc)
            vlaw[i] = v[i] + acc * dt
            ex = xT - s_along[i] + s_along[T] - x_i
            age_used[i] = age
            n_used[i] = 1.0
        else:  # consensus: over the neighbours i hears in time
            u = 0.0
            ex = 0.0
            w = 0.0
            vbar = 0.0
            for j in range(n):
                if A[i, j] <= 0.0 or sent[i, j] < 0:
                    continue
                age = (tick - sent[i, j]) / rate_hz
                if age > timeout_s or held[i, j, M_STATUS] == ST_LANDED:
                    continue
                hj = held[i, j, M_H] + held[i, j, M_VREF] * age
                xj = held[i, j, M_X] + held[i, j, M_GS] * age
                u += A[i, j] * (hj - h_i)
                # a flaring neighbour's slowing sink is its flare's, not the glide's
                vbar += A[i, j] * (held[i, j, M_VREF] if held[i, j, M_STATUS] == ST_FLYING
                                   else -sink_g)
                ex += A[i, j] * ((xj + s_along[j]) - (x_i + s_along[i]))
                w += A[i, j]
                n_used[i] += 1.0
                if not age_used[i] >= age:  # NaN-safe max
                    age_used[i] = age
                if j == L:
                    hcons[i] = hj
            vi = (vbar / w if w > 0.0 else -sink_g) + k_c * u
            vlaw[i] = min(max(vi, v[i] - max_acc * dt), v[i] + max_acc * dt)
            ex = ex / w if w > 0.0 else 0.0
        if fl[i, FLARING] <= 0.0 and k_x > 0.0:  # along track, out of the flare
            dv = min(max(k_x * ex, v_lo - v_glide), v_hi - v_glide)
            if ob[0] > 0.0 and ob[1] - rho_a < x_i <= ob[1] + ob[3]:
                dv = max(dv, 0.0)  # the obstacle's climb ahead: no slower than the glide
            # energy first: no faster while above the reference, no slower while below it
            conflict = (h_i - r[i]) if dv > 0.0 else (r[i] - h_i)
            gate = 1.0 - min(max(conflict - ENERGY_DEADBAND_M, 0.0) / ENERGY_FADE_M, 1.0)
            speed[i] = v_glide + gate * dv


class MeasuredFeedback:
    """The per-agent laws of measured feedback for one flight: the links, what every agent has
    heard, who leads whom. :class:`coland.controllers.coordination.Coordinator` owns one and
    calls :meth:`law` once per controller tick before its bounds and the flare."""

    def __init__(self, network: Network, A: np.ndarray, mode: int, leader: int,
                 offsets_m: np.ndarray, along_slots_m: np.ndarray, rate_hz: float,
                 timeout_s: float, along: tuple[float, float, float]) -> None:
        """``network``: the links; ``A``: who hears whom (a_ij > 0: i hears j); ``mode``: 0
        consensus, 1 leader–follower; ``leader``: the scenario's leader (first of the
        succession, then scenario order); ``rate_hz``: the controller rate; ``along``:
        (k_x, lowest, highest airspeed command)."""
        self.network = network
        self.A = A
        self.mode, self.rate_hz, self.timeout_s = mode, rate_hz, timeout_s
        n = len(A)
        self.order = np.array([leader] + [i for i in range(n) if i != leader], dtype=np.int64)
        self.d = np.ascontiguousarray(offsets_m, dtype=float)
        self.s = np.ascontiguousarray(along_slots_m, dtype=float)
        self.along = np.array(along, dtype=float)

    def reset(self) -> None:
        """A new flight: every agent alive and fresh (the fleet knows its roster at the start)."""
        n = len(self.A)
        self.network.reset()
        self.alive = np.ones(n, dtype=np.bool_)
        self.landed = np.zeros(n, dtype=np.bool_)
        self.fresh = np.zeros((n, n))
        self.leader_of = self.order[0] * np.ones(n, dtype=np.int64)
        self.holding = np.arange(n) == self.order[0]  # the leader flies its glide from its IC
        self.payload = np.zeros((n, message_width(n)))
        self.vlaw, self.speed, self.hcons = np.zeros(n), np.zeros(n), np.zeros(n)
        self.age_used, self.n_used = np.full(n, math.nan), np.zeros(n)
        self.tick = 0

    def ended(self, i: int, landed: bool) -> None:
        """Agent i's flight is over: landed, it says so; otherwise its radio is silent."""
        if landed:
            self.landed[i] = True
        else:
            self.alive[i] = False

    def law(self, X: np.ndarray, fl: np.ndarray, r: np.ndarray, v: np.ndarray,
            h0: np.ndarray, x0: np.ndarray, p: np.ndarray, ob: np.ndarray,
            dt: float) -> None:
        """Broadcast, listen, choose leaders, evaluate every agent's law (``vlaw``, ``speed``,
        ``hcons``); an agent that has just become its own leader anchors its glide here."""
        k = self.tick
        for j in np.flatnonzero(self.alive):
            self.fresh[j, j] = k
        pack_messages(X, fl, self.landed, self.fresh, v, self.order, self.payload)
        net = self.network
        net.exchange(k, self.payload, self.alive)
        update_fresh(net.held, net.sent_tick, self.fresh, self.alive, self.order, k)
        choose_leaders(self.fresh, self.order, SUCCESSION, k, self.rate_hz, self.timeout_s,
                       self.leader_of)
        measured_law(X, net.held, net.sent_tick, self.A, self.leader_of, k, self.rate_hz,
                     self.timeout_s, self.mode, self.d, self.s, r, v, h0, x0, p, ob, dt,
                     self.along, self.vlaw, self.speed, self.hcons, self.age_used,
                     self.n_used, fl, self.order, self.holding)
        self.tick = k + 1

    def telemetry(self) -> np.ndarray:
        """Per agent, :data:`TELEMETRY`."""
        return np.column_stack([self.age_used, self.n_used, self.leader_of.astype(float)])
