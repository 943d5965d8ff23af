"""The fuzzy control allocator: pitch control split between the elevator and the TVC nozzle.

Two FIS (``spec.ELEVATOR``, ``spec.TVC``) turn deviations from the commanded flight path into
increments of the two actuators around their trim deflections (the paper's "angle changes");
trim + increment is the command, saturated at ±20° by the harness. The flight-path command comes
from the same outer loop as the baseline autopilot, so both controllers track the same
reference: γ_cmd = γ_ref + clip(k_h (h_ref − h), ±gamma_cmd_limit) (``guidance``),
ḣ_cmd = V sin γ_cmd.

Trim is scheduled with height (the reference carries JSBSim's trim at the agent's current
height, ``controllers/trim_schedule.py``): the elevator increment is taken around that trim and
α is compared with the trim α there. A static fuzzy map has no integrator, so without the
schedule the equilibrium's drift along the descent (≈0.5° of elevator from 560 m to the ground)
would have to be held by a standing error.

Inputs (deviations, state − command; positive = too high, which needs a positive, nose-down
increment): TVC FIS (ḣ − ḣ_cmd [m/s], γ − γ_cmd [deg]); elevator FIS (γ − γ_cmd [deg],
α − α_trim [deg]). Outputs ΔδT, Δδe [deg]. The last inputs and outputs are kept for telemetry
(:data:`FIS_COLUMNS`, outputs before saturation).
"""

from __future__ import annotations

import math

import numpy as np

from .. import signals as sig
from ..guidance import gamma_command
from ..jit import kernel
from . import spec
from .engine import evaluate

FIS_COLUMNS = ("fis_tvc_in1", "fis_tvc_in2", "fis_tvc_out_deg", "fis_ele_in1", "fis_ele_in2",
               "fis_ele_out_deg")
BACKENDS = ("fast", "skfuzzy")
_RAD2DEG = 180.0 / math.pi


@kernel
def _inputs(X: np.ndarray, R: np.ndarray, k_h: float, lim: float, F: np.ndarray) -> None:
    for i in range(X.shape[0]):
        alpha_trim = R[i, sig.ALPHA_TRIM]
        g_cmd = gamma_command(X, R, i, k_h, lim)
        hdot_cmd = X[i, sig.V] * math.sin(g_cmd)
        dg = (X[i, sig.GAMMA] - g_cmd) * _RAD2DEG
        F[0, i] = X[i, sig.HDOT] - hdot_cmd
        F[1, i] = dg
        F[3, i] = dg
        F[4, i] = (X[i, sig.ALPHA] - alpha_trim) * _RAD2DEG


@kernel
def _apply(U: np.ndarray, F: np.ndarray, R: np.ndarray, trim_t: np.ndarray) -> None:
    d = math.pi / 180.0
    for i in range(U.shape[0]):
        U[i, sig.TVC] = trim_t[i] + F[2, i] * d
        U[i, sig.ELEVATOR] = R[i, sig.ELEV_TRIM] + F[5, i] * d


class FuzzyAllocator:
    """Elevator + TVC from the two FIS, batched over agents (one parameter row per agent)."""

    TELEMETRY = FIS_COLUMNS

    def __init__(self, params: np.ndarray, k_h_degpm: float, gamma_cmd_limit_deg: float,
                 backend: str = "fast") -> None:
        if backend not in BACKENDS:
            raise ValueError(f"unknown fuzzy backend {backend!r} (expected one of {BACKENDS})")
        self.params = spec.check_vector(params)
        self.k_h = math.radians(k_h_degpm)
        self.gamma_lim = math.radians(gamma_cmd_limit_deg)
        self.backend = backend
        self._n = -1

    def _sample(self, n: int) -> None:
        rows = self.params if len(self.params) == n else np.repeat(self.params[:1], n, axis=0)
        if len(rows) != n:  # pragma: no cover - guarded by check in reset
            raise ValueError("one parameter row per agent, or one for all")
        blocks = spec.split(rows)
        self._tvc = spec.sample(spec.TVC, blocks["tvc"])
        self._ele = spec.sample(spec.ELEVATOR, blocks["elevator"])
        self._n = n

    def reset(self, trim: np.ndarray) -> None:
        """Remember the TVC trim; sample the sets once."""
        n = len(trim)
        if len(self.params) not in (1, n):
            raise ValueError(f"{len(self.params)} parameter rows for {n} agents")
        if n != self._n:
            self._sample(n)
        self._trim_t = np.ascontiguousarray(trim[:, sig.TVC])
        self.F = np.zeros((len(FIS_COLUMNS), n))  # one row per column of FIS_COLUMNS
        if self.backend == "skfuzzy":
            from .reference import evaluate_reference
            self._eval = evaluate_reference
        else:
            self._eval = evaluate

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the elevator and TVC columns of ``U`` (absolute, rad)."""
        F = self.F
        _inputs(X, R, self.k_h, self.gamma_lim, F)
        if self.backend == "fast":
            evaluate(self._tvc, F[0], F[1], F[2])
            evaluate(self._ele, F[3], F[4], F[5])
        else:
            F[2] = self._eval(self._tvc, F[0], F[1])
            F[5] = self._eval(self._ele, F[3], F[4])
        _apply(U, F, R, self._trim_t)

    def telemetry(self) -> np.ndarray:
        """Last FIS inputs and outputs, (n_agents × len(FIS_COLUMNS))."""
        return self.F.T
