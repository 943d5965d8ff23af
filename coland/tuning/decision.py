"""Choosing the operating point on an optimisation's Pareto front (the paper's Figure 2 rule).

The paper picks, on the front of (J1, J2), *the point of lowest cost whose agents do not
oscillate near the ground* ("several other points ... show lower cost functions ... could lead
to slight oscillations of the agents around zero altitudes as they approach the ground").
:func:`choose` does exactly that, in a stated order:

1. read the folder (:func:`load_run`): ``history.csv`` (required) and the non-dominated feasible
   set recomputed from it with :func:`.history.pareto_front` (``pareto.csv`` is only written
   at the end of an ``optimize`` call, so it is missing or stale in an interrupted run; when it
   is present and disagrees, the recomputed set is used and a note says so);
2. order the front (:func:`rank_front`) by ``method``:

   * ``lowest-cost`` (default, the paper's rule): ascending J1 + J2 [deg²·s];
   * ``pseudo-weights``: pymoo's :class:`~pymoo.mcdm.pseudo_weights.PseudoWeights` — ascending
     L1 distance of a point's pseudo-weight vector to ``weights`` (pymoo's own pick comes first);
   * ``high-tradeoff``: pymoo's :class:`~pymoo.mcdm.high_tradeoff.HighTradeoffPoints` first
     (by cost), then the others by cost (fewer than 3 points: cost order, with a note);
   * ``asf``: pymoo's :class:`~pymoo.decomposition.asf.ASF` of the objectives normalised to the
     front's ideal/nadir, ascending;

3. fly each candidate in that order on the optimisation's scenarios (``optimize.json``) with
   ``run_scenario(sc, write=False, params=x)`` and take the first that lands everywhere and does
   not oscillate (:func:`check_candidate`).

The oscillation test (q and ḣ − ḣ_ref reversals with hysteresis in the last 20 s below
30 m, per agent and scenario) and its thresholds are in :mod:`.oscillation`.

If every candidate oscillates, the one with the fewest reversals (then lowest cost) is chosen
and the decision says so (``fallback = "all-oscillate"``). If the front is **empty** (no feasible
evaluation), the *least-violating* evaluation (:func:`.history.least_violating`: smallest
Σ max(0, G) over Table 2's columns, then lowest cost) is chosen without a flight check, with
``fallback = "no-feasible"``; both the provenance of the written file and the command's output
say so.

:func:`.choice_file.write_choice` writes the chosen vector with
:func:`coland.records.params.save_params`; the file is what ``coland run --params`` reads.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from coland.harness.scenario import Scenario, ScenarioError, scenario_from_dict
from coland.records.files import read_json_file
from coland.tuning.history import (
    F_COLUMNS,
    G_COLUMNS,
    HISTORY,
    NO_FEASIBLE,
    PARETO,
    STATE,
    X_COLUMNS,
    constraint_violation,
    cost,
    least_violating,
    pareto_front,
    read_history,
)
from coland.tuning.oscillation import (
    DEFAULT_CRITERIA,
    CandidateCheck,
    OscillationCriteria,
    check_candidate,
)
from coland.tuning.problem_spec import decision_of, with_extras

METHODS: tuple[str, ...] = ("lowest-cost", "pseudo-weights", "high-tradeoff", "asf")
"""Orderings of the front (see the module doc); ``lowest-cost`` is the paper's rule."""

ALL_OSCILLATE = "all-oscillate"


class DecisionError(ValueError):
    """An unusable optimisation folder or option; the message names the file or field."""


@dataclass
class OptimisationRun:
    """What an optimisation folder holds, read by :func:`load_run`."""

    folder: Path
    history: pd.DataFrame
    front: pd.DataFrame
    state: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    def scenarios(self) -> list[Scenario]:
        """The scenarios every evaluation flew (from ``optimize.json``)."""
        docs = self.state.get("scenarios")
        if not isinstance(docs, list) or not docs:
            raise DecisionError(f"{self.folder / STATE}: no scenarios recorded (needed to fly "
                                "the candidates)")
        try:
            return [scenario_from_dict(d, source=f"{self.folder / STATE}: scenarios[{i}]",
                                       resolved=True)
                    for i, d in enumerate(docs)]
        except ScenarioError as exc:
            raise DecisionError(str(exc)) from None

    @property
    def generations(self) -> int:
        """Completed generations (the state file's, else the history's last)."""
        g = self.state.get("generations_done")
        if isinstance(g, int):
            return g
        return int(self.history["generation"].max()) if len(self.history) else 0


@dataclass
class Decision:
    """The chosen evaluation and how it was chosen."""

    row: pd.Series
    method: str
    weights: tuple[float, float]
    checks: list[CandidateCheck]
    criteria: OscillationCriteria
    fallback: str | None = None
    notes: list[str] = field(default_factory=list)
    gate: dict[str, Any] | None = None
    chosen_gate: dict[str, Any] | None = None

    @property
    def x(self) -> np.ndarray:
        """The decision vector (spec order, then an extended subset's scenario fields)."""
        return self.row[_x_names(self.row)].to_numpy(dtype=float)

    @property
    def eval(self) -> int:
        """The chosen evaluation's index in the history."""
        return int(self.row["eval"])


def _x_names(row: pd.Series) -> list[str]:
    return [c for c in row.index if str(c).startswith("x_")]


def default_check(x: np.ndarray, scenarios: Sequence[Scenario], eval_index: int,
                  criteria: OscillationCriteria) -> CandidateCheck:
    """:func:`.oscillation.check_candidate`, with an extended vector's scenario fields."""
    x = np.asarray(x, dtype=float)
    if len(x) > len(X_COLUMNS):
        sp = decision_of(len(x))
        scenarios = [with_extras(sc, sp, x) for sc in scenarios]
    return check_candidate(x[:len(X_COLUMNS)], scenarios, eval_index, criteria)


# --- reading the folder -----------------------------------------------------------------------

def load_run(folder: str | Path) -> OptimisationRun:
    """Read ``history.csv`` (required), ``optimize.json`` (optional) and the front.

    Raises:
        DecisionError: Missing folder, missing/unreadable/empty history, wrong columns.
    """
    d = Path(folder)
    if not d.is_dir():
        raise DecisionError(f"{d}: no such optimisation folder")
    hist_path = d / HISTORY
    if not hist_path.is_file():
        if (d / STATE).is_file():
            import shlex

            raise DecisionError(f"{d}: no {HISTORY} yet (the optimisation stopped before its "
                                "first generation); continue it with `coland optimize "
                                f"--resume {shlex.quote(str(d))}`")
        raise DecisionError(f"{d}: no {HISTORY} (not a coland optimisation folder, or it "
                            "stopped before its first generation)")
    try:
        history = read_history(hist_path)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError,
            KeyError, ValueError) as exc:
        raise DecisionError(f"{hist_path}: cannot be read: {type(exc).__name__}: "
                            f"{' '.join(str(exc).split())}") from None
    missing = [c for c in ("generation", "eval", *X_COLUMNS, *F_COLUMNS, *G_COLUMNS)
               if c not in history.columns]
    if missing:
        raise DecisionError(f"{hist_path}: missing column {missing[0]} (expected the columns "
                            "of coland optimize's history)")
    if history.empty:
        raise DecisionError(f"{hist_path}: no evaluations")
    state: dict[str, Any] = {}
    notes: list[str] = []
    st = d / STATE
    if st.is_file():
        state = read_json_file(st, "optimisation state", "optimize.json", DecisionError)
        if not isinstance(state, dict):
            raise DecisionError(f"{st}: expected a JSON object")
    else:
        notes.append(f"no {STATE}: seed and scenarios unknown")
    front = pareto_front(history)
    pp = d / PARETO
    if not pp.is_file():
        notes.append(f"no {PARETO} (run not finished?): front recomputed from {HISTORY}")
    else:
        try:
            recorded = read_history(pp)
            same = sorted(recorded["eval"].astype(int)) == sorted(front["eval"].astype(int))
        except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError,
                KeyError, ValueError):
            same = False
        if not same:
            notes.append(f"{PARETO} differs from the front of {HISTORY} (stale or edited): "
                         "the recomputed front is used")
    return OptimisationRun(folder=d, history=history, front=front, state=state, notes=notes)


# --- ordering the front -----------------------------------------------------------------------

def rank_front(front: pd.DataFrame, method: str = "lowest-cost",
               weights: Sequence[float] = (0.5, 0.5)) -> tuple[np.ndarray, list[str]]:
    """Positions of ``front``'s rows in the order they are tried, and notes.

    Ties (and NaN scores of degenerate fronts) are broken by cost, then evaluation index.
    """
    if method not in METHODS:
        raise DecisionError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    w = np.asarray(weights, dtype=float)
    if w.shape != (2,) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise DecisionError(f"weights: expected two finite non-negative numbers, not both 0, "
                            f"got {tuple(weights)!r}")
    w = w / w.sum()
    n = len(front)
    notes: list[str] = []
    c = cost(front)
    ev = front["eval"].to_numpy(float) if n else np.zeros(0)
    if n == 0:
        return np.zeros(0, dtype=int), notes
    F = front[list(F_COLUMNS)].to_numpy(float)
    score = np.zeros(n)
    if method == "lowest-cost":
        score = c
    elif n < 2 or np.any(F.max(axis=0) - F.min(axis=0) <= 0):
        notes.append(f"{method}: front of {n} point(s) with no spread: ordered by cost")
    elif method == "pseudo-weights":
        from pymoo.mcdm.pseudo_weights import PseudoWeights

        _, pw = PseudoWeights(w).do(F, return_pseudo_weights=True)
        score = np.abs(pw - w).sum(axis=1)
    elif method == "high-tradeoff":
        from pymoo.mcdm.high_tradeoff import HighTradeoffPoints

        picked = HighTradeoffPoints().do(F) if n >= 3 else None
        if picked is None or len(picked) == 0:
            notes.append("high-tradeoff: pymoo found no high trade-off point: ordered by cost")
        else:
            score = np.ones(n)
            score[np.asarray(picked, dtype=int)] = 0.0
    else:  # asf
        from pymoo.decomposition.asf import ASF

        ideal, nadir = F.min(axis=0), F.max(axis=0)
        Fn = (F - ideal) / (nadir - ideal)
        score = ASF().do(Fn, w, utopian_point=np.zeros(2) - 1e-6)
    score = np.where(np.isfinite(score), score, np.inf)
    order = np.lexsort((ev, c, score))
    return order, notes


# --- choosing -------------------------------------------------------------------------------

CheckFn = Callable[[np.ndarray, Sequence[Scenario], int, OscillationCriteria], CandidateCheck]


def choose(run: OptimisationRun, method: str = "lowest-cost",
           weights: Sequence[float] = (0.5, 0.5),
           criteria: OscillationCriteria = DEFAULT_CRITERIA,
           scenarios: Sequence[Scenario] | None = None, check: CheckFn | None = None,
           max_candidates: int | None = None) -> Decision:
    """The operating point of ``run`` (module doc: order, oscillation test, fallbacks).

    Args:
        run: The folder's contents (:func:`load_run`).
        method: One of :data:`METHODS`.
        weights: (J1, J2) weights of ``pseudo-weights`` and ``asf``.
        criteria: The oscillation test's thresholds.
        scenarios: Scenarios to fly; default the optimisation's (``optimize.json``).
        check: Flight check (default :func:`check_candidate`; tests replace it).
        max_candidates: Try at most this many front points (None: all).

    Raises:
        DecisionError: Bad method/weights, or no scenarios to fly.
    """
    check_fn = default_check if check is None else check
    problem = run.state.get("problem") if isinstance(run.state.get("problem"), dict) else {}
    robust = bool(problem.get("samples"))
    wt = (float(weights[0]), float(weights[1])) if len(weights) == 2 else tuple(weights)
    order, notes = rank_front(run.front, method, weights)
    if len(run.front) == 0:
        row = least_violating(run.history)
        notes.append(f"no feasible evaluation in {len(run.history)}: fell back to the "
                     f"least-violating one (eval {int(row['eval'])}, Σ max(0, G) = "
                     f"{constraint_violation(row):.4g}; reason: {row.get('reason', '')}); "
                     "it was not flight-checked")
        return Decision(row=row, method=method, weights=wt, checks=[], criteria=criteria,
                        fallback=NO_FEASIBLE, notes=notes)
    scs = list(scenarios) if scenarios is not None else run.scenarios()
    if max_candidates is not None:
        order = order[:max_candidates]
    checks: list[CandidateCheck] = []
    for pos in order:
        row = run.front.iloc[int(pos)]
        x = row[_x_names(row)].to_numpy(dtype=float)
        ck = check_fn(x, scs, int(row["eval"]), criteria)
        checks.append(ck)
        if ck.landed and not ck.error and not robust:  # robust F is not the nominal sum
            recorded = row[list(F_COLUMNS)].to_numpy(float)
            flown = np.array([ck.J1, ck.J2])
            if not np.allclose(recorded, flown, rtol=1e-9, atol=1e-12):
                notes.append(f"eval {ck.eval}: re-flown J1, J2 = {flown[0]:.6g}, "
                             f"{flown[1]:.6g} differ from the history's {recorded[0]:.6g}, "
                             f"{recorded[1]:.6g}")
        if ck.ok:
            return Decision(row=row, method=method, weights=wt, checks=checks,
                            criteria=criteria, notes=notes)
    # every candidate oscillates (or fails): the least oscillating one that landed
    flown = [(k, ck) for k, ck in enumerate(checks) if ck.landed and not ck.error] or \
        list(enumerate(checks))
    k, best = min(flown, key=lambda kc: (kc[1].max_reversals, kc[0]))
    row = run.front.iloc[int(order[k])]
    notes.append(f"all {len(checks)} candidate(s) oscillate or fail near the ground: chose "
                 f"the one with the fewest reversals (eval {best.eval}, {best.max_reversals})")
    return Decision(row=row, method=method, weights=wt, checks=checks, criteria=criteria,
                    fallback=ALL_OSCILLATE, notes=notes)


# --- output (the parameter file: coland/tuning/choice_file.py) ------------------------------

def front_table(front: pd.DataFrame, chosen_eval: int | None = None) -> str:
    """The front as a text table, by J1 (``*`` marks the chosen evaluation)."""
    head = f"  {'eval':>6} {'gen':>5} {'J1 [deg2 s]':>13} {'J2 [deg2 s]':>13} {'J1+J2':>13}"
    lines = [head]
    for _, r in front.iterrows():
        mark = "*" if chosen_eval is not None and int(r["eval"]) == chosen_eval else " "
        lines.append(f"{mark} {int(r['eval']):>6} {int(r['generation']):>5} "
                     f"{r['F_J1']:>13.6g} {r['F_J2']:>13.6g} {r['F_J1'] + r['F_J2']:>13.6g}")
    return "\n".join(lines)


__all__ = ["ALL_OSCILLATE", "METHODS", "CheckFn", "Decision", "DecisionError",
           "OptimisationRun", "choose", "default_check", "front_table", "load_run",
           "rank_front"]
