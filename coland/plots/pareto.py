"""The Pareto front of an optimisation (the paper's Figure 2; :mod:`coland.tuning`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from coland.plots.style import plt


def pareto_figure(history_df: pd.DataFrame, pareto_df: pd.DataFrame,
                  chosen: pd.Series | tuple[float, float] | None = None,
                  title: str = "", fail_value: float = float("inf")) -> Figure:
    """J1 against J2 of every evaluation, the front highlighted, the chosen point marked.

    Feasible evaluations are blue dots, infeasible ones (flown, Table 2 violated) grey crosses;
    evaluations whose flight failed so badly that J1/J2 are the failure value
    (``fail_value``: ``coland.tuning.problem.F_FAIL``) cannot be placed and are counted in the
    legend instead. The front
    (``pareto_df``, non-dominated feasible set) is joined by a step line in J1 order. Axes are
    logarithmic when the plotted values span more than two decades (and are all positive).

    Args:
        history_df: ``history.csv`` rows (``F_J1``, ``F_J2``, ``feasible``).
        pareto_df: ``pareto.csv`` rows (may be empty).
        chosen: The chosen row (with ``F_J1``/``F_J2``, optionally ``eval``) or (J1, J2).
        title: Figure title.
        fail_value: J1/J2 at or above this mark a failed flight.
    """
    F_FAIL = fail_value
    h = history_df
    j1, j2 = h["F_J1"].to_numpy(float), h["F_J2"].to_numpy(float)
    placed = np.isfinite(j1) & np.isfinite(j2) & (j1 < F_FAIL) & (j2 < F_FAIL)
    feas = h["feasible"].to_numpy(bool)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    n_inf = int(np.sum(placed & ~feas))
    n_feas = int(np.sum(placed & feas))
    ax.scatter(j1[placed & ~feas], j2[placed & ~feas], marker="x", s=14, lw=0.8, color="0.6",
               label=f"infeasible ({n_inf})", zorder=1)
    ax.scatter(j1[placed & feas], j2[placed & feas], marker="o", s=14, color="tab:blue",
               alpha=0.6, label=f"feasible ({n_feas})", zorder=2)
    if len(pareto_df):
        p = pareto_df.sort_values("F_J1")
        ax.step(p["F_J1"], p["F_J2"], where="post", color="tab:red", lw=1.0, zorder=3)
        ax.scatter(p["F_J1"], p["F_J2"], marker="o", s=30, facecolor="none",
                   edgecolor="tab:red", lw=1.3, label=f"Pareto front ({len(p)})", zorder=4)
    if chosen is not None:
        if isinstance(chosen, pd.Series):
            c1, c2 = float(chosen["F_J1"]), float(chosen["F_J2"])
            label = f"chosen (eval {int(chosen['eval'])})" if "eval" in chosen else "chosen"
        else:
            c1, c2 = float(chosen[0]), float(chosen[1])
            label = "chosen"
        ax.scatter([c1], [c2], marker="*", s=220, color="gold", edgecolor="k", lw=0.8,
                   label=label, zorder=5)
    n_fail = int(np.sum(~placed))
    if n_fail:
        ax.plot([], [], ls="none", label=f"not shown: {n_fail} failed flight(s)")
    for vals, set_scale in ((j1[placed], ax.set_xscale), (j2[placed], ax.set_yscale)):
        if vals.size and np.all(vals > 0) and vals.max() / vals.min() > 100.0:
            set_scale("log")
    ax.set_xlabel(r"$J_1 = \int \Delta\delta_e^2\,dt$ [deg$^2\cdot$s]")
    ax.set_ylabel(r"$J_2 = \int \Delta\delta_T^2\,dt$ [deg$^2\cdot$s]")
    ax.grid(True, which="both", lw=0.4, alpha=0.6)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title or f"Pareto front: {len(h)} evaluations")
    return fig
