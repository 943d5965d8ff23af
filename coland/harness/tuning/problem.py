"""The tuning problem: 10 fuzzy parameters → fly the scenarios headless → F = [J1, J2], G (Table 2).

:func:`evaluate_one` is the whole evaluation of one decision vector ``x`` (``spec.VARIABLES``
order): it flies every scenario with the fuzzy allocator on ``x``, without writing anything,
and returns an :class:`Evaluation`:

* ``F = [J1, J2]`` of eq. (8), ∫Δδe² dt and ∫Δδ_T² dt [deg²·s] summed over the agents (the
  metrics' ``J1_total`` / ``J2_total``) and over the scenarios;
* ``G``: one column per row of Table 2 (:mod:`.constraints`), G ≤ 0 feasible;
* the raw constraint values, feasibility, the reason of an infeasible one, the wall time.

A flight that crashes, diverges or does not land, and even an exception inside the simulation,
is an *infeasible evaluation with its reason*, never an exception that stops the optimisation
(only ``KeyboardInterrupt``/``SystemExit`` propagate). J1/J2 that are not finite numbers
become :data:`F_FAIL`.

:class:`LandingProblem` is the pymoo problem (vectorised: one call evaluates a population).
With ``workers == 1`` rows are flown in this process; with more, in a ``spawn`` pool whose
workers each build their FDMs once (a per-process cache, :data:`_FLEETS`) and reset them for
every evaluation. ``Pool.map`` keeps the row order and each evaluation depends only on ``x``
(a reset FDM flies bit-identically), so results are identical whatever the number of workers.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from ...controllers.fuzzy import spec
from ..fleet import Fleet
from ..run import run_scenario
from ..scenario import Scenario
from . import constraints as cons

F_FAIL = 1.0e12
"""Objective value of an evaluation whose J1 or J2 is not a finite number [deg²·s]."""

OBJECTIVES: tuple[str, ...] = ("J1", "J2")

FleetCache = dict[tuple[str, int, float], Fleet]

_FLEETS: FleetCache = {}
"""This process's FDMs, keyed by (aircraft, number of agents, dt): built once, reset per run."""

_WORKER_SCENARIOS: tuple[Scenario, ...] = ()
"""The scenarios a pool worker flies (set by :func:`_init_worker`)."""


@dataclass(frozen=True)
class Evaluation:
    """The outcome of flying one decision vector.

    Attributes:
        x: The decision vector (10,), spec order.
        F: [J1, J2] summed over agents and scenarios [deg²·s].
        G: Table 2's columns (len ``constraints.N_CONSTR``), G ≤ 0 feasible.
        raw: Raw value of each Table 2 row in its unit (NaN where it does not apply).
        feasible: Every G ≤ 0 and every flight landed.
        reason: Why it is infeasible ("" when feasible).
        wall_s: Wall time of the evaluation [s] (the only field that varies between reruns).
    """

    x: np.ndarray
    F: np.ndarray
    G: np.ndarray
    raw: dict[str, float]
    feasible: bool
    reason: str
    wall_s: float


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
                res = run_scenario(sc, write=False, params=x, fleet=fleet, figures=False)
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
    failure = assessment.failure
    if not np.all(np.isfinite(F)):
        F = np.where(np.isfinite(F), F, F_FAIL)
        if not failure:
            failure = "not a number: J1/J2"
            assessment = cons.Assessment(raw=assessment.raw, G=cons.G_FAIL + np.maximum(
                assessment.G, 0.0), failure=failure)
    return Evaluation(x=x, F=F, G=assessment.G, raw=assessment.raw,
                      feasible=assessment.feasible, reason=assessment.reason,
                      wall_s=time.perf_counter() - t0)


def _init_worker(scenarios: tuple[Scenario, ...]) -> None:
    global _WORKER_SCENARIOS
    _WORKER_SCENARIOS = scenarios


def _worker_evaluate(x: np.ndarray) -> Evaluation:
    return evaluate_one(x, _WORKER_SCENARIOS)


class LandingProblem(Problem):
    """pymoo problem: 10 fuzzy parameters (spec bounds), 2 objectives, Table 2's 12 constraints.

    Args:
        scenarios: Scenarios every evaluation flies (at least one).
        workers: Processes evaluating rows (1 = in this process).

    The pool is created at the first evaluation and is not part of the pickled state (a
    checkpoint); after unpickling call :meth:`set_workers` (or just evaluate: a pool of the
    recorded size is made again). Use as a context manager or call :meth:`close`.
    """

    def __init__(self, scenarios: Sequence[Scenario], workers: int = 1) -> None:
        scs = tuple(scenarios)
        if not scs:
            raise ValueError("LandingProblem: expected at least one scenario, got none")
        super().__init__(n_var=len(spec.VARIABLES), n_obj=len(OBJECTIVES),
                         n_ieq_constr=cons.N_CONSTR, xl=spec.LOWER.copy(), xu=spec.UPPER.copy(),
                         vtype=float)
        self.scenarios = scs
        self.workers = 1
        self._pool: Any = None
        self._pending: list[Evaluation] = []
        self.set_workers(workers)

    def set_workers(self, workers: int) -> None:
        """Use ``workers`` processes from the next evaluation on (closes a running pool)."""
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
        if workers != self.workers:
            self.close()
        self.workers = workers

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        evals = self.evaluate_rows(X)
        out["F"] = np.array([e.F for e in evals])
        out["G"] = np.array([e.G for e in evals])

    def evaluate_rows(self, X: np.ndarray) -> list[Evaluation]:
        """Evaluate every row of X (n × 10) in order; the evaluations are also kept for
        :meth:`take_evaluations`."""
        rows = [np.asarray(r, dtype=float) for r in np.atleast_2d(X)]
        if self.workers == 1:
            evals = [evaluate_one(r, self.scenarios) for r in rows]
        else:
            if self._pool is None:
                ctx = multiprocessing.get_context("spawn")
                self._pool = ctx.Pool(self.workers, initializer=_init_worker,
                                      initargs=(self.scenarios,))
            evals = self._pool.map(_worker_evaluate, rows, chunksize=1)
        self._pending.extend(evals)
        return evals

    def take_evaluations(self) -> list[Evaluation]:
        """The evaluations made since the last call, in order (and forget them)."""
        out, self._pending = self._pending, []
        return out

    def close(self) -> None:
        """Stop the worker pool, if any."""
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> LandingProblem:
        """The problem itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the pool."""
        self.close()

    def __getstate__(self) -> dict[str, Any]:
        """Pickled state without the pool and pending evaluations (see the class doc)."""
        state = self.__dict__.copy()
        state["_pool"] = None
        state["_pending"] = []
        return state


__all__ = ["F_FAIL", "OBJECTIVES", "Evaluation", "LandingProblem", "evaluate_one"]
