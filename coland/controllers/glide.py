"""Descent reference of the foundation: each agent holds the straight glide slope from its IC.

h_ref(x) = max(h0 + tan γ · (x − x0), 0), ḣ_ref = V_ref sin γ while h_ref > 0; γ_ref = γ;
the lane (y_ref) and heading (ψ_ref) are the agent's initial ones; the trim elevator and α at the
agent's current height come from its trim schedule. No coordination and no flare: that is the
next layer (the paper's eqs. 11–12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import ranged
from coland.controllers.jit import kernel
from coland.controllers.trim_schedule import TrimSchedule, lookup


@dataclass(frozen=True)
class GlideConfig:
    """The descent every agent flies (``[glide]``): a straight glide slope from its IC, at a
    reference airspeed (also the coordination layer's nominal glide)."""

    gamma_deg: float = ranged(-3.0, -15.0, 0.0, hi_open=True, doc="glide flight-path angle [deg]")
    speed_mps: float = ranged(46.0, 5.0, 200.0, doc="reference airspeed [m/s]")


@kernel
def glide_kernel(X: np.ndarray, R: np.ndarray, h0: np.ndarray, x0: np.ndarray, tan_g: float,
                 hdot_ref: float, lo: np.ndarray, step: np.ndarray, count: np.ndarray,
                 elev: np.ndarray, alpha: np.ndarray) -> None:
    """Altitude, sink-rate and trim reference columns of ``R`` for every row."""
    for i in range(X.shape[0]):
        h = max(h0[i] + tan_g * (X[i, sig.X_] - x0[i]), 0.0)
        R[i, sig.H_REF] = h
        R[i, sig.HDOT_REF] = hdot_ref if h > 0.0 else 0.0
        R[i, sig.ELEV_TRIM] = lookup(lo, step, count, elev, i, X[i, sig.H])
        R[i, sig.ALPHA_TRIM] = lookup(lo, step, count, alpha, i, X[i, sig.H])


class GlideSlope:
    """Per-agent straight glide-slope reference, batched over agents."""

    @classmethod
    def from_config(cls, config: GlideConfig) -> GlideSlope:
        """The reference that ``config`` describes."""
        return cls(config.gamma_deg, config.speed_mps)

    def __init__(self, gamma_deg: float, speed_mps: float) -> None:
        self.gamma = math.radians(gamma_deg)
        self.speed = speed_mps

    def reset(self, X0: np.ndarray, schedule: TrimSchedule) -> None:
        """Anchor each agent's glide at its initial state ``X0``; keep its trim schedule."""
        self._s = schedule
        self._h0 = X0[:, sig.H].copy()
        self._x0 = X0[:, sig.X_].copy()
        self._R = np.zeros((len(X0), len(sig.REF)))
        self._R[:, sig.GAMMA_REF] = self.gamma
        self._R[:, sig.SPEED_REF] = self.speed
        self._R[:, sig.Y_REF] = X0[:, sig.Y_]
        self._R[:, sig.PSI_REF] = X0[:, sig.PSI]
        self._R[:, sig.H_CONS] = np.nan  # no coordination

    def reference(self, X: np.ndarray, t_s: float) -> np.ndarray:
        """Reference matrix (layout ``signals.REF``) for the current state (reused array)."""
        s = self._s
        glide_kernel(X, self._R, self._h0, self._x0, math.tan(self.gamma),
                     self.speed * math.sin(self.gamma), s.lo_m, s.step_m, s.count,
                     s.elevator_rad, s.alpha_rad)
        return self._R
