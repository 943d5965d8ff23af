"""Run folders of an optimisation's evaluations: the Pareto members and, optionally, every one.

An evaluation is re-flown with ``run_scenario(sc, out=..., params=x)`` — the same call, hence
the same folder (``telemetry.csv``, ``manifest.json``, ``metrics.json``, ``figures/``), as
``coland run --params`` — once per scenario of the optimisation. Flying is deterministic (a
given ``x`` gives byte-identical telemetry whatever process flies it and whether its FDMs are
fresh or reset), so a re-flown folder holds exactly the flight the evaluation assessed. The
history is never taken from these flights: they are written *after* the evaluations, in this
machine's processes (the optimisation's Dask workers may be elsewhere), so ``history.csv`` is
the same whatever the telemetry setting, the backend and the number of workers.

Layout in the optimisation folder ``DIR`` (``<id>`` is history's ``eval``, 6 digits, e.g.
``000017``; ``<scenario>`` the scenario's name, ``-2``, ``-3``… appended to a repeated one):

* ``DIR/pareto/<id>/<scenario>/`` — every member of the Pareto front
  (:func:`.history.pareto_front`: the non-dominated feasible evaluations, ``pareto.csv``).
  Written at the end of ``coland optimize`` (and of a resume) unless ``--telemetry none``, and
  by ``coland pareto DIR``. Folders of evaluations no longer on the front (a resume moved it)
  are removed. With no feasible evaluation the least-violating one (as ``coland pareto
  --choose`` falls back to: :func:`.history.least_violating`) is written instead, as
  ``DIR/pareto/least-violating-<id>/<scenario>/``;
* ``DIR/evals/<id>/<scenario>/`` — with ``--telemetry all``, every evaluation, written after
  each generation and before it is recorded in ``history.csv`` and the checkpoint (a resume that
  re-flies a generation skips the folders already there). A Pareto member whose ``evals``
  folder exists is copied from it instead of flown again.

Atomicity: a member folder is built as ``<id>.partial`` (:class:`..rundir.RunDir`), each
scenario folder inside it by ``run_scenario`` (its own ``.partial``), and renamed when complete,
so ``<id>/`` exists only complete. Writing is idempotent: a complete member is skipped, a
member missing a scenario folder gets only that one, a leftover ``.partial`` (a killed writer)
is removed and written again. On Ctrl-C the writer processes are stopped and their
``.partial`` folders removed; the members already renamed stay. A flight that raises (an
evaluation whose reason is ``error: ...``) leaves no folder and is reported.

With ``workers > 1`` the folders are written by a spawn process pool
(:class:`.executors.SpawnPool`; each process keeps its FDMs between flights, like the
optimisation's workers); ``workers == 1`` writes in this process.
"""

from __future__ import annotations

import re
import shutil
import signal
import sys
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from coland.api import run_scenario
from coland.controllers.fuzzy import spec
from coland.harness.scenario import Scenario
from coland.harness.simulator import Fleet
from coland.records.rundir import PARTIAL_SUFFIX, RunDir, partial_path
from coland.tuning.executors import SpawnPool, check_workers
from coland.tuning.history import NO_FEASIBLE, least_violating, pareto_front, x_columns
from coland.tuning.problem_spec import decision_of, with_extras

TELEMETRY_MODES: tuple[str, ...] = ("pareto", "all", "none")
"""``coland optimize --telemetry``: Pareto members at the end (default), every evaluation as
well, or none."""

DEFAULT_TELEMETRY = "pareto"
PARETO_DIR = "pareto"
EVALS_DIR = "evals"
LEAST_VIOLATING = "least-violating-"

_MEMBER_NAME = re.compile(rf"^(?:{LEAST_VIOLATING})?\d+(?:{re.escape(PARTIAL_SUFFIX)})?$")

_FLEETS: dict[tuple[str, int, float], Fleet] = {}
"""This process's FDMs for re-flying, keyed by (aircraft, agents, dt)."""


def check_telemetry(mode: object) -> str:
    """``mode`` if it is one of :data:`TELEMETRY_MODES`, else ValueError naming them."""
    if not isinstance(mode, str) or mode not in TELEMETRY_MODES:
        raise ValueError(f"telemetry: expected one of {', '.join(TELEMETRY_MODES)}, "
                         f"got {mode!r}")
    return mode


def eval_dirname(eval_id: int) -> str:
    """The folder name of evaluation ``eval_id``: 6 digits, zero-padded (``000017``)."""
    return f"{int(eval_id):06d}"


def scenario_dirnames(scenarios: Sequence[Scenario]) -> list[str]:
    """One folder name per scenario: its name, ``-2``, ``-3``… appended to a repeated one."""
    seen: dict[str, int] = {}
    out = []
    for sc in scenarios:
        n = seen[sc.name] = seen.get(sc.name, 0) + 1
        out.append(sc.name if n == 1 else f"{sc.name}-{n}")
    return out


@dataclass(frozen=True)
class Job:
    """One folder to write: ``final/<scenario>/`` for every scenario, flying ``x``; copied from
    ``source/<scenario>/`` where that folder exists (an ``evals`` folder of the same ``x``)."""

    eval: int
    final: Path
    x: np.ndarray
    source: Path | None = None


@dataclass
class WriteReport:
    """What a :meth:`Writer.write` (or :func:`write_pareto_runs`) did."""

    root: Path
    members: list[int] = field(default_factory=list)
    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    errors: dict[int, str] = field(default_factory=dict)
    removed: list[str] = field(default_factory=list)
    fallback: str | None = None
    notes: list[str] = field(default_factory=list)
    noun: str = "member(s)"

    def summary(self) -> str:
        """One line: where, how many written, already there, failed, removed."""
        parts = [f"{len(self.written)} written", f"{len(self.skipped)} already complete"]
        if self.errors:
            parts.append(f"{len(self.errors)} failed")
        if self.removed:
            parts.append(f"{len(self.removed)} stale removed")
        what = ("least-violating evaluation (no feasible one)" if self.fallback == NO_FEASIBLE
                else self.noun)
        return f"{self.root}: {len(self.members)} {what}; {', '.join(parts)}"


def _complete(folder: Path, names: Sequence[str]) -> bool:
    return folder.is_dir() and all((folder / n).is_dir() for n in names)


def _remove_partial(final: Path) -> None:
    p = partial_path(final)
    if p.exists():
        shutil.rmtree(p)


def _fly_one(sc: Scenario, x: np.ndarray, out: Path, src: Path | None) -> None:
    if src is not None and src.is_dir():
        with RunDir(out) as rd:
            shutil.copytree(src, rd.path, dirs_exist_ok=True)
        return
    if len(x) > len(spec.NAMES):  # an extended decision vector: its scenario fields too
        sc, x = with_extras(sc, decision_of(len(x)), x), x[:len(spec.NAMES)]
    key = (sc.aircraft, len(sc.agents), sc.dt_s)
    if key not in _FLEETS:
        _FLEETS[key] = Fleet(*key)
    try:
        run_scenario(sc, out=out, params=x, fleet=_FLEETS[key])
    except Exception:
        _FLEETS.pop(key, None)  # its state is unknown
        raise


def write_job(job: Job, scenarios: Sequence[Scenario]) -> bool:
    """Write ``job``'s folder (module doc: atomic, idempotent). True if anything was written."""
    names = scenario_dirnames(scenarios)
    x = np.asarray(job.x, dtype=float)
    src = [None if job.source is None else job.source / n for n in names]
    if _complete(job.final, names):
        return False
    if job.final.is_dir():  # a scenario folder is missing: write only those
        for sc, n, s in zip(scenarios, names, src, strict=True):
            if not (job.final / n).is_dir():
                _remove_partial(job.final / n)
                _fly_one(sc, x, job.final / n, s)
        return True
    _remove_partial(job.final)
    with RunDir(job.final) as rd:
        for sc, n, s in zip(scenarios, names, src, strict=True):
            _fly_one(sc, x, rd.path / n, s)
    return True


def _init_writer() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


class Writer:
    """Writes :class:`Job` folders in this process (``workers == 1``) or a spawn pool.

    Use as a context manager (or call :meth:`close`); the pool starts at the first write.
    """

    def __init__(self, scenarios: Sequence[Scenario], workers: int = 1) -> None:
        self.scenarios = tuple(scenarios)
        self.workers = check_workers(workers)
        self._pool: SpawnPool | None = None

    def write(self, jobs: Sequence[Job], report: WriteReport, *, progress: bool = False,
              desc: str = "run folders") -> WriteReport:
        """Write every job (complete ones are skipped), recording the outcome in ``report``."""
        from tqdm import tqdm

        names = scenario_dirnames(self.scenarios)
        todo = []
        for job in jobs:  # complete folders are skipped here: no process is started for them
            (report.skipped.append(job.eval) if _complete(job.final, names)
             else todo.append(job))
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit="folder", desc=desc,
                   disable=not progress, file=sys.stderr, dynamic_ncols=True)
        try:
            if self.workers == 1 or len(todo) <= 1:
                for job in todo:
                    try:
                        done = write_job(job, self.scenarios)
                    except Exception as exc:  # noqa: BLE001 - one failed folder is reported
                        self._record(report, job, exc)
                    else:
                        (report.written if done else report.skipped).append(job.eval)
                    bar.update(1)
            else:
                self._write_pool(todo, report, bar)
        finally:
            bar.close()
        return report

    @staticmethod
    def _record(report: WriteReport, job: Job, exc: BaseException) -> None:
        report.errors[job.eval] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"

    def _write_pool(self, jobs: Sequence[Job], report: WriteReport, bar: Any) -> None:
        if self._pool is None:
            self._pool = SpawnPool(min(self.workers, len(jobs)), initializer=_init_writer)
        futs: dict[Future[bool], Job] = {self._pool.submit(write_job, j, self.scenarios): j
                                         for j in jobs}
        try:
            pending = set(futs)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    job = futs[fut]
                    try:
                        wrote = self._pool.result(fut)
                        (report.written if wrote else report.skipped).append(job.eval)
                    except Exception as exc:  # noqa: BLE001 - incl. a dead writer process
                        self._record(report, job, exc)
                    bar.update(1)
        except BaseException:
            self.close(kill=True)
            for job in jobs:  # what the stopped processes left
                _remove_partial(job.final)
                if job.final.is_dir():
                    for n in scenario_dirnames(self.scenarios):
                        _remove_partial(job.final / n)
            raise
        if any(e.startswith("BrokenProcessPool") for e in report.errors.values()):
            self.close()  # a writer process died: a new pool next time

    def close(self, kill: bool = False) -> None:
        """Stop the pool (``kill``: terminate its processes first)."""
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.close(kill=kill)

    def __enter__(self) -> Writer:
        """The writer itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Stop the pool."""
        self.close(kill=exc[0] is not None)


def eval_jobs(folder: Path, first_eval: int, xs: Sequence[np.ndarray]) -> list[Job]:
    """Jobs writing ``DIR/evals/<id>/`` of evaluations ``first_eval``, ``first_eval + 1``…"""
    root = Path(folder) / EVALS_DIR
    return [Job(eval=first_eval + k, final=root / eval_dirname(first_eval + k),
                x=np.asarray(x, dtype=float)) for k, x in enumerate(xs)]


def pareto_members(history: pd.DataFrame) -> tuple[pd.DataFrame, str | None]:
    """The rows whose folders go to ``DIR/pareto``: the front, or (no feasible evaluation) the
    least-violating row with fallback :data:`.history.NO_FEASIBLE`."""
    front = pareto_front(history)
    if len(front) or history.empty:
        return front, None
    row = least_violating(history)
    return history.loc[[row.name]].reset_index(drop=True), NO_FEASIBLE


def write_pareto_runs(folder: str | Path, history: pd.DataFrame,
                      scenarios: Sequence[Scenario], *, workers: int = 1,
                      progress: bool = True, writer: Writer | None = None) -> WriteReport:
    """(Re)write ``DIR/pareto/<id>/<scenario>/`` of every Pareto member (module doc).

    Args:
        folder: The optimisation folder.
        history: Its history (:func:`.history.read_history`).
        scenarios: The optimisation's scenarios, in order.
        workers: Writer processes (1: this process); unused when ``writer`` is given.
        progress: Show a progress bar on stderr.
        writer: A running :class:`Writer` to use (its scenarios must be ``scenarios``).
    """
    d = Path(folder)
    root = d / PARETO_DIR
    rows, fallback = pareto_members(history)
    prefix = LEAST_VIOLATING if fallback == NO_FEASIBLE else ""
    jobs = []
    for _, r in rows.iterrows():
        ev = int(r["eval"])
        jobs.append(Job(eval=ev, final=root / f"{prefix}{eval_dirname(ev)}",
                        x=r[x_columns(history)].to_numpy(dtype=float),
                        source=d / EVALS_DIR / eval_dirname(ev)))
    report = WriteReport(root=root, members=[j.eval for j in jobs], fallback=fallback)
    if fallback == NO_FEASIBLE:
        report.notes.append(f"no feasible evaluation: the least-violating one (eval "
                            f"{jobs[0].eval}) stands in, as {jobs[0].final.name} (not a "
                            "Pareto member)")
    own = writer is None
    w = Writer(scenarios, workers) if own else writer
    try:
        w.write(jobs, report, progress=progress, desc="pareto run folders")
    finally:
        if own:
            w.close()
    keep = {j.final.name for j in jobs}
    if root.is_dir():
        for entry in sorted(root.iterdir()):
            base = entry.name.removesuffix(PARTIAL_SUFFIX)
            if _MEMBER_NAME.match(entry.name) and (base not in keep or entry.name != base):
                shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
                report.removed.append(entry.name)
    return report


__all__ = ["DEFAULT_TELEMETRY", "EVALS_DIR", "LEAST_VIOLATING", "PARETO_DIR",
           "TELEMETRY_MODES", "Job", "WriteReport", "Writer", "check_telemetry",
           "eval_dirname", "eval_jobs", "pareto_members", "scenario_dirnames", "write_job",
           "write_pareto_runs"]
