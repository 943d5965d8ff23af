"""What every coland figure shares: the Agg backend, paper-size fonts, one style per agent,
the fixed layout, panel letters, legends, touchdown and end-of-flight markers, the obstacle and
saving.

:mod:`coland.plots` is the only package of coland that imports matplotlib.

**Agents.** Each agent has a colour, a marker and a line width (:func:`agent_styles`): the
first agent is drawn widest and underneath, later agents thinner on top, and each line carries
a few markers of its agent's shape, staggered along the line. Agents that fly the same path
(a converged fleet) therefore stay visible: the coinciding lines read as one banded line with
every agent's markers on it.

**References** (height reference, trim α, trim elevator) are wide pale bands in the agent's
colour under the data: where an agent tracks its reference the band is the line's halo, where
it lags the band shows beside it.

**Layout.** Figures are laid out once, from the font size (:func:`layout`): fixed margins in
ems for tick labels, axis labels, panel titles, the figure title and the legend rows. There is
no layout engine, so saving draws each PNG once (a constrained layout draws the figure a
second time and measures every text to place the panels).

**Every sample is drawn.** Lines are not decimated: at 20 Hz a flight is a few thousand
samples per line, and Agg's path simplification already merges sub-pixel segments when it
rasterises (a min/max decimation to 2000 points measured no faster).
"""

from __future__ import annotations

import math
import re
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.artist import Artist  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402

from coland.harness.scenario import Obstacle

PAPER_WIDTH_IN = 7.0
"""Width of every figure [in]: a two-column paper page."""
FONT_PT = 8.0
"""Tick, axis-label and legend font size [pt]; panel titles are one point larger."""
TITLE_PT = FONT_PT + 1.5
"""Figure title font size [pt]."""
FLYING = "flying"
"""``status`` of a telemetry row while the agent is still flying."""
LANDED = "landed"
_TIME_LIMIT = "time_limit"
_OBSTACLE_COLOR = "tab:red"
_HANDLE_EM = 2.6
_COLSPACE_EM = 1.4
_RUN_STYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))
_MARKERS = ("o", "s", "^", "D", "v", "p", "h", "<", ">", "*")
_REF_LW = 4.2
_REF_ALPHA = 0.28
_TOUCHDOWN_LS = (0, (1.5, 1.5))
_EM = FONT_PT / 72.0  # [in]


def __getattr__(name: str) -> Any:
    """``style.plt``: pyplot, imported on first use (the figures here do not need it)."""
    if name == "plt":
        import matplotlib.pyplot as plt

        return plt
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- agents ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class AgentStyle:
    """How one agent is drawn in every figure."""

    color: str
    marker: str
    lw: float  # line width [pt]: the first agent widest
    end_ms: float  # size of its end-of-flight marker [pt]: the first agent largest
    zorder: float  # later agents on top
    mark_phase: float  # where its markers sit between two marker times (0…1): staggered


def agent_colors(agents: list[str] | tuple[str, ...]) -> dict[str, str]:
    """One colour per agent id, by position in ``agents`` (tab10, then tab20 past ten)."""
    import matplotlib.colors as mcolors
    from matplotlib import colormaps

    palette = list(colormaps["tab10"].colors)
    if len(agents) > len(palette):
        palette = list(colormaps["tab20"].colors)
    return {a: mcolors.to_hex(palette[k % len(palette)]) for k, a in enumerate(agents)}


def agent_styles(agents: list[str] | tuple[str, ...]) -> dict[str, AgentStyle]:
    """Colour (:func:`agent_colors`), marker, width and draw order of each agent, by position.

    Widths fall from 2.0 pt (first agent, drawn first) to 0.8 pt (last, drawn on top); the
    markers of agent k sit (k + 0.5)/n of a marker step later than the first marker time, so
    agents on one path show their markers side by side.
    """
    colors = agent_colors(agents)
    n = len(agents)
    out = {}
    for k, a in enumerate(agents):
        frac = k / (n - 1) if n > 1 else 0.0
        out[a] = AgentStyle(color=colors[a], marker=_MARKERS[k % len(_MARKERS)],
                            lw=2.0 - 1.2 * frac, end_ms=8.0 - 3.5 * frac, zorder=3.0 + 0.01 * k,
                            mark_phase=(k + 0.5) / max(n, 1))
    return out


def _agents(df: pd.DataFrame) -> list[str]:
    """Agent ids in order of first appearance."""
    return [str(a) for a in pd.unique(df["agent"])]


N_MARKS = 7
"""Markers per agent line over the time span of a panel."""


def plot_agent(ax: Axes, x: Any, y: Any, st: AgentStyle, *, t: Any = None,
               span: tuple[float, float] | None = None, **kw: Any) -> Line2D:
    """One agent's line in its style, every sample, and its markers.

    The markers sit at the samples nearest to :data:`N_MARKS` times spread over ``span``
    (default: the line's own time range), shifted by the agent's ``mark_phase``; ``t`` is the
    time of each sample (default: ``x`` is time). They are drawn above every agent's line.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    line, = ax.plot(x, y, color=st.color, lw=st.lw, zorder=st.zorder,
                    solid_joinstyle="round", **kw)
    t = x if t is None else np.asarray(t, dtype=float)
    if t.size:
        t0, t1 = span if span is not None else (float(t[0]), float(t[-1]))
        step = (t1 - t0) / N_MARKS
        at = t0 + step * (st.mark_phase + np.arange(N_MARKS))
        at = at[(at >= t[0]) & (at <= t[-1])]
        idx = np.unique(np.clip(np.searchsorted(t, at), 0, t.size - 1))
        idx = idx[np.isfinite(y[idx])]
        ax.plot(x[idx], y[idx], ls="", marker=st.marker, ms=3.8, mew=0.5, mec="white",
                color=st.color, zorder=5.0 + st.zorder / 100.0, gid="agent-marker")
    return line


def plot_reference(ax: Axes, x: Any, y: Any, st: AgentStyle) -> Line2D:
    """A reference of one agent: a wide pale band in its colour, under every data line."""
    line, = ax.plot(np.asarray(x, dtype=float), np.asarray(y, dtype=float), color=st.color,
                    lw=_REF_LW, alpha=_REF_ALPHA, zorder=1.5,
                    solid_capstyle="butt")
    line.set_gid("reference")
    return line


def reference_handle(label: str) -> Line2D:
    """Legend entry of the reference bands."""
    return Line2D([], [], color="0.35", lw=_REF_LW, alpha=_REF_ALPHA + 0.1,
                  solid_capstyle="butt", label=label)


def agent_handles(agents: list[str], styles: dict[str, AgentStyle]) -> list[Artist]:
    """Legend entries of the agents: colour, width and marker."""
    return [Line2D([], [], color=styles[a].color, lw=styles[a].lw, marker=styles[a].marker,
                   ms=4.0, mec="white", mew=0.5, label=a) for a in agents]


# --- ends of flights --------------------------------------------------------------------------

def _end_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Each agent's last row (it holds the termination reason)."""
    return df.groupby("agent", sort=False).tail(1)


def touchdowns(df: pd.DataFrame) -> pd.DataFrame:
    """The last row of every agent that landed (its touchdown: ``time_s``, ``x_m``, …)."""
    ends = _end_rows(df)
    return ends[ends["status"] == LANDED]


def _touchdown_groups(td: pd.DataFrame) -> list[tuple[float, list[str]]]:
    """Touchdown times with the agents that landed then (equal to the logged 0.01 s), in time
    order; each time is its first agent's."""
    groups: dict[float, tuple[float, list[str]]] = {}
    for a, t in zip(td["agent"], td["time_s"], strict=True):
        groups.setdefault(round(float(t), 2), (float(t), []))[1].append(str(a))
    return [groups[k] for k in sorted(groups)]


def touchdown_label(df: pd.DataFrame) -> str:
    """Legend text of the touchdown lines: the times, each with its agents."""
    groups = _touchdown_groups(touchdowns(df))
    every = len(groups) == 1 and len(groups[0][1]) == df["agent"].nunique() > 1
    if every:
        return f"touchdown, all at {groups[0][0]:.2f} s"
    return "touchdown " + ", ".join(f"{' '.join(a)} {t:.2f} s" for t, a in groups)


def touchdown_handle(df: pd.DataFrame) -> Line2D | None:
    """Legend entry of the touchdown lines (None if nobody landed)."""
    if not len(touchdowns(df)):
        return None
    return Line2D([], [], color="0.3", lw=0.9, ls=_TOUCHDOWN_LS, label=touchdown_label(df))


def mark_touchdowns(ax: Axes, df: pd.DataFrame, styles: dict[str, AgentStyle]) -> None:
    """A vertical dotted line at each touchdown time (x axis = time): in the agent's colour,
    dark grey where several agents touched down at that time (to the logged 0.01 s)."""
    for t, agents in _touchdown_groups(touchdowns(df)):
        color = styles[agents[0]].color if len(agents) == 1 else "0.25"
        ax.axvline(t, color=color, lw=0.9, ls=_TOUCHDOWN_LS, zorder=1.8, gid="touchdown")


def end_marker(ax: Axes, d: pd.DataFrame, x: Any, y: Any, st: AgentStyle) -> None:
    """Mark where one agent's flight ended: its marker (black edge) if landed, a cross if it
    crashed or diverged; nothing at the time limit. Earlier agents' markers are larger and
    drawn first, so markers at one point stay visible."""
    status = str(d["status"].iloc[-1])
    if status in (_TIME_LIMIT, FLYING):
        return
    marker, size = (st.marker, st.end_ms) if status == LANDED else ("X", st.end_ms + 1.0)
    ax.plot(np.asarray(x)[-1], np.asarray(y)[-1], ls="", marker=marker, ms=size,
            color=st.color, mec="k", mew=0.6, zorder=6.0 + st.zorder / 100.0, gid="end")


def end_handles(df: pd.DataFrame) -> list[Artist]:
    """Legend entries of the end markers that occur in ``df``."""
    ends = _end_rows(df)["status"]
    out: list[Artist] = []
    if (ends == LANDED).any():
        out.append(Line2D([], [], color="0.75", ls="", marker="o", ms=5, mec="k", mew=0.6,
                          label="landed"))
    if (~ends.isin([LANDED, _TIME_LIMIT, FLYING])).any():
        out.append(Line2D([], [], color="0.75", ls="", marker="X", ms=6, mec="k", mew=0.6,
                          label="crash / diverged"))
    return out


# --- panels, layout, title, legend -----------------------------------------------------------

def new_figure(width_in: float = PAPER_WIDTH_IN) -> Figure:
    """An empty Agg figure of the given width (its height is set by :func:`layout`)."""
    fig = Figure(figsize=(width_in, width_in))
    FigureCanvasAgg(fig)
    return fig


def _panel(ax: Axes, letter: str, name: str, xlabel: str, ylabel: str) -> None:
    """Panel letter and name as title, labels with units, paper-size ticks, light grid."""
    # an explicit y: matplotlib then skips measuring the x axis to lift the title past it
    ax.set_title(f"({letter}) {name}" if letter else name, fontsize=FONT_PT + 1, pad=4.0,
                 y=1.0)
    ax.set_xlabel(xlabel, fontsize=FONT_PT, labelpad=2.0)
    ax.set_ylabel(ylabel, fontsize=FONT_PT, labelpad=3.0)
    ax.tick_params(labelsize=FONT_PT, pad=2.5, length=3.0)
    ax.grid(True, lw=0.4, alpha=0.6)
    fmt = ax.yaxis.get_major_formatter()
    if isinstance(fmt, ScalarFormatter):  # small values as "×1e−4" above the axis, not 0.00015
        fmt.set_powerlimits((-3, 4))
        ax.yaxis.get_offset_text().set_fontsize(FONT_PT)


def _text_len(label: str) -> int:
    """Characters a label shows (mathtext markup counted as what it renders)."""
    shown = re.sub(r"\\[A-Za-z]+", "x", label)
    return len(re.sub(r"[${}^_]|\\.", "", shown))


def _legend_grid(handles: list[Artist], width_in: float) -> tuple[list[Artist], int, int]:
    """Handles reordered to read left to right, row by row; columns and rows for the width.

    matplotlib fills legend columns first, hence the reordering. The width of an entry is
    estimated from its label's length (0.55 em a character), so no text is measured; a column
    is as wide as its widest entry, and rows are added until the columns fit.
    """
    if not handles:
        return [], 1, 0
    widths = [(_HANDLE_EM + 0.8 + _COLSPACE_EM + 0.55 * _text_len(str(h.get_label()))) * _EM
              for h in handles]
    for rows in range(1, len(handles) + 1):
        ncol = math.ceil(len(handles) / rows)
        total = sum(max(widths[r * ncol + c] for r in range(rows) if r * ncol + c < len(widths))
                    for c in range(ncol))
        if total <= 0.97 * width_in or ncol == 1:
            break
    grid = [handles[r * ncol:(r + 1) * ncol] for r in range(rows)]
    ordered = [g[c] for c in range(ncol) for g in grid if c < len(g)]
    return ordered, ncol, rows


def _wrap_title(title: str, width_in: float) -> list[str]:
    """The figure title's lines for the width (0.5 em a character at the title size)."""
    if not title:
        return []
    chars = max(20, int(0.95 * width_in * 72.0 / (0.5 * TITLE_PT)))
    return textwrap.wrap(title, chars)


# fixed margins [em of FONT_PT]
_LEFT_EM = 6.6  # y tick labels (up to "−10.5") + y label
_RIGHT_EM = 1.2
_WGAP_EM = 8.0  # between panels of a row: the right panel's y tick labels and label
_XAXIS_EM = 3.7  # below an axes: x tick labels + x label
_PTITLE_EM = 2.0  # above an axes: its title
_TITLE_LINE_EM = 1.6
_LEGEND_ROW_EM = 1.75
_PAD_EM = 0.7


def layout(fig: Figure, rows: list[list[Axes]], heights_in: list[float], *, title: str = "",
           legend: list[Artist] | None = None, width_ratios: list[list[float]] | None = None,
           legend_in_axes: str = "", right_em: float = 0.0) -> None:
    """Set the figure's height and place its panels, title and legend, once.

    Args:
        fig: The figure (its width is kept).
        rows: Panels row by row, top to bottom; a row of one panel spans the width.
        heights_in: Height of each row's panels [in].
        title: Figure title (wrapped to the width; one title, at the top).
        legend: Handles of the figure legend, centred below the panels (rows as needed).
        width_ratios: Per row, the panels' relative widths (default: equal).
        legend_in_axes: Give the first panel the legend, at this location ("lower left", …;
            "outside right": right of the panel, in a margin reserved for it), instead of
            a figure legend below the panels.
        right_em: Extra right margin [em] (for a colour bar placed there by the caller).
    """
    w = fig.get_figwidth()
    lines = _wrap_title(title, w)
    ordered, ncol, n_rows = _legend_grid(list(legend or []), w)
    if legend_in_axes:
        n_rows = 0
    top = _PAD_EM + len(lines) * _TITLE_LINE_EM + (0.3 if lines else 0.0) + _PTITLE_EM
    bottom = _XAXIS_EM + n_rows * _LEGEND_ROW_EM + _PAD_EM
    gap = _XAXIS_EM + _PTITLE_EM + 0.4
    h = (top + bottom + gap * (len(rows) - 1)) * _EM + sum(heights_in)
    fig.set_size_inches(w, h)
    y = h - top * _EM
    left, right, wgap = _LEFT_EM * _EM, (_RIGHT_EM + right_em) * _EM, _WGAP_EM * _EM
    outside = legend_in_axes == "outside right" and bool(legend)
    if outside:
        right += (1.0 + _HANDLE_EM + 1.6 + 0.55 * max(_text_len(str(a.get_label()))
                                                      for a in legend or [])) * _EM
    for r, (row, hr) in enumerate(zip(rows, heights_in, strict=True)):
        y -= hr
        ratios = width_ratios[r] if width_ratios is not None else [1.0] * len(row)
        avail = w - left - right - wgap * (len(row) - 1)
        x = left
        for ax, q in zip(row, ratios, strict=True):
            wa = avail * q / sum(ratios)
            ax.set_position((x / w, y / h, wa / w, hr / h))
            x += wa + wgap
        y -= gap * _EM
    if lines:
        fig.suptitle("\n".join(lines), fontsize=TITLE_PT, y=1.0 - _PAD_EM * _EM / h, va="top")
    if ordered and not legend_in_axes:
        fig.legend(handles=ordered, loc="lower center", bbox_to_anchor=(0.5, 0.3 * _EM / h),
                   ncol=ncol, fontsize=FONT_PT, frameon=False, handlelength=_HANDLE_EM,
                   columnspacing=_COLSPACE_EM, borderaxespad=0.0, borderpad=0.2,
                   labelspacing=0.35)
    elif ordered:
        where = ({"loc": "upper left", "bbox_to_anchor": (1.0 + 0.8 * _EM / (w - left - right),
                                                           1.0), "borderaxespad": 0.0}
                 if outside else {"loc": legend_in_axes})
        rows[0][0].legend(handles=list(legend or []), fontsize=FONT_PT, handlelength=_HANDLE_EM,
                          framealpha=0.9, **where)


# --- the obstacle, windows, fleet effort ----------------------------------------------------

def _draw_obstacle(ax: Axes, ob: Obstacle) -> None:
    """The obstacle (filled red) and its clearance margin (dotted outline) in x [km]–h [m]."""
    x0 = (ob.x_m - ob.length_m / 2) / 1000.0
    m = ob.clearance_margin_m
    ax.add_patch(Rectangle((x0, 0.0), ob.length_m / 1000.0, ob.top_m, color=_OBSTACLE_COLOR,
                           alpha=0.85, lw=0, zorder=2.5))
    ax.add_patch(Rectangle((x0 - m / 1000.0, 0.0), (ob.length_m + 2 * m) / 1000.0, ob.top_m + m,
                           fill=False, ec=_OBSTACLE_COLOR, ls=":", lw=1.0, zorder=2.5))


def _closeup_window(df: pd.DataFrame, ob: Obstacle | None
                    ) -> tuple[str, tuple[float, float], tuple[float, float]]:
    """Name, x range [km] and h range [m] of the trajectory close-up.

    Around the obstacle if there is one (high enough to show every agent and reference passing
    it, with a tenth of headroom); else the last 800 m before the touchdown points (as high as
    the agents fly there); else (nobody landed) the last fifth of the distance flown.
    """
    if ob is not None:
        half_m = max(600.0, 5 * ob.length_m)
        near = df.loc[(df["x_m"] - ob.x_m).abs() <= half_m, ["h_m", "h_ref_m"]]
        h_near = float(np.nanmax(near.to_numpy())) if len(near) else 0.0
        h_top = max(1.25 * (ob.top_m + ob.clearance_margin_m), 1.1 * h_near)
        return ("obstacle", ((ob.x_m - half_m) / 1000.0, (ob.x_m + half_m) / 1000.0),
                (0.0, h_top))
    landed = touchdowns(df)
    if len(landed):
        lo, hi = landed["x_m"].min() / 1000.0, landed["x_m"].max() / 1000.0
        near = df.loc[df["x_m"].between(1000.0 * (lo - 0.8), 1000.0 * (hi + 0.2)), "h_m"]
        return "touchdown", (lo - 0.8, hi + 0.2), (0.0, max(1.15 * float(near.max()), 5.0))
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
    """Write ``fig`` as PNG (drawn once: no layout engine) and release it."""
    fig.savefig(path, dpi=dpi)
    if fig.canvas.manager is not None:  # a pyplot figure
        import matplotlib.pyplot as plt

        plt.close(fig)
