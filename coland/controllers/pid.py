"""Baseline longitudinal autopilot: glide-slope tracking on the elevator alone (TVC held at trim).

Outer loop (``guidance.gamma_command``): altitude error → flight-path command,
γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit). Inner loop: PI on the flight-path
error e = γ_cmd − γ plus pitch-rate damping, Δδe = −[k_γ e + k_i ∫e dt] + k_q q (δe > 0 is nose
down, so a positive γ error needs a negative Δδe). δe = δe_trim(h) + Δδe, around the trim at
the current height that the reference carries (``signals.ELEV_TRIM``). The integrator is clamped
(anti-windup) so its share never exceeds ±10°. The fuzzy allocator replaces this through
configuration; it stays as the baseline for comparison.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import ranged
from coland.controllers.guidance import gamma_command
from coland.controllers.jit import kernel

_I_LIMIT_RAD = math.radians(10.0)


@kernel
def pid_kernel(X: np.ndarray, R: np.ndarray, U: np.ndarray, trim_t: np.ndarray,
               integ: np.ndarray, k_h: float, gamma_lim: float, k_gamma: float, ki: float,
               k_q: float, i_lim: float, dt: float) -> None:
    """Elevator (and TVC at trim) columns of ``U`` for every row; updates ``integ`` in place."""
    for i in range(X.shape[0]):
        g_cmd = gamma_command(X, R, i, k_h, gamma_lim)
        e = g_cmd - X[i, sig.GAMMA]
        if ki > 0.0:
            integ[i] = min(max(integ[i] + e * dt, -i_lim), i_lim)
        U[i, sig.ELEVATOR] = (R[i, sig.ELEV_TRIM] - (k_gamma * e + ki * integ[i])
                              + k_q * X[i, sig.Q])
        U[i, sig.TVC] = trim_t[i]


@dataclass(frozen=True)
class PidConfig:
    """Gains of the baseline (``[controller.pid]``): altitude error → γ command → elevator.

    γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit_deg);
    Δδe = −[k_gamma (γ_cmd − γ) + ki_gamma ∫(γ_cmd − γ) dt − k_q q]   (δe > 0 is nose down).
    """

    k_h_degpm: float = ranged(0.15, 0.0, 10.0, doc="altitude error → γ command [deg/m]")
    gamma_cmd_limit_deg: float = ranged(4.0, 0.0, 30.0, lo_open=True,
                                        doc="bound of the γ command's correction [deg]")
    k_gamma: float = ranged(2.0, 0.0, 100.0, doc="proportional gain on the γ error [-]")
    ki_gamma_ps: float = ranged(1.0, 0.0, 100.0, doc="integral gain on the γ error [1/s]")
    k_q_s: float = ranged(0.5, 0.0, 100.0, doc="pitch-rate damping [s]")


class PidLongitudinal:
    """Elevator-only glide-slope autopilot, batched over agents."""

    def __init__(self, k_h_degpm: float, gamma_cmd_limit_deg: float, k_gamma: float,
                 ki_gamma_ps: float, k_q_s: float) -> None:
        self.k_h = math.radians(k_h_degpm)
        self.gamma_lim = math.radians(gamma_cmd_limit_deg)
        self.k_gamma = k_gamma
        self.ki = ki_gamma_ps
        self.k_q = k_q_s
        self.i_lim = _I_LIMIT_RAD / ki_gamma_ps if ki_gamma_ps > 0 else 0.0
        self.reset(np.zeros((0, len(sig.CMD))))

    @classmethod
    def from_config(cls, config: PidConfig) -> PidLongitudinal:
        """The controller that ``config`` describes."""
        return cls(**dataclasses.asdict(config))

    def reset(self, trim: np.ndarray) -> None:
        """Zero the integrators; remember the trim TVC (the elevator trim comes with R)."""
        self._trim_t = np.ascontiguousarray(trim[:, sig.TVC])
        self._integ = np.zeros(len(trim))

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the elevator (and TVC at trim) columns of ``U``."""
        pid_kernel(X, R, U, self._trim_t, self._integ, self.k_h, self.gamma_lim,
                   self.k_gamma, self.ki, self.k_q, self.i_lim, dt_s)
