"""An optimisation's record: the history schema, reading and writing it, and its Pareto front.

The driver (:mod:`.optimize`) writes it, the decision (:mod:`.decision`) and the run folders
(:mod:`.runs`) read it; all of them import the names from here. In the run folder:

* ``history.csv`` (:data:`HISTORY`) — one row per evaluation, appended after each generation
  (:func:`append_history`), columns :data:`HISTORY_COLUMNS`: ``generation`` (1-based),
  ``eval`` (0-based running count), the 10 ``x_*`` columns (spec order), ``F_J1``, ``F_J2``,
  ``G_*`` (Table 2, :mod:`coland.analysis.requirements`), ``raw_*`` (the rows' raw values in
  their units), ``feasible``, ``reason``, ``wall_s``. Floats are written in shortest
  round-trip form, so :func:`read_history` restores them bit for bit;
  :data:`REPRODUCIBLE_COLUMNS` (all but ``wall_s``) are identical whatever the backend, the
  number of workers, an interruption or the telemetry setting;
* ``pareto.csv`` (:data:`PARETO`) — :func:`pareto_front` of the whole history, same columns;
* ``optimize.json`` (:data:`STATE`) — the run's settings, scenarios and progress.

:func:`pareto_front` is the non-dominated *feasible* evaluations (the first of equal ``x``),
sorted by J1; when nothing is feasible, :func:`least_violating` is the stand-in (smallest
Σ max(0, G), then lowest cost), marked :data:`NO_FEASIBLE` where it is used.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from coland.analysis import requirements as cons
from coland.controllers.fuzzy import spec
from coland.records.files import write_text_atomic
from coland.tuning.evaluation import OBJECTIVES, Evaluation

HISTORY = "history.csv"
PARETO = "pareto.csv"
STATE = "optimize.json"

X_COLUMNS = tuple(f"x_{n}" for n in spec.NAMES)
F_COLUMNS = tuple(f"F_{n}" for n in OBJECTIVES)
G_COLUMNS = tuple(f"G_{n}" for n in cons.NAMES)
RAW_COLUMNS = tuple(f"raw_{n}" for n in cons.NAMES)
HISTORY_COLUMNS = ("generation", "eval", *X_COLUMNS, *F_COLUMNS, *G_COLUMNS, *RAW_COLUMNS,
                   "feasible", "reason", "wall_s")
REPRODUCIBLE_COLUMNS = tuple(c for c in HISTORY_COLUMNS if c != "wall_s")
"""The history columns that are identical whatever the backend, the number of workers, an
interruption or the telemetry setting (all but the wall time)."""

NO_FEASIBLE = "no-feasible"
"""The fallback when the front is empty: the least-violating evaluation stands in."""


def history_frame(generation: int, first_eval: int, evals: Sequence[Evaluation]
                  ) -> pd.DataFrame:
    """History rows (:data:`HISTORY_COLUMNS`) of one generation's evaluations, in order."""
    recs = []
    for k, e in enumerate(evals):
        rec: dict[str, Any] = {"generation": generation, "eval": first_eval + k}
        rec.update(zip(X_COLUMNS, map(float, e.x), strict=True))
        rec.update(zip(F_COLUMNS, map(float, e.F), strict=True))
        rec.update(zip(G_COLUMNS, map(float, e.G), strict=True))
        rec.update(zip(RAW_COLUMNS, (float(e.raw[n]) for n in cons.NAMES), strict=True))
        rec.update(feasible=bool(e.feasible), reason=e.reason, wall_s=float(e.wall_s))
        recs.append(rec)
    return pd.DataFrame(recs, columns=list(HISTORY_COLUMNS))


def read_history(path: str | Path) -> pd.DataFrame:
    """Read a history (or pareto) CSV; floats are restored bit for bit."""
    df = pd.read_csv(path, keep_default_na=False, na_values=["NaN"])
    df["reason"] = df["reason"].astype(str)
    df["feasible"] = df["feasible"].astype(bool)
    return df


def append_history(rows: pd.DataFrame, path: str | Path) -> None:
    """Append ``rows`` to the CSV at ``path`` (with the header if it is new), synced to disk."""
    p = Path(path)
    new = not p.exists()
    with open(p, "a", encoding="utf-8", newline="") as fh:
        rows.to_csv(fh, header=new, index=False, lineterminator="\n", na_rep="NaN")
        fh.flush()
        os.fsync(fh.fileno())


def write_table(df: pd.DataFrame, path: str | Path) -> None:
    """Write ``df`` as a history-format CSV, atomically (pareto.csv, a truncated history)."""
    write_text_atomic(Path(path), df.to_csv(index=False, lineterminator="\n", na_rep="NaN"))


def truncate_history(path: str | Path, generations: int) -> None:
    """Drop the rows of generations after ``generations`` (written before a kill)."""
    p = Path(path)
    if not p.exists():
        return
    df = read_history(p)
    keep = df[df["generation"] <= generations]
    if len(keep) != len(df):
        write_table(keep, p)


def pareto_front(history: pd.DataFrame) -> pd.DataFrame:
    """The non-dominated feasible rows of ``history`` (first evaluation of equal x), by J1."""
    feas = history[history["feasible"].astype(bool)]
    feas = feas.drop_duplicates(subset=list(X_COLUMNS), keep="first")
    if feas.empty:
        return feas.reset_index(drop=True)
    F = feas[list(F_COLUMNS)].to_numpy(float)
    idx = NonDominatedSorting().do(F, only_non_dominated_front=True)
    front = feas.iloc[np.sort(idx)]
    return front.sort_values([*F_COLUMNS, "eval"], kind="stable").reset_index(drop=True)


def cost(df: pd.DataFrame) -> np.ndarray:
    """J1 + J2 of each row [deg²·s]."""
    return df[list(F_COLUMNS)].to_numpy(float).sum(axis=1)


def constraint_violation(row: pd.Series) -> float:
    """Σ max(0, G) of one history row."""
    g = row[list(G_COLUMNS)].to_numpy(float)
    return float(np.sum(np.maximum(g, 0.0)))


def least_violating(history: pd.DataFrame) -> pd.Series:
    """The evaluation of smallest Σ max(0, G) (NaN counts as infinite), then lowest cost, then
    first."""
    G = history[list(G_COLUMNS)].to_numpy(float)
    cv = np.where(np.isnan(G), np.inf, np.maximum(G, 0.0)).sum(axis=1)
    order = np.lexsort((history["eval"].to_numpy(float), cost(history), cv))
    return history.iloc[int(order[0])]


__all__ = ["F_COLUMNS", "G_COLUMNS", "HISTORY", "HISTORY_COLUMNS", "NO_FEASIBLE", "PARETO",
           "RAW_COLUMNS", "REPRODUCIBLE_COLUMNS", "STATE", "X_COLUMNS", "append_history",
           "constraint_violation", "cost", "history_frame", "least_violating", "pareto_front",
           "read_history", "truncate_history", "write_table"]
