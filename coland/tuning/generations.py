"""The generation loop of ``coland optimize``: step NSGA-II, write (telemetry ``all``) the
evaluations' run folders, append the history, checkpoint the state as data, report progress.
After every generation the folder is whole: a kill loses at most the generation under way."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from pymoo.algorithms.moo.nsga2 import NSGA2

from coland.records.rundir import write_json
from coland.tuning import checkpoint
from coland.tuning.checkpoint import CHECKPOINT
from coland.tuning.evaluation import OBJECTIVES
from coland.tuning.executors import Executor
from coland.tuning.history import (
    F_COLUMNS,
    HISTORY,
    STATE,
    append_history,
    history_frame,
    hypervolume,
    read_history,
)
from coland.tuning.problem import population_evaluations
from coland.tuning.problem_spec import PAPER
from coland.tuning.runs import Writer, WriteReport, eval_jobs


def run_generations(algorithm: NSGA2, executor: Executor, folder: Path, state: dict[str, Any],
                 target: int, progress: bool, writer: Writer,
                 eval_runs: WriteReport | None) -> int:
    """The generation loop: step, (telemetry ``all``) write the evaluations' run folders,
    append the history, checkpoint. Returns the generations done."""
    from tqdm import tqdm

    done = state["generations_done"]
    state["backend"] = executor.backend
    calls = state.get("calls")
    if isinstance(calls, list) and calls and isinstance(calls[-1], dict):
        calls[-1]["backend"] = executor.backend
    stats = _Stats.from_history(folder / HISTORY)
    bar = tqdm(total=target, initial=done, unit="gen", disable=not progress, file=sys.stderr,
               dynamic_ncols=True, desc="optimize")
    t0 = time.perf_counter()
    n_new = 0
    try:
        while done < target:
            before = algorithm.evaluator.n_eval
            algorithm.next()
            done = algorithm.n_iter - 1  # pymoo counts the generation to come
            evals = _evaluated(algorithm, algorithm.evaluator.n_eval - before)
            if eval_runs is not None:  # before the history: a resume re-flies the rest
                jobs = eval_jobs(folder, state["n_eval"], [e.x for e in evals])
                eval_runs.members.extend(j.eval for j in jobs)
                writer.write(jobs, eval_runs)
            problem = getattr(algorithm.problem, "spec", PAPER)
            hv = None
            if not problem.is_paper:
                hv = stats.hypervolume(evals, (problem.reference or {}).get("F"))
            rows = history_frame(done, state["n_eval"], evals, problem, hv)
            append_history(rows, folder / HISTORY)
            state["n_eval"] += len(evals)
            state["generations_done"] = done
            checkpoint.write_checkpoint(algorithm, folder / CHECKPOINT,
                                        settings=state["settings"])
            write_json(state, folder / STATE)
            stats.add(rows)
            n_new += len(evals)
            bar.set_postfix_str(stats.postfix(n_new / max(time.perf_counter() - t0, 1e-9)))
            bar.update(1)
    finally:
        bar.close()
    return done


def _evaluated(algorithm: NSGA2, n: int) -> list[Any]:
    """The ``n`` evaluations of the step just made: its offspring, in evaluation order."""
    off = algorithm.off
    problem = getattr(algorithm.problem, "spec", PAPER)
    evals = (population_evaluations(off, problem) if n and off is not None and len(off)
             else [])
    if len(evals) != n:  # pymoo skipped (or added) an individual: the history would be wrong
        raise RuntimeError(f"generation {algorithm.n_iter - 1}: pymoo evaluated {n} "
                           f"individual(s), {len(evals)} offspring")
    return evals


class _Stats:
    """Running counts for the progress bar: evaluations, feasible share, best J1/J2."""

    def __init__(self) -> None:
        self.n = 0
        self.n_feasible = 0
        self.best = [math.inf, math.inf]
        self.front = np.empty((0, len(F_COLUMNS)))

    @classmethod
    def from_history(cls, path: Path) -> _Stats:
        s = cls()
        if path.exists():
            s.add(read_history(path))
        return s

    def add(self, rows: pd.DataFrame) -> None:
        self.n += len(rows)
        feas = rows[rows["feasible"].astype(bool)]
        self.n_feasible += len(feas)
        for k, c in enumerate(F_COLUMNS):
            if len(feas):
                self.best[k] = min(self.best[k], float(feas[c].min()))
        self._add_front(feas[list(F_COLUMNS)].to_numpy(float))

    def _add_front(self, F: np.ndarray) -> None:
        """Keep the non-dominated feasible F seen so far (all of them suffice for HV)."""
        if len(F):
            from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

            allF = np.vstack([self.front, F])
            idx = NonDominatedSorting().do(allF, only_non_dominated_front=True)
            self.front = allF[np.sort(idx)]

    def hypervolume(self, evals: list[Any], F_ref: Any) -> float | None:
        """The hypervolume after adding this generation's feasible evaluations (None without a
        reference F): the front's HV, normalised by the reference (history.hypervolume)."""
        if F_ref is None:
            return None
        F = np.array([e.F for e in evals if e.feasible], dtype=float).reshape(-1,
                                                                              len(F_COLUMNS))
        allF = np.vstack([self.front, F])
        return hypervolume(allF, F_ref)

    def postfix(self, rate: float) -> str:
        share = self.n_feasible / self.n if self.n else 0.0
        best = " ".join(f"{n} {'-' if math.isinf(b) else f'{b:.4g}'}"
                        for n, b in zip(OBJECTIVES, self.best, strict=True))
        return f"{rate:.2f} eval/s, feasible {share:.0%}, best {best}"
