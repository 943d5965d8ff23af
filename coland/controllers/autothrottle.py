"""Autothrottle: airspeed hold, PI on the speed error around the trim throttle.

throttle = throttle_trim + kp (V_ref − V) + ki ∫(V_ref − V) dt, clamped to [0, 1]; the
integrator is frozen while the throttle is saturated in the direction of the error
(anti-windup).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import ranged
from coland.controllers.jit import kernel


@kernel
def autothrottle_kernel(X: np.ndarray, R: np.ndarray, U: np.ndarray, trim: np.ndarray,
                        integ: np.ndarray, kp: float, ki: float, dt: float) -> None:
    """Throttle column of ``U`` for every row; updates ``integ`` in place."""
    for i in range(X.shape[0]):
        e = R[i, sig.SPEED_REF] - X[i, sig.V]
        trial = integ[i] + e * dt
        raw = trim[i] + kp * e + ki * trial
        if (0.0 < raw < 1.0) or (raw <= 0.0 and e > 0.0) or (raw >= 1.0 and e < 0.0):
            integ[i] = trial
        u = trim[i] + kp * e + ki * integ[i]
        U[i, sig.THROTTLE] = min(max(u, 0.0), 1.0)


@dataclass(frozen=True)
class AutothrottleConfig:
    """Airspeed hold on the throttle (``[controller.autothrottle]``):
    Δthrottle = kp (V_ref − V) + ki ∫(V_ref − V) dt."""

    kp_per_mps: float = ranged(0.05, 0.0, 10.0, doc="proportional gain [1/(m/s)]")
    ki_per_m: float = ranged(0.02, 0.0, 10.0, doc="integral gain [1/m]")


class Autothrottle:
    """Airspeed hold on the throttle, batched over agents."""

    @classmethod
    def from_config(cls, config: AutothrottleConfig) -> Autothrottle:
        """The controller that ``config`` describes."""
        return cls(**dataclasses.asdict(config))

    def __init__(self, kp_per_mps: float, ki_per_m: float) -> None:
        self.kp = kp_per_mps
        self.ki = ki_per_m
        self.reset(np.zeros((0, len(sig.CMD))))

    def reset(self, trim: np.ndarray) -> None:
        """Zero the integrator; remember the trim throttle."""
        self._trim = np.ascontiguousarray(trim[:, sig.THROTTLE])
        self._integ = np.zeros(len(trim))

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the throttle column of ``U``."""
        autothrottle_kernel(X, R, U, self._trim, self._integ, self.kp, self.ki, dt_s)
