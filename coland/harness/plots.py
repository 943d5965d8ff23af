"""Figures of a run, drawn from its telemetry table (never from the live simulation).

The only module of coland that imports matplotlib (with the non-interactive Agg backend).
Every function takes the telemetry DataFrame and returns a Figure; saving is the caller's.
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
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402

from ..controllers.fuzzy import spec  # noqa: E402
from .scenario import Obstacle  # noqa: E402


def trajectory_figure(df: pd.DataFrame, obstacle: Obstacle | None = None,
                      title: str = "") -> Figure:
    """Height against along-track distance, with the obstacle and its clearance margin.

    Panel (a) is the whole run; panel (b) a close-up: around the obstacle when there is one,
    else around the touchdown points (or, if nobody landed, the last fifth of the distance).
    Dashed lines are the height references, the obstacle is red and its clearance margin a
    dotted red outline.

    Args:
        df: Telemetry table (``x_m``, ``h_m``, ``h_ref_m``, ``status``).
        obstacle: The scenario's ground obstacle, if any.
        title: Figure title.
    """
    colors = agent_colors(_agents(df))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(PAPER_WIDTH_IN, 3.2), layout="constrained",
                                   width_ratios=(1.6, 1.0))
    for agent, d in df.groupby("agent", sort=False):
        c = colors[str(agent)]
        for ax in (ax1, ax2):
            ax.plot(d["x_m"] / 1000.0, d["h_m"], lw=1.2, color=c)
            ax.plot(d["x_m"] / 1000.0, d["h_ref_m"], lw=0.7, ls="--", color=c)
            _end_marker(ax, d, d["x_m"] / 1000.0, d["h_m"], c)
    name, x_range, h_range = _closeup_window(df, obstacle)
    if obstacle is not None:
        for ax in (ax1, ax2):
            _draw_obstacle(ax, obstacle)
    ax2.set_xlim(*x_range)
    ax2.set_ylim(*h_range)
    _panel(ax1, "a", "trajectories", "along-track distance x [km]", "height above ground h [m]")
    _panel(ax2, "b", f"close-up: {name}", "along-track distance x [km]",
           "height above ground h [m]")
    ax1.set_ylim(bottom=0.0)
    extra = [Line2D([], [], color="0.3", lw=0.7, ls="--", label="reference")]
    if obstacle is not None:
        extra += [Patch(color=_OBSTACLE_COLOR, label="obstacle"),
                  Patch(fill=False, ec=_OBSTACLE_COLOR, ls=":", lw=1.0,
                        label=f"clearance margin {obstacle.clearance_margin_m:g} m")]
    _suptitle(fig, title)
    _agent_legend(fig, df, colors, extra)
    return fig


def states_figure(df: pd.DataFrame, title: str = "") -> Figure:
    """The agents' state variables against time (the paper's Figures 3 and 5).

    Panels: (a) altitude h (dashed: reference), (b) pitch rate q, (c) x–y position,
    (d) flight-path angle γ, (e) load factor n, (f) angle of attack α (dashed: trim α).
    The load factor leaves out each agent's final contact row (its gear impact spike, as
    :func:`coland.harness.metrics.compute_metrics` does). Markers: end of each agent's flight
    (dot: landed, cross: any other termination except the time limit).

    Args:
        df: Telemetry table.
        title: Figure title.
    """
    colors = agent_colors(_agents(df))
    fig, axes = plt.subplots(3, 2, figsize=(PAPER_WIDTH_IN, 7.6), layout="constrained")
    (ax_h, ax_q), (ax_xy, ax_g), (ax_n, ax_a) = axes
    for agent, d in df.groupby("agent", sort=False):
        c = colors[str(agent)]
        t = d["time_s"]
        ax_h.plot(t, d["h_m"], lw=1.1, color=c)
        ax_h.plot(t, d["h_ref_m"], lw=0.7, ls="--", color=c)
        _end_marker(ax_h, d, t, d["h_m"], c)
        ax_q.plot(t, d["q_degps"], lw=1.0, color=c)
        ax_xy.plot(d["x_m"] / 1000.0, d["y_m"], lw=1.1, color=c)
        _end_marker(ax_xy, d, d["x_m"] / 1000.0, d["y_m"], c)
        ax_g.plot(t, d["gamma_deg"], lw=1.0, color=c)
        air = d[d["status"] == FLYING]
        ax_n.plot(air["time_s"], air["nz_g"], lw=1.0, color=c)
        ax_a.plot(t, d["alpha_deg"], lw=1.0, color=c)
        if "alpha_trim_deg" in d:
            ax_a.plot(t, d["alpha_trim_deg"], lw=0.7, ls="--", color=c)
    _panel(ax_h, "a", "altitude", "time [s]", "altitude h [m]")
    _panel(ax_q, "b", "pitch rate", "time [s]", "pitch rate q [deg/s]")
    _panel(ax_xy, "c", "x–y position", "along-track x [km]", "cross-track y [m]")
    _panel(ax_g, "d", "flight-path angle", "time [s]", r"flight-path angle $\gamma$ [deg]")
    _panel(ax_n, "e", "load factor (airborne rows)", "time [s]", "load factor n [g]")
    _panel(ax_a, "f", "angle of attack", "time [s]", r"angle of attack $\alpha$ [deg]")
    ax_h.set_ylim(bottom=0.0)
    extra = [Line2D([], [], color="0.3", lw=0.7, ls="--", label=r"reference / trim $\alpha$")]
    _suptitle(fig, title)
    _agent_legend(fig, df, colors, extra)
    return fig


def actuators_figure(df: pd.DataFrame, title: str = "") -> Figure:
    """Actuator angles and cumulative control efforts (the paper's Figures 4 and 6).

    Panels: (a) elevator angle δe (dashed: trim elevator, the origin of J1), (b) TVC angle
    δT, (c) cumulative elevator effort J1 = ∫(δe − δe_trim)² dt, (d) cumulative TVC effort
    J2 = ∫(δT − δT_trim)² dt.

    Args:
        df: Telemetry table.
        title: Figure title.
    """
    colors = agent_colors(_agents(df))
    fig, axes = plt.subplots(2, 2, figsize=(PAPER_WIDTH_IN, 5.4), layout="constrained")
    (ax_e, ax_t), (ax_j1, ax_j2) = axes
    for agent, d in df.groupby("agent", sort=False):
        c = colors[str(agent)]
        t = d["time_s"]
        ax_e.plot(t, d["elevator_deg"], lw=1.0, color=c)
        if "elevator_trim_deg" in d:
            ax_e.plot(t, d["elevator_trim_deg"], lw=0.7, ls="--", color=c)
        ax_t.plot(t, d["tvc_deg"], lw=1.0, color=c)
        ax_j1.plot(t, d["J1_cum"], lw=1.1, color=c)
        ax_j2.plot(t, d["J2_cum"], lw=1.1, color=c)
    _panel(ax_e, "a", "elevator angle", "time [s]", r"elevator $\delta_e$ [deg]")
    _panel(ax_t, "b", "thrust-vector angle", "time [s]", r"TVC angle $\delta_T$ [deg]")
    _panel(ax_j1, "c", "elevator control effort", "time [s]",
           r"$J_1$ [deg$^2\!\cdot$s]")
    _panel(ax_j2, "d", "TVC control effort", "time [s]", r"$J_2$ [deg$^2\!\cdot$s]")
    extra = [Line2D([], [], color="0.3", lw=0.7, ls="--", label="trim elevator")]
    _suptitle(fig, title)
    _agent_legend(fig, df, colors, extra, end_markers=False)
    return fig


def compare_figure(runs: list[tuple[str, pd.DataFrame]], title: str = "") -> Figure:
    """Several runs overlaid: altitude per agent and the fleet's total effort, against time.

    Colour = agent (as in the other figures), line style and width = run (later runs are
    drawn thinner on top, so runs that coincide stay visible). Panel (b) is
    Σ_agents (J1_cum + J2_cum): an agent that has stopped keeps its final effort.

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
    colors = agent_colors(agents)
    fig, (ax_h, ax_j) = plt.subplots(1, 2, figsize=(PAPER_WIDTH_IN, 3.4), layout="constrained")
    run_handles = []
    for k, ((label, df), ls) in enumerate(zip(runs, _RUN_STYLES, strict=False)):
        lw = max(1.8 - 0.3 * k, 0.7)  # later runs thinner: coinciding runs stay visible
        for agent, d in df.groupby("agent", sort=False):
            ax_h.plot(d["time_s"], d["h_m"], lw=lw, ls=ls, color=colors[str(agent)])
        t, total = _fleet_effort(df)
        ax_j.plot(t, total, lw=lw, ls=ls, color="0.15")
        run_handles.append(Line2D([], [], color="0.15", lw=lw, ls=ls, label=label))
    _panel(ax_h, "a", "altitude", "time [s]", "altitude h [m]")
    _panel(ax_j, "b", "fleet control effort", "time [s]",
           r"$\Sigma\,(J_1 + J_2)$ [deg$^2\!\cdot$s]")
    ax_h.set_ylim(bottom=0.0)
    agent_handles = [Line2D([], [], color=colors[a], lw=1.4, label=a) for a in agents]
    _figure_legend(fig, agent_handles + run_handles)
    _suptitle(fig, title)
    return fig


# --- helpers of the run figures: one colour per agent, paper-size fonts, panel letters --------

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


# --- the Pareto front of an optimisation (the paper's Figure 2; coland/harness/tuning) -------

def pareto_figure(history_df: pd.DataFrame, pareto_df: pd.DataFrame,
                  chosen: pd.Series | tuple[float, float] | None = None,
                  title: str = "") -> Figure:
    """J1 against J2 of every evaluation, the front highlighted, the chosen point marked.

    Feasible evaluations are blue dots, infeasible ones (flown, Table 2 violated) grey crosses;
    evaluations whose flight failed so badly that J1/J2 are the failure value
    (``tuning.problem.F_FAIL``) cannot be placed and are counted in the legend instead. The front
    (``pareto_df``, non-dominated feasible set) is joined by a step line in J1 order. Axes are
    logarithmic when the plotted values span more than two decades (and are all positive).

    Args:
        history_df: ``history.csv`` rows (``F_J1``, ``F_J2``, ``feasible``).
        pareto_df: ``pareto.csv`` rows (may be empty).
        chosen: The chosen row (with ``F_J1``/``F_J2``, optionally ``eval``) or (J1, J2).
        title: Figure title.
    """
    from .tuning.problem import F_FAIL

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
