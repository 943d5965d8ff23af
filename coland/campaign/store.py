"""The campaign folder: its settings, the checkpoint that makes it resumable, its results.

A campaign ``DIR`` follows the run-folder convention (:mod:`coland.records.rundir`): it is
written as ``DIR.partial`` while it runs, under an advisory lock (``flock``, the one
:func:`~coland.records.rundir.partial_in_use` tests) so that a second campaign or a resume
cannot write into it at the same time, and renamed to ``DIR`` when every run is in. A folder
without the suffix is always a complete campaign; a ``DIR.partial`` without a live lock is an
interrupted one, which ``coland campaign --resume DIR`` completes.

Files:

* ``campaign.json`` — the settings, written once at the start: the fully resolved scenario
  (its ``[dispersion]`` table included, so a resume samples exactly the same runs, whatever the
  scenario file has become), where it came from, the campaign seed, the runs per sweep value,
  the sweep (``{name, values}``; a grid's two as a list of them), ``--telemetry``. A resume
  reads nothing else to know what to fly.
* ``runs.jsonl`` — **the checkpoint**: one JSON line per completed run, in the order of
  completion (``run``, its ``row``, its ``folder``, its ``wall_s``), each written with one
  ``write`` and ``fsync`` before the next result is taken, so a hard kill (SIGKILL, power loss)
  loses at most the runs in flight. A line cut short by the kill is dropped (and cut from the
  file) when the campaign resumes; a run recorded twice keeps its first line.
* ``runs.csv`` — one row per run **in run order** (:mod:`.fly` gives the columns), written at
  the end from the checkpoint, so it is byte-identical whatever the order of completion, the
  backend, the number of workers and the interruptions. Floats are written as Python's
  shortest round-trip ``repr``, None as an empty cell.
* ``summary.json`` — the statistics (:mod:`.stats`), a function of ``runs.csv`` alone.
* ``timing.json`` — everything that varies between two identical campaigns: every session
  (start, end, backend, runs flown, wall time, whether it was interrupted) and the runs' wall
  times. Kept out of the other files so that they compare byte for byte.
* ``runs/run-XXXXX/`` — run folders (``--telemetry``), each a complete ``coland run`` folder.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from coland import __version__
from coland.campaign.fly import RUNS_DIR, RunRecord
from coland.harness.scenario import Scenario, ScenarioError, scenario_from_dict
from coland.records.files import parse_json, read_json_file, write_text_atomic
from coland.records.rundir import (
    PARTIAL_SUFFIX,
    lock_folder,
    partial_in_use,
    partial_path,
    write_json,
)

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX: no lock
    fcntl = None  # type: ignore[assignment]

SETTINGS = "campaign.json"
CHECKPOINT = "runs.jsonl"
RUNS_CSV = "runs.csv"
SUMMARY = "summary.json"
TIMING = "timing.json"
FORMAT = 1


class CampaignError(ValueError):
    """A campaign folder that cannot be created, resumed or read; one line naming it."""


@dataclass(frozen=True)
class Settings:
    """What a campaign flies (``campaign.json``)."""

    scenario: Scenario
    source: str
    campaign_seed: int
    runs: int
    telemetry: str = "failed"
    sweep: tuple[str, tuple[Any, ...]] | None = None
    grid: tuple[tuple[str, tuple[Any, ...]], ...] | None = None
    """Two swept names (``--sweep`` twice): their product; ``sweep`` is then None."""

    @property
    def axes(self) -> tuple[tuple[str, tuple[Any, ...]], ...]:
        """The swept names and their values: the grid's two, the sweep's one, or none."""
        if self.grid is not None:
            return self.grid
        return () if self.sweep is None else (self.sweep,)

    @property
    def total(self) -> int:
        """Runs in the campaign: ``runs`` at every sweep value (every cell of a grid)."""
        return self.runs * math.prod(len(values) for _, values in self.axes)

    def to_json(self) -> dict[str, Any]:
        """The ``campaign.json`` document."""
        return {"format": FORMAT, "coland_version": __version__, "source": self.source,
                "campaign_seed": self.campaign_seed, "runs": self.runs,
                "total_runs": self.total, "telemetry": self.telemetry,
                "sweep": self._sweep_json(),
                "agents": list(self.scenario.agent_ids), "scenario": self.scenario.to_dict()}

    def _sweep_json(self) -> Any:
        """``campaign.json``'s ``sweep``: None, ``{name, values}``, or a grid's list of them."""
        if self.grid is not None:
            return [{"name": n, "values": list(v)} for n, v in self.grid]
        return None if self.sweep is None else {"name": self.sweep[0],
                                                "values": list(self.sweep[1])}

    @classmethod
    def from_json(cls, doc: Any, where: str) -> Settings:
        """The settings of a ``campaign.json`` document (CampaignError naming ``where``)."""
        try:
            sweep = doc["sweep"]
            sc = scenario_from_dict(doc["scenario"], source=f"{where}: scenario",
                                    resolved=True)
            return cls(scenario=sc, source=str(doc["source"]),
                       campaign_seed=int(doc["campaign_seed"]), runs=int(doc["runs"]),
                       telemetry=str(doc["telemetry"]),
                       sweep=None if sweep is None or isinstance(sweep, list) else
                       (str(sweep["name"]), tuple(sweep["values"])),
                       grid=tuple((str(a["name"]), tuple(a["values"])) for a in sweep)
                       if isinstance(sweep, list) else None)
        except ScenarioError as exc:
            raise CampaignError(str(exc)) from None
        except (KeyError, TypeError, ValueError) as exc:
            raise CampaignError(f"{where}: not a campaign's settings ({exc!r} missing or "
                                "malformed)") from None


def now_utc() -> str:
    """The current UTC time, ``2026-12-13T14:42:10Z``."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def final_of(path: Path) -> Path:
    """The campaign folder ``DIR`` named by ``DIR`` or ``DIR.partial``."""
    path = Path(path)
    if path.name.endswith(PARTIAL_SUFFIX):
        return path.with_name(path.name[: -len(PARTIAL_SUFFIX)])
    return path


class CampaignFolder:
    """An open campaign folder (module doc): create it or open it to resume, append runs,
    finish it. Use as a context manager (the lock is released on exit)."""

    def __init__(self, final: Path, settings: Settings, done: dict[int, RunRecord],
                 fd: int | None) -> None:
        self.final = Path(final)
        self.partial = partial_path(self.final)
        self.settings = settings
        self.done = done
        self._fd = fd

    @property
    def path(self) -> Path:
        """Where the campaign is written now (``DIR.partial`` until it is finished)."""
        return self.partial if self.partial.is_dir() else self.final

    @property
    def runs_dir(self) -> Path:
        """The run folders' folder."""
        return self.path / RUNS_DIR

    @classmethod
    def create(cls, final: Path, settings: Settings) -> CampaignFolder:
        """Start a new campaign in ``final`` (written as ``final.partial``)."""
        final = Path(final)
        msg = taken_message(final)
        if msg is not None:
            raise CampaignError(msg)
        partial = partial_path(final)
        try:
            partial.mkdir(parents=True)
        except FileExistsError:
            raise CampaignError(taken_message(final) or f"{partial}: exists") from None
        except OSError as exc:
            raise CampaignError(f"{final}: cannot create the campaign folder: "
                                f"{exc.strerror or exc}") from None
        fd = lock_folder(partial)
        try:
            write_json(settings.to_json(), partial / SETTINGS)
            (partial / CHECKPOINT).touch()
        except BaseException:
            if fd is not None:
                os.close(fd)
            shutil.rmtree(partial, ignore_errors=True)
            raise
        return cls(final, settings, {}, fd)

    @classmethod
    def resume(cls, path: Path) -> CampaignFolder:
        """Open the interrupted campaign ``path`` (``DIR`` or ``DIR.partial``) to complete it,
        or a complete one (nothing left to fly)."""
        final = final_of(path)
        partial = partial_path(final)
        folder = partial if partial.is_dir() else final
        if not (folder / SETTINGS).is_file():
            if not partial.exists() and not final.exists():
                raise CampaignError(f"{final}: no such campaign folder (nor {partial.name})")
            raise CampaignError(f"{folder}: not a campaign folder (no {SETTINGS})")
        fd = None
        if folder == partial:
            fd = lock_folder(partial)
            if fd is None and fcntl is not None:
                raise CampaignError(f"{partial}: another campaign is writing it right now "
                                    "(wait for it to finish)")
        try:
            doc = read_json_file(folder / SETTINGS, "campaign settings file",
                                 "a campaign's campaign.json", CampaignError)
            settings = Settings.from_json(doc, str(folder / SETTINGS))
            done = read_checkpoint(folder / CHECKPOINT, repair=folder == partial)
        except BaseException:
            if fd is not None:
                os.close(fd)
            raise
        return cls(final, settings, done, fd)

    @property
    def complete(self) -> bool:
        """Whether the campaign was finished (renamed to ``DIR``)."""
        return not self.partial.is_dir() and (self.final / RUNS_CSV).is_file()

    def append(self, rec: RunRecord) -> None:
        """Checkpoint ``rec``: one line, written and flushed to disk before this returns."""
        line = json.dumps({"run": rec.run, "row": rec.row, "folder": rec.folder,
                           "wall_s": round(rec.wall_s, 4)}, allow_nan=False) + "\n"
        fd = os.open(self.partial / CHECKPOINT, os.O_WRONLY | os.O_APPEND)
        try:
            os.write(fd, line.encode("utf-8"))
            os.fsync(fd)
        finally:
            os.close(fd)
        self.done.setdefault(rec.run, rec)

    def clear_orphans(self) -> list[str]:
        """Remove the run folders (and partials) of runs the checkpoint does not hold: the
        leftovers of runs in flight when the campaign was killed (they are flown again)."""
        removed = []
        kept = {r.folder for r in self.done.values() if r.folder}
        if not self.runs_dir.is_dir():
            return removed
        for p in sorted(self.runs_dir.iterdir()):
            if p.name in kept or (p.name.endswith(PARTIAL_SUFFIX) and partial_in_use(p)):
                continue
            if p.is_dir():
                shutil.rmtree(p)
                removed.append(p.name)
        return removed

    def add_session(self, session: dict[str, Any]) -> None:
        """Record a session (start, end, backend, runs flown, interrupted) in timing.json."""
        path = self.path / TIMING
        doc: dict[str, Any] = {"sessions": []}
        if path.is_file():
            with contextlib.suppress(OSError, ValueError):
                doc = json.loads(path.read_text(encoding="utf-8"))
        doc.setdefault("sessions", []).append(session)
        walls = [r.wall_s for r in self.done.values()]
        doc["runs"] = {"count": len(walls), "wall_s_total": round(sum(walls), 3),
                       "wall_s_max": round(max(walls), 3) if walls else None}
        write_json(doc, path)

    def finish(self, csv_text: str, summary: dict[str, Any]) -> Path:
        """Write runs.csv and summary.json, then rename ``DIR.partial`` to ``DIR``."""
        write_text_atomic(self.partial / RUNS_CSV, csv_text)
        write_json(summary, self.partial / SUMMARY)
        if self.final.exists():
            raise CampaignError(f"{self.final}: appeared while the campaign ran; its results "
                                f"are left in {self.partial}")
        os.rename(self.partial, self.final)
        return self.final

    def close(self) -> None:
        """Release the lock."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> CampaignFolder:
        """The folder itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Release the lock (the folder stays as it is: resumable when not finished)."""
        self.close()


def taken_message(final: Path) -> str | None:
    """Why ``final`` cannot take a new campaign, in one line; None when it can."""
    from coland.records.rundir import creatable_message

    partial = partial_path(final)
    if (partial / SETTINGS).is_file():
        if partial_in_use(partial):
            return (f"{final}: a campaign is being written into {partial} right now (choose "
                    "another --out)")
        return (f"{final}: {partial} is an interrupted campaign: complete it with `coland "
                f"campaign --resume {final}`, or remove it, or choose another --out")
    if (final / SETTINGS).is_file():
        return f"{final}: campaign folder already exists (choose another --out)"
    if final.exists() or final.is_symlink():
        return f"{final}: already exists (choose another --out: a campaign never writes into " \
               "an existing path)"
    if partial.exists() or partial.is_symlink():
        return f"{final}: {partial} exists and is not a campaign (choose another --out)"
    return creatable_message(final)


def read_checkpoint(path: Path, repair: bool = False) -> dict[int, RunRecord]:
    """The runs a checkpoint holds, by run number. A last line cut short (a kill in the middle
    of a write) is ignored and, with ``repair``, cut from the file; any other bad line is an
    error naming its line."""
    if not path.is_file():
        return {}
    data = path.read_bytes()
    done: dict[int, RunRecord] = {}
    good = 0
    lines = data.split(b"\n")
    for k, raw in enumerate(lines):
        last = k == len(lines) - 1
        if not raw.strip():
            if not last:
                good += len(raw) + 1
            continue
        try:
            doc = parse_json(raw.decode("utf-8"), f"{path}: line {k + 1}", "a JSON object",
                             CampaignError)
            rec = RunRecord(run=int(doc["run"]), row=dict(doc["row"]), folder=doc["folder"],
                            wall_s=float(doc["wall_s"]))
        except (CampaignError, UnicodeDecodeError, KeyError, TypeError, ValueError) as exc:
            if last:  # the line the kill cut short (it has no newline)
                break
            raise CampaignError(f"{path}: line {k + 1}: not a run record ({exc})") from None
        if last:  # a complete record without its newline: keep it, end the line
            good += len(raw)
            done.setdefault(rec.run, rec)
            if repair:
                with open(path, "ab") as fh:
                    fh.write(b"\n")
            return done
        good += len(raw) + 1
        done.setdefault(rec.run, rec)
    if repair and good < len(data):
        os.truncate(path, good)
    return done


def csv_text(rows: list[dict[str, Any]], cols: list[str]) -> str:
    """``runs.csv``'s text (module doc): a header, one line per row, floats as ``repr``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in cols])
    return buf.getvalue()


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return str(v)


__all__ = ["CHECKPOINT", "RUNS_CSV", "SETTINGS", "SUMMARY", "TIMING", "CampaignError",
           "CampaignFolder", "Settings", "csv_text", "final_of", "now_utc", "read_checkpoint",
           "taken_message"]
