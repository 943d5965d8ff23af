"""Lateral-directional hold: keep wings level on the approach lane; yaw damper on the rudder.

ψ_cmd = ψ_ref + k_y (y_ref − y) (lane capture, clipped to ±20°), φ_cmd = k_ψ (ψ_cmd − ψ)
clipped to ±phi_cmd_limit, δa = k_φ (φ_cmd − φ) − k_p p (δa > 0 rolls right), δr = k_r r (the
aircraft's Cnδr < 0, so a positive δr yaws the nose left and damps a positive r).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import ranged
from coland.controllers.jit import kernel

_PSI_CMD_LIMIT = math.radians(20.0)


@kernel
def lateral_kernel(X: np.ndarray, R: np.ndarray, U: np.ndarray, trim_a: np.ndarray,
                   trim_r: np.ndarray, k_phi: float, k_p: float, k_psi: float, k_y: float,
                   k_r: float, phi_lim: float, psi_lim: float) -> None:
    """Aileron and rudder columns of ``U`` for every row."""
    for i in range(X.shape[0]):
        psi_off = min(max(k_y * (R[i, sig.Y_REF] - X[i, sig.Y_]), -psi_lim), psi_lim)
        err = R[i, sig.PSI_REF] + psi_off - X[i, sig.PSI]
        err = (err + math.pi) % (2.0 * math.pi) - math.pi
        phi_cmd = min(max(k_psi * err, -phi_lim), phi_lim)
        U[i, sig.AILERON] = trim_a[i] + k_phi * (phi_cmd - X[i, sig.PHI]) - k_p * X[i, sig.P]
        U[i, sig.RUDDER] = trim_r[i] + k_r * X[i, sig.R_]


@dataclass(frozen=True)
class LateralConfig:
    """Wings level / heading / lane hold on aileron and rudder (``[controller.lateral]``)."""

    k_phi: float = ranged(1.0, 0.0, 100.0, doc="roll-angle gain on the aileron [-]")
    k_p_s: float = ranged(0.2, 0.0, 100.0, doc="roll-rate damping [s]")
    k_psi: float = ranged(1.0, 0.0, 100.0, doc="heading error → roll command [-]")
    k_y_radpm: float = ranged(0.002, 0.0, 1.0, doc="lane offset → heading command [rad/m]")
    k_r_s: float = ranged(0.1, 0.0, 100.0, doc="yaw damper on the rudder [s]")
    phi_cmd_limit_deg: float = ranged(15.0, 0.0, 60.0, doc="bound of the roll command [deg]")


class LateralHold:
    """Wings-level / heading / lane hold on aileron and rudder, batched over agents."""

    def __init__(self, k_phi: float, k_p_s: float, k_psi: float, k_y_radpm: float, k_r_s: float,
                 phi_cmd_limit_deg: float) -> None:
        self.k_phi, self.k_p, self.k_psi, self.k_y, self.k_r = k_phi, k_p_s, k_psi, k_y_radpm, k_r_s
        self.phi_lim = math.radians(phi_cmd_limit_deg)
        self.reset(np.zeros((0, len(sig.CMD))))

    @classmethod
    def from_config(cls, config: LateralConfig) -> LateralHold:
        """The controller that ``config`` describes."""
        return cls(**dataclasses.asdict(config))

    def reset(self, trim: np.ndarray) -> None:
        """Remember the trim aileron and rudder (zero for a symmetric aircraft)."""
        self._trim_a = np.ascontiguousarray(trim[:, sig.AILERON])
        self._trim_r = np.ascontiguousarray(trim[:, sig.RUDDER])

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the aileron and rudder columns of ``U``."""
        lateral_kernel(X, R, U, self._trim_a, self._trim_r, self.k_phi, self.k_p, self.k_psi,
                       self.k_y, self.k_r, self.phi_lim, _PSI_CMD_LIMIT)
