"""What every coland figure shares: the Agg backend, paper-size fonts, one colour per agent,
panel letters, legends, end-of-flight markers, the obstacle and saving.

:mod:`coland.plots` is the only package of coland that imports matplotlib.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.artist import Artist  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402

from coland.harness.scenario import Obstacle

PAPER_WIDTH_IN = 7.0
"""Width of every run figure [in]: a two-column paper page."""
FONT_PT = 8.0
"""Tick, axis-label and legend font size [pt]; panel titles are one point larger."""
FLYING = "flying"
"""``status`` of a telemetry row while the agent is still flying."""
_TIME_LIMIT = "time_limit"
_LANDED = "landed"
_OBSTACLE_COLOR = "tab:red"
_HANDLE_EM = 2.4
_COLSPACE_EM = 1.4
_RUN_STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))


def agent_colors(agents: list[str] | tuple[str, ...]) -> dict[str, str]:
    """One colour per agent id, by position in ``agents`` (tab10, then tab20 past ten)."""
    palette = list(plt.get_cmap("tab10").colors)
    if len(agents) > len(palette):
        palette = list(plt.get_cmap("tab20").colors)
    return {a: matplotlib.colors.to_hex(palette[k % len(palette)]) for k, a in enumerate(agents)}


def _agents(df: pd.DataFrame) -> list[str]:
    """Agent ids in order of first appearance."""
    return [str(a) for a in pd.unique(df["agent"])]


def _panel(ax: Axes, letter: str, name: str, xlabel: str, ylabel: str) -> None:
    """Panel letter and name as title, labels with units, paper-size ticks, light grid."""
    ax.set_title(f"({letter}) {name}", fontsize=FONT_PT + 1)
    ax.set_xlabel(xlabel, fontsize=FONT_PT)
    ax.set_ylabel(ylabel, fontsize=FONT_PT)
    ax.tick_params(labelsize=FONT_PT)
    ax.grid(True, lw=0.4, alpha=0.6)
    fmt = ax.yaxis.get_major_formatter()
    if isinstance(fmt, ScalarFormatter):  # small values as "×1e−4" above the axis, not 0.00015
        fmt.set_powerlimits((-3, 4))
        ax.yaxis.get_offset_text().set_fontsize(FONT_PT)


def _agent_legend(fig: Figure, df: pd.DataFrame, colors: dict[str, str],
                  extra: list[Artist], end_markers: bool = True) -> None:
    """One legend below the panels: the agents, the line meanings, the end markers used."""
    handles: list[Artist] = [Line2D([], [], color=colors[a], lw=1.4, label=a)
                             for a in _agents(df)]
    handles += extra
    ends = _end_rows(df)["status"]
    if end_markers and (ends == _LANDED).any():
        handles.append(Line2D([], [], color="0.3", ls="", marker="o", ms=4, label="landed"))
    if end_markers and (~ends.isin([_LANDED, _TIME_LIMIT, FLYING])).any():
        handles.append(Line2D([], [], color="0.3", ls="", marker="X", ms=5,
                              label="crash / diverged"))
    _figure_legend(fig, handles)


def _figure_legend(fig: Figure, handles: list[Artist]) -> None:
    """A frameless legend centred below the panels, in as many rows as the width needs.

    Entries read left to right, row by row (matplotlib fills legend columns first, so the
    handles are reordered for that).
    """
    em = FONT_PT / 72.0  # [in]
    width_in = sum((_HANDLE_EM + 0.8 + _COLSPACE_EM) * em
                   + 0.55 * em * len(str(h.get_label())) for h in handles)
    rows = max(1, math.ceil(width_in / (0.92 * fig.get_figwidth())))
    ncol = math.ceil(len(handles) / rows)
    grid = [handles[r * ncol:(r + 1) * ncol] for r in range(rows)]
    ordered = [g[c] for c in range(ncol) for g in grid if c < len(g)]
    fig.legend(handles=ordered, loc="outside lower center", ncol=ncol, fontsize=FONT_PT,
               frameon=False, handlelength=_HANDLE_EM, columnspacing=_COLSPACE_EM)


def _suptitle(fig: Figure, title: str) -> None:
    """Figure title, wrapped to the figure's width."""
    if title:
        fig.suptitle(textwrap.fill(title, 110), fontsize=FONT_PT + 1.5)


def _end_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Each agent's last row (it holds the termination reason)."""
    return df.groupby("agent", sort=False).tail(1)


def _end_marker(ax: Axes, d: pd.DataFrame, x: pd.Series, y: pd.Series, color: str) -> None:
    """Mark where one agent's flight ended: dot if landed, cross if it crashed or diverged."""
    status = str(d["status"].iloc[-1])
    if status in (_TIME_LIMIT, FLYING):
        return
    marker, size = ("o", 4) if status == _LANDED else ("X", 6)
    ax.plot(x.iloc[-1], y.iloc[-1], ls="", marker=marker, ms=size, color=color, mec="k",
            mew=0.5, zorder=5)


def _draw_obstacle(ax: Axes, ob: Obstacle) -> None:
    """The obstacle (filled red) and its clearance margin (dotted outline) in x [km]–h [m]."""
    x0 = (ob.x_m - ob.length_m / 2) / 1000.0
    m = ob.clearance_margin_m
    ax.add_patch(Rectangle((x0, 0.0), ob.length_m / 1000.0, ob.top_m, color=_OBSTACLE_COLOR,
                           alpha=0.85, lw=0, zorder=3))
    ax.add_patch(Rectangle((x0 - m / 1000.0, 0.0), (ob.length_m + 2 * m) / 1000.0, ob.top_m + m,
                           fill=False, ec=_OBSTACLE_COLOR, ls=":", lw=1.0, zorder=3))


def _closeup_window(df: pd.DataFrame, ob: Obstacle | None
                    ) -> tuple[str, tuple[float, float], tuple[float, float]]:
    """Name, x range [km] and h range [m] of the trajectory close-up.

    Around the obstacle if there is one (high enough to show every agent passing it); else
    around the touchdown points; else (nobody landed) the last fifth of the distance flown.
    """
    if ob is not None:
        half_m = max(600.0, 5 * ob.length_m)
        near = df.loc[(df["x_m"] - ob.x_m).abs() <= half_m, "h_m"]
        h_top = max(3.0 * (ob.top_m + ob.clearance_margin_m),
                    1.1 * float(near.max()) if len(near) else 0.0)
        return ("obstacle", ((ob.x_m - half_m) / 1000.0, (ob.x_m + half_m) / 1000.0),
                (0.0, h_top))
    ends = _end_rows(df)
    landed = ends[ends["status"] == _LANDED]
    if len(landed):
        lo, hi = landed["x_m"].min() / 1000.0, landed["x_m"].max() / 1000.0
        return "touchdown", (lo - 0.8, hi + 0.3), (0.0, 50.0)
    x_lo, x_hi = float(df["x_m"].min()), float(df["x_m"].max())
    start = x_hi - max(0.2 * (x_hi - x_lo), 1.0)
    h = df.loc[df["x_m"] >= start, "h_m"]
    pad = max(0.05 * float(h.max() - h.min()), 1.0)
    return ("end of run", (start / 1000.0, x_hi / 1000.0 + 0.02 * (x_hi - start) / 1000.0),
            (max(float(h.min()) - pad, 0.0), float(h.max()) + pad))


def _fleet_effort(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Time and Σ_agents (J1_cum + J2_cum); a stopped agent keeps its last value."""
    wide = (df.assign(J=df["J1_cum"] + df["J2_cum"])
              .pivot(index="tick", columns="agent", values="J")
              .sort_index())
    times = df.groupby("tick")["time_s"].first().reindex(wide.index)
    total = wide.ffill().fillna(0.0).sum(axis=1)
    return times.to_numpy(), total.to_numpy()


def save_figure(fig: Figure, path: Path, dpi: int = 150) -> None:
    """Write ``fig`` as PNG and close it."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
