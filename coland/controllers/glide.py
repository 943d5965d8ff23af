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
