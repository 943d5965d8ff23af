"""Figures of a run, drawn from its telemetry table (never from the live simulation).

The only module of coland that imports matplotlib (with the non-interactive Agg backend).
Every function takes the telemetry DataFrame and returns a Figure; saving is the caller's.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..controllers.fuzzy import spec  # noqa: E402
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


# --- Fuzzy inference systems (coland fis plot): membership functions and control surfaces ------
# Added with coland/harness/fis_io.py. engine is imported inside control_surface: it pulls in
# numba-compiled kernels that the run figures above do not need.

_UNITS = {"mps": "m/s", "deg": "deg"}
_QUANTITIES = {"hdot_dev": r"$\dot h - \dot h_{cmd}$", "gamma_dev": r"$\gamma - \gamma_{cmd}$",
               "alpha_dev": r"$\alpha - \alpha_{trim}$",
               "tvc_delta": r"TVC increment $\Delta\delta_T$",
               "elevator_delta": r"elevator increment $\Delta\delta_e$"}


def fis_axis_label(name: str) -> str:
    """Axis label of a FIS variable from its unit-suffixed name (``hdot_dev_mps`` → … [m/s])."""
    base, _, unit = name.rpartition("_")
    if not base or unit not in _UNITS:
        return name.replace("_", " ")
    return f"{_QUANTITIES.get(base, base.replace('_', ' '))} [{_UNITS[unit]}]"


def membership_figure(s: spec.Sampled, row: int = 0) -> Figure:
    """The sampled Gaussian sets of every variable of one FIS (the paper's Figure 1).

    One panel per variable (input 1, input 2, output), each set drawn over its universe and
    labelled (NB … PB) at its center.

    Args:
        s: Sampled sets (:func:`spec.sample`) of one FIS.
        row: Which parameter row of ``s`` to draw.
    """
    n_rows = s.u1.shape[0]
    if not 0 <= row < n_rows:
        raise IndexError(f"row {row} out of range: the sampled sets have {n_rows} rows")
    fis = s.fis
    panels = [("input 1", fis.inputs[0], s.u1[row], s.mf1[row], s.centers1[row], s.sigma1[row],
               spec.IN_LABELS),
              ("input 2", fis.inputs[1], s.u2[row], s.mf2[row], s.centers2[row], s.sigma2[row],
               spec.IN_LABELS),
              ("output", fis.output, s.uo[row], s.mfo[row], s.centerso[row], s.sigmao[row],
               spec.OUT_LABELS)]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), constrained_layout=True)
    for ax, (role, name, u, mf, centers, sigma, labels) in zip(axes, panels, strict=True):
        for k, label in enumerate(labels):
            line, = ax.plot(u, mf[k], lw=1.3)
            ha = "left" if k == 0 else "right" if k == len(labels) - 1 else "center"
            ax.text(centers[k], 1.04, label, ha=ha, va="bottom", color=line.get_color(),
                    fontsize=8 if len(labels) <= 7 else 6.5)
        ax.set_xlim(u[0], u[-1])
        ax.set_ylim(0.0, 1.18)
        ax.set_xlabel(fis_axis_label(name))
        ax.set_ylabel(r"membership $\mu$")
        ax.set_title(f"{role}: {len(labels)} Gaussian sets, $\\sigma$ = {sigma:.4g}", fontsize=10)
        ax.grid(True, lw=0.4, alpha=0.6)
    fig.suptitle(f"{fis.name} FIS: membership functions")
    return fig


def control_surface(fis: spec.FisDef, block: np.ndarray, n: int = 61
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The FIS output over an n × n grid of its input plane, from ``engine.evaluate``.

    Args:
        fis: :data:`spec.TVC` or :data:`spec.ELEVATOR`.
        block: Its 5 parameters (span 1, span 2, span out, input σ ratio, output σ ratio).
        n: Grid points per input (≥ 2), spanning each input's universe.

    Returns:
        ``x1`` (n,), ``x2`` (n,) and ``z`` (n × n) with ``z[j, i]`` the output at
        (``x1[i]``, ``x2[j]``) (matplotlib's contour layout).
    """
    from ..controllers.fuzzy import engine

    b = np.asarray(block, dtype=float).reshape(-1)
    if b.shape != (5,):
        raise ValueError(f"{fis.name}: expected 5 parameters, got shape {np.shape(block)}")
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    s = spec.sample(fis, np.repeat(b[None, :], n, axis=0))  # one row per x1 grid point
    x1 = np.linspace(-b[0], b[0], n)
    x2 = np.linspace(-b[1], b[1], n)
    z = np.empty((n, n))
    for j, v in enumerate(x2):
        z[j] = engine.evaluate(s, x1, np.full(n, v))
    return x1, x2, z


def surface_figure(fis: spec.FisDef, block: np.ndarray, n: int = 61) -> Figure:
    """Filled contours of the FIS output over its input plane, with a colour bar in its units.

    Args:
        fis: :data:`spec.TVC` or :data:`spec.ELEVATOR`.
        block: Its 5 parameters (see :func:`control_surface`).
        n: Grid points per input.
    """
    x1, x2, z = control_surface(fis, block, n)
    lim = float(np.max(np.abs(z))) or 1.0
    fig, ax = plt.subplots(figsize=(6.4, 5.2), constrained_layout=True)
    cs = ax.contourf(x1, x2, z, levels=np.linspace(-lim, lim, 25), cmap="RdBu_r")
    ax.contour(x1, x2, z, levels=[0.0], colors="k", linewidths=0.8)
    fig.colorbar(cs, ax=ax, label=fis_axis_label(fis.output))
    ax.set_xlabel(fis_axis_label(fis.inputs[0]))
    ax.set_ylabel(fis_axis_label(fis.inputs[1]))
    ax.set_title(f"{fis.name} FIS: control surface (black: zero output)")
    return fig
