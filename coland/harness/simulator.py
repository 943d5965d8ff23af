"""N agents in lockstep: one FGFDMExec each, one batched controller stack for all.

One tick, for all agents together (design.md §1), at t = tick · dt:

1. at a controller tick (every ``rate_divisor`` ticks) read every active agent's state into one
   snapshot ``X`` and check the envelope;
2. the reference layer computes every agent's reference ``R`` from the snapshot;
3. the controllers compute the commands ``U`` for all agents at once (batched arrays);
4. commands are clipped to the actuator limits and written (held until the next controller tick);
5. a telemetry row per active agent is appended (every ``log_divisor`` ticks): the state at t,
   the reference and the commands in force at t (set at the last controller tick);
6. every active FDM advances one dt; its contact flag is checked at every tick, so touchdown and
   strikes are caught at the tick they happen. The agent's last row is its state at the last
   tick before the contact (kept at every tick below 3 m): after the step that made contact the
   gear force has already slowed the sink, so that row is the honest touchdown state.

Control effort J1 = ∫(δe − δe_trim)² dt, J2 = ∫(δT − δT_trim)² dt is integrated in the
aircraft's FCS at the full rate (see the aircraft XML), from the equilibrium at the agent's
current height (the reference's trim, written to ``fcs/elevator-trim-rad`` at every controller
tick), so a run with telemetry off flies exactly as one with it on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from coland.controllers import signals as sig
from coland.controllers.base import Controller, clip_kernel
from coland.controllers.jit import kernel
from coland.controllers.trim_schedule import TrimSchedule
from coland.harness.fdm import EXTRA, Aircraft, BatchIO
from coland.harness.fdm import E as XE
from coland.harness.scenario import Scenario
from coland.harness.telemetry import EXTRA_COLUMNS, TelemetryLog
from coland.harness.termination import (
    ENVELOPE_REASONS,
    FLYING,
    TIME_LIMIT,
    classify_contact,
    envelope_arrays,
    envelope_kernel,
)
from coland.harness.trim import TrimPoint, trim_point

RAD2DEG = 180.0 / math.pi
RAD2_TO_DEG2 = RAD2DEG * RAD2DEG


class Reference:
    """What the reference layer looks like: ``reset(X0)``, then ``reference(X, t) -> R``."""

    def reset(self, X0: np.ndarray, schedule: TrimSchedule) -> None:  # pragma: no cover
        """Anchor on the initial snapshot; keep the agents' trim schedule."""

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


@kernel
def _record(buf: np.ndarray, n: int, tick: int, rows: np.ndarray, X: np.ndarray,
            XEm: np.ndarray, R: np.ndarray, G: np.ndarray) -> None:
    ns, ne, nr, ng = X.shape[1], XEm.shape[1], R.shape[1], G.shape[1]
    for j in range(rows.shape[0]):
        i = rows[j]
        b = buf[n + j]
        b[0] = tick
        b[1] = i
        for k in range(ns):
            b[2 + k] = X[i, k]
        for k in range(ne):
            b[2 + ns + k] = XEm[i, k]
        for k in range(nr):
            b[2 + ns + ne + k] = R[i, k]
        for k in range(ng):
            b[2 + ns + ne + nr + k] = G[i, k]


def _probes(controllers: Sequence[Controller]) -> list[tuple[object, list[int], list[int]]]:
    """(controller, its telemetry indices, their columns in EXTRA_COLUMNS) per contributor."""
    out = []
    for c in controllers:
        names = getattr(c, "TELEMETRY", ())
        pairs = [(k, EXTRA_COLUMNS.index(nm)) for k, nm in enumerate(names)
                 if nm in EXTRA_COLUMNS]
        if pairs:
            out.append((c, [k for k, _ in pairs], [j for _, j in pairs]))
    return out


def _probe(probes: list[tuple[object, list[int], list[int]]], G: np.ndarray) -> None:
    for c, src, dst in probes:
        G[:, dst] = c.telemetry()[:, src]


NEAR_GROUND_M = 3.0  # below this CG height the state is kept at every tick (touchdown row)
SCHEDULE_STEP_M = 25.0
SCHEDULE_MIN_M = 2.0


def trim_schedule(sc: Scenario) -> TrimSchedule:
    """JSBSim trim at about every 25 m from 2 m up to each agent's IC height (its speed and γ).

    The top point is the IC height itself, so at the start the schedule equals the IC trim.
    Trim points are cached per process: a fleet that flies the same scenario again pays once.
    """
    n = len(sc.agents)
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
                            sc.ground_elevation_m)
            de[i, j], al[i, j] = tp.elevator_rad, math.radians(tp.alpha_deg)
        de[i, k:], al[i, k:] = de[i, k - 1], al[i, k - 1]
    return TrimSchedule(lo_m=lo, step_m=step, count=np.array(counts, dtype=np.int64),
                        elevator_rad=de, alpha_rad=al)


class _Recorder:
    """Raw SI rows (tick, agent, X, extras, R) in a growing preallocated array.

    Converting to telemetry columns (degrees, names) happens once, vectorised, at the end:
    per logged tick the loop only copies three small matrices.
    """

    def __init__(self, n_agents: int, capacity: int) -> None:
        self._w = 2 + len(sig.STATE) + len(EXTRA) + len(sig.REF) + len(EXTRA_COLUMNS)
        self._buf = np.empty((max(capacity, 16), self._w))
        self._n = 0
        self._final: dict[int, str] = {}
        self._block: tuple[int, int, np.ndarray] = (-1, 0, np.zeros(0, dtype=np.intp))

    def add(self, tick: int, rows: np.ndarray, X: np.ndarray, XEm: np.ndarray,
            R: np.ndarray, G: np.ndarray) -> None:
        k = len(rows)
        if self._n + k > len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        _record(self._buf, self._n, tick, rows, X, XEm, R, G)
        self._block = (tick, self._n, rows)
        self._n += k

    def add_final(self, tick: int, i: int, X: np.ndarray, XEm: np.ndarray, R: np.ndarray,
                  G: np.ndarray, reason: str) -> None:
        one = np.array([i], dtype=np.intp)
        t0, start, rows = self._block
        if t0 == tick and i in rows:  # already logged as flying at this tick: that row ends it
            at = start + int(np.flatnonzero(rows == i)[0])
            _record(self._buf, at, tick, one, X, XEm, R, G)
            self._final[at] = reason
            return
        self._final[self._n] = reason
        self.add(tick, one, X, XEm, R, G)

    def emit(self, log: TelemetryLog, dt_s: float) -> None:
        """Append every recorded row to ``log`` in one call."""
        b = self._buf[:self._n]
        ns, ne = len(sig.STATE), len(EXTRA)
        nr = len(sig.REF)
        x = b[:, 2:2 + ns]
        e = b[:, 2 + ns:2 + ns + ne]
        r = b[:, 2 + ns + ne:2 + ns + ne + nr]
        g = b[:, 2 + ns + ne + nr:]
        ticks = b[:, 0].astype(np.int64)
        status = [FLYING] * self._n
        for row, reason in self._final.items():
            status[row] = reason
        log.append(ticks, ticks * dt_s, b[:, 1].astype(np.intp), {
            "x_m": x[:, sig.X_], "y_m": x[:, sig.Y_], "h_m": x[:, sig.H],
            "speed_mps": x[:, sig.V], "alpha_deg": x[:, sig.ALPHA] * RAD2DEG,
            "alpha_trim_deg": r[:, sig.ALPHA_TRIM] * RAD2DEG,
            "gamma_deg": x[:, sig.GAMMA] * RAD2DEG, "theta_deg": x[:, sig.THETA] * RAD2DEG,
            "phi_deg": x[:, sig.PHI] * RAD2DEG, "psi_deg": x[:, sig.PSI] * RAD2DEG,
            "q_degps": x[:, sig.Q] * RAD2DEG, "hdot_mps": x[:, sig.HDOT],
            "nz_g": e[:, XE["nz_g"]], "elevator_deg": e[:, XE["elevator_rad"]] * RAD2DEG,
            "elevator_trim_deg": r[:, sig.ELEV_TRIM] * RAD2DEG,
            "tvc_deg": e[:, XE["tvc_rad"]] * RAD2DEG, "throttle": e[:, XE["throttle"]],
            "thrust_n": e[:, XE["thrust_n"]], "h_ref_m": r[:, sig.H_REF],
            "hdot_ref_mps": r[:, sig.HDOT_REF], "h_cons_m": r[:, sig.H_CONS],
            "wow": e[:, XE["wow_main"]].astype(np.int64),
            "J1_cum": e[:, XE["J1_rad2s"]] * RAD2_TO_DEG2,
            "J2_cum": e[:, XE["J2_rad2s"]] * RAD2_TO_DEG2,
            **{name: g[:, k] for k, name in enumerate(EXTRA_COLUMNS) if name in log.columns},
        }, status)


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
    X = np.zeros((n, len(sig.STATE)))
    XEm = np.zeros((n, len(EXTRA)))
    active = list(range(n))
    io = BatchIO(agents, active)
    io.read_state(X)
    U = T.copy()
    stack.reference.reset(X, trim_schedule(sc))
    for c in stack.controllers:
        c.reset(T)
    probes = _probes(stack.controllers)
    G = np.full((n, len(EXTRA_COLUMNS)), np.nan)
    R = stack.reference.reference(X, 0.0)
    status = [FLYING] * n
    end_tick = [sc.n_ticks] * n
    lim, obst = envelope_arrays(sc)
    clearance = np.full(n, np.nan)
    codes = np.zeros(n, dtype=np.int64)
    rec = _Recorder(n, n * (sc.n_ticks // ldiv + 2)) if log is not None else None
    Xpre = np.zeros_like(X)
    XEpre = np.zeros_like(XEm)
    low: list[int] = []
    near: BatchIO | None = None

    def finish(i: int, tick: int, reason: str, read: bool = True) -> None:
        status[i] = reason
        end_tick[i] = tick
        if rec is not None:
            if read:
                BatchIO(agents, [i]).read_extra(XEm)
            _probe(probes, G)
            rec.add_final(tick, i, X, XEm, R, G, reason)

    for tick in range(sc.n_ticks + 1):
        if tick % cdiv == 0:
            io.read_state(X)
            if envelope_kernel(X, io.rows, lim, obst, clearance, codes):
                for i in [int(r) for r in io.rows if codes[r]]:
                    finish(i, tick, ENVELOPE_REASONS[codes[i]])
                    active.remove(i)
                if not active:
                    break
                io = BatchIO(agents, active)
            R = stack.reference.reference(X, tick * dt)
            for c in stack.controllers:
                c.step(X, R, U, dt * cdiv)
            clip_kernel(U)
            io.write(U, R)  # and R's trim: J1, J2 count from the equilibrium at this height
        if rec is not None and tick % ldiv == 0 and tick < sc.n_ticks:  # last row: finish()
            if tick % cdiv:
                io.read_state(X)  # between controller ticks: commands and reference are held
            io.read_extra(XEm)
            _probe(probes, G)
            rec.add(tick, io.rows, X, XEm, R, G)
        if tick == sc.n_ticks:
            break
        if tick % cdiv == 0:  # agents close to the ground: keep their state of every tick
            low = [i for i in active if X[i, sig.H] < NEAR_GROUND_M]
            near = BatchIO(agents, low) if low else None
        if near is not None:
            near.read_state(Xpre)
            near.read_extra(XEpre)
        for run in io.steppers:
            run()
        if io.any_contact():
            touched = io.contact_rows()
            one = BatchIO(agents, touched)
            one.read_state(X)
            one.read_extra(XEm)
            for i in touched:
                if near is not None and i in low:
                    # classify on the contact flags, but log and measure the last state before
                    # the wheels touched: after the step the gear force has already acted
                    reason = classify_contact(Xpre[i], XEm[i], sc.limits.max_sink_rate_mps)
                    X[i], XEm[i] = Xpre[i], XEpre[i]
                    finish(i, tick, reason, read=False)
                else:
                    reason = classify_contact(X[i], XEm[i], sc.limits.max_sink_rate_mps)
                    finish(i, tick + 1, reason, read=False)
                active.remove(i)
            if not active:
                break
            io = BatchIO(agents, active)
            low = [i for i in low if i in active]
            near = BatchIO(agents, low) if low else None
    if active:
        io.read_state(X)  # the final tick need not be a controller tick
    for i in active:
        finish(i, sc.n_ticks, TIME_LIMIT)
    if rec is not None:
        rec.emit(log, dt)
    clr = [None if math.isnan(c) else float(c) for c in clearance]
    return Outcome(termination=status, end_tick=end_tick, trims=trims,
                   min_obstacle_clearance_m=clr)
