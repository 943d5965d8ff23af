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
3. the controllers compute the commands ``U`` for all agents at once (batched arrays);
4. commands are clipped to the actuator limits and written (held until the next controller tick);
5. a telemetry row per active agent is recorded (every ``log_divisor`` ticks): the state at t,
   the reference and the commands in force at t (set at the last controller tick);
6. every active FDM advances one dt; its contact flag is checked at every tick, so touchdown and
   strikes are caught at the tick they happen. The agent's last row is its state at the last
   tick before the contact (kept at every tick below 3 m): after the step that made contact the
   gear force has already slowed the sink, so that row is the honest touchdown state.
Steps 5–6 repeat for every FDM tick of the period.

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
import pandas as pd

from coland.controllers import signals as sig
from coland.controllers.base import Controller, clip_kernel
from coland.harness.atmosphere import Atmosphere
from coland.harness.events import Events
from coland.harness.fdm import EXTRA, BatchIO
from coland.harness.fleet import Fleet, trim_schedule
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
from coland.harness.trim import TrimPoint


@dataclass
class Outcome:
    """What a flight ended with, per agent (in scenario order)."""

    termination: list[str]
    end_tick: list[int]
    trims: list[TrimPoint]
    min_obstacle_clearance_m: list[float | None] = field(default_factory=list)
    #: per ``scenario.faults`` entry: the tick it struck at (None: it never struck)
    fault_ticks: list[int | None] = field(default_factory=list)
    #: per ``scenario.atmosphere.gusts`` entry, per agent: the tick it started on that agent
    #: (None: not on that agent, or never)
    gust_ticks: list[list[int | None]] = field(default_factory=list)


@dataclass(frozen=True)
class StepResult:
    """What one ``Simulator.step()`` reports, per agent in scenario order.

    ``terminated[i]``: agent i's flight ended by itself (landed, crash, strike, divergence);
    ``truncated[i]``: it was stopped by the time limit; ``status[i]``: ``flying`` or the
    termination reason. ``done``: no agent flies any more (the run is over).
    """

    tick: int
    time_s: float
    status: tuple[str, ...]
    terminated: np.ndarray
    truncated: np.ndarray

    @property
    def done(self) -> bool:
        """Whether every agent's flight has ended."""
        return bool(np.all(self.terminated | self.truncated))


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
        self._io.read_state(self._X)
        self._sensors = (None if sc.sensors is None else
                         Sensors(sc.sensors, sc.seed, n, sc.rate_hz // sc.controller.rate_divisor,
                                 [a.sensor_bias for a in sc.agents]))
        self._Xm = self._X if self._sensors is None else self._sensors.reset(self._X)
        self._U = T.copy()
        self.stack.reference.reset(self._Xm, trim_schedule(sc))
        for c in self.stack.controllers:
            c.reset(T)
        self._probes, columns = _probes(self.stack.controllers)
        self._G = np.full((n, len(columns)), np.nan)
        self._R = self.stack.reference.reference(self._Xm, 0.0)
        self._missed = getattr(self.stack.reference, "missed_approach", None)
        self._ended = getattr(self.stack.reference, "agent_ended", None)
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
        sc = self.scenario
        cdiv, n_ticks = sc.controller.rate_divisor, sc.n_ticks
        while True:
            stop = self._advance(self._tick)
            self._tick += 1
            if stop or self._tick > n_ticks:
                self._close()
                break
            if self._tick % cdiv == 0:
                break
        return self._result()

    def run(self) -> Outcome:
        """Reset, fly to the end and return the outcome (the same ticks as stepping to the end,
        without a StepResult per controller period)."""
        self.reset()
        advance = self._advance
        tick, n_ticks = 0, self.scenario.n_ticks
        while not advance(tick) and tick < n_ticks:
            tick += 1
        self._tick = tick + 1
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

    def _advance(self, tick: int) -> bool:
        """One FDM tick; True when the flight is over (no agent left, or the time limit)."""
        agents = self.fleet.agents
        cdiv, ldiv, dt, n_ticks = self._cdiv, self._ldiv, self._dt, self._n_ticks
        X, XE, active, rec, ev = self._X, self._XE, self._active, self._rec, self._ev
        if tick % cdiv == 0:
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
            for c in self.stack.controllers:
                c.step(Xm, R, self._U, dt * cdiv)
            clip_kernel(self._U)
            self._io.write(self._U, R)  # and R's trim: J1, J2 count from the equilibrium here
            for struck in ev.struck:  # commands a fault holds override the controllers'
                struck.hold()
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
            touched = io.contact_rows()
            one = BatchIO(agents, touched)
            one.read_state(X)
            one.read_extra(XE)
            for i in touched:
                if near is not None and i in low:
                    # classify on the contact flags, but log and measure the last state before
                    # the wheels touched: after the step the gear force has already acted
                    reason = classify_contact(self._Xpre[i], XE[i], self._max_sink)
                    X[i], XE[i] = self._Xpre[i], self._XEpre[i]
                    self._finish(i, tick, reason, read=False)
                else:
                    reason = classify_contact(X[i], XE[i], self._max_sink)
                    self._finish(i, tick + 1, reason, read=False)
                active.remove(i)
            if not active:
                return True
            self._io = BatchIO(agents, active)
            self._low = [i for i in low if i in active]
            self._near = BatchIO(agents, self._low) if self._low else None
        return False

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
