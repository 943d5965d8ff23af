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

The paper's FIS see no pitch rate, and a static map of (γ, α) deviations cannot damp the short
period: above a modest gain the loop oscillates. So, our choice, a pitch-rate damper
δe += k_q q (the baseline's, ``k_q_s``) sits under the allocator; its deflection is part of δe
and counts in J1.

Inputs (deviations, state − command; positive = too high, which needs a positive, nose-down
increment): TVC FIS (ḣ − ḣ_cmd [m/s], γ − γ_cmd [deg]); elevator FIS (γ − γ_cmd [deg],
α − α_trim [deg]). Outputs ΔδT, Δδe [deg]. The last inputs and outputs are kept for telemetry
(:data:`FIS_COLUMNS`, outputs before saturation).
"""

from __future__ import annotations

import math

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.fuzzy import spec, surface
from coland.controllers.fuzzy.engine import evaluate
from coland.controllers.fuzzy.moment import ALLOCATIONS, MomentAllocation
from coland.controllers.guidance import gamma_command
from coland.controllers.jit import kernel

FIS_COLUMNS = ("fis_tvc_in1", "fis_tvc_in2", "fis_tvc_out_deg", "fis_ele_in1", "fis_ele_in2",
               "fis_ele_out_deg")
BACKENDS = ("fast", "skfuzzy", "surface")
_TELEMETRY_ORDER = np.array([0, 2, 4, 1, 3, 5])  # the buffer's columns in FIS_COLUMNS order
_RAD2DEG = 180.0 / math.pi


@kernel
def _inputs(X: np.ndarray, R: np.ndarray, k_h: float, lim: float, B: np.ndarray) -> None:
    """FIS inputs into B (3 × 2n: input 1, input 2, output; TVC rows then elevator rows)."""
    n = X.shape[0]
    for i in range(n):
        g_cmd = gamma_command(X, R, i, k_h, lim)
        hdot_cmd = X[i, sig.V] * math.sin(g_cmd)
        dg = (X[i, sig.GAMMA] - g_cmd) * _RAD2DEG
        B[0, i] = X[i, sig.HDOT] - hdot_cmd
        B[1, i] = dg
        B[0, n + i] = dg
        B[1, n + i] = (X[i, sig.ALPHA] - R[i, sig.ALPHA_TRIM]) * _RAD2DEG


@kernel
def _apply(U: np.ndarray, B: np.ndarray, X: np.ndarray, R: np.ndarray, trim_t: np.ndarray,
           k_q: float) -> None:
    d = math.pi / 180.0
    n = U.shape[0]
    for i in range(n):
        U[i, sig.TVC] = trim_t[i] + B[2, i] * d
        U[i, sig.ELEVATOR] = R[i, sig.ELEV_TRIM] + B[2, n + i] * d + k_q * X[i, sig.Q]


def _rows_of(s: spec.Sampled, rows: np.ndarray) -> spec.Sampled:
    """``s`` with its rows repeated as ``rows`` says (the reference backend takes one per pair)."""
    names = ("u1", "u2", "uo", "mf1", "mf2", "mfo", "centers1", "centers2", "centerso",
             "sigma1", "sigma2", "sigmao")
    return spec.Sampled(fis=s.fis, **{k: np.ascontiguousarray(getattr(s, k)[rows]) for k in names})


class FuzzyAllocator:
    """Elevator + TVC from the two FIS, batched over agents (one parameter row per agent)."""

    #: the telemetry columns this controller declares (:meth:`telemetry`'s columns)
    TELEMETRY = FIS_COLUMNS

    def __init__(self, params: np.ndarray, k_h_degpm: float, gamma_cmd_limit_deg: float, *,
                 backend: str, k_q_s: float, allocation: str,
                 moment: MomentAllocation | None = None) -> None:
        # backend, k_q_s and allocation have no defaults here: the recommended values live in
        # one place, the scenario schema (config.FuzzyConfig), which builds this object
        if allocation not in ALLOCATIONS:
            raise ValueError(f"unknown allocation {allocation!r} (expected one of {ALLOCATIONS})")
        # allocation = "moment": the FIS outputs mean moments (``moment.py``); None: "angle"
        self._moment = (moment or MomentAllocation()) if allocation == "moment" else None
        if backend not in BACKENDS:
            raise ValueError(f"unknown fuzzy backend {backend!r} (expected one of {BACKENDS})")
        self.params = spec.check_vector(params)
        self.k_h = math.radians(k_h_degpm)
        self.gamma_lim = math.radians(gamma_cmd_limit_deg)
        self.backend = backend
        self.k_q = k_q_s
        self._n = -1

    def _sample(self, n: int) -> None:
        rows = self.params if len(self.params) == n else np.repeat(self.params[:1], n, axis=0)
        # agents that share a parameter vector share its sampled sets (less memory to stream)
        uniq, inv = np.unique(rows, axis=0, return_inverse=True)
        inv = inv.reshape(-1).astype(np.int64)
        blocks = spec.split(uniq)
        self._tvc = spec.sample(spec.TVC, blocks["tvc"])
        self._ele = spec.sample(spec.ELEVATOR, blocks["elevator"])
        self._both = spec.stack(self._tvc, self._ele)  # one engine call for both FIS
        if self.backend == "surface":  # tables per unique row, cached by vector (surface.py)
            self._surface = surface.for_sampled(blocks["tvc"], blocks["elevator"], self._both)
        self._rows_t = inv
        self._rows = np.concatenate([inv, inv + len(uniq)])  # TVC rows, then elevator rows
        self._n = n

    def reset(self, trim: np.ndarray) -> None:
        """Remember the TVC trim; sample the sets once."""
        n = len(trim)
        if len(self.params) not in (1, n):
            raise ValueError(f"{len(self.params)} parameter rows for {n} agents")
        if n != self._n:
            self._sample(n)
        self._trim_t = np.ascontiguousarray(trim[:, sig.TVC])
        if self._moment is not None:
            self._moment.reset(n)
        self.B = np.zeros((3, 2 * n))  # input 1, input 2, output; TVC rows then elevator rows
        # (n × 6) views of B: (tvc in1, ele in1, tvc in2, ele in2, tvc out, ele out) → TELEMETRY
        self._view = self.B.reshape(6, n).T
        if self.backend == "skfuzzy":
            from coland.controllers.fuzzy.reference import evaluate_reference
            self._eval = evaluate_reference
        else:
            self._eval = evaluate

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the elevator and TVC columns of ``U`` (absolute, rad)."""
        B = self.B
        _inputs(X, R, self.k_h, self.gamma_lim, B)
        if self._moment is not None:
            self._moment.inputs(B, R)
        if self.backend == "fast":
            evaluate(self._both, B[0], B[1], B[2], self._rows)
        elif self.backend == "surface":
            self._surface.evaluate(B[0], B[1], B[2], self._rows)
        else:
            n, r = self._n, self._rows_t
            B[2, :n] = self._eval(_rows_of(self._tvc, r), B[0, :n], B[1, :n])
            B[2, n:] = self._eval(_rows_of(self._ele, r), B[0, n:], B[1, n:])
        if self._moment is None:
            _apply(U, B, X, R, self._trim_t, self.k_q)
        else:
            self._moment.apply(U, B, X, R, self._trim_t, self.k_q, dt_s)

    def actuator_failed(self, i: int, actuator: str, position_rad: float) -> None:
        """The harness's fault detection: agent ``i``'s ``actuator`` is gone, stuck at
        ``position_rad``. In moment allocation a lost elevator hands the whole pitching moment
        to the nozzle (``moment.py``); the angle allocation (the paper's) does not reconfigure."""
        if self._moment is not None and actuator == "elevator":
            self._moment.elevator_failed(i, position_rad)

    def telemetry(self) -> np.ndarray:
        """Last FIS inputs and outputs, (n_agents × 6) in :attr:`TELEMETRY` order."""
        return self._view[:, _TELEMETRY_ORDER]
