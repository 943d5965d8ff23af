"""Autothrottle: airspeed hold, PI on the speed error around the trim throttle.

throttle = throttle_trim + kp (V_ref − V) + ki ∫(V_ref − V) dt, clamped to [0, 1]; the integrator
stops growing while the throttle is saturated (anti-windup).
"""

from __future__ import annotations

import numpy as np

from . import signals as sig


class Autothrottle:
    """Airspeed hold on the throttle, batched over agents."""

    def __init__(self, kp_per_mps: float, ki_per_m: float) -> None:
        self.kp = kp_per_mps
        self.ki = ki_per_m
        self._trim = np.zeros(0)
        self._integ = np.zeros(0)

    def reset(self, trim: np.ndarray) -> None:
        """Zero the integrator; remember the trim throttle."""
        self._trim = trim[:, sig.THROTTLE].copy()
        self._integ = np.zeros(len(trim))

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the throttle column of ``U``."""
        e = R[:, sig.SPEED_REF] - X[:, sig.V]
        raw = self._trim + self.kp * e + self.ki * (self._integ + e * dt_s)
        free = (raw > 0.0) & (raw < 1.0)
        self._integ += np.where(free | ((raw <= 0.0) & (e > 0)) | ((raw >= 1.0) & (e < 0)),
                                e * dt_s, 0.0)
        U[:, sig.THROTTLE] = np.clip(self._trim + self.kp * e + self.ki * self._integ, 0.0, 1.0)
