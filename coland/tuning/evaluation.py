"""One evaluation of the tuning problem: 10 fuzzy parameters → fly the scenarios → F, G, reason.

:func:`evaluate_one` is the whole evaluation of one decision vector ``x`` (``spec.VARIABLES``
order): it flies every scenario with the fuzzy allocator on ``x``, without writing anything,
and returns an :class:`Evaluation`:

* ``F = [J1, J2]`` of eq. (8), ∫Δδe² dt and ∫Δδ_T² dt [deg²·s] summed over the agents (the
  metrics' ``J1_total`` / ``J2_total``) and over the scenarios;
* ``G``: one column per row of Table 2 (:mod:`coland.analysis.requirements`), G ≤ 0 feasible;
* the raw constraint values, the reason of an infeasible one ("" when feasible), the wall time.

A flight that crashes, diverges or does not land, and even an exception inside the simulation,
is an *infeasible evaluation with its reason*, never an exception that stops the optimisation
(only ``KeyboardInterrupt``/``SystemExit`` propagate). J1/J2 that are not finite numbers
become :data:`F_FAIL`.

Each process keeps its FDMs (:data:`_FLEETS`, keyed by aircraft, number of agents and dt):
built once, reset for every evaluation. A reset FDM flies bit-identically, so an evaluation
depends only on ``x``, whatever process makes it (:mod:`.executors`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coland.analysis import requirements as cons
from coland.api import simulate
from coland.harness.scenario import Scenario
from coland.harness.simulator import Fleet

F_FAIL = 1.0e12
"""Objective value of an evaluation whose J1 or J2 is not a finite number [deg²·s]."""

OBJECTIVES: tuple[str, ...] = ("J1", "J2")

WORKER_DIED = "worker died (twice)"
"""Reason of an evaluation whose worker process died on its first attempt and on its retry."""

FleetCache = dict[tuple[str, int, float], Fleet]

_FLEETS: FleetCache = {}
"""This process's FDMs, keyed by (aircraft, number of agents, dt): built once, reset per run."""


@dataclass(frozen=True)
class Evaluation:
    """The outcome of flying one decision vector.

    Attributes:
        x: The decision vector (10,), spec order.
        F: [J1, J2] summed over agents and scenarios [deg²·s].
        G: Table 2's columns (len ``requirements.N_CONSTR``), G ≤ 0 feasible.
        raw: Raw value of each Table 2 row in its unit (NaN where it does not apply).
        reason: Why it is infeasible ("" when feasible: every G ≤ 0 and every flight landed).
        wall_s: Wall time of the evaluation [s] (the only field that varies between reruns).
    """

    x: np.ndarray
    F: np.ndarray
    G: np.ndarray
    raw: dict[str, float]
    reason: str
    wall_s: float

    @property
    def feasible(self) -> bool:
        """No reason to be infeasible (an infeasible evaluation always says why)."""
        return self.reason == ""


@dataclass(frozen=True)
class FlyScenarios:
    """The evaluation task that executors run: ``FlyScenarios(scs)(x) == evaluate_one(x, scs)``
    with the calling process's FDM cache (picklable: it travels to worker processes)."""

    scenarios: tuple[Scenario, ...]

    def __call__(self, x: np.ndarray) -> Evaluation:
        """Evaluate ``x``."""
        return evaluate_one(x, self.scenarios)


def _fleet_for(sc: Scenario, cache: FleetCache) -> tuple[tuple[str, int, float], Fleet]:
    key = (sc.aircraft, len(sc.agents), sc.dt_s)
    if key not in cache:
        cache[key] = Fleet(*key)
    return key, cache[key]


def evaluate_one(x: np.ndarray, scenarios: Sequence[Scenario],
                 fleet_cache: FleetCache | None = None) -> Evaluation:
    """Fly ``scenarios`` with the fuzzy allocator on ``x`` and assess the flights.

    Args:
        x: The 10 decision variables (spec order).
        scenarios: Scenarios to fly, in order (resolved objects).
        fleet_cache: FDMs to reuse, keyed by (aircraft, agents, dt); this process's cache when
            None. A fleet whose run raised is dropped (its state is unknown) and rebuilt next time.

    Returns:
        The evaluation; never raises for a bad flight or a failing simulation.
    """
    t0 = time.perf_counter()
    cache = _FLEETS if fleet_cache is None else fleet_cache
    x = np.asarray(x, dtype=float).copy()
    flights = []
    F = np.zeros(len(OBJECTIVES))
    try:
        for sc in scenarios:
            key, fleet = _fleet_for(sc, cache)
            try:
                res = simulate(sc, params=x, fleet=fleet)
            except Exception:
                cache.pop(key, None)
                raise
            flights.append((sc.name, res.telemetry, res.metrics))
            for k, name in enumerate(OBJECTIVES):
                v = res.metrics["fleet"][f"{name}_total"]
                F[k] += math.nan if v is None else v
        assessment = cons.assess(flights)
    except Exception as exc:  # noqa: BLE001 - any failure is an infeasible evaluation
        msg = " ".join(str(exc).split())
        assessment = cons.failed_assessment(f"error: {type(exc).__name__}: {msg}")
        F[:] = math.nan
    if not np.all(np.isfinite(F)):
        F = np.where(np.isfinite(F), F, F_FAIL)
        if not assessment.failure:
            assessment = cons.Assessment(raw=assessment.raw, G=cons.G_FAIL + np.maximum(
                assessment.G, 0.0), failure="not a number: J1/J2")
    return Evaluation(x=x, F=F, G=assessment.G, raw=assessment.raw, reason=assessment.reason,
                      wall_s=time.perf_counter() - t0)


def died_evaluation(x: np.ndarray, reason: str = WORKER_DIED) -> Evaluation:
    """The infeasible evaluation of an ``x`` whose worker died (no flight: G = G_FAIL)."""
    a = cons.failed_assessment(reason)
    return Evaluation(x=np.asarray(x, dtype=float).copy(), F=np.full(len(OBJECTIVES), F_FAIL),
                      G=a.G, raw=a.raw, reason=a.reason, wall_s=0.0)


__all__ = ["F_FAIL", "OBJECTIVES", "WORKER_DIED", "Evaluation", "FleetCache", "FlyScenarios",
           "died_evaluation", "evaluate_one"]
