"""Figures of a run, drawn from its telemetry table (never from the live simulation).

The only module of coland that imports matplotlib (with the non-interactive Agg backend).
Every function takes the telemetry DataFrame and returns a Figure; saving is the caller's.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .scenario import Obstacle  # noqa: E402


def trajectory_figure(df: pd.DataFrame, obstacle: Obstacle | None = None,
                      title: str = "") -> Figure:
    """Altitude against along-track distance (and against time), one colour per agent."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    for agent, d in df.groupby("agent", sort=False):
        line, = ax1.plot(d["x_m"] / 1000.0, d["h_m"], lw=1.4, label=str(agent))
        ax1.plot(d["x_m"] / 1000.0, d["h_ref_m"], lw=0.8, ls="--", color=line.get_color())
        ax2.plot(d["time_s"], d["h_m"], lw=1.4, color=line.get_color(), label=str(agent))
    if obstacle is not None:
        x0 = (obstacle.x_m - obstacle.length_m / 2) / 1000.0
        ax1.bar(x0, obstacle.top_m, width=obstacle.length_m / 1000.0, align="edge",
                color="tab:red", alpha=0.8, label="obstacle")
        x1 = x0 + obstacle.length_m / 1000.0
        ax1.hlines(obstacle.top_m + obstacle.clearance_margin_m, x0 - 0.3, x1 + 0.3,
                   color="tab:red", lw=0.8, ls=":", label="clearance margin")
    ax1.set_xlabel("along-track distance x [km]")
    ax1.set_ylabel("height above ground h [m]")
    ax1.set_title("trajectory (dashed: reference)")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("height above ground h [m]")
    ax2.set_title("altitude")
    for ax in (ax1, ax2):
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.set_ylim(bottom=0.0)
    ax1.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: Figure, path: Path, dpi: int = 150) -> None:
    """Write ``fig`` as PNG and close it."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
