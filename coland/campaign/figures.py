"""A finished campaign's figures (:mod:`coland.plots.campaign`), drawn from its ``runs.csv``
into ``DIR/figures/``: ``touchdowns.png`` (touchdown points with their 2σ ellipses),
``ecdf.png`` (touchdown sink rate and spread against the limits and goals) and, with a sweep,
``sweep.png`` (success rate against the swept value; with two swept names the heat maps of
success and p95 touchdown spread over their grid, :mod:`coland.plots.sweep_grid`). They are
drawn after the folder is complete (a figure that cannot be drawn loses no run) and can be drawn
again from the folder alone (:func:`draw`)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from coland.campaign.store import RUNS_CSV, Settings

FIGURES_DIR = "figures"


def draw(folder: Path, settings: Settings) -> list[Path]:
    """Draw the figures of the complete campaign ``folder``; return the files written."""
    from coland.plots.campaign import ecdf_figure, sweep_figure, sweep_rows, touchdown_figure

    runs = pd.read_csv(Path(folder) / RUNS_CSV)
    out = Path(folder) / FIGURES_DIR
    out.mkdir(exist_ok=True)
    sc = settings.scenario
    title = sc.description or sc.name
    paths = [touchdown_figure(runs, sc.agent_ids, out / "touchdowns.png", title=title),
             ecdf_figure(runs, sc.agent_ids, sc.limits, out / "ecdf.png", title=title)]
    if settings.grid is not None:
        from coland.plots.sweep_grid import sweep_grid_figure

        names = [name for name, _ in settings.grid]
        paths.append(sweep_grid_figure(runs, names, out / "sweep.png"))
    elif settings.sweep is not None:
        name = settings.sweep[0]
        paths.append(sweep_figure(sweep_rows(runs, name), name, out / "sweep.png"))
    return paths


__all__ = ["FIGURES_DIR", "draw"]
