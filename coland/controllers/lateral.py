"""Lateral-directional hold: keep wings level on the approach lane; yaw damper on the rudder.

ψ_cmd = ψ_ref + k_y (y_ref − y) (lane capture, clipped to ±20°), φ_cmd = k_ψ (ψ_cmd − ψ)
clipped to ±phi_cmd_limit, δa = k_φ (φ_cmd − φ) − k_p p (δa > 0 rolls right), δr = k_r r (the
aircraft's Cnδr < 0, so a positive δr yaws the nose left and damps a positive r).
"""

from __future__ import annotations

import math

import numpy as np

from . import signals as sig
from .base import wrap_angle

_PSI_CMD_LIMIT = math.radians(20.0)


class LateralHold:
    """Wings-level / heading / lane hold on aileron and rudder, batched over agents."""

    def __init__(self, k_phi: float, k_p_s: float, k_psi: float, k_y_radpm: float, k_r_s: float,
                 phi_cmd_limit_deg: float) -> None:
        self.k_phi, self.k_p, self.k_psi, self.k_y, self.k_r = k_phi, k_p_s, k_psi, k_y_radpm, k_r_s
        self.phi_lim = math.radians(phi_cmd_limit_deg)
        self._trim_a = np.zeros(0)
        self._trim_r = np.zeros(0)

    def reset(self, trim: np.ndarray) -> None:
        """Remember the trim aileron and rudder (zero for a symmetric aircraft)."""
        self._trim_a = trim[:, sig.AILERON].copy()
        self._trim_r = trim[:, sig.RUDDER].copy()

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the aileron and rudder columns of ``U``."""
        psi_off = np.clip(self.k_y * (R[:, sig.Y_REF] - X[:, sig.Y_]), -_PSI_CMD_LIMIT,
                          _PSI_CMD_LIMIT)
        psi_err = wrap_angle(R[:, sig.PSI_REF] + psi_off - X[:, sig.PSI])
        phi_cmd = np.clip(self.k_psi * psi_err, -self.phi_lim, self.phi_lim)
        U[:, sig.AILERON] = self._trim_a + self.k_phi * (phi_cmd - X[:, sig.PHI]) \
            - self.k_p * X[:, sig.P]
        U[:, sig.RUDDER] = self._trim_r + self.k_r * X[:, sig.R_]
