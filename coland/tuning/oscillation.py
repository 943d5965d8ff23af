"""The near-ground oscillation test of a front point (the paper's Figure 2 rule).

**The oscillation test** (:class:`OscillationCriteria`, per agent and per scenario). The
window is the agent's airborne rows (``status == "flying"``) that are below ``window_h_m``
(30 m) *and* within the last ``window_s`` (20 s) before its final row (touchdown): the flare and
the last seconds of the approach. Two signals are examined there:

* the pitch rate q [deg/s];
* the vertical-speed error ḣ − ḣ_ref [m/s] (the derivative of the altitude error h − h_ref:
  an altitude that oscillates about its reference shows up here first and without the offset
  that the flare's h error carries).

A *reversal* is counted with a hysteresis band (a Schmitt trigger): the signal must leave
±band on one side and then leave it on the other side, so ripple inside the band and a single
excursion are not counted. The agent **oscillates** when either signal has more than
``max_reversals`` (1) reversals: a single reversal is one corrective pitch (e.g. flare onset,
then pitch-down), two are a full period (+, −, +), i.e. an oscillation. Bands: q 0.5 deg/s,
ḣ − ḣ_ref 0.05 m/s (10 % of Table 2's 0.5 m/s ḣ bound). The simulation has no turbulence or
sensor noise, so the bands only have to exclude the numerical ripple of the fuzzy surface and
the 20 Hz telemetry. On a probe of the hand-tuned vector and 15 random vectors (the tests'
scenario1 from 30–40 m) the default and 13 random vectors had 0–1 reversals in every window,
two had 3 and 10 on q (flagged); two more whose q reversed 3–5 times in A2's initial transient
(it starts at 30 m) are not flagged, because that is more than 20 s before touchdown, which
is what the time bound of the window is for. The values are engineering choices, not the
paper's (it gives no number), calibrated on that small probe only; change them through
:class:`OscillationCriteria`.

:func:`check_candidate` flies a vector on the optimisation's scenarios with
``simulate(sc, params=x)`` and applies the test to every agent
(:func:`assess_flight`); :func:`oscillating` is the verdict, shared with
``docs/accept_tuned.py``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from coland.harness.scenario import Scenario


@dataclass(frozen=True)
class OscillationCriteria:
    """Thresholds of the near-ground oscillation test (module doc: values and reasons)."""

    window_h_m: float = 30.0
    window_s: float = 20.0
    q_band_degps: float = 0.5
    hdot_band_mps: float = 0.05
    max_reversals: int = 1


DEFAULT_CRITERIA = OscillationCriteria()
"""The module doc's thresholds."""


@dataclass(frozen=True)
class AgentCheck:
    """One agent's flight in one scenario, as the oscillation test saw it."""

    scenario: str
    agent: str
    termination: str
    n_rows: int
    q_reversals: int
    hdot_reversals: int


@dataclass(frozen=True)
class CandidateCheck:
    """A front point flown again: every agent's check, the verdict and the re-flown cost."""

    eval: int
    agents: tuple[AgentCheck, ...]
    landed: bool
    oscillates: bool
    J1: float
    J2: float
    error: str = ""

    @property
    def ok(self) -> bool:
        """Landed everywhere and no oscillation."""
        return self.landed and not self.oscillates and not self.error

    @property
    def max_reversals(self) -> int:
        """The largest reversal count over agents and both signals."""
        return max((max(a.q_reversals, a.hdot_reversals) for a in self.agents), default=0)

    def summary(self) -> str:
        """One line: verdict and the worst agent."""
        if self.error:
            return f"eval {self.eval}: flight failed ({self.error})"
        worst = max(self.agents, key=lambda a: max(a.q_reversals, a.hdot_reversals),
                    default=None)
        where = (f" (worst {worst.agent} in {worst.scenario}: q {worst.q_reversals}, "
                 f"hdot-hdot_ref {worst.hdot_reversals})") if worst is not None else ""
        verdict = ("does not land" if not self.landed else
                   "oscillates" if self.oscillates else "no oscillation")
        return f"eval {self.eval}: {verdict}, max reversals {self.max_reversals}{where}"


def reversals(values: np.ndarray, band: float) -> int:
    """Sign reversals of ``values`` with hysteresis ±``band`` (NaN ignored).

    The signal must be beyond +band (or −band) and later beyond the opposite side for one
    reversal to count; values inside the band never change the remembered side.
    """
    v = np.asarray(values, dtype=float)
    side = np.where(v > band, 1, np.where(v < -band, -1, 0))
    side = side[side != 0]
    return int(np.count_nonzero(side[1:] != side[:-1])) if side.size else 0


def assess_flight(telemetry: pd.DataFrame, scenario: str,
                  criteria: OscillationCriteria = OscillationCriteria()) -> list[AgentCheck]:
    """The oscillation test of every agent of one flight's telemetry table."""
    out = []
    for agent, d in telemetry.groupby("agent", sort=False):
        term = str(d["status"].iloc[-1])
        fl = d[d["status"] == "flying"]
        t_end = float(d["time_s"].iloc[-1])
        w = fl[(fl["h_m"] < criteria.window_h_m) & (fl["time_s"] >= t_end - criteria.window_s)]
        q = w["q_degps"].to_numpy(float)
        e = (w["hdot_mps"] - w["hdot_ref_mps"]).to_numpy(float)
        out.append(AgentCheck(scenario=scenario, agent=str(agent), termination=term,
                              n_rows=len(w), q_reversals=reversals(q, criteria.q_band_degps),
                              hdot_reversals=reversals(e, criteria.hdot_band_mps)))
    return out


def oscillating(agents: Sequence[AgentCheck], criteria: OscillationCriteria) -> bool:
    """Whether any agent's q or ḣ − ḣ_ref reverses more than ``criteria.max_reversals``."""
    return any(max(a.q_reversals, a.hdot_reversals) > criteria.max_reversals for a in agents)


def check_candidate(x: np.ndarray, scenarios: Sequence[Scenario], eval_index: int = -1,
                    criteria: OscillationCriteria = OscillationCriteria()) -> CandidateCheck:
    """Fly ``x`` on ``scenarios`` (nothing written) and apply the oscillation test."""
    from coland.analysis.metrics import LANDED
    from coland.api import simulate

    agents: list[AgentCheck] = []
    J = [0.0, 0.0]
    try:
        for sc in scenarios:
            res = simulate(sc, params=np.asarray(x, float))
            agents += assess_flight(res.telemetry, sc.name, criteria)
            for k, name in enumerate(("J1", "J2")):
                v = res.metrics["fleet"][f"{name}_total"]
                J[k] += math.nan if v is None else float(v)
    except Exception as exc:  # noqa: BLE001 - a failing flight is a rejected candidate
        return CandidateCheck(eval=eval_index, agents=tuple(agents), landed=False,
                              oscillates=False, J1=math.nan, J2=math.nan,
                              error=f"{type(exc).__name__}: {' '.join(str(exc).split())}")
    landed = all(a.termination == LANDED for a in agents)
    return CandidateCheck(eval=eval_index, agents=tuple(agents), landed=landed,
                          oscillates=oscillating(agents, criteria), J1=J[0], J2=J[1])


__all__ = ["DEFAULT_CRITERIA", "AgentCheck", "CandidateCheck", "OscillationCriteria",
           "assess_flight", "check_candidate", "oscillating", "reversals"]
