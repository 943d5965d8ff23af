"""The energy manager: the speed brake, flown after the autothrottle (issue 13 §1).

Why a brake. At the paper's glide (46 m/s, −3°, 510 m) the airframe needs 9.6 N of thrust
(throttle 0.06), so the nozzle gives 0.13 N·m per degree against the elevator's 1.13: the thrust
vector hardly matters. The brake's drag (``aero/coef/CDsb`` = 0.10 at full deployment,
``coland/aircraft/README.md``) raises the glide thrust to 77.8 N (JSBSim's trim with the brake
out; throttle 0.486), and the nozzle's moment per degree with it (l·T·π/180 = 1.09 N·m/deg).

Modes (``[controller.energy] mode``):

* ``off`` — no brake (the command stays at 0, no controller in the stack, no column).
* ``fixed`` — the brake held at ``deploy_norm`` for the whole flight.
* ``managed`` — starts at ``deploy_norm`` (the nominal deployment b₀). The throttle u the
  autothrottle has just computed (this controller runs after it, in the same tick) sets a target

      b* = b₀ − (b₀ − b_min) · min((u − u_hi) / (1 − u_hi), 1)   when u > u_hi  (retract)
      b* = b₀ + (b_max − b₀) · min((u_lo − u) / u_lo, 1)          when u < u_lo  (deploy)
      b* = b₀                                                     in between

  which the brake follows through a first-order lag (``time_constant_s``) and a rate limit
  (``rate_ps``). A static map, not an integrator: the first version integrated the brake
  while u sat beyond a threshold and held it in between; over scenario 1 it retracted A2's
  brake to 0.27 in the consensus climb (the throttle lags the drag it removes), the throttle
  then fell to 0.10, the aircraft gained 3.7 m/s and A2's h row failed (0.61 m). With the map
  the brake comes back to b₀ by itself once the thrust demand passes, and the loop gain
  (a full brake is 0.49 of throttle at the glide; 0.49·b₀/(1 − u_hi) ≈ 1.6 at u_hi = 0.7)
  with the 2 s lag keeps it from ringing. The target is continuous in u and the command
  slews, so the brake's drag never steps (a step would excite the pitch loop through speed
  and α). Near full throttle (A2's consensus climb needs 146 N of the 160 N with the brake
  out) the brake comes in, so thrust keeps a margin; near idle (scenario 2 after the obstacle,
  when b₀ < b_max) it goes out, so the aircraft does not gain speed and lag its reference.
* In the flare (height below ``flare_height_m``) ``flare = "hold"`` (default) holds the
  brake's command: a retraction there takes drag away as the aircraft flares (it floats), a
  deployment costs speed just when the flare needs it. ``flare = "retract"`` brings it in at
  ``rate_ps`` instead (thrust margin for a gust's speed loss near the ground). Measured in
  still air, retract doubles the touchdown sink (0.30 → 0.59 m/s in scenario 1, 0.30 → 0.57
  in scenario 2), scenario 1's J1 14.3 → 25.5 and nozzle share 28–33 % → 10–27 %: hold is the
  default.

Measured (shipped fuzzy controller, still air, b₀ = 1; scenario 1 / scenario 2, off → managed):
all agents land both ways; touchdown spread 0.00 → 0.00 s / 0.71 → 0.72 s; J1 33.1 → 14.3 /
170.0 → 61.9 deg²·s, J2 4.2 → 2.6 / 21.7 → 12.3 deg²·s; the nozzle's share of the incremental
pitching moment (Σ|M_T| / (Σ|M_e| + Σ|M_T|) over the airborne telemetry rows, M_e = 1.125
N·m/deg · q̄/q̄₅₁₀ · |δe − δe_trim|, M_T = 0.8 m · T · |sin δT|) 8.5–14.1 % → 28.0–33.4 % /
10.9–12.6 % → 31.6–32.8 %; throttle 0.00–0.64 →
0.48–0.88 / 0.00–0.65 → 0.38–0.88 (never saturated; the fixed brake saturates 1.4 s / 2.4–6.6 s);
scenario 2's time at idle after the obstacle 20.5 s → 0 s, and its Table 2 h row (max |h − h_ref|
in regulation, limit 0.5 m) 1.86 → 0.41 m (fixed brake: 1.29 m, set in A2's saturated climb).
Holding or leaving the map on in the flare gives the same flight in still air (the throttle stays
in the band below 25 m: 0.48–0.68, the brake at b₀).

**Turbulence is open.** Eight samples of ``scenario1-turbulence`` (campaign seed 1, paired):
off 7/8 land (one missed approach), managed 6/8 (sample 1: A2 crash on sink rate; sample 6:
A1 diverges in α at 5 m, airspeed 43 → 34 m/s in 1.5 s at full throttle with the brake out),
managed with ``flare = "retract"`` 7/8 (sample 6 still diverges), managed with the fuzzy
allocator's moment allocation 6/8; max |α − α_trim| p95 8.9° off against 9.7–11.5° with the
brake. Eight samples decide nothing (McNemar p = 1); a larger paired campaign is needed
before the brake is the default in turbulence.

The initial deployment (``initial_norm``) is what the harness trims with (throttle, elevator
and α of the IC and of the trim schedule), so a run with the brake out from the start has no
transient, provided its IC α and θ are the brake-out trim's (0.21° below the paper's 8.2°, the
stowed trim; aircraft README §11): the leader's start then pitches at 0.19 °/s at most (stowed
at 8.2°: 0.16 °/s), at 8.2° with the brake out at 0.62 °/s. The telemetry column
``speedbrake_cmd`` (0..1) is the command in force.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.config import choice, ranged
from coland.controllers.jit import kernel

MODES = ("off", "fixed", "managed")
FLARE_LAWS = ("hold", "retract")


@dataclass(frozen=True)
class EnergyConfig:
    """The speed brake and its manager (``[controller.energy]``; module
    :mod:`coland.controllers.energy`)."""

    mode: str = choice("managed", MODES, doc="off: no brake; fixed: held at deploy_norm; managed: "
                                         "deployed near idle, retracted near full throttle")
    deploy_norm: float = ranged(1.0, 0.0, 1.0, doc="brake deployment at the start (fixed: "
                                                   "all flight), 0..1 of CDsb [-]")
    min_norm: float = ranged(0.0, 0.0, 1.0, doc="managed: least deployment [-]")
    max_norm: float = ranged(1.0, 0.0, 1.0, doc="managed: greatest deployment [-]")
    retract_throttle: float = ranged(0.7, 0.0, 1.0, lo_open=True, hi_open=True,
                                     doc="managed: throttle above which the brake retracts "
                                         "(all the way at full throttle) [-]")
    deploy_throttle: float = ranged(0.1, 0.0, 1.0, lo_open=True, hi_open=True,
                                    doc="managed: throttle below which the brake deploys "
                                        "(to max_norm at idle) [-]")
    time_constant_s: float = ranged(2.0, 0.0, 60.0, lo_open=True,
                                    doc="managed: lag of the brake behind its target [s]")
    rate_ps: float = ranged(0.25, 0.0, 10.0, lo_open=True,
                               doc="managed: greatest brake rate [1/s]")
    flare_height_m: float = ranged(25.0, 0.0, 500.0,
                                   doc="managed: below this height the flare law applies [m]")
    flare: str = choice("hold", FLARE_LAWS, doc="managed, below flare_height_m: hold the "
                                                "brake, or retract it to min_norm at rate_ps")

    @property
    def initial_norm(self) -> float:
        """The deployment at the start, which the trim is computed with."""
        return 0.0 if self.mode == "off" else self.deploy_norm

    def errors(self, prefix: str = "controller.energy.") -> list[str]:
        """What is inconsistent in this config (one line each, naming the field)."""
        ignored = _MANAGED if self.mode == "fixed" else _MANAGED + ("deploy_norm",)
        if self.mode != "managed":
            for name in ignored:
                if getattr(self, name) != _DEFAULT[name]:
                    return [f"{prefix}{name}: given, but mode is {self.mode!r} (it is used "
                            f"only with mode {'managed' if name in _MANAGED else 'fixed'!r}"
                            f"{'' if name in _MANAGED else ' or managed'})"]
            return []
        out = []
        if self.min_norm > self.max_norm:
            out.append(f"{prefix}min_norm: {self.min_norm:g} is above max_norm "
                       f"{self.max_norm:g}")
        elif not self.min_norm <= self.deploy_norm <= self.max_norm:
            out.append(f"{prefix}deploy_norm: {self.deploy_norm:g} is outside "
                       f"[min_norm, max_norm] = [{self.min_norm:g}, {self.max_norm:g}]")
        if self.deploy_throttle >= self.retract_throttle:
            out.append(f"{prefix}deploy_throttle: {self.deploy_throttle:g} must be below "
                       f"retract_throttle {self.retract_throttle:g}")
        return out


_MANAGED = ("min_norm", "max_norm", "retract_throttle", "deploy_throttle", "time_constant_s",
            "rate_ps", "flare_height_m", "flare")
_DEFAULT = {f.name: f.default for f in dataclasses.fields(EnergyConfig)}


@kernel
def energy_kernel(X: np.ndarray, U: np.ndarray, b: np.ndarray, b0: float, lo: float, hi: float,
                  u_lo: float, u_hi: float, tau: float, rate: float, flare_m: float,
                  retract: bool, dt: float) -> None:
    """Managed law (module docstring): update every row's brake ``b`` and write it to ``U``."""
    for i in range(X.shape[0]):
        u = U[i, sig.THROTTLE]
        if X[i, sig.H] < flare_m:
            if retract:
                b[i] = max(b[i] - rate * dt, lo)
        else:
            target = b0
            if u > u_hi:
                target = b0 - (b0 - lo) * min((u - u_hi) / (1.0 - u_hi), 1.0)
            elif u < u_lo:
                target = b0 + (hi - b0) * min((u_lo - u) / u_lo, 1.0)
            step = (target - b[i]) * min(dt / tau, 1.0)
            b[i] += min(max(step, -rate * dt), rate * dt)
        U[i, sig.SPEEDBRAKE] = b[i]


class EnergyManager:
    """The speed brake's command, batched over agents (fly it after the autothrottle)."""

    TELEMETRY = ("speedbrake_cmd",)

    @classmethod
    def from_config(cls, config: EnergyConfig) -> EnergyManager:
        """The controller that ``config`` describes (mode ``fixed`` or ``managed``)."""
        if config.mode == "off":
            raise ValueError("mode 'off' flies no energy manager")
        return cls(config)

    def __init__(self, config: EnergyConfig) -> None:
        """A manager flying ``config`` (mode ``fixed`` or ``managed``)."""
        self.config = config
        self.reset(np.zeros((0, len(sig.CMD))))

    def reset(self, trim: np.ndarray) -> None:
        """Start every agent's brake at its trim deployment (the ``speedbrake`` column)."""
        self._b = np.array(trim[:, sig.SPEEDBRAKE], dtype=float)

    def step(self, X: np.ndarray, R: np.ndarray, U: np.ndarray, dt_s: float) -> None:
        """Write the speed-brake column of ``U`` (after the autothrottle wrote the throttle)."""
        c = self.config
        if c.mode == "fixed":
            U[:, sig.SPEEDBRAKE] = self._b
            return
        energy_kernel(X, U, self._b, c.deploy_norm, c.min_norm, c.max_norm, c.deploy_throttle,
                      c.retract_throttle, c.time_constant_s, c.rate_ps, c.flare_height_m,
                      c.flare == "retract", dt_s)

    def telemetry(self) -> np.ndarray:
        """The brake command in force, one row per agent (column ``speedbrake_cmd``)."""
        return self._b.reshape(-1, 1).copy()
