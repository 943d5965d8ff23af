"""The descent every agent flies: a straight glide slope from its initial condition.

The coordination layer (:mod:`coland.controllers.coordination`) guides every reference along it:
the leader (and, in mode ``none``, every agent) by eq. 12 on the profile
q_d(x) = h0 + tan γ · (x − x0) from its IC, the followers by agreeing with the leader. The flare
and the obstacle's avoidance always fly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import ranged
from coland.controllers.jit import kernel

BRAKE_SHARE = 0.5
"""Share of the acceleration bound a leader–follower reference keeps for braking onto its slot
(both feedbacks, :mod:`coordination` and :mod:`measured`): its closing speed is at most
√(2 · BRAKE_SHARE · max_accel · |e|) (the other half is left for the leader's own
manoeuvres)."""

JERK_BRAKE_SHARE = 0.5
"""Share of the jerk bound a jerk-limited reference plans with when it closes on a velocity
(:func:`approach_accel`): it brakes along a = √(2 · JERK_BRAKE_SHARE · J · |Δv|), on which the
acceleration decays at jerk JERK_BRAKE_SHARE · J, and keeps the rest of the slew for a target
that moves. A linear law a = λ Δv (leader–follower's λ2) meets that curve at
Δv = 2 · JERK_BRAKE_SHARE · J / λ², where its own jerk λ² Δv is 2 · JERK_BRAKE_SHARE · J = J:
at 0.5 the linear law never asks for more than the bound, whatever λ."""


@kernel
def brake_reach(e: float, a_b: float, jerk: float) -> float:
    """The closing speed from which a reference stops within distance |e| with deceleration
    ``a_b`` reached at jerk ``jerk`` (inf: at once): the s with s²/(2a_b) + s·a_b/(2J) = |e|
    (a trapezoid of deceleration: ramp up, hold, ramp down). √(2 a_b |e|) without a jerk bound."""
    if not jerk < math.inf:
        return math.sqrt(2.0 * a_b * abs(e))
    c = a_b * a_b / (2.0 * jerk)
    return -c + math.sqrt(c * c + 2.0 * a_b * abs(e))


@kernel
def approach_accel(dv: float, max_acc: float, jerk: float, dt: float) -> float:
    """The acceleration that closes a velocity gap ``dv`` under the acceleration bound and the
    jerk bound: sign(dv) · min(max_acc, √(2 · JERK_BRAKE_SHARE · J · |dv|), |dv|/dt) (on that
    curve the acceleration decays to 0 at jerk JERK_BRAKE_SHARE · J as the gap closes)."""
    m = min(max_acc, math.sqrt(2.0 * JERK_BRAKE_SHARE * jerk * abs(dv)))
    if dt > 0.0:
        m = min(m, abs(dv) / dt)
    return m if dv >= 0.0 else -m


@dataclass(frozen=True)
class GlideConfig:
    """The descent every agent flies (``[glide]``): a straight glide slope from its IC, at a
    reference airspeed (also the coordination layer's nominal glide)."""

    gamma_deg: float = ranged(-3.0, -15.0, 0.0, hi_open=True, doc="glide flight-path angle [deg]")
    speed_mps: float = ranged(46.0, 5.0, 200.0, doc="reference airspeed [m/s]")


@kernel
def own_glide(X: np.ndarray, i: int, r_i: float, v_i: float, h0: float, x0: float,
              tan_g: float, k_o: float, rho_a: float, ob: np.ndarray) -> float:
    """Acceleration of a self-guided reference (the leader; every agent in mode ``none``):
    eq. 12 with unit gains on the glide profile q_d(x) from the agent's IC, plus the obstacle's
    push while the agent has not passed it."""
    x = X[i, sig.X_]
    q_d = h0 + tan_g * (x - x0)
    qd_dot = tan_g * X[i, sig.V]
    acc = (qd_dot - v_i) + (q_d - r_i)
    if ob[0] > 0.0 and x <= ob[1] + ob[3]:
        rho = math.sqrt((x - ob[1]) ** 2 + (r_i - ob[2]) ** 2)
        if 0.0 < rho <= rho_a:
            acc += k_o / rho * (1.0 / rho - 1.0 / rho_a)
    return acc
