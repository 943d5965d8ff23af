"""The campaign loop: fly every run not yet checkpointed, as results arrive, then summarise.

:func:`plan` turns a scenario and the command line's choices into :class:`.store.Settings`;
:func:`start` creates the campaign folder and flies it; :func:`resume` completes an interrupted
one from its checkpoint. Both go through :func:`fly_remaining`:

1. the jobs are the runs the checkpoint lacks (run ``r`` flies sample ``r % runs`` at sweep
   value ``r // runs``; with two ``--sweep`` names, in cell ``r // runs`` of their grid,
   :mod:`.grid`), in run order;
2. the executor (:mod:`coland.parallel`: this process, a spawn pool or Dask) streams the records
   as they complete (:meth:`~coland.parallel.Executor.imap_unordered`); each is checkpointed
   (one fsynced line of ``runs.jsonl``) the moment it arrives, then counted on the progress bar
   (tqdm on stderr: runs done, successes so far, the ETA). A worker that dies is retried once,
   then the run is recorded failed (``worker died (twice)``);
3. when every run is in: ``runs.csv`` in run order and ``summary.json`` (:mod:`.stats`) are
   written from the checkpoint's rows (through JSON, so a resumed campaign's rows are the
   very same values as an uninterrupted one's) and the folder is renamed from ``DIR.partial``
   to ``DIR``.

An interrupt (Ctrl-C; SIGTERM when the CLI turns it into one) stops the executor's running
flights, records the session in ``timing.json`` and raises :class:`CampaignInterrupted`, which
says how many runs are kept; the folder stays ``DIR.partial``, resumable. Results do not depend
on the backend, the number of workers, the order of completion or the interruptions: each run
depends only on (scenario, campaign seed, sample index, sweep value).

Run folders: a worker on this machine (``shares_filesystem``) writes its run's folder before it
returns, so a checkpointed run's folder is complete; a remote Dask worker sends the flight back
and this process writes it before checkpointing. A resume first removes the folders of runs the
checkpoint does not hold (runs in flight at the kill), which are flown and written again.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from coland.campaign.fly import TELEMETRY_MODES, FlyRun, Job, RunRecord, columns, one_line
from coland.campaign.fly import write_folder as _write_folder
from coland.campaign.grid import GridFlyRun, grid_columns, grid_summary
from coland.campaign.stats import summarize
from coland.campaign.store import CampaignFolder, Settings, csv_text, now_utc
from coland.campaign.sweep import apply_cell, apply_sweep, grid_cells, parse_grid
from coland.harness.scenario import Scenario, ScenarioError
from coland.parallel import WORKER_DIED, Executor


class CampaignInterrupted(KeyboardInterrupt):
    """The campaign stopped on an interrupt; its folder is resumable."""

    def __init__(self, folder: Path, done: int, total: int, cause: BaseException) -> None:
        super().__init__(f"{folder}: {done} of {total} runs done")
        self.folder, self.done, self.total, self.cause = folder, done, total, cause


@dataclass(frozen=True)
class Result:
    """A finished campaign: its folder, rows (run order), summary, and whether this call
    flew anything (False: it was complete already)."""

    folder: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    flown: int


def plan(scenario: Scenario, source: str, *, runs: int, seed: int | None = None,
         telemetry: str = "failed", sweep: str | Sequence[str] | None = None) -> Settings:
    """The settings of a new campaign (ScenarioError naming the option when one is wrong);
    ``sweep``: one ``NAME=v1,...`` or a sequence of at most two (a grid, :mod:`.grid`)."""
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ScenarioError(f"--runs: expected an integer >= 1, got {runs!r}")
    seed = scenario.seed if seed is None else seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"--seed: expected an integer >= 0, got {seed!r}")
    if telemetry not in TELEMETRY_MODES:
        raise ScenarioError(f"--telemetry: expected one of {', '.join(TELEMETRY_MODES)}, got "
                            f"{telemetry!r}")
    texts = [] if sweep is None else [sweep] if isinstance(sweep, str) else list(sweep)
    axes = parse_grid(texts, scenario)
    return Settings(scenario=scenario, source=source, campaign_seed=seed, runs=runs,
                    telemetry=telemetry, sweep=axes[0] if len(axes) == 1 else None,
                    grid=axes if len(axes) > 1 else None)


def variants(settings: Settings) -> tuple[Scenario, ...]:
    """The scenario of every sweep value or grid cell (the scenario alone without a sweep)."""
    if settings.grid is not None:
        return tuple(apply_cell(settings.scenario, settings.grid, cell)
                     for cell in grid_cells(settings.grid))
    if settings.sweep is None:
        return (settings.scenario,)
    name, values = settings.sweep
    return tuple(apply_sweep(settings.scenario, name, v) for v in values)


def task(settings: Settings, runs_dir: Path | None) -> FlyRun:
    """The campaign's worker task (``runs_dir`` None: the flights of folders come back)."""
    if settings.grid is not None:
        return GridFlyRun(variants=variants(settings), campaign_seed=settings.campaign_seed,
                          source=settings.source, telemetry=settings.telemetry,
                          runs_dir=None if runs_dir is None else str(runs_dir.resolve()),
                          grid=settings.grid)
    return FlyRun(variants=variants(settings), campaign_seed=settings.campaign_seed,
                  source=settings.source, sweep=settings.sweep, telemetry=settings.telemetry,
                  runs_dir=None if runs_dir is None else str(runs_dir.resolve()))


def jobs(settings: Settings, skip: set[int] | dict[int, Any] = frozenset()) -> list[Job]:
    """The jobs of every run not in ``skip``, in run order."""
    return [Job(run=r, index=r % settings.runs, variant=r // settings.runs)
            for r in range(settings.total) if r not in skip]


def start(settings: Settings, out: Path, executor: Executor,
          progress: bool = False) -> Result:
    """Create the campaign folder ``out`` and fly the campaign (module doc)."""
    with CampaignFolder.create(out, settings) as folder:
        return fly_remaining(folder, executor, progress)


def resume(path: Path, executor: Executor, progress: bool = False) -> Result:
    """Complete the interrupted campaign ``path`` (``DIR`` or ``DIR.partial``); a complete
    one is returned as it is."""
    with CampaignFolder.resume(path) as folder:
        if folder.complete:
            rows = [folder.done[r].row for r in sorted(folder.done)]
            summary = json.loads((folder.final / "summary.json").read_text(encoding="utf-8"))
            return Result(folder=folder.final, rows=rows, summary=summary, flown=0)
        folder.clear_orphans()
        return fly_remaining(folder, executor, progress)


def fly_remaining(folder: CampaignFolder, executor: Executor, progress: bool) -> Result:
    """Fly the runs ``folder``'s checkpoint lacks, then finish the folder (module doc)."""
    settings = folder.settings
    todo = jobs(settings, folder.done)
    runs_dir = folder.runs_dir if executor.shares_filesystem else None
    fly = task(settings, runs_dir)
    session = {"started_utc": now_utc(), "backend": executor.backend, "runs_flown": 0}
    t0 = time.perf_counter()
    bar = _Bar(settings.total, folder.done, progress)
    try:
        with executor:
            for _, rec in executor.imap_unordered(fly, todo,
                                                  lambda job: fly.died(job, WORKER_DIED)):
                rec = _write_parent_side(fly, rec, folder.runs_dir)
                folder.append(dataclasses.replace(rec, flight=None))
                session["runs_flown"] += 1
                bar.update(rec)
    except KeyboardInterrupt as exc:
        bar.close()
        session.update(ended_utc=now_utc(), wall_s=round(time.perf_counter() - t0, 3),
                       interrupted=True)
        folder.add_session(session)
        raise CampaignInterrupted(folder.final, len(folder.done), settings.total, exc) from exc
    bar.close()
    rows = [json.loads(json.dumps(folder.done[r].row)) for r in range(settings.total)]
    summary = summarize_rows(settings, rows)
    session.update(ended_utc=now_utc(), wall_s=round(time.perf_counter() - t0, 3),
                   interrupted=False)
    folder.add_session(session)
    final = folder.finish(csv_text(rows, table_columns(settings, rows)), summary)
    return Result(folder=final, rows=rows, summary=summary, flown=session["runs_flown"])


def summarize_rows(settings: Settings, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """``summary.json`` of the campaign's rows in run order (:mod:`.stats`, :mod:`.grid`)."""
    ids = settings.scenario.agent_ids
    if settings.grid is not None:
        return grid_summary(rows, ids, settings.grid, settings.runs)
    return summarize(rows, ids, None if settings.sweep is None else settings.sweep[0])


def table_columns(settings: Settings, rows: list[dict[str, Any]]) -> list[str]:
    """``runs.csv``'s columns: the sampled names in the order of their first appearance in
    run order (every row that sampled has them all; a run whose sampling failed has none)."""
    names: dict[str, None] = {}
    for row in rows:
        for k in row:
            if k.startswith("sample."):
                names.setdefault(k[len("sample."):])
    if settings.grid is not None:
        return grid_columns(settings.scenario.agent_ids, list(names), settings.grid)
    return columns(settings.scenario.agent_ids, list(names),
                   None if settings.sweep is None else settings.sweep[0])


def _write_parent_side(fly: FlyRun, rec: RunRecord, runs_dir: Path) -> RunRecord:
    """Write the run folder of a record whose worker could not (a remote Dask worker)."""
    if rec.flight is None:
        return rec
    try:
        _write_folder(rec.flight, runs_dir, rec.run)
        return rec
    except Exception as exc:  # noqa: BLE001 - recorded, the campaign goes on
        job = Job(run=rec.run, index=rec.flight.sample["index"], variant=0)
        row = dict(fly.row(job, None, f"run folder not written: {one_line(exc)}", None,
                           rec.flight.sample))
        for k, v in rec.row.items():  # keep the sweep value
            if k.startswith("sweep."):
                row[k] = v
        return dataclasses.replace(rec, row=row, folder=None)


class _Bar:
    """tqdm on stderr: runs done of the total, successes so far, the ETA."""

    def __init__(self, total: int, done: dict[int, RunRecord], show: bool) -> None:
        self.ok = sum(int(r.row["success"]) for r in done.values())
        self.n = len(done)
        self.bar: Any = None
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=self.n, unit="run", file=sys.stderr,
                            dynamic_ncols=True, mininterval=0.5, desc="campaign")
            self.bar.set_postfix_str(self._postfix(), refresh=False)

    def _postfix(self) -> str:
        return f"{self.ok}/{self.n} succeeded"

    def update(self, rec: RunRecord) -> None:
        self.n += 1
        self.ok += int(rec.row["success"])
        if self.bar is not None:
            self.bar.set_postfix_str(self._postfix(), refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


__all__ = ["CampaignInterrupted", "Result", "fly_remaining", "jobs", "plan", "resume", "start",
           "summarize_rows", "table_columns", "task", "variants"]
