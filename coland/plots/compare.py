"""Several runs overlaid (``coland compare --plot``): altitude and fleet effort."""

from __future__ import annotations

import dataclasses

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from coland.plots.style import (  # the package-private helpers
    _RUN_STYLES,
    _agents,
    _fleet_effort,
    _panel,
    agent_styles,
    layout,
    new_figure,
    plot_agent,
)


def compare_figure(runs: list[tuple[str, pd.DataFrame]], title: str = "") -> Figure:
    """Several runs overlaid: altitude per agent and the fleet's total effort, against time.

    Colour and marker = agent (as in the other figures; the markers staggered, so agents on one
    path stay visible), line style and width = run (later runs are drawn thinner on top, so
    runs that coincide stay visible). Panel (b) is Σ_agents (J1_cum + J2_cum): an agent that
    has stopped keeps its final effort.

    Args:
        runs: ``(label, telemetry table)`` per run, drawn in this order.
        title: Figure title.

    Raises:
        ValueError: If ``runs`` is empty or has more runs than there are line styles.
    """
    if not runs:
        raise ValueError("compare_figure: expected at least one run, got none")
    if len(runs) > len(_RUN_STYLES):
        raise ValueError(f"compare_figure: at most {len(_RUN_STYLES)} runs can be told apart "
                         f"by line style, got {len(runs)}")
    agents = list(dict.fromkeys(a for _, df in runs for a in _agents(df)))
    styles = agent_styles(agents)
    span = (min(float(df["time_s"].min()) for _, df in runs),
            max(float(df["time_s"].max()) for _, df in runs))
    fig = new_figure()
    ax_h, ax_j = (fig.add_axes((0.0, 0.0, 1.0, 1.0)) for _ in range(2))
    run_handles = []
    for k, ((label, df), ls) in enumerate(zip(runs, _RUN_STYLES, strict=False)):
        lw = max(1.8 - 0.3 * k, 0.7)  # later runs thinner: coinciding runs stay visible
        for agent, d in df.groupby("agent", sort=False):
            st = dataclasses.replace(styles[str(agent)], lw=lw,
                                     zorder=styles[str(agent)].zorder + k)
            plot_agent(ax_h, d["time_s"], d["h_m"], st, span=span, ls=ls)
        t, total = _fleet_effort(df)
        ax_j.plot(t, total, lw=lw, ls=ls, color="0.15", zorder=2 + k)
        run_handles.append(Line2D([], [], color="0.15", lw=lw, ls=ls, label=label))
    _panel(ax_h, "a", "altitude", "time [s]", "altitude h [m]")
    _panel(ax_j, "b", "fleet control effort", "time [s]",
           r"$\Sigma\,(J_1 + J_2)$ [deg$^2\!\cdot$s]")
    ax_h.set_ylim(bottom=0.0)
    handles = [Line2D([], [], color=styles[a].color, lw=1.4, marker=styles[a].marker, ms=4.0,
                      mec="white", mew=0.5, label=a) for a in agents]
    layout(fig, [[ax_h, ax_j]], [2.3], title=title, legend=handles + run_handles)
    return fig
