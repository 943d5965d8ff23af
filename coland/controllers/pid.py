"""Baseline longitudinal autopilot: glide-slope tracking on the elevator alone (TVC held at trim).

Outer loop: altitude error → flight-path command, γ_cmd = γ_ref + k_h (h_ref − h), clipped to
±gamma_cmd_limit. Inner loop: PI on the flight-path error plus pitch-rate damping,
Δδe = −[k_γ e + k_i ∫e dt] + k_q q with e = γ_cmd − γ (δe > 0 is nose down, so a positive γ
error needs a negative Δδe). δe = δe_trim + Δδe. The integrator is clamped (anti-windup) so its
share never exceeds ±10°. The later fuzzy allocator replaces this through configuration; it stays
as the baseline for comparison.
"""

from __future__ import annotations

import math

import numpy as np

from . import signals as sig

_I_LIMIT_RAD = math.radians(10.0)


class PidLongitudinal:
    """Elevator-only glide-slope autopilot, batched over agents."""

    def __init__(self, k_h_degpm: float, gamma_cmd_limit_deg: float, k_gamma: float,
                 ki_gamma_ps: float, k_q_s: float) -> None:
        self.k_h = math.radians(k_h_degpm)
        self.gamma_lim = math.radians(gamma_cmd_limit_deg)
        self.k_gamma = k_gamma
        self.ki = ki_gamma_ps
        self.k_q = k_q_s
        self._trim_e = np.zeros(0)
        self._trim_t = np.zeros(0)
        self._integ = np.zeros(0)

    def reset(self, trim: np.ndarray) -> None:
        """Zero the integrators; remember the trim elevator and TVC."""
        self._trim_e = trim[:, sig.ELEVATOR].copy()
        self._trim_t = trim[:, sig.TVC].copy()
        self._integ = np.zeros(len(trim))

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the elevator (and TVC at trim) columns of ``U``."""
        gamma_cmd = R[:, sig.GAMMA_REF] + self.k_h * (R[:, sig.H_REF] - X[:, sig.H])
        np.clip(gamma_cmd, -self.gamma_lim, self.gamma_lim, out=gamma_cmd)
        e = gamma_cmd - X[:, sig.GAMMA]
        if self.ki > 0.0:
            self._integ += e * dt_s
            lim = _I_LIMIT_RAD / self.ki
            np.clip(self._integ, -lim, lim, out=self._integ)
        U[:, sig.ELEVATOR] = (self._trim_e - (self.k_gamma * e + self.ki * self._integ)
                              + self.k_q * X[:, sig.Q])
        U[:, sig.TVC] = self._trim_t
