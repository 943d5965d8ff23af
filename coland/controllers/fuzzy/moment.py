"""Allocation by pitching moment: the fuzzy allocator's ``allocation = "moment"`` kernel.

In ``"angle"`` allocation (the paper's) the TVC FIS output ΔδT is a nozzle angle. The nozzle's
moment is −l T sin δT (aircraft README §4, l = 0.8 m), so the same angle is worth 0.134 N·m/deg
at glide thrust (9.6 N) and 16× that at 160 N: the FIS output means a different moment at every
thrust and the nozzle loop gain follows the throttle. Here the FIS output means a **moment**:

* nozzle FIS: M_T = l · T_ref · ΔδT_fis [N·m, positive nose down], T_ref = ``tvc_ref_thrust_n``
  (default 9.6 N, the 510 m glide trim without the brake: at that thrust both allocations give
  the same angle). T_ref is the nozzle channel's gain in moment: with the managed brake and the
  jerk-limited reference, J1 + J2 over scenario1 / scenario2 is 15.96 / 67.84 deg²·s in angle
  allocation, 17.69 / 75.18 at T_ref = 80 N (the glide thrust with the brake: the same angle
  there), 15.25 / 64.98 at 120 N (nozzle share 32 → 27 → 37 %), every agent landed at 0.29–
  0.30 m/s; 120 N was the recommended value with tuned (scenario3 then: spread 0.09 s stuck,
  0.90 s hard-over). A decision variable for the tuning: the default, 112.9 N, is the one
  the default vector tuned2 was tuned with (:data:`TVC_REF_THRUST_N`);
* nozzle command δT = δT_trim + M_T / (l · T), small-angle (sin δ ≈ δ: 2.1 % at 20°), saturated
  at the nozzle span ±20° (:data:`SPAN_RAD`, the servo's stop). T = throttle · T_max: the
  electric engine has no spool (aircraft XML, §3: thrust = throttle · 160 N), so the thrust in
  force is the throttle command in force. The allocator reads it from the THROTTLE column of
  ``U`` *before* the autothrottle writes it: the stack steps longitudinal → autothrottle →
  lateral (``harness/stack.py``), so that column still holds the command the harness wrote at
  the last controller tick (clipped), which is the throttle the FDM flies now. (A throttle fault
  overrides the FDM's throttle behind the command matrix; the allocator then reads the
  controller's command, not the fault's.)
* **below a thrust threshold** the nozzle is held at trim: when its moment per degree l·T is
  below ``tvc_min_ratio`` (default 0.02) of the elevator's M_δe = q̄ S c |Cm_δe|, it moves but
  does almost nothing (robustness.md: 18–25 % of scenario2's J2 accrues below 2 N). 2 % at the
  510 m glide's q̄ (M_δe = 64.4 N·m/rad) is T < 1.6 N; the whole ±20° of nozzle is then worth
  < 0.4° of elevator, which is also the largest step the switch puts into the elevator;
* the moment the nozzle cannot give (below the threshold, or beyond its span) goes to the
  elevator: Δδe += M_unmet / M_δe. q̄ = ½ ρ V² with ρ from the ISA troposphere at the CG height
  above the runway (:func:`isa_density`: a sea-level runway; a runway at 500 m would make the
  elevator 5 % stronger than assumed, well inside the FIS's robustness), V the true airspeed of
  the snapshot; S, c, Cm_δe from the aircraft file (:data:`S_M2`, :data:`CHORD_M`,
  :data:`CMDE_PER_RAD`).

**Reconfiguration when the elevator is gone.** The harness's fault detection (FDI with a
latency, ``faults.detect_after_s``, 0.1 s) calls :meth:`MomentAllocation.elevator_failed` with the
surface's position when it detects a stuck, zeroed or hard-over elevator. From then on the
nozzle takes the whole pitching moment: both FIS outputs as moments (M_T + M_δe · Δδe_fis), the
pitch-rate damper as the equivalent moment (M_δe · k_q · q, so the damping is the elevator's
whatever the thrust, since δT = M / (l T) removes the ~6× loop-gain rise from 10 to 58 N that
made the wider-span nozzle diverge, robustness.md), less the moment of the jammed surface about
the trim at the current height, M_δe · (δe_jam − δe_trim(h)). No threshold then (the nozzle is
all there is); the elevator command is left at the jammed position. The jammed surface's lift
moves the equilibrium's α (CL_δe (δe_jam − δe_trim) / CL_α: −1.2° for a −20° hard-over from
−8.9° trim; 1.6–2.2° measured with the nozzle's own normal force), so the elevator FIS's α
input is then taken about that α (:func:`lost_inputs`); and the FIS have no integrator, while
the jam model misses what the new equilibrium brings (Cm_α Δα ≈ 1.4 N·m), so the nozzle also
integrates the FIS moment into a trim, bias += dt/τ · (M_T + M_δe Δδe_fis + M_δe k_q q), τ =
:data:`TRIM_TIME_S` = 10 s (5× the short period's 2 s), bounded by what the nozzle can push
(l T · 20°), and held below :data:`TRIM_HOLD_M` = 30 m (the flare starts at 25 m, the
coordination's ``flare_height_m`` default: its nose-up manoeuvre is not trim, and integrated
it delays the touchdown; scenario3's spread, stuck / hard-over: 2.25 / 4.9 s integrating to
the ground, 0.25 / 0.97 s held below 30 m, 0.38 / 1.79 s below 20 m, 0.22 / 1.07 s below 50 m).
Measured, fault at 300 m, managed brake, T_ref 80 N, nose-up (−20°) hard-over: with neither
correction a single agent holds a standing 3.4 m above the glide and floats past the flare's
limit (missed approach); with both, A2 of scenario1 / scenario2 lands at 0.27 / 0.29 m/s, the
fleet's spread 0.95 / 0.89 s (0.71 s unfaulted in scenario2); stuck 0.30 m/s, zero 0.33 m/s
(single agent). The speed brake's energy manager
must keep thrust up for the nozzle to have the authority (a +20° hard-over needs
≈ 32 N·m, which the nozzle gives only above ≈ 120 N).
"""

from __future__ import annotations

import math

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.jit import kernel

ALLOCATIONS = ("angle", "moment")
ARM_M = 0.8  # nozzle's moment arm aft of the CG (aircraft XML <location> x = 0.8 m)
S_M2 = 0.55  # wing area (aircraft XML <wingarea>)
CHORD_M = 0.18994  # mean chord (aircraft XML <chord>)
CMDE_PER_RAD = -0.5  # Cm_δe (aircraft XML aero/coef/Cmde, Beard & McLain App. E)
CLDE_PER_RAD = -0.36  # CL_δe (aircraft XML aero/coef/CLde)
CLALPHA_PER_RAD = 3.45  # CL_α (aircraft XML aero/coef/CLalpha)
THRUST_MAX_N = 160.0  # thrust at throttle 1 (aircraft README §3, electric engine, no spool)
SPAN_RAD = math.radians(20.0)  # nozzle stops (aircraft XML: clipto ±0.349 rad)
GLIDE_THRUST_N = 9.6  # 510 m glide trim thrust (aircraft README §3: 9.601 N)
# the default T_ref: tuned2's (config.py; 120 N, the best of three measured in the module note,
# is what tuned flew with and versions before 3 pin)
TVC_REF_THRUST_N = 112.94410759008318
TRIM_TIME_S = 10.0  # elevator lost: time constant of the nozzle's moment trim (module note)
TRIM_HOLD_M = 30.0  # elevator lost: below this height the moment trim is held (module note)
_RHO0, _T0, _LAPSE, _EXP = 1.225, 288.15, 0.0065, 4.255876  # ISA troposphere, g0 M/(R L) − 1


@kernel
def isa_density(h_m: float) -> float:
    """ISA troposphere density [kg/m³] at geopotential height ``h_m`` (clipped to 0..11 km)."""
    h = min(max(h_m, 0.0), 11000.0)
    return _RHO0 * (1.0 - _LAPSE * h / _T0) ** _EXP


@kernel
def elevator_power(h_m: float, v_mps: float) -> float:
    """The elevator's pitching moment per radian, q̄ S c |Cm_δe| [N·m/rad], ISA at ``h_m``."""
    return 0.5 * isa_density(h_m) * v_mps * v_mps * S_M2 * CHORD_M * abs(CMDE_PER_RAD)


@kernel
def moment_apply(U: np.ndarray, B: np.ndarray, X: np.ndarray, R: np.ndarray,
                 trim_t: np.ndarray, k_q: float, p: np.ndarray, lost: np.ndarray,
                 jam: np.ndarray, bias: np.ndarray, dt_s: float) -> None:
    """Elevator and nozzle commands from the FIS outputs (B row 2, deg) as moments.

    ``p`` = (T_ref [N], T_max [N], min ratio [-]); ``lost[i]`` 1 once agent i's elevator is
    known to be gone, ``jam[i]`` its position then [rad], ``bias[i]`` its moment trim [N·m]
    (integrated here over ``dt_s``). Writes U's ELEVATOR and TVC."""
    d = math.pi / 180.0
    n = U.shape[0]
    t_ref, t_max, ratio = p[0], p[1], p[2]
    for i in range(n):
        m_e = elevator_power(X[i, sig.H], X[i, sig.V])
        m_t = ARM_M * max(U[i, sig.THROTTLE], 0.0) * t_max  # N·m/rad at the thrust in force
        moment = ARM_M * t_ref * B[2, i] * d
        de = B[2, n + i] * d + k_q * X[i, sig.Q]
        if lost[i] != 0.0:  # the nozzle takes all: FIS, damper, and the jammed surface's offset
            fis = moment + m_e * de
            reach = m_t * SPAN_RAD  # the trim winds no further than the nozzle can push
            if X[i, sig.H] > TRIM_HOLD_M:  # the flare's manoeuvre is not trim: held there
                bias[i] = min(max(bias[i] + dt_s / TRIM_TIME_S * fis, -reach), reach)
            moment = fis + bias[i] - m_e * (jam[i] - R[i, sig.ELEV_TRIM])
            dt = moment / max(m_t, 1e-9)
            U[i, sig.TVC] = min(max(trim_t[i] + dt, -SPAN_RAD), SPAN_RAD)
            U[i, sig.ELEVATOR] = jam[i]
            continue
        if m_t < ratio * m_e:
            U[i, sig.TVC] = trim_t[i]
            unmet = moment
        else:
            cmd = min(max(trim_t[i] + moment / m_t, -SPAN_RAD), SPAN_RAD)
            U[i, sig.TVC] = cmd
            unmet = moment - m_t * (cmd - trim_t[i])
        U[i, sig.ELEVATOR] = R[i, sig.ELEV_TRIM] + de + unmet / m_e


@kernel
def lost_inputs(B: np.ndarray, R: np.ndarray, lost: np.ndarray, jam: np.ndarray) -> None:
    """The elevator FIS's α input (B row 1, deg) of agents whose elevator is gone, taken about
    the trim α the jammed surface leaves: its lift CL_δe (δe_jam − δe_trim) moves the trim α
    by −CL_δe (δe_jam − δe_trim) / CL_α."""
    n = lost.shape[0]
    for i in range(n):
        if lost[i] != 0.0:
            shift = -CLDE_PER_RAD * (jam[i] - R[i, sig.ELEV_TRIM]) / CLALPHA_PER_RAD
            B[1, n + i] -= shift * 180.0 / math.pi


class MomentAllocation:
    """What the moment kernel keeps per flight: its parameters and which elevators are gone."""

    def __init__(self, tvc_ref_thrust_n: float = GLIDE_THRUST_N,
                 thrust_max_n: float = THRUST_MAX_N, tvc_min_ratio: float = 0.02) -> None:
        self.p = np.array([tvc_ref_thrust_n, thrust_max_n, tvc_min_ratio], dtype=float)
        self.lost = np.zeros(0)
        self.jam = np.zeros(0)
        self.bias = np.zeros(0)

    def reset(self, n: int) -> None:
        """A new flight of ``n`` agents: every elevator works."""
        self.lost = np.zeros(n)
        self.jam = np.zeros(n)
        self.bias = np.zeros(n)

    def elevator_failed(self, i: int, position_rad: float) -> None:
        """Agent ``i``'s elevator is gone, stuck at ``position_rad`` (from then on)."""
        self.lost[i] = 1.0
        self.jam[i] = position_rad

    def inputs(self, B: np.ndarray, R: np.ndarray) -> None:
        """Correct the FIS inputs of agents whose elevator is gone (:func:`lost_inputs`)."""
        if self.lost.any():
            lost_inputs(B, R, self.lost, self.jam)

    def apply(self, U: np.ndarray, B: np.ndarray, X: np.ndarray, R: np.ndarray,
              trim_t: np.ndarray, k_q: float, dt_s: float) -> None:
        """Write U's elevator and nozzle columns (:func:`moment_apply`); ``dt_s`` the
        controller period."""
        moment_apply(U, B, X, R, trim_t, k_q, self.p, self.lost, self.jam, self.bias, dt_s)
