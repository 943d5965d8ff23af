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

import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from coland.analysis import requirements as cons
from coland.controllers.fuzzy import spec
from coland.records.files import write_bytes_atomic, write_text_atomic
from coland.tuning.evaluation import OBJECTIVES, Evaluation
from coland.tuning.problem_spec import HV_REF_POINT, PAPER, ProblemSpec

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

HV_COLUMN = "hv"
"""Hypervolume of the feasible front so far (issue-13 problems only; :mod:`.problem_spec`)."""


def history_columns(problem: ProblemSpec = PAPER) -> tuple[str, ...]:
    """The history columns of a run of ``problem``: :data:`HISTORY_COLUMNS` for the paper's
    problem; else its x names, G and raw columns of the extra constraints, and ``hv``."""
    if problem.is_paper:
        return HISTORY_COLUMNS
    g = (*G_COLUMNS, *(f"G_{n}" for n in problem.extra_constraints))
    raw = (*RAW_COLUMNS, "raw_ise_h", "raw_landed",
           *(("raw_hdot_lag",) if problem.lag_bound else ()))
    return ("generation", "eval", *(f"x_{n}" for n in problem.names), *F_COLUMNS, *g, *raw,
            "feasible", "reason", HV_COLUMN, "wall_s")


def x_columns(df: pd.DataFrame) -> list[str]:
    """The decision columns of a history frame, in x order."""
    return [c for c in df.columns if c.startswith("x_")]


def g_columns(df: pd.DataFrame) -> list[str]:
    """The constraint columns of a history frame."""
    return [c for c in df.columns if c.startswith("G_")]


def hypervolume(F: np.ndarray, F_ref: Sequence[float]) -> float:
    """pymoo's hypervolume of the points ``F`` (feasible, n × 2) normalised by ``F_ref`` (the
    hand-tuned vector's F), reference point :data:`.problem_spec.HV_REF_POINT`; 0 for none."""
    from pymoo.indicators.hv import HV

    F = np.atleast_2d(np.asarray(F, dtype=float))
    if F.size == 0:
        return 0.0
    Fn = F / np.asarray(F_ref, dtype=float)
    Fn = Fn[np.all(Fn < np.asarray(HV_REF_POINT), axis=1)]
    if not len(Fn):
        return 0.0
    return float(HV(ref_point=np.asarray(HV_REF_POINT, dtype=float))(Fn))


NO_FEASIBLE = "no-feasible"
"""The fallback when the front is empty: the least-violating evaluation stands in."""


def history_frame(generation: int, first_eval: int, evals: Sequence[Evaluation],
                  problem: ProblemSpec = PAPER, hv: float | None = None) -> pd.DataFrame:
    """History rows (:func:`history_columns`) of one generation's evaluations, in order;
    ``hv`` (issue-13 problems) is the generation's hypervolume, on each of its rows."""
    cols = history_columns(problem)
    xc = [c for c in cols if c.startswith("x_")]
    gc = [c for c in cols if c.startswith("G_")]
    rc = [c for c in cols if c.startswith("raw_")]
    recs = []
    for k, e in enumerate(evals):
        rec: dict[str, Any] = {"generation": generation, "eval": first_eval + k}
        rec.update(zip(xc, map(float, e.x), strict=True))
        rec.update(zip(F_COLUMNS, map(float, e.F), strict=True))
        rec.update(zip(gc, map(float, e.G), strict=True))
        rec.update(zip(rc, (float(e.raw.get(n[4:], np.nan)) for n in rc), strict=True))
        rec.update(feasible=bool(e.feasible), reason=e.reason, wall_s=float(e.wall_s))
        if not problem.is_paper:
            rec[HV_COLUMN] = math.nan if hv is None else float(hv)
        recs.append(rec)
    return pd.DataFrame(recs, columns=list(cols))


def read_history(path: str | Path) -> pd.DataFrame:
    """Read a history (or pareto) CSV; floats are restored bit for bit."""
    df = pd.read_csv(path, keep_default_na=False, na_values=["NaN"])
    df["reason"] = df["reason"].astype(str)
    df["feasible"] = df["feasible"].astype(bool)
    return df


def append_history(rows: pd.DataFrame, path: str | Path) -> None:
    """Append ``rows`` to the CSV at ``path`` (with the header if it is new), synced to disk.

    The rows are formatted first and written with single ``os.write`` calls on an append
    descriptor, so an interrupt (Ctrl-C, SIGTERM: Python handles signals between calls) does
    not cut a row in the middle of pandas' formatting; a row cut by a hard kill is dropped by a
    resume (:func:`truncate_history` keeps the checkpoint's count of rows).
    """
    p = Path(path)
    new = not p.exists()
    data = rows.to_csv(header=new, index=False, lineterminator="\n",
                       na_rep="NaN").encode("utf-8")
    fd = os.open(p, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)


def write_table(df: pd.DataFrame, path: str | Path) -> None:
    """Write ``df`` as a history-format CSV, atomically (pareto.csv, a truncated history)."""
    write_text_atomic(Path(path), df.to_csv(index=False, lineterminator="\n", na_rep="NaN"))


def _records(text: str) -> list[tuple[int | None, int]]:
    """The data records of a history CSV's text: (generation, or None for a record that is
    cut or malformed; the offset just after it). Quoted fields may span lines."""
    pieces = text.split("\n")
    lines = [ln + "\n" for ln in pieces[:-1]] + ([pieces[-1]] if pieces[-1] else [])
    ends: list[int] = []

    def feed() -> Any:
        pos = 0
        for ln in lines:
            pos += len(ln)
            ends.append(pos)
            yield ln

    reader = csv.reader(feed())
    header = next(reader, None)
    out: list[tuple[int | None, int]] = []
    if header is None:
        return out
    for rec in reader:
        end = ends[-1]
        gen: int | None = None
        if len(rec) == len(header) and text[end - 1:end] == "\n":
            try:
                gen = int(rec[0])
            except ValueError:
                gen = None
        out.append((gen, end))
    return out


def count_rows(path: str | Path, generations: int) -> int:
    """The complete rows at the start of the history at ``path`` whose generation is at most
    ``generations`` (0 when there is no file)."""
    p = Path(path)
    if not p.exists():
        return 0
    n = 0
    for gen, _ in _records(p.read_bytes().decode("utf-8", "surrogateescape")):
        if gen is None or gen > generations:
            break
        n += 1
    return n


def truncate_history(path: str | Path, generations: int, n_eval: int | None = None) -> None:
    """Keep the history's first complete rows of generations up to ``generations`` (with
    ``n_eval``, the checkpoint's count of evaluations: at most that many) and drop the rest:
    rows of later generations written before a kill, a row cut by one. The kept part is the
    file's own bytes (nothing is reformatted); with nothing kept the file is removed."""
    p = Path(path)
    if not p.exists():
        return
    data = p.read_bytes()
    text = data.decode("utf-8", "surrogateescape")
    keep = 0
    header_end = text.find("\n") + 1
    n = 0
    for gen, end in _records(text):
        if gen is None or gen > generations or (n_eval is not None and n >= n_eval):
            break
        keep, n = end, n + 1
    if n == 0:
        p.unlink()
        return
    if keep < len(text):
        write_bytes_atomic(p, text[:max(keep, header_end)].encode("utf-8", "surrogateescape"))


def pareto_front(history: pd.DataFrame) -> pd.DataFrame:
    """The non-dominated feasible rows of ``history`` (first evaluation of equal x), by J1."""
    feas = history[history["feasible"].astype(bool)]
    feas = feas.drop_duplicates(subset=x_columns(history), keep="first")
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
    g = row[[c for c in row.index if str(c).startswith("G_")]].to_numpy(float)
    return float(np.sum(np.maximum(g, 0.0)))


def least_violating(history: pd.DataFrame) -> pd.Series:
    """The evaluation of smallest Σ max(0, G) (NaN counts as infinite), then lowest cost, then
    first."""
    G = history[g_columns(history)].to_numpy(float)
    cv = np.where(np.isnan(G), np.inf, np.maximum(G, 0.0)).sum(axis=1)
    order = np.lexsort((history["eval"].to_numpy(float), cost(history), cv))
    return history.iloc[int(order[0])]


__all__ = ["F_COLUMNS", "G_COLUMNS", "HISTORY", "HISTORY_COLUMNS", "HV_COLUMN", "NO_FEASIBLE",
           "g_columns", "history_columns", "hypervolume", "x_columns", "PARETO",
           "RAW_COLUMNS", "REPRODUCIBLE_COLUMNS", "STATE", "X_COLUMNS", "append_history",
           "constraint_violation", "cost", "count_rows", "history_frame", "least_violating",
           "pareto_front", "read_history", "truncate_history", "write_table"]
