"""Flights in measured feedback for the tests, with what every agent heard at every controller
tick (``coordination.feedback = "measured"``, :mod:`coland.controllers.measured`).

:func:`fly` steps a :class:`coland.harness.simulator.Simulator` by hand and, after every
controller period, copies the true state of every agent (``sim.state``) and what its
coordination law used (``sim.stack.reference._mf``: ``leader_of``, ``n_used``, ``age_used``,
``hcons``) into a :class:`Trace`; ``actions`` run at given times (an agent ending, say). The
telemetry table and the metrics are the ones ``coland.api.simulate`` would give.

:func:`measured_scenario` is scenario 1 or 2 (still air, as shipped) in measured feedback, with
optional lower starts (:data:`LOW_START_M`: the same 100 m / 50 m spread as Table 4, 300 m
lower, so a landing takes ~120 s of flight instead of ~240 s) and link overrides.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from coland.api import metrics_for
from coland.controllers import signals as sig
from coland.controllers.links import EdgeOverride, LinksConfig
from coland.harness.outcome import Outcome
from coland.harness.scenario import Scenario, load_scenario
from coland.harness.simulator import Simulator

LOW_START_M = (260.0, 160.0, 210.0)
"""Scenario 1's 560 / 460 / 510 m, 300 m lower: the same spread, half the flight."""


def edge(sender: str, receiver: str, down_at_s: float) -> EdgeOverride:
    """A ``[[coordination.links.edge]]`` entry that kills ``sender → receiver`` at a time."""
    return EdgeOverride(from_=sender, to=receiver, down_at_s=down_at_s)


def measured_scenario(base: str = "scenario1", *, duration_s: float | None = None,
                      altitudes_m: Sequence[float] | None = None,
                      x_m: Sequence[float] | None = None,
                      edges: Sequence[EdgeOverride] = (), rate_hz: float = 40.0,
                      latency_s: float = 0.0, links: bool = True,
                      **coordination: object) -> Scenario:
    """``base`` with ``coordination.feedback = "measured"``; ``links``: a ``[coordination.links]``
    table (``rate_hz``, ``latency_s``, ``edges``) or, False, none (ideal links); other keywords
    replace fields of ``coordination``; ``altitudes_m`` / ``x_m``: the agents' starts."""
    sc = load_scenario(base)
    table = (LinksConfig(rate_hz=rate_hz, latency_s=latency_s, edge=tuple(edges))
             if links else None)
    c = dataclasses.replace(sc.coordination, feedback="measured", links=table, **coordination)
    agents = list(sc.agents)
    if altitudes_m is not None:
        agents = [dataclasses.replace(a, altitude_m=float(h))
                  for a, h in zip(agents, altitudes_m, strict=True)]
    if x_m is not None:
        agents = [dataclasses.replace(a, x_m=float(x)) for a, x in zip(agents, x_m, strict=True)]
    sc = sc.replace(coordination=c, agents=tuple(agents))
    return sc if duration_s is None else sc.replace(duration_s=duration_s)


@dataclass
class Trace:
    """One flight, per controller period (rows) and agent (columns), in scenario order."""

    t_s: np.ndarray
    """the time of each row's controller tick, when the laws ran [s]"""
    h_m: np.ndarray
    x_m: np.ndarray
    speed_mps: np.ndarray
    speed_ref_mps: np.ndarray
    leader: np.ndarray
    heard: np.ndarray
    age_s: np.ndarray
    status: list[tuple[str, ...]]
    outcome: Outcome
    telemetry: pd.DataFrame
    metrics: dict
    dt_s: float

    def at(self, t_s: float) -> int:
        """The row of the first controller period at or after ``t_s``."""
        return int(np.searchsorted(self.t_s, t_s - 1e-9))

    def window(self, t0: float, t1: float = np.inf) -> slice:
        """The rows with t0 <= t < t1."""
        return slice(self.at(t0), self.at(t1) if np.isfinite(t1) else len(self.t_s))

    def flying(self, i: int) -> np.ndarray:
        """Per row: whether agent i was still flying."""
        return np.array([s[i] == "flying" for s in self.status])

    def touchdown_s(self) -> list[float]:
        """Each agent's end time [s] (its end tick × dt)."""
        return [tick * self.dt_s for tick in self.outcome.end_tick]


Action = Callable[[Simulator], None]


def fly(sc: Scenario, actions: Mapping[float, Action] | None = None) -> Trace:
    """Fly ``sc`` to the end, one controller period at a time; ``actions[t](sim)`` runs once,
    just before the first controller tick at or after t (the first law that can see it)."""
    sim = Simulator(sc)
    res = sim.reset()
    mf = sim.stack.reference._mf
    assert mf is not None, "not measured feedback"
    todo = sorted((actions or {}).items())
    rows: dict[str, list] = {k: [] for k in ("t", "h", "x", "V", "Vr", "L", "n", "age")}
    status = []
    while not res.done:
        res = sim.step()
        X, R = sim.state, sim.reference
        rows["t"].append((mf.tick - 1) / mf.rate_hz)  # the controller tick of the law
        rows["h"].append(X[:, sig.H].copy())
        rows["x"].append(X[:, sig.X_].copy())
        rows["V"].append(X[:, sig.V].copy())
        rows["Vr"].append(R[:, sig.SPEED_REF].copy())
        rows["L"].append(mf.leader_of.copy())
        rows["n"].append(mf.n_used.copy())
        rows["age"].append(mf.age_used.copy())
        status.append(res.status)
        while todo and res.time_s >= todo[0][0] - 1e-9:
            todo.pop(0)[1](sim)
    df = sim.telemetry()
    a = {k: np.array(v) for k, v in rows.items()}
    return Trace(t_s=a["t"], h_m=a["h"], x_m=a["x"], speed_mps=a["V"], speed_ref_mps=a["Vr"],
                 leader=a["L"].astype(int), heard=a["n"], age_s=a["age"], status=status,
                 outcome=sim.outcome(), telemetry=df, metrics=dict(metrics_for(df, sc)),
                 dt_s=sc.dt_s)
