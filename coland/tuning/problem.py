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
With ``workers == 1`` and no Dask, rows are flown in this process. With more workers, in a
``spawn`` ``ProcessPoolExecutor`` whose workers each build their FDMs once (a per-process
cache, :data:`_FLEETS`) and reset them for every evaluation. With ``dask``, each row is a task
on a Dask distributed cluster (an existing scheduler's address, or ``"local"``: a LocalCluster
of ``workers`` processes on 127.0.0.1); a Dask worker process keeps the same module-level
cache between tasks. Results are put back in row order and each evaluation depends only on
``x`` (a reset FDM flies bit-identically), so they are identical whatever the backend and the
number of workers.

A worker process that dies (killed, out of memory, a crash in native code) does not stop the
optimisation: the evaluation is retried once, alone, then recorded infeasible with reason
:data:`WORKER_DIED` (see :class:`LandingProblem`; :data:`KILL_HOOK_ENV` is the test hook).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import time
from collections import deque
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from coland.analysis import requirements as cons
from coland.api import run_scenario
from coland.controllers.fuzzy import spec
from coland.harness.scenario import Scenario
from coland.harness.simulator import Fleet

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


WORKER_DIED = "worker died (twice)"
"""Reason of an evaluation whose worker process died on its first attempt and on its retry."""

KILL_HOOK_ENV = "COLAND_TEST_KILL_ON"
"""Test hook (environment variable, read in worker processes only).

``COLAND_TEST_KILL_ON="I"`` makes the evaluation with running number ``I`` (history's ``eval``
column, 0-based) call ``os._exit(1)`` in its worker on its first attempt; ``"I:N"`` on its
first N attempts (``"I:2"``: it dies on the retry too and is marked :data:`WORKER_DIED`).
Several entries are comma-separated. The in-process path (``workers == 1``, no Dask) ignores
it. Unset, it costs one dictionary look-up per evaluation.
"""


def _kill_hook(index: int, attempt: int) -> None:
    spec_ = os.environ.get(KILL_HOOK_ENV, "")
    for item in filter(None, (s.strip() for s in spec_.split(","))):
        idx, _, times = item.partition(":")
        if int(idx) == index and attempt < (int(times) if times else 1):
            os._exit(1)


def _init_worker(scenarios: tuple[Scenario, ...]) -> None:
    global _WORKER_SCENARIOS
    _WORKER_SCENARIOS = scenarios


def _pool_evaluate(x: np.ndarray, index: int, attempt: int) -> Evaluation:
    """A pool task: the worker's scenarios (set by :func:`_init_worker`)."""
    _kill_hook(index, attempt)
    return evaluate_one(x, _WORKER_SCENARIOS)


def _dask_evaluate(x: np.ndarray, scenarios: tuple[Scenario, ...], index: int,
                   attempt: int) -> Evaluation:
    """A Dask task: the worker process's FDM cache (:data:`_FLEETS`) persists between tasks."""
    _kill_hook(index, attempt)
    return evaluate_one(x, scenarios)


def died_evaluation(x: np.ndarray, reason: str = WORKER_DIED) -> Evaluation:
    """The infeasible evaluation of an ``x`` whose worker died (no flight: G = G_FAIL)."""
    a = cons.failed_assessment(reason)
    return Evaluation(x=np.asarray(x, dtype=float).copy(), F=np.full(len(OBJECTIVES), F_FAIL),
                      G=a.G, raw=a.raw, feasible=False, reason=a.reason, wall_s=0.0)


class _Pool:
    """``workers`` spawn processes (ProcessPoolExecutor: a dead worker breaks it, detectably);
    rebuilt after a break."""

    def __init__(self, workers: int, scenarios: tuple[Scenario, ...]) -> None:
        self.workers = workers
        self.scenarios = scenarios
        self._ex: ProcessPoolExecutor | None = None
        self._owner: dict[Any, ProcessPoolExecutor] = {}

    def _executor(self) -> ProcessPoolExecutor:
        if self._ex is None:
            self._ex = ProcessPoolExecutor(self.workers,
                                           mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_init_worker, initargs=(self.scenarios,))
        return self._ex

    def capacity(self) -> int:
        return self.workers

    def submit(self, x: np.ndarray, index: int, attempt: int) -> Any:
        try:
            fut = self._executor().submit(_pool_evaluate, x, index, attempt)
        except BrokenProcessPool:
            self._drop(self._ex)
            fut = self._executor().submit(_pool_evaluate, x, index, attempt)
        self._owner[fut] = self._executor()
        return fut

    def wait(self, futures: Sequence[Any]) -> set[Any]:
        return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done

    def result(self, fut: Any) -> Evaluation:
        """The evaluation; :class:`_WorkerDiedError` when its worker died."""
        owner = self._owner.pop(fut, None)
        try:
            return fut.result()
        except BrokenProcessPool as exc:
            self._drop(owner)
            raise _WorkerDiedError(str(exc)) from exc

    def _drop(self, ex: ProcessPoolExecutor | None) -> None:
        """Forget the broken executor ``ex`` (if it is still the current one)."""
        if ex is not None and ex is self._ex:
            self._ex.shutdown(wait=False, cancel_futures=True)
            self._ex = None

    def close(self, kill: bool = False) -> None:
        """Shut the pool down; ``kill``: terminate running evaluations first (interrupt)."""
        self._owner.clear()
        if self._ex is not None:
            if kill:
                for proc in list((getattr(self._ex, "_processes", None) or {}).values()):
                    proc.terminate()
            self._ex.shutdown(wait=True, cancel_futures=True)
            self._ex = None


class _Dask:
    """A Dask ``Client``: on ``address``, or on a LocalCluster of ``workers`` processes
    (``address == "local"``; 127.0.0.1, one thread each, no dashboard)."""

    CONNECT_TIMEOUT_S = 5.0

    def __init__(self, address: str, workers: int, scenarios: tuple[Scenario, ...]) -> None:
        import dask
        from distributed import Client, LocalCluster

        self.scenarios = scenarios
        self.cluster: Any = None
        self.client: Any = None
        try:
            if address == "local":
                # a lost worker fails its tasks at once (KilledWorker); the retry is ours
                with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                    self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                                processes=True, host="127.0.0.1",
                                                dashboard_address=None)
                self.client = Client(self.cluster)
            else:
                self.client = Client(address, timeout=self.CONNECT_TIMEOUT_S)
        except BaseException:
            self.close()
            raise

    def capacity(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, x: np.ndarray, index: int, attempt: int) -> Any:
        # pure=False: a retry is a new task, not the erred one again
        return self.client.submit(_dask_evaluate, x, self.scenarios, index, attempt, pure=False)

    def wait(self, futures: Sequence[Any]) -> set[Any]:
        from distributed import wait

        return wait(futures, return_when="FIRST_COMPLETED").done

    def result(self, fut: Any) -> Evaluation:
        from distributed import KilledWorker

        try:
            return fut.result()
        except KilledWorker as exc:
            raise _WorkerDiedError(str(exc)) from exc

    def close(self, kill: bool = False) -> None:
        """Close the client and the cluster started here (its workers are stopped)."""
        for obj in (self.client, self.cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # noqa: BLE001, S110 - closing a half-dead cluster
                    pass
        self.client = self.cluster = None


class _WorkerDiedError(Exception):
    """The worker running an evaluation died."""


class LandingProblem(Problem):
    """pymoo problem: 10 fuzzy parameters (spec bounds), 2 objectives, Table 2's 12 constraints.

    Args:
        scenarios: Scenarios every evaluation flies (at least one).
        workers: Processes evaluating rows (1 = in this process, unless ``dask``); with
            ``dask="local"`` the number of LocalCluster workers.
        dask: None (local processes), ``"local"`` (a LocalCluster on 127.0.0.1 started here)
            or the address of an existing Dask scheduler (its workers are used; ``workers``
            is then ignored).

    The backend (pool or Dask client/cluster) is started by :meth:`start` or at the first
    evaluation and is not part of the pickled state (a checkpoint); after unpickling call
    :meth:`set_backend` (or just evaluate: the recorded backend is made again). Use as a
    context manager or call :meth:`close`.

    Worker death (pool or Dask): evaluations are submitted at most as many as the backend has
    worker threads at a time; an evaluation whose worker died is retried once, *alone* (after
    the others in flight finished, so it cannot take an innocent one down with it), and if it
    dies again it becomes :func:`died_evaluation` (reason :data:`WORKER_DIED`). Neighbours
    lost with it are retried the same way and then succeed. A pool is rebuilt after a death; a
    Dask nanny restarts its worker. Other backend errors propagate.
    """

    def __init__(self, scenarios: Sequence[Scenario], workers: int = 1,
                 dask: str | None = None) -> None:
        scs = tuple(scenarios)
        if not scs:
            raise ValueError("LandingProblem: expected at least one scenario, got none")
        super().__init__(n_var=len(spec.VARIABLES), n_obj=len(OBJECTIVES),
                         n_ieq_constr=cons.N_CONSTR, xl=spec.LOWER.copy(), xu=spec.UPPER.copy(),
                         vtype=float)
        self.scenarios = scs
        self.workers = 1
        self.dask: str | None = None
        self.n_eval = 0
        """Evaluations made so far (the running number the kill hook and history use)."""
        self._backend: Any = None
        self._pending: list[Evaluation] = []
        self.set_backend(workers, dask)

    def set_workers(self, workers: int) -> None:
        """Use ``workers`` local processes from the next evaluation on (no Dask)."""
        self.set_backend(workers, None)

    def set_backend(self, workers: int, dask: str | None = None) -> None:
        """Use ``workers`` processes or Dask from the next evaluation on (closes a running
        backend if it changes)."""
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
        if dask is not None and (not isinstance(dask, str) or not dask.strip()):
            raise ValueError(f"dask: expected 'local' or a scheduler address, got {dask!r}")
        if (workers, dask) != (self.workers, self.dask):
            self.close()
        self.workers, self.dask = workers, dask

    def start(self) -> None:
        """Start the backend now (connect to Dask, start the cluster); no-op in-process."""
        if self._backend is not None or (self.workers == 1 and self.dask is None):
            return
        if self.dask is not None:
            self._backend = _Dask(self.dask, self.workers, self.scenarios)
        else:
            self._backend = _Pool(self.workers, self.scenarios)

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        evals = self.evaluate_rows(X)
        out["F"] = np.array([e.F for e in evals])
        out["G"] = np.array([e.G for e in evals])

    def evaluate_rows(self, X: np.ndarray) -> list[Evaluation]:
        """Evaluate every row of X (n × 10) in order; the evaluations are also kept for
        :meth:`take_evaluations`."""
        rows = [np.asarray(r, dtype=float) for r in np.atleast_2d(X)]
        if self.workers == 1 and self.dask is None:
            evals = [evaluate_one(r, self.scenarios) for r in rows]
        else:
            self.start()
            evals = self._remote(rows, self.n_eval)
        self.n_eval += len(rows)
        self._pending.extend(evals)
        return evals

    def _remote(self, rows: list[np.ndarray], first: int) -> list[Evaluation]:
        be = self._backend
        out: list[Evaluation | None] = [None] * len(rows)
        attempts = [0] * len(rows)
        fresh = deque(range(len(rows)))
        retry: deque[int] = deque()
        inflight: dict[Any, int] = {}
        try:
            while fresh or retry or inflight:
                if retry:
                    if not inflight:  # a retry flies alone
                        i = retry.popleft()
                        inflight[be.submit(rows[i], first + i, attempts[i])] = i
                else:
                    cap = be.capacity()
                    while fresh and len(inflight) < cap:
                        i = fresh.popleft()
                        inflight[be.submit(rows[i], first + i, attempts[i])] = i
                for fut in be.wait(list(inflight)):
                    i = inflight.pop(fut)
                    try:
                        out[i] = be.result(fut)
                    except _WorkerDiedError:
                        attempts[i] += 1
                        if attempts[i] >= 2:
                            out[i] = died_evaluation(rows[i])
                        else:
                            retry.append(i)
        except BaseException:
            self.close(kill=True)
            raise
        assert all(e is not None for e in out)
        return out  # type: ignore[return-value]

    def take_evaluations(self) -> list[Evaluation]:
        """The evaluations made since the last call, in order (and forget them)."""
        out, self._pending = self._pending, []
        return out

    def close(self, kill: bool = False) -> None:
        """Stop the worker pool or the Dask client (and the cluster started here), if any;
        ``kill`` terminates the pool's running evaluations instead of waiting for them."""
        if self._backend is not None:
            be, self._backend = self._backend, None
            be.close(kill=kill)

    def __enter__(self) -> LandingProblem:
        """The problem itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the backend."""
        self.close()

    def __getstate__(self) -> dict[str, Any]:
        """Pickled state without the backend and pending evaluations (see the class doc)."""
        state = self.__dict__.copy()
        state["_backend"] = None
        state["_pending"] = []
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore; checkpoints from before ``dask``/``n_eval`` existed get their defaults."""
        state.pop("_pool", None)
        state.setdefault("dask", None)
        state.setdefault("n_eval", 0)
        state.setdefault("_backend", None)
        self.__dict__.update(state)


__all__ = ["F_FAIL", "KILL_HOOK_ENV", "OBJECTIVES", "WORKER_DIED", "Evaluation",
           "LandingProblem", "died_evaluation", "evaluate_one"]
