"""The outer altitude loop shared by every longitudinal controller.

γ_cmd = γ_ref + clip(k_h (h_ref − h), ±limit): the reference flight path plus a bounded
correction toward the reference altitude, symmetric about γ_ref (so a descent can steepen as much
as it can shallow). Both the baseline PID and the fuzzy allocator track this command, so they
are compared on the same task.
"""

from __future__ import annotations

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.jit import kernel


@kernel
def gamma_command(X: np.ndarray, R: np.ndarray, i: int, k_h: float, limit: float) -> float:
    """Flight-path command [rad] of agent i (k_h in rad/m, limit in rad)."""
    corr = k_h * (R[i, sig.H_REF] - X[i, sig.H])
    return R[i, sig.GAMMA_REF] + min(max(corr, -limit), limit)
