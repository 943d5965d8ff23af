"""The simulator: N agents in lockstep, one FGFDMExec each, one batched controller stack for all.

``Simulator(scenario)`` with ``reset()`` and ``step()`` is the step contract (as Gymnasium's):
each ``step()`` advances one controller period (``controller.rate_divisor`` FDM ticks) and
reports per agent whether its flight has *terminated* (landed, crashed, diverged) apart from
*truncated* (still flying at the time limit). ``Simulator.run()`` steps to the end.

One controller period, for all agents together, at t = tick · dt:

1. at the controller tick read every active agent's state into one snapshot ``X`` and check
   the envelope; with ``[sensors]``, measure it (:mod:`coland.harness.sensors`): the snapshot
   ``Xm`` the reference layer and the controllers see (without sensors ``Xm`` *is* ``X``). The
   envelope, contacts, termination, metrics and the state columns of the telemetry stay on the
   true ``X``;
2. the reference layer computes every agent's reference ``R`` from ``Xm``; if it has a method
   ``missed_approach(Xm)`` (a bool per agent), every active agent it flags ends there with
   ``missed_approach``; if it has ``agent_ended(i, reason)``, it is told of every agent whose
   flight ends (its radio goes silent: :mod:`coland.controllers.links`);
   with faults, the controllers' optional ``actuator_failed(i, actuator, position_rad)`` is
   called once per stuck, zeroed or hard-over fault, ``detect_after_s`` after it struck (an FDI
   with a latency, :mod:`coland.harness.faults`);
3. the controllers compute the commands ``U`` for all agents at once (batched arrays);
4. commands are clipped to the actuator limits and written (held until the next controller tick);
5. a telemetry row per active agent is recorded (every ``log_divisor`` ticks): the state at t,
   the reference and the commands in force at t (set at the last controller tick);
6. every active FDM advances one dt; its contact flag is checked at every tick, so touchdown and
   strikes are caught at the tick they happen. The agent's last row is its state at the last
   tick before the contact (kept at every tick below 3 m): after the step that made contact the
   gear force has already slowed the sink, so that row is the honest touchdown state.
Steps 5–6 repeat for every FDM tick of the period, agent by agent (:mod:`.period`: each FDM
runs through the period before the next starts, then rows and contacts are replayed in tick
order: the same bytes as tick by tick, and a cost per agent-tick flat in the fleet's size).

Control effort J1 = ∫(δe − δe_trim)² dt, J2 = ∫(δT − δT_trim)² dt is integrated in the
aircraft's FCS at the full rate (see the aircraft XML), from the equilibrium at the agent's
current height (the reference's trim, written to ``fcs/elevator-trim-rad`` at every controller
tick), so a run with telemetry off flies exactly as one with it on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from coland.controllers import signals as sig
from coland.controllers.base import Controller, clip_kernel
from coland.harness.atmosphere import Atmosphere
from coland.harness.events import Events
from coland.harness.faults import DETECTED_KINDS, POSITION_PROPERTY
from coland.harness.fdm import EXTRA, BatchIO
from coland.harness.fleet import Fleet, trim_schedule
from coland.harness.outcome import Outcome, StepResult
from coland.harness.period import step_agent_major
from coland.harness.scenario import Scenario
from coland.harness.sensors import Sensors
from coland.harness.stack import Stack, build_stack
from coland.harness.telemetry import Recorder, TelemetryLog
from coland.harness.termination import (
    ENVELOPE_REASONS,
    FLYING,
    MISSED_APPROACH,
    TIME_LIMIT,
    classify_contact,
    envelope_arrays,
    envelope_kernel,
)


def _probes(controllers: Sequence[Controller]) -> tuple[list[tuple[Controller, int, int]],
                                                         tuple[str, ...]]:
    """The telemetry columns the controllers declare (``TELEMETRY`` + ``telemetry()``), in
    stack order: (controller, first column, number of columns) per contributor, and the names."""
    probes, names = [], []
    for c in controllers:
        cols = tuple(getattr(c, "TELEMETRY", ()) or ())
        if cols and callable(getattr(c, "telemetry", None)):
            probes.append((c, len(names), len(cols)))
            names += cols
    return probes, tuple(names)


NEAR_GROUND_M = 3.0  # below this CG height the state is kept at every tick (touchdown row)
class Simulator:
    """One scenario's flight, stepped one controller period at a time.

    Args:
        scenario: What to fly.
        fleet: FDMs to reuse (checked: same aircraft, agent count and time step); built when
            None or when they do not fit.
        longitudinal: A controller instance to fly instead of the scenario's (the protocol of
            :class:`coland.controllers.base.Controller`).
        record: Record telemetry (``telemetry()`` after the run); a flight without it flies
            exactly the same.

    Raises:
        ScenarioError: the aircraft or a user's controller cannot be built (one line).
    """

    def __init__(self, scenario: Scenario, *, fleet: Fleet | None = None,
                 longitudinal: Controller | None = None, record: bool = True) -> None:
        self.scenario = scenario
        self.fleet = Fleet.for_scenario(scenario, fleet)
        self._longitudinal = longitudinal
        self._record = record
        self.stack: Stack | None = None
        self._tick = -1

    # -- the step contract ------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> StepResult:
        """Put every agent at its initial condition with fresh controllers (a new stack).

        ``seed``: accepted for the Gymnasium-style contract; a flight is deterministic and its
        random streams (JSBSim's turbulence, one per agent) are seeded from ``scenario.seed``,
        so a seed other than None or the scenario's is an error.
        """
        sc = self.scenario
        if seed is not None and seed != sc.seed:
            raise ValueError(f"seed {seed} differs from the scenario's seed {sc.seed}: set it "
                             "in the scenario (scenario.replace(seed=...))")
        self.stack = build_stack(sc, self._longitudinal)
        n = len(sc.agents)
        T, self._trims = self.fleet.reset(sc)
        agents = self.fleet.agents
        self._X = np.zeros((n, len(sig.STATE)))
        self._XE = np.zeros((n, len(EXTRA)))
        self._active = list(range(n))
        self._io = BatchIO(agents, self._active)
        self._one = [BatchIO(agents, [i]) for i in range(n)]  # per agent (agent-major ticks)
        self._io.read_state(self._X)
        self._sensors = (None if sc.sensors is None else
                         Sensors(sc.sensors, sc.seed, n, sc.rate_hz // sc.controller.rate_divisor,
                                 [a.sensor_bias for a in sc.agents]))
        self._Xm = self._X if self._sensors is None else self._sensors.reset(self._X)
        self._U = T.copy()
        self.stack.reference.reset(self._Xm, trim_schedule(sc))
        for c in self.stack.controllers:
            c.reset(T)
        # the controllers' columns, then the reference layer's (measured feedback: link ages)
        self._probes, columns = _probes([*self.stack.controllers, self.stack.reference])
        self._G = np.full((n, len(columns)), np.nan)
        self._R = self.stack.reference.reference(self._Xm, 0.0)
        self._missed = getattr(self.stack.reference, "missed_approach", None)
        self._ended = getattr(self.stack.reference, "agent_ended", None)
        # fault detection (faults.py): faults to report, and the controllers that listen
        self._fdi = [j for j, f in enumerate(sc.faults) if f.kind in DETECTED_KINDS]
        self._failed = [h for c in self.stack.controllers
                        if callable(h := getattr(c, "actuator_failed", None))]
        self._status = [FLYING] * n
        self._end_tick = [sc.n_ticks] * n
        self._lim, self._obst = envelope_arrays(sc)
        self._clearance = np.full(n, np.nan)
        self._codes = np.zeros(n, dtype=np.int64)
        self._rec = (Recorder(n, n * (sc.n_ticks // sc.log_divisor + 2), columns,
                              measured=self._sensors is not None) if self._record else None)
        self._Xlog = np.zeros((n, 0)) if self._sensors is None else self._Xm
        self._Xpre = np.zeros_like(self._X)
        self._XEpre = np.zeros_like(self._XE)
        self._low: list[int] = []
        self._near: BatchIO | None = None
        self._air = Atmosphere(sc.atmosphere)
        self._ev = Events(sc, self._air)
        self._tick = 0
        self._closed = False
        self._cdiv, self._ldiv = sc.controller.rate_divisor, sc.log_divisor
        self._dt, self._n_ticks = sc.dt_s, sc.n_ticks
        self._max_sink = sc.limits.max_sink_rate_mps
        return self._result()

    def step(self) -> StepResult:
        """Advance one controller period (or to the end of the flight)."""
        if self._tick < 0:
            raise RuntimeError("call reset() before step()")
        if self._closed:
            raise RuntimeError("the flight is over: call reset() to fly again")
        stop = self._period(self._tick)
        if stop >= 0:
            self._tick = stop + 1
            self._close()
        else:
            self._tick += self._cdiv
        return self._result()

    def run(self) -> Outcome:
        """Reset, fly to the end and return the outcome (the same ticks as stepping to the end,
        without a StepResult per controller period)."""
        self.reset()
        period, cdiv = self._period, self._cdiv
        tick = 0
        while (stop := period(tick)) < 0:
            tick += cdiv
        self._tick = stop + 1
        self._close()
        return self.outcome()

    # -- results ----------------------------------------------------------------------------

    @property
    def state(self) -> np.ndarray:
        """The last snapshot of every agent (layout ``signals.STATE``; read-only use)."""
        return self._X

    @property
    def measured(self) -> np.ndarray:
        """The last measured snapshot, what the reference and the controllers saw (layout
        ``signals.STATE``; the true :attr:`state` itself without ``[sensors]``)."""
        return self._Xm

    @property
    def reference(self) -> np.ndarray:
        """The references of the last controller tick (layout ``signals.REF``)."""
        return self._R

    @property
    def commands(self) -> np.ndarray:
        """The commands in force (layout ``signals.CMD``, after clipping)."""
        return self._U

    def outcome(self) -> Outcome:
        """Per agent: termination reason, end tick, trim point and obstacle clearance."""
        clr = [None if math.isnan(c) else float(c) for c in self._clearance]
        return Outcome(termination=list(self._status), end_tick=list(self._end_tick),
                       trims=list(self._trims), min_obstacle_clearance_m=clr,
                       fault_ticks=list(self._ev.fault_ticks),
                       gust_ticks=[list(g) for g in self._ev.gust_ticks])

    def telemetry(self) -> pd.DataFrame:
        """The telemetry table of the finished flight (columns: ``harness.telemetry``)."""
        if self._rec is None:
            raise RuntimeError("telemetry was not recorded (record=False)")
        if not self._closed:
            raise RuntimeError("the flight is not over yet")
        log = TelemetryLog(self.scenario.agent_ids, extra_columns=self._rec.extra_columns)
        self._rec.emit(log, self.scenario.dt_s)
        return log.to_frame()

    def _result(self) -> StepResult:
        st = tuple(self._status)
        term = np.array([s not in (FLYING, TIME_LIMIT) for s in st])
        trunc = np.array([s == TIME_LIMIT for s in st])
        return StepResult(tick=max(self._tick, 0), time_s=max(self._tick, 0) * self.scenario.dt_s,
                          status=st, terminated=term, truncated=trunc)

    # -- the tick loop ----------------------------------------------------------------------

    def _finish(self, i: int, tick: int, reason: str, read: bool = True) -> None:
        self._status[i] = reason
        self._end_tick[i] = tick
        if self._ended is not None:  # the reference layer stops hearing from it
            self._ended(i, reason)
        if self._rec is not None:
            if read:
                BatchIO(self.fleet.agents, [i]).read_extra(self._XE)
            self._probe()
            self._rec.add_final(tick, i, self._X, self._XE, self._R, self._G, self._Xlog,
                                reason)

    def _probe(self) -> None:
        G = self._G
        for c, start, k in self._probes:
            G[:, start:start + k] = c.telemetry()

    def _period(self, t0: int) -> int:
        """The controller period of ticks t0 … t0 + cdiv − 1 (t0 a controller tick): the tick
        the flight stopped at (no agent left, or the time limit), or −1 when it goes on.

        Agent-major (module note) unless a fault or gust is still to come or a jam still moves
        (they fire per tick, across agents): then tick by tick."""
        if self._control(t0):
            return t0
        end = min(t0 + self._cdiv, self._n_ticks + 1)
        ev = self._ev
        if ev.pending or ev.jams or end - t0 == 1:
            for tick in range(t0, end):
                if self._tick_major(tick):
                    return tick
            return -1
        return self._agent_major(t0, end)

    def _advance(self, tick: int) -> bool:
        """One FDM tick, tick-major; True when the flight is over (no agent left, or the time
        limit)."""
        if tick % self._cdiv == 0 and self._control(tick):
            return True
        return self._tick_major(tick)

    def _control(self, tick: int) -> bool:
        """Steps 1–4 at a controller tick; True when no agent is left."""
        agents = self.fleet.agents
        cdiv, dt = self._cdiv, self._dt
        X, active, ev = self._X, self._active, self._ev
        self._io.read_state(X)
        if envelope_kernel(X, self._io.rows, self._lim, self._obst, self._clearance,
                           self._codes):
            for i in [int(r) for r in self._io.rows if self._codes[r]]:
                self._finish(i, tick, ENVELOPE_REASONS[self._codes[i]])
                active.remove(i)
            if not active:
                return True
            self._io = BatchIO(agents, active)
        if self._air.sheared:  # the wind at each agent's height, held to the next tick
            self._air.write_wind(agents, self._io.rows, X[:, sig.H])
        Xm = X if self._sensors is None else self._sensors.measure(X, self._io.rows,
                                                                   tick // cdiv)
        self._R = R = self.stack.reference.reference(Xm, tick * dt)
        if self._missed is not None and self._missed_approach(Xm, tick):
            return True
        if self._fdi:
            self._detect(tick)
        for c in self.stack.controllers:
            c.step(Xm, R, self._U, dt * cdiv)
        clip_kernel(self._U)
        self._io.write(self._U, R)  # and R's trim: J1, J2 count from the equilibrium here
        for struck in ev.struck:  # commands a fault holds override the controllers'
            struck.hold()
        return False

    def _detect(self, tick: int) -> None:
        """Fault detection: tell the controllers (``actuator_failed``) of every fault that
        struck at least its ``detect_after_s`` ago, with its actuator's position now."""
        sc = self.scenario
        for j in list(self._fdi):
            struck = self._ev.fault_ticks[j]
            f = sc.faults[j]
            if struck is None or tick < struck + round(f.detect_after_s * sc.rate_hz):
                continue
            self._fdi.remove(j)
            i = sc.agent_ids.index(f.agent)
            pos = float(self.fleet.agents[i].fdm[POSITION_PROPERTY[f.actuator]])
            for hook in self._failed:
                hook(i, f.actuator, pos)

    def _tick_major(self, tick: int) -> bool:
        """Steps 5–6 of one FDM tick for every agent (after :meth:`_control` at a controller
        tick); True when the flight is over."""
        agents = self.fleet.agents
        cdiv, ldiv, n_ticks = self._cdiv, self._ldiv, self._n_ticks
        X, XE, active, rec, ev = self._X, self._XE, self._active, self._rec, self._ev
        if ev.pending:
            ev.fire(tick, agents, self._status, self._U)
        if ev.jams:
            ev.jam()
        io = self._io
        if rec is not None and tick % ldiv == 0 and tick < n_ticks:  # last row: _finish()
            if tick % cdiv:
                io.read_state(X)  # between controller ticks: commands and reference are held
            io.read_extra(XE)
            self._probe()
            rec.add(tick, io.rows, X, XE, self._R, self._G, self._Xlog)
        if tick == n_ticks:
            return True
        if tick % cdiv == 0:  # agents close to the ground: keep their state of every tick
            self._low = [i for i in active if X[i, sig.H] < NEAR_GROUND_M]
            self._near = BatchIO(agents, self._low) if self._low else None
        near, low = self._near, self._low
        if near is not None:
            near.read_state(self._Xpre)
            near.read_extra(self._XEpre)
        for run in io.steppers:
            run()
        if io.any_contact():
            if self._touched(tick, io.contact_rows(), low if near is not None else []):
                return True
            self._io = BatchIO(agents, active)
            self._low = [i for i in low if i in active]
            self._near = BatchIO(agents, self._low) if self._low else None
        return False

    def _touched(self, tick: int, touched: list[int], low: list[int]) -> bool:
        """End the agents whose wheels or structure touched in the step of ``tick`` (their FDMs
        still just after that step); ``low``: the agents whose state before it was kept. True
        when no agent is left."""
        X, XE, active = self._X, self._XE, self._active
        one = BatchIO(self.fleet.agents, touched)
        one.read_state(X)
        one.read_extra(XE)
        for i in touched:
            if i in low:
                # classify on the contact flags, but log and measure the last state before
                # the wheels touched: after the step the gear force has already acted
                reason = classify_contact(self._Xpre[i], XE[i], self._max_sink)
                X[i], XE[i] = self._Xpre[i], self._XEpre[i]
                self._finish(i, tick, reason, read=False)
            else:
                reason = classify_contact(X[i], XE[i], self._max_sink)
                self._finish(i, tick + 1, reason, read=False)
            active.remove(i)
        return not active

    def _agent_major(self, t0: int, end: int) -> int:
        """Steps 5–6 for the ticks t0 … end − 1 of one controller period, agent by agent: each
        FDM runs through the whole period (its contact checked after every step) before the
        next one starts, then the period's rows and contacts are replayed in tick order, so
        the recorder, the reference's ``agent_ended`` and the snapshots see exactly what tick
        by tick would give (module note). The tick it stopped at, or −1."""
        X, XE, active, rec, n_ticks = self._X, self._XE, self._active, self._rec, self._n_ticks
        ldiv = self._ldiv
        last = min(end, n_ticks)  # the last tick stepped is last − 1
        logs = ([t for t in range(t0 + 1, last) if t % ldiv == 0] if rec is not None else [])
        if rec is not None and t0 % ldiv == 0 and t0 < n_ticks:
            self._io.read_extra(XE)
            self._probe()
            rec.add(t0, self._io.rows, X, XE, self._R, self._G, self._Xlog)
        low = [i for i in active if X[i, sig.H] < NEAR_GROUND_M]
        self._low, self._near = low, None
        staged = {t: (X.copy(), XE.copy()) for t in logs}
        hit = step_agent_major(active, self._io.steppers, self._io.contacts, self._one, t0, last,
                               staged, low, self._Xpre, self._XEpre)
        if not hit and not logs:
            return n_ticks if end > n_ticks else -1
        for t in range(t0, end):
            if t in staged:  # a telemetry row between controller ticks
                rows = np.asarray(active, dtype=np.intp)
                Xs, XEs = staged[t]
                X[rows], XE[rows] = Xs[rows], XEs[rows]
                self._probe()
                rec.add(t, rows, X, XE, self._R, self._G, self._Xlog)
            if t == n_ticks:
                return t
            if t in hit:
                if self._touched(t, sorted(hit[t]), low):
                    return t
        if hit:
            self._io = BatchIO(self.fleet.agents, active)
        return -1

    def _missed_approach(self, Xm: np.ndarray, tick: int) -> bool:
        """End the active agents the reference layer's ``missed_approach`` flags; True when
        none is left."""
        flags = np.asarray(self._missed(Xm), dtype=bool)
        if flags.shape != (len(Xm),):
            raise ValueError(f"the reference's missed_approach(X) returned shape {flags.shape}, "
                             f"expected ({len(Xm)},): one bool per agent")
        gone = [i for i in self._active if flags[i]]
        for i in gone:
            self._finish(i, tick, MISSED_APPROACH)
            self._active.remove(i)
        if gone and self._active:
            self._io = BatchIO(self.fleet.agents, self._active)
        return not self._active

    def _close(self) -> None:
        """End the flight: agents still flying are truncated at the time limit."""
        if self._active:
            self._io.read_state(self._X)  # the final tick need not be a controller tick
        for i in list(self._active):
            self._finish(i, self.scenario.n_ticks, TIME_LIMIT)
        self._active.clear()
        self._closed = True
