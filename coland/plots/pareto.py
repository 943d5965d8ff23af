"""The Pareto front of an optimisation (the paper's Figure 2; :mod:`coland.tuning`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from coland.plots.style import FONT_PT, PAPER_WIDTH_IN, _panel, layout, new_figure

LOG_SPAN = 100.0
"""An axis is logarithmic when its positive values span more than this ratio (two decades)."""
_MARGIN = 0.04
"""Margin around the plotted values, as a fraction of the axis span (in decades on log axes)."""


def _limits(ax: Axes, vals: np.ndarray, log: bool, axis: str) -> None:
    """Axis limits that just cover ``vals`` (no empty decade on a log axis)."""
    if not vals.size:
        return
    lo, hi = float(vals.min()), float(vals.max())
    if log:
        a, b = np.log10(lo), np.log10(hi)
        pad = _MARGIN * max(b - a, 0.1)
        lim = (10.0 ** (a - pad), 10.0 ** (b + pad))
    else:
        pad = _MARGIN * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        lim = (lo - pad, hi + pad)
    (ax.set_xlim if axis == "x" else ax.set_ylim)(*lim)


def pareto_figure(history_df: pd.DataFrame, pareto_df: pd.DataFrame,
                  chosen: pd.Series | tuple[float, float] | None = None,
                  title: str = "", fail_value: float = float("inf"),
                  hv: pd.Series | None = None) -> Figure:
    """J1 against J2 of every evaluation, the front highlighted, the chosen point marked.

    Feasible evaluations are blue dots, infeasible ones (flown, Table 2 violated) grey crosses;
    evaluations whose flight failed so badly that J1/J2 are the failure value
    (``fail_value``: ``coland.tuning.problem.F_FAIL``) cannot be placed and are counted in the
    legend instead. The front (``pareto_df``, non-dominated feasible set) is joined by a step
    line in J1 order; the chosen point is a gold star on top of everything, labelled with its
    J1 and J2. Axes are logarithmic when the plotted values span more than two decades (and
    are all positive); their limits just cover the plotted points (and the chosen one).

    Args:
        history_df: ``history.csv`` rows (``F_J1``, ``F_J2``, ``feasible``).
        pareto_df: ``pareto.csv`` rows (may be empty).
        chosen: The chosen row (with ``F_J1``/``F_J2``, optionally ``eval``) or (J1, J2).
        title: Figure title (default: "Pareto front: N evaluations").
        fail_value: J1/J2 at or above this mark a failed flight.
        hv: Hypervolume per generation (index: generation; history's ``hv`` column), drawn
            as an inset in the upper right corner; None or empty: no inset.
    """
    h = history_df
    j1, j2 = h["F_J1"].to_numpy(float), h["F_J2"].to_numpy(float)
    placed = np.isfinite(j1) & np.isfinite(j2) & (j1 < fail_value) & (j2 < fail_value)
    feas = h["feasible"].to_numpy(bool)
    fig = new_figure(PAPER_WIDTH_IN)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    n_inf = int(np.sum(placed & ~feas))
    n_feas = int(np.sum(placed & feas))
    ax.scatter(j1[placed & ~feas], j2[placed & ~feas], marker="x", s=12, lw=0.7, color="0.6",
               label=f"infeasible ({n_inf})", zorder=1, rasterized=False)
    ax.scatter(j1[placed & feas], j2[placed & feas], marker="o", s=10, color="tab:blue",
               alpha=0.5, lw=0, label=f"feasible ({n_feas})", zorder=2)
    if len(pareto_df):
        p = pareto_df.sort_values("F_J1")
        ax.step(p["F_J1"], p["F_J2"], where="post", color="tab:red", lw=1.0, zorder=3)
        ax.scatter(p["F_J1"], p["F_J2"], marker="o", s=22, facecolor="none",
                   edgecolor="tab:red", lw=1.0, label=f"Pareto front ({len(p)})", zorder=4)
    xs, ys = [j1[placed]], [j2[placed]]
    if chosen is not None:
        if isinstance(chosen, pd.Series):
            c1, c2 = float(chosen["F_J1"]), float(chosen["F_J2"])
            label = f"chosen (eval {int(chosen['eval'])})" if "eval" in chosen else "chosen"
        else:
            c1, c2 = float(chosen[0]), float(chosen[1])
            label = "chosen"
        ax.scatter([c1], [c2], marker="*", s=260, color="gold", edgecolor="k", lw=0.9,
                   label=label, zorder=10, clip_on=False, gid="chosen")
        ax.annotate(f"$J_1$ = {c1:.4g}, $J_2$ = {c2:.4g}", xy=(c1, c2), xytext=(12, 10),
                    textcoords="offset points", fontsize=FONT_PT, zorder=10,
                    bbox={"fc": "white", "ec": "0.5", "lw": 0.5, "alpha": 0.9, "pad": 1.5},
                    arrowprops={"arrowstyle": "-", "lw": 0.6, "color": "0.3"})
        xs.append(np.array([c1]))
        ys.append(np.array([c2]))
    n_fail = int(np.sum(~placed))
    if n_fail:
        ax.plot([], [], ls="none", label=f"not shown: {n_fail} failed flight(s)")
    for vals, axis in ((np.concatenate(xs), "x"), (np.concatenate(ys), "y")):
        vals = vals[np.isfinite(vals)]
        log = bool(vals.size and np.all(vals > 0) and vals.max() / vals.min() > LOG_SPAN)
        if log:
            (ax.set_xscale if axis == "x" else ax.set_yscale)("log")
        _limits(ax, vals, log, axis)
    _panel(ax, "", title or f"Pareto front: {len(h)} evaluations",
           r"$J_1 = \int \Delta\delta_e^2\,dt$ [deg$^2\cdot$s]",
           r"$J_2 = \int \Delta\delta_T^2\,dt$ [deg$^2\cdot$s]")
    ax.grid(True, which="major", lw=0.5, alpha=0.7)
    ax.grid(True, which="minor", lw=0.3, alpha=0.35)
    layout(fig, [[ax]], [3.6], legend=ax.get_legend_handles_labels()[0],
           legend_in_axes="outside right")
    if hv is not None and len(hv):
        _hv_inset(ax, hv)
    return fig


def _hv_inset(ax: Axes, hv: pd.Series) -> None:
    """Hypervolume per generation, inset in the upper right corner of ``ax``."""
    ins = ax.inset_axes((0.60, 0.60, 0.37, 0.35), gid="hypervolume")
    gens = np.asarray(hv.index, dtype=float)
    ins.plot(gens, hv.to_numpy(float), marker="o", ms=2.5, lw=0.9, color="tab:green")
    ins.set_title("hypervolume", fontsize=FONT_PT - 1, pad=2)
    ins.set_xlabel("generation", fontsize=FONT_PT - 2, labelpad=1)
    ins.tick_params(labelsize=FONT_PT - 2, pad=1)
    ins.grid(True, lw=0.3, alpha=0.5)
