"""N agents in lockstep: one FGFDMExec each, one batched controller stack for all.

One tick, for all agents together (design.md §1), at t = tick · dt:

1. at a controller tick (every ``rate_divisor`` ticks) read every active agent's state into one
   snapshot ``X`` and check the envelope;
2. the reference layer computes every agent's reference ``R`` from the snapshot;
3. the controllers compute the commands ``U`` for all agents at once (batched arrays);
4. commands are clipped to the actuator limits and written (held until the next controller tick);
5. a telemetry row per active agent is appended (every ``log_divisor`` ticks): the state at t and
   the commands issued at t;
6. every active FDM advances one dt; its contact flag is checked at every tick, so touchdown and
   strikes are caught at the tick they happen (that agent's last row is logged at that tick).

Control effort J1, J2 is integrated in the aircraft's FCS at the full rate (see the aircraft
XML), so a run with telemetry off flies exactly as one with it on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..controllers import signals as sig
from ..controllers.base import Controller, clip_commands
from .fdm import EXTRA, Aircraft
from .fdm import E as XE
from .scenario import Scenario
from .telemetry import TelemetryLog
from .trim import TrimPoint, trim_point

RAD2DEG = 180.0 / math.pi
RAD2_TO_DEG2 = RAD2DEG * RAD2DEG

FLYING = "flying"
LANDED = "landed"
TIME_LIMIT = "time_limit"


class Reference:
    """What the reference layer looks like: ``reset(X0)``, then ``reference(X, t) -> R``."""

    def reset(self, X0: np.ndarray) -> None:  # pragma: no cover - protocol
        """Anchor on the initial snapshot."""

    def reference(self, X: np.ndarray, t_s: float) -> np.ndarray:  # pragma: no cover
        """Reference matrix (layout ``signals.REF``)."""
        raise NotImplementedError


@dataclass
class Stack:
    """A reference layer and the controllers that share the command matrix, in order."""

    reference: Reference
    controllers: Sequence[Controller]


@dataclass
class Outcome:
    """What a flight ended with, per agent (in scenario order)."""

    termination: list[str]
    end_tick: list[int]
    trims: list[TrimPoint]
    min_obstacle_clearance_m: list[float | None] = field(default_factory=list)


class Fleet:
    """The agents' FDMs, created once and reset for every run (bit-identical reruns)."""

    def __init__(self, aircraft: str, n_agents: int, dt_s: float) -> None:
        self.aircraft = aircraft
        self.dt_s = dt_s
        self.agents = [Aircraft(aircraft, dt_s) for _ in range(n_agents)]

    def reset(self, scenario: Scenario) -> tuple[np.ndarray, list[TrimPoint]]:
        """Put every agent at its IC with the trim commands; return (trim matrix, trim points).

        Each agent's controls start at JSBSim's trim for its IC's height, speed and flight-path
        angle (γ = θ − α); TVC trim is 0.
        """
        trims: list[TrimPoint] = []
        T = np.zeros((len(scenario.agents), len(sig.CMD)))
        for i, (ag, a) in enumerate(zip(self.agents, scenario.agents, strict=True)):
            tp = trim_point(self.aircraft, a.altitude_m, a.speed_mps, a.gamma_deg,
                            scenario.ground_elevation_m)
            trims.append(tp)
            T[i, sig.ELEVATOR] = tp.elevator_rad
            T[i, sig.THROTTLE] = tp.throttle
            ic = dict(altitude_m=a.altitude_m, ground_elevation_m=scenario.ground_elevation_m,
                      speed_mps=a.speed_mps, alpha_deg=a.alpha_deg, theta_deg=a.theta_deg,
                      beta_deg=a.beta_deg, phi_deg=a.phi_deg, psi_deg=a.psi_deg,
                      p_degps=a.p_degps, q_degps=a.q_degps, r_degps=a.r_degps)
            key = (self.dt_s, *sorted(ic.items()))
            ag.reset(key, ic, a.x_m, a.lane_offset_m, T[i], scenario.seed)
        return T, trims


def _classify_contact(x: np.ndarray, e: np.ndarray, max_sink_mps: float) -> str:
    """Why an agent's contact ends its flight: landed, or which kind of crash."""
    if e[XE["strike_tail"]] > 0:
        return "tail_strike"
    if e[XE["strike_nose"]] > 0:
        return "nose_strike"
    if e[XE["wow_main"]] == 0 and e[XE["wow_nose"]] > 0:
        return "nose_gear_first"
    if -x[sig.HDOT] > max_sink_mps:
        return "crash_sink_rate"
    return LANDED


def _envelope(x: np.ndarray, sc: Scenario) -> str | None:
    """Divergence check on one agent's state; the reason, or None when inside the envelope."""
    lim = sc.limits
    if not np.all(np.isfinite(x)):
        return "diverged_nan"
    a = x[sig.ALPHA] * RAD2DEG
    if a < lim.min_alpha_deg or a > lim.max_alpha_deg:
        return "diverged_alpha"
    if x[sig.V] < lim.min_speed_mps or x[sig.V] > lim.max_speed_mps:
        return "diverged_speed"
    if (abs(x[sig.THETA]) * RAD2DEG > lim.max_abs_theta_deg
            or abs(x[sig.PHI]) * RAD2DEG > lim.max_abs_phi_deg):
        return "diverged_attitude"
    return None


def fly(fleet: Fleet, scenario: Scenario, stack: Stack,
        log: TelemetryLog | None = None) -> Outcome:
    """Fly ``scenario`` with ``stack`` from the ICs to termination; append rows to ``log``."""
    sc = scenario
    n = len(sc.agents)
    dt = sc.dt_s
    cdiv = sc.controller.rate_divisor
    ldiv = sc.log_divisor
    T, trims = fleet.reset(sc)
    agents = fleet.agents
    X = np.stack([a.read_state() for a in agents])
    XEm = np.zeros((n, len(EXTRA)))
    U = T.copy()
    stack.reference.reset(X)
    for c in stack.controllers:
        c.reset(T)
    R = stack.reference.reference(X, 0.0)
    status = [FLYING] * n
    end_tick = [sc.n_ticks] * n
    obstacle = sc.obstacle
    clearance: list[float | None] = [None] * n
    active = list(range(n))

    def finish(i: int, tick: int, reason: str) -> None:
        status[i] = reason
        end_tick[i] = tick
        if log is not None:
            XEm[i] = agents[i].read_extra()
            _append(log, tick, tick * dt, [i], X, XEm, R, [reason])

    for tick in range(sc.n_ticks + 1):
        t = tick * dt
        if tick % cdiv == 0:
            for i in active:
                X[i] = agents[i].read_state()
            for i in list(active):
                reason = _envelope(X[i], sc)
                if reason is None and obstacle is not None:
                    half = 0.5 * obstacle.length_m
                    if abs(X[i, sig.X_] - obstacle.x_m) <= half:
                        gap = X[i, sig.H] - obstacle.top_m
                        clearance[i] = gap if clearance[i] is None else min(clearance[i], gap)
                        if gap < 0.0:
                            reason = "crash_obstacle"
                if reason is not None:
                    finish(i, tick, reason)
                    active.remove(i)
            if not active:
                break
            R = stack.reference.reference(X, t)
            for c in stack.controllers:
                c.step(X, R, U, dt * cdiv)
            clip_commands(U)
            for i in active:
                agents[i].write(U[i])
            if log is not None and tick % ldiv == 0:
                for i in active:
                    XEm[i] = agents[i].read_extra()
                _append(log, tick, t, active, X, XEm, R, [FLYING] * len(active))
        if tick == sc.n_ticks:
            break
        for i in active:
            agents[i].run()
        touched = [i for i in active if agents[i].contact()]
        for i in touched:
            X[i] = agents[i].read_state()
            e = agents[i].read_extra()
            finish(i, tick + 1, _classify_contact(X[i], e, sc.limits.max_sink_rate_mps))
            active.remove(i)
        if touched and not active:
            break
    for i in active:
        finish(i, sc.n_ticks, TIME_LIMIT)
    return Outcome(termination=status, end_tick=end_tick, trims=trims,
                   min_obstacle_clearance_m=clearance)


def _append(log: TelemetryLog, tick: int, t: float, idx: Sequence[int], X: np.ndarray,
            XEm: np.ndarray, R: np.ndarray, status: Sequence[str]) -> None:
    rows = np.asarray(idx, dtype=np.intp)
    x, e, r = X[rows], XEm[rows], R[rows]
    log.append(tick, t, rows, {
        "x_m": x[:, sig.X_], "y_m": x[:, sig.Y_], "h_m": x[:, sig.H],
        "speed_mps": x[:, sig.V], "alpha_deg": x[:, sig.ALPHA] * RAD2DEG,
        "gamma_deg": x[:, sig.GAMMA] * RAD2DEG, "theta_deg": x[:, sig.THETA] * RAD2DEG,
        "phi_deg": x[:, sig.PHI] * RAD2DEG, "psi_deg": x[:, sig.PSI] * RAD2DEG,
        "q_degps": x[:, sig.Q] * RAD2DEG, "hdot_mps": x[:, sig.HDOT],
        "nz_g": e[:, XE["nz_g"]], "elevator_deg": e[:, XE["elevator_rad"]] * RAD2DEG,
        "tvc_deg": e[:, XE["tvc_rad"]] * RAD2DEG, "throttle": e[:, XE["throttle"]],
        "thrust_n": e[:, XE["thrust_n"]], "h_ref_m": r[:, sig.H_REF],
        "hdot_ref_mps": r[:, sig.HDOT_REF], "wow": e[:, XE["wow_main"]].astype(np.int64),
        "J1_cum": e[:, XE["J1_rad2s"]] * RAD2_TO_DEG2,
        "J2_cum": e[:, XE["J2_rad2s"]] * RAD2_TO_DEG2,
    }, status)
