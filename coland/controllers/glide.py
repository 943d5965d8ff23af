"""The descent every agent flies: a straight glide slope from its initial condition.

The coordination layer (:mod:`coland.controllers.coordination`) guides every reference along it:
the leader (and, in mode ``none``, every agent) by eq. 12 on the profile
q_d(x) = h0 + tan γ · (x − x0) from its IC, the followers by agreeing with the leader. The flare
and the obstacle's avoidance always fly.
"""

from __future__ import annotations

from dataclasses import dataclass

from coland.controllers.config import ranged


@dataclass(frozen=True)
class GlideConfig:
    """The descent every agent flies (``[glide]``): a straight glide slope from its IC, at a
    reference airspeed (also the coordination layer's nominal glide)."""

    gamma_deg: float = ranged(-3.0, -15.0, 0.0, hi_open=True, doc="glide flight-path angle [deg]")
    speed_mps: float = ranged(46.0, 5.0, 200.0, doc="reference airspeed [m/s]")
