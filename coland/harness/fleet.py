"""The agents' FDMs (one FGFDMExec each, created once and reset for every run) and the trim
schedule each agent's reference carries (JSBSim's trim every 25 m of height).

See :mod:`coland.harness.fdm` for why a reused FDM flies bit-identically to a fresh one.

**Scaled aerodynamics** (the scenario's ``aero_scale``, e.g. a dispersion's ``aero.Cmalpha``):
at every reset each agent's ``aero/coef/<name>`` becomes its value as loaded × the factor,
written before ``run_ic`` and restored at the next reset (a reused fleet flies the next scenario
as a fresh one). An empty table writes nothing. **Trim stays nominal**: the IC's controls are
JSBSim's trim of the *nominal* aircraft (:mod:`coland.harness.trim`, cached), and so is the
controllers' trim schedule. The schedule is the controller's model of the aircraft, which a
model error does not change; the IC is where an autopilot engaged on that model would hold the
controls, so a dispersed airframe starts slightly out of trim and the controller must absorb it,
as it must absorb the error all the way down. (Trimming the IC on the dispersed airframe would
hide the start of that error and cost a JSBSim trim per sample.) Measured on scenario1 with
Cmα × 1.1 and Cmδe × 0.9 (the corner of the shipped ±10 %): the elevator the airframe needs moves
by −1.5° (−8.96° → −10.45° on the 560 m agent); starting at the nominal trim, θ dips 1.2° in the
first second and is back within 0.3° of the nominal flight after 8 s, hundreds of metres above
the flare; what remains (2.5 m lower at 40 s) is the model error itself, which no IC removes.
"""

from __future__ import annotations

import math

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.trim_schedule import TrimSchedule
from coland.harness.atmosphere import Atmosphere, agent_seed
from coland.harness.fdm import Aircraft, aircraft_file
from coland.harness.scenario import Scenario, ScenarioError
from coland.harness.trim import TrimPoint, trim_point


class Fleet:
    """The agents' FDMs, created once and reset for every run (bit-identical reruns)."""

    def __init__(self, aircraft: str, n_agents: int, dt_s: float) -> None:
        self.aircraft = aircraft
        self.dt_s = dt_s
        self.agents = [Aircraft(aircraft, dt_s) for _ in range(n_agents)]

    def fits(self, scenario: Scenario) -> bool:
        """Whether these FDMs can fly ``scenario``: same aircraft, agent count and time step."""
        return (self.aircraft == scenario.aircraft and len(self.agents) == len(scenario.agents)
                and self.dt_s == scenario.dt_s)

    @classmethod
    def for_scenario(cls, scenario: Scenario, reuse: Fleet | None = None) -> Fleet:
        """``reuse`` when it fits ``scenario``, else new FDMs.

        Raises:
            ScenarioError: the scenario's aircraft has no definition (one line).
        """
        if reuse is not None and reuse.fits(scenario):
            return reuse
        try:
            aircraft_file(scenario.aircraft)  # an unknown aircraft fails here, in one line
            return cls(scenario.aircraft, len(scenario.agents), scenario.dt_s)
        except ValueError as exc:
            raise ScenarioError(f"scenario {scenario.name!r}: aircraft: {exc}") from None

    def reset(self, scenario: Scenario) -> tuple[np.ndarray, list[TrimPoint]]:
        """Put every agent at its IC with the trim commands; return (trim matrix, trim points).

        Each agent's controls start at JSBSim's trim for its IC's height, speed and flight-path
        angle (γ = θ − α); TVC trim is 0. Agent i's random stream (JSBSim's turbulence) is
        seeded with ``agent_seed(scenario.seed, i)`` (:func:`coland.harness.atmosphere.agent_seed`),
        so every agent flies its own turbulence; the wind at the start height goes into the IC.
        The scenario's ``aero_scale`` scales the coefficients (module note; trim stays nominal).
        The speed brake starts at ``controller.energy``'s initial deployment, and the trim is
        JSBSim's with the brake there (no start transient).
        """
        trims: list[TrimPoint] = []
        T = np.zeros((len(scenario.agents), len(sig.CMD)))
        air = Atmosphere(scenario.atmosphere)
        brake = scenario.controller.energy.initial_norm
        for i, (ag, a) in enumerate(zip(self.agents, scenario.agents, strict=True)):
            tp = trim_point(self.aircraft, a.altitude_m, a.speed_mps, a.gamma_deg,
                            scenario.ground_elevation_m, *_brake(brake))
            trims.append(tp)
            T[i, sig.ELEVATOR] = tp.elevator_rad
            T[i, sig.THROTTLE] = tp.throttle
            T[i, sig.SPEEDBRAKE] = brake
            ic = dict(altitude_m=a.altitude_m, ground_elevation_m=scenario.ground_elevation_m,
                      speed_mps=a.speed_mps, alpha_deg=a.alpha_deg, theta_deg=a.theta_deg,
                      beta_deg=a.beta_deg, phi_deg=a.phi_deg, psi_deg=a.psi_deg,
                      p_degps=a.p_degps, q_degps=a.q_degps, r_degps=a.r_degps,
                      **air.ic_wind(a.altitude_m))
            key = (self.dt_s, *sorted(ic.items()))
            ag.reset(key, ic, a.x_m, a.lane_offset_m, T[i], agent_seed(scenario.seed, i),
                     after_ic=air.after_ic, aero_scale=scenario.aero_scale)
        return T, trims


SCHEDULE_STEP_M = 25.0
SCHEDULE_MIN_M = 2.0


def trim_schedule(sc: Scenario) -> TrimSchedule:
    """JSBSim trim at about every 25 m from 2 m up to each agent's IC height (its speed and γ).

    The top point is the IC height itself, so at the start the schedule equals the IC trim.
    Every point is trimmed with the speed brake at its initial deployment (the approach's
    configuration; the managed brake moves around it, and the trim elevator with the brake out
    is 0.16° from the stowed one at 510 m, −8.75° against −8.91°).
    Trim points are cached per process: a fleet that flies the same scenario again pays once.
    """
    n = len(sc.agents)
    brake = sc.controller.energy.initial_norm
    counts = [max(2, math.ceil((a.altitude_m - SCHEDULE_MIN_M) / SCHEDULE_STEP_M) + 1)
              for a in sc.agents]
    kmax = max(counts)
    lo = np.full(n, SCHEDULE_MIN_M)
    step = np.zeros(n)
    de = np.zeros((n, kmax))
    al = np.zeros((n, kmax))
    for i, (a, k) in enumerate(zip(sc.agents, counts, strict=True)):
        lo[i] = min(SCHEDULE_MIN_M, a.altitude_m)
        step[i] = (a.altitude_m - lo[i]) / (k - 1) if a.altitude_m > lo[i] else 1.0
        for j in range(k):
            h = a.altitude_m if j == k - 1 else lo[i] + step[i] * j
            tp = trim_point(sc.aircraft, float(h), a.speed_mps, a.gamma_deg,
                            sc.ground_elevation_m, *_brake(brake))
            de[i, j], al[i, j] = tp.elevator_rad, math.radians(tp.alpha_deg)
        de[i, k:], al[i, k:] = de[i, k - 1], al[i, k - 1]
    return TrimSchedule(lo_m=lo, step_m=step, count=np.array(counts, dtype=np.int64),
                        elevator_rad=de, alpha_rad=al)


def _brake(deployment: float) -> tuple[float, ...]:
    """The trim's speed-brake argument: none when stowed, so a run without the brake asks for
    (and caches) the very trim points it always did."""
    return () if deployment == 0.0 else (deployment,)
