"""The figure of a campaign over a grid of two swept fields (``--sweep`` twice, issue 12 §6):
two heat maps side by side over (first name × second name), drawn from ``runs.csv`` alone.

* **(a) success rate [%]** of each cell, k/n over every run of the cell (a run that raised
  counts as a failure, as in ``summary.json``), with its exact two-sided 95 % Clopper–Pearson
  interval (:func:`coland.plots.campaign.clopper_pearson`, scipy's ``binomtest``) written in the
  cell: ``97 %`` and below it ``91–99``. Colour scale fixed at 0–100 % (two campaigns' figures
  compare by colour); the 99 % goal (issue 11/12 §6) is a line on the colour bar.
* **(b) p95 touchdown spread [s]**: ``numpy.percentile(..., 95, method="linear")`` (what
  ``summary.json`` reports) of the cell's ``fleet.touchdown_spread_s`` over the runs in which
  every agent landed, written in the cell with its n when some runs have none (``n 7``). Colour
  scale from 0 to the largest cell (at least 1 s); the 1.0 s goal of issue 12 §6 is a line on the
  colour bar. A cell with no such run is grey with ``–``.

The first name is the x axis, the second the y axis (low values bottom left). The cells are
categories, equally wide whatever the spacing of the values (0, 0.25, 0.5, 1 s latency), in
increasing order when every value is a number, else in the order given. Axis labels are the
field names with the unit of their suffix (``_s`` → [s]); ``coordination.links.loss`` (a
fraction of packets, no suffix) is labelled ``[fraction]``, a gain ``_ps`` [1/s]. Each panel
has its own colour bar, carved out of its own width so both panels keep the paper layout of
:mod:`.style` (7 in wide).
Text in a cell is black or white by the luminance of the cell's colour.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.colors import Colormap, Normalize
from matplotlib.figure import Figure

from coland.plots.campaign import _label_of, _numeric, _succeeded, clopper_pearson
from coland.plots.style import FONT_PT, _panel, layout, new_figure, save_figure

GOAL_SUCCESS_PCT = 99.0
"""Issue 12 §6: success ≥ 99 %."""
GOAL_SPREAD_S = 1.0
"""Issue 12 §6: p95 touchdown spread ≤ 1.0 s."""
SPREAD_COLUMN = "fleet.touchdown_spread_s"
_NO_VALUE = "0.86"
_PANEL_H_IN = 2.5
_CBAR_W_IN, _CBAR_PAD_IN, _CBAR_LABELS_IN = 0.11, 0.07, 0.55
_UNITLESS = {"loss": "fraction", "p_bad_to_good": "probability", "p_good_to_bad": "probability"}
_RATES = (("_ps2", "1/s²"), ("_ps", "1/s"))


def axis_label(name: str) -> str:
    """The label of a swept field: its name and unit (module doc)."""
    last = name.rsplit(".", 1)[-1]
    if last in _UNITLESS:
        return f"{name} [{_UNITLESS[last]}]"
    for suffix, unit in _RATES:
        if last.endswith(suffix):
            return f"{name} [{unit}]"
    return _label_of(name)


def _ordered(values: list[Any]) -> list[Any]:
    nums = _numeric(values)
    if nums is None:
        return values
    return [values[i] for i in np.argsort(nums, kind="stable")]


def grid_table(runs: pd.DataFrame, names: Sequence[str]) -> pd.DataFrame:
    """Per cell of the two names (columns ``sweep.<name>``): ``x``, ``y`` (the values),
    ``runs``, ``successes``, ``spread_n`` and ``p95_spread_s`` (NaN without a value), the
    cells in x-major order of the sorted values (module doc)."""
    cols = [f"sweep.{n}" for n in names]
    missing = [c for c in [*cols, "success"] if c not in runs]
    if len(names) != 2 or missing:
        raise ValueError(f"grid table: needs two swept names and their columns; missing "
                         f"{missing or list(names)}")
    ok = _succeeded(runs)
    spread = pd.to_numeric(runs[SPREAD_COLUMN], errors="coerce").to_numpy(float) \
        if SPREAD_COLUMN in runs else np.full(len(runs), np.nan)
    xs = _ordered(list(dict.fromkeys(runs[cols[0]].tolist())))
    ys = _ordered(list(dict.fromkeys(runs[cols[1]].tolist())))
    out = []
    for x in xs:
        for y in ys:
            sel = ((runs[cols[0]] == x) & (runs[cols[1]] == y)).to_numpy()
            s = spread[sel]
            s = s[np.isfinite(s)]
            out.append({"x": x, "y": y, "runs": int(sel.sum()), "successes": int(ok[sel].sum()),
                        "spread_n": int(s.size),
                        "p95_spread_s": float(np.percentile(s, 95, method="linear"))
                        if s.size else np.nan})
    return pd.DataFrame(out)


def _text_color(cmap: Colormap, norm: Normalize, v: float) -> str:
    r, g, b, _ = cmap(norm(v))
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.45 else "white"


def _heat(ax: Axes, table: pd.DataFrame, values: np.ndarray, cmap: Colormap,
          norm: Normalize, texts: list[str], gid: str) -> Any:
    xs = list(dict.fromkeys(table["x"].tolist()))
    ys = list(dict.fromkeys(table["y"].tolist()))
    grid = np.full((len(ys), len(xs)), np.nan)
    for (x, y), v in zip(zip(table["x"], table["y"], strict=True), values, strict=True):
        grid[ys.index(y), xs.index(x)] = v
    ax.set_facecolor(_NO_VALUE)
    mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                         np.ma.masked_invalid(grid), cmap=cmap, norm=norm,
                         edgecolors="white", linewidth=1.0)
    mesh.set_gid(gid)
    for (x, y), v, text in zip(zip(table["x"], table["y"], strict=True), values, texts,
                               strict=True):
        color = "0.2" if not np.isfinite(v) else _text_color(cmap, norm, v)
        ax.text(xs.index(x), ys.index(y), text, ha="center", va="center", color=color,
                fontsize=FONT_PT - 1.0, linespacing=1.15, gid=f"{gid}-text")
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    return mesh


def _colorbar(fig: Figure, ax: Axes, mesh: Any, label: str, goal: float) -> None:
    """A colour bar carved out of the right of ``ax``'s own width, the goal a line on it."""
    w, h = fig.get_size_inches()
    p = ax.get_position()
    take = (_CBAR_W_IN + _CBAR_PAD_IN + _CBAR_LABELS_IN) / w
    ax.set_position((p.x0, p.y0, p.width - take, p.height))
    cax = fig.add_axes((p.x0 + p.width - take + _CBAR_PAD_IN / w, p.y0, _CBAR_W_IN / w,
                        p.height))
    cb = fig.colorbar(mesh, cax=cax)
    cb.set_label(label, fontsize=FONT_PT, labelpad=2.0)
    cb.ax.tick_params(labelsize=FONT_PT - 0.5, length=2.5, pad=2.0)
    cb.outline.set_linewidth(0.5)
    lo, hi = mesh.norm.vmin, mesh.norm.vmax
    if lo <= goal <= hi:
        cb.ax.axhline(goal, color="black", lw=1.4, gid="goal")


def draw_sweep_grid(runs: pd.DataFrame, names: Sequence[str], title: str = "") -> Figure:
    """The two heat maps of a grid campaign's ``runs.csv`` (module doc)."""
    table = grid_table(runs, names)
    fig = new_figure()
    ax_s = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax_p = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    n, k = table["runs"].to_numpy(int), table["successes"].to_numpy(int)
    rate = np.where(n > 0, 100.0 * k / np.maximum(n, 1), np.nan)
    texts = []
    for ki, ni, r in zip(k, n, rate, strict=True):
        if ni == 0:
            texts.append("no run")
            continue
        lo, hi = clopper_pearson(ki, ni)
        texts.append(f"{r:.0f} %\n({100 * lo:.0f}–{100 * hi:.0f})")
    m_s = _heat(ax_s, table, rate, colormaps["viridis"], Normalize(0.0, 100.0), texts,
                "success")
    p95 = table["p95_spread_s"].to_numpy(float)
    top = max(GOAL_SPREAD_S, float(np.nanmax(p95)) if np.isfinite(p95).any() else 0.0)
    ptexts = []
    for v, sn, ni in zip(p95, table["spread_n"], n, strict=True):
        if not np.isfinite(v):
            ptexts.append("–")
        else:
            ptexts.append(f"{v:.2f}" + ("" if sn == ni else f"\nn {sn}"))
    m_p = _heat(ax_p, table, p95, colormaps["magma_r"], Normalize(0.0, top), ptexts, "spread")
    xl, yl = axis_label(names[0]), axis_label(names[1])
    per = sorted(set(n.tolist()))
    runs_txt = f"{per[0]} runs per cell" if len(per) == 1 else "runs per cell vary"
    _panel(ax_s, "a", "success rate, 95 % Clopper–Pearson", xl, yl)
    _panel(ax_p, "b", "p95 touchdown spread [s]", xl, yl)
    for ax in (ax_s, ax_p):
        ax.grid(False)
    layout(fig, [[ax_s, ax_p]], [_PANEL_H_IN],
           title=title or f"Landing success and touchdown spread, {runs_txt}")
    _colorbar(fig, ax_s, m_s, f"success rate [%] (line: goal {GOAL_SUCCESS_PCT:g} %)",
              GOAL_SUCCESS_PCT)
    _colorbar(fig, ax_p, m_p, f"p95 spread [s] (line: goal {GOAL_SPREAD_S:g} s)",
              GOAL_SPREAD_S)
    return fig


def sweep_grid_figure(runs: pd.DataFrame, names: Sequence[str], out: Path,
                      title: str = "") -> Path:
    """Write :func:`draw_sweep_grid` to ``out`` (PNG) and return ``out``."""
    save_figure(draw_sweep_grid(runs, names, title), Path(out))
    return Path(out)


__all__ = ["GOAL_SPREAD_S", "GOAL_SUCCESS_PCT", "axis_label", "draw_sweep_grid", "grid_table",
           "sweep_grid_figure"]
