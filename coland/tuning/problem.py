"""The tuning problem for pymoo: 10 fuzzy parameters → F = [J1, J2], G (Table 2), and why.

:class:`LandingProblem` is a vectorised pymoo :class:`~pymoo.core.problem.Problem` and nothing
else: its ``_evaluate`` hands the population's rows to the injected executor
(:mod:`.executors`; this process when none) with the task :class:`.evaluation.FlyScenarios`,
and puts every outcome in pymoo's ``out``:

* ``out["F"]`` (n × 2) and ``out["G"]`` (n × 12), which NSGA-II uses;
* the extra keys :data:`OUT_KEYS`: ``"raw"`` (n × 12, Table 2's raw values in
  ``requirements.NAMES`` order), ``"reason"`` (n, "" when feasible) and ``"wall_s"`` (n).

pymoo's evaluator stores every key of ``out`` on the evaluated individuals, so the driver
reads the evaluations of a generation back from the algorithm's offspring
(:func:`population_evaluations`) — the problem keeps no count, no pending list and no backend:
evaluating the same rows gives the same ``out`` (but ``wall_s``) whatever the executor.

Checkpoints hold no problem (:mod:`.checkpoint`: a resume rebuilds it from the scenarios in
``optimize.json``). Pickled, the problem holds its scenarios only; after unpickling it evaluates
in this process until an executor is given (:attr:`LandingProblem.executor`). Old pickled
checkpoints, converted knowingly by their owner (``python -m coland.tuning.legacy
convert``), may hold a problem pickled when it owned its backend (``workers``, ``dask``,
``n_eval``, ``_backend``, ``_pending``, ``_pool``): it loads the same way.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pymoo.core.problem import Problem

from coland.analysis import requirements as cons
from coland.harness.scenario import Scenario
from coland.tuning.evaluation import (
    F_FAIL,  # re-exported: the failure value's documented home before evaluation.py
    OBJECTIVES,
    Evaluation,
    FlyScenarios,
)
from coland.tuning.executors import Executor, InProcessExecutor
from coland.tuning.problem_spec import PAPER, ProblemSpec
from coland.tuning.robust import FlySpec

OUT_KEYS: tuple[str, ...] = ("raw", "reason", "wall_s")
"""The keys :meth:`LandingProblem._evaluate` sets in pymoo's ``out`` besides F and G."""

_LEGACY_STATE = ("workers", "dask", "n_eval", "_backend", "_pending", "_pool")
"""Attributes of a problem pickled before the executor was injected (dropped on load)."""


class LandingProblem(Problem):
    """pymoo problem: 10 fuzzy parameters (spec bounds), 2 objectives, Table 2's 12 constraints.

    Args:
        scenarios: Scenarios every evaluation flies (at least one).
        executor: Where the rows are flown (:mod:`.executors`); None: in this process. The
            caller owns it (starts and closes it); it can be replaced between evaluations
            (:attr:`executor`) and is not pickled.
    """

    def __init__(self, scenarios: Sequence[Scenario], executor: Executor | None = None,
                 problem: ProblemSpec = PAPER) -> None:
        scs = tuple(scenarios)
        if not scs:
            raise ValueError("LandingProblem: expected at least one scenario, got none")
        n_g = cons.N_CONSTR + len(problem.extra_constraints)
        super().__init__(n_var=len(problem.names), n_obj=len(OBJECTIVES), n_ieq_constr=n_g,
                         xl=problem.lower, xu=problem.upper, vtype=float)
        self.scenarios = scs
        self.spec = problem
        self.executor: Executor = InProcessExecutor() if executor is None else executor

    def task(self) -> Any:
        """What the executor maps over the rows: the paper's evaluation, or the spec's."""
        spec_ = getattr(self, "spec", PAPER)
        if spec_.is_paper:
            return FlyScenarios(self.scenarios)
        return FlySpec(self.scenarios, spec_)

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        """Evaluate every row of X (n × n_var) on the executor; F, G and :data:`OUT_KEYS`."""
        rows = [np.asarray(r, dtype=float) for r in np.atleast_2d(X)]
        out.update(out_values(self.executor.map(self.task(), rows),
                              getattr(self, "spec", PAPER)))

    def __getstate__(self) -> dict[str, Any]:
        """Pickled state without the executor (see the module doc)."""
        state = self.__dict__.copy()
        state["executor"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore; the executor is this process until one is given. Older checkpoints' backend
        attributes are dropped (module doc)."""
        for key in _LEGACY_STATE:
            state.pop(key, None)
        self.__dict__.update(state)
        self.executor = InProcessExecutor()


def raw_names(problem: ProblemSpec = PAPER) -> tuple[str, ...]:
    """The raw values an evaluation of ``problem`` reports (Table 2's, then the spec's)."""
    if problem.is_paper:
        return cons.NAMES
    return (*cons.NAMES, "ise_h", "landed", *(("hdot_lag",) if problem.lag_bound else ()))


def _padded_g(e: Evaluation, n_g: int) -> np.ndarray:
    """G of ``e`` with ``n_g`` columns: a died evaluation (Table 2's only) fails the rest."""
    g = np.asarray(e.G, dtype=float)
    return g if len(g) == n_g else np.concatenate([g, np.full(n_g - len(g), cons.G_FAIL)])


def out_values(evals: Sequence[Evaluation], problem: ProblemSpec = PAPER
               ) -> dict[str, np.ndarray]:
    """pymoo ``out`` entries of the evaluations, in row order: F, G and :data:`OUT_KEYS`."""
    n = len(evals)
    n_g = cons.N_CONSTR + len(problem.extra_constraints)
    names = raw_names(problem)
    return {"F": np.array([e.F for e in evals], dtype=float).reshape(n, len(OBJECTIVES)),
            "G": np.array([_padded_g(e, n_g) for e in evals], dtype=float).reshape(n, n_g),
            "raw": np.array([[e.raw.get(k, np.nan) for k in names] for e in evals],
                            dtype=float).reshape(n, len(names)),
            # object, not str: pymoo tries float64 on every value and keeps what fails
            "reason": np.array([e.reason for e in evals], dtype=object),
            "wall_s": np.array([e.wall_s for e in evals], dtype=float)}


def evaluations(X: np.ndarray, values: Mapping[str, Any], problem: ProblemSpec = PAPER
                ) -> list[Evaluation]:
    """The evaluations of the rows of ``X`` from what :meth:`LandingProblem._evaluate` put in
    ``out`` (pymoo's returned dictionary, or an evaluated population's values)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    F, G, raw = (np.atleast_2d(np.asarray(values[k], dtype=float)) for k in ("F", "G", "raw"))
    names = raw_names(problem)
    return [Evaluation(x=X[i].copy(), F=F[i].copy(), G=G[i].copy(),
                       raw=dict(zip(names, map(float, raw[i]), strict=True)),
                       reason=str(values["reason"][i]), wall_s=float(values["wall_s"][i]))
            for i in range(len(X))]


def population_evaluations(pop: Any, problem: ProblemSpec = PAPER) -> list[Evaluation]:
    """The evaluations of an evaluated pymoo population (e.g. ``algorithm.off``), in order."""
    keys = ("F", "G", *OUT_KEYS)
    return evaluations(pop.get("X"), dict(zip(keys, pop.get(*keys), strict=True)), problem)


__all__ = ["F_FAIL", "OUT_KEYS", "LandingProblem", "evaluations", "out_values",
           "population_evaluations", "raw_names"]
