"""A campaign over a grid of two swept names (``--sweep`` twice): its task, columns and summary.

The grid's parsing and cells are :mod:`.sweep`'s (:func:`~.sweep.parse_grid`,
:func:`~.sweep.grid_cells`: the first name outer). Variant ``c`` of the campaign is cell ``c``
and run ``r`` flies sample ``r % runs`` in cell ``r // runs``, exactly as the values of one
sweep, so the cells are paired (sample ``i`` has the same seed and offsets in every cell).

* :class:`GridFlyRun` is :class:`~.fly.FlyRun` with one ``sweep.<name>`` column per name (the
  one-sweep column, generalised), placed where a single sweep's column goes: after ``success``.
* :func:`grid_columns`: ``runs.csv``'s columns, the same as a single sweep's with both
  ``sweep.`` columns in the grid's order.
* :func:`grid_summary`: the summary over all runs (:func:`~.stats.summarize`) and, under
  ``sweep``, ``names`` (the two), ``values`` (each name's values, as given) and ``cells``: per
  cell in grid order ``values`` (name → value) and the very summary of its runs (success with
  its Clopper–Pearson interval, percentiles of the touchdown spread, sink, separation, …). A
  cell's runs are taken by run number (cell ``c`` holds runs ``c·runs … (c+1)·runs − 1``), not by
  comparing values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from coland.api import Flight
from coland.campaign.fly import HEAD_COLUMNS, FlyRun, Job, columns
from coland.campaign.stats import summarize
from coland.campaign.sweep import Axis, grid_cells


@dataclass(frozen=True)
class GridFlyRun(FlyRun):
    """The task of a grid campaign: ``variants`` one per cell (grid order), ``grid`` the axes;
    :attr:`~.fly.FlyRun.sweep` stays None."""

    grid: tuple[Axis, ...] = ()

    def row(self, job: Job, flight: Flight | None, error: str, sweep: tuple[str, Any] | None,
            sample: dict[str, Any] | None = None) -> dict[str, Any]:
        """:meth:`.FlyRun.row` with the cell's value of each name after ``success``."""
        base = super().row(job, flight, error, None, sample)
        cell = grid_cells(self.grid)[job.variant]
        return with_sweep_columns(base, self.grid, cell)


def with_sweep_columns(row: dict[str, Any], grid: Sequence[Axis],
                       cell: Sequence[Any]) -> dict[str, Any]:
    """``row`` with ``sweep.<name>`` = the cell's value inserted after the head columns."""
    out: dict[str, Any] = {k: row[k] for k in HEAD_COLUMNS if k in row}
    for (name, _), value in zip(grid, cell, strict=True):
        out[f"sweep.{name}"] = value
    out.update((k, v) for k, v in row.items() if k not in out)
    return out


def grid_columns(agent_ids: tuple[str, ...], sample_names: list[str],
                 grid: Sequence[Axis]) -> list[str]:
    """``runs.csv``'s columns with a grid (module doc)."""
    cols = columns(agent_ids, sample_names, None)
    at = len(HEAD_COLUMNS)
    return cols[:at] + [f"sweep.{name}" for name, _ in grid] + cols[at:]


def grid_summary(rows: Sequence[dict[str, Any]], agent_ids: Sequence[str],
                 grid: Sequence[Axis], runs: int) -> dict[str, Any]:
    """``summary.json`` of a grid campaign's rows in run order (module doc)."""
    out = summarize(rows, agent_ids)
    cells = []
    for c, cell in enumerate(grid_cells(grid)):
        part = rows[c * runs:(c + 1) * runs]
        cells.append({"values": {name: v for (name, _), v in zip(grid, cell, strict=True)},
                      **summarize(part, agent_ids)})
    out["sweep"] = {"names": [name for name, _ in grid],
                    "values": [list(values) for _, values in grid], "cells": cells}
    return out


__all__ = ["GridFlyRun", "grid_columns", "grid_summary", "with_sweep_columns"]
