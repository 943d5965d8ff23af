"""The figures of one run, drawn from its telemetry table (never from the live simulation):
``states`` (the paper's Figures 3/5), ``actuators`` (Figures 4/6), ``trajectory`` (x–h with the
obstacle). Every function takes the telemetry DataFrame and returns a Figure; saving is the
caller's (:func:`coland.plots.style.save_figure`).
"""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from coland.harness.scenario import Obstacle
from coland.plots.style import (  # the package-private helpers
    _OBSTACLE_COLOR,
    FLYING,
    PAPER_WIDTH_IN,
    _agent_legend,
    _agents,
    _closeup_window,
    _draw_obstacle,
    _end_marker,
    _panel,
    _suptitle,
    agent_colors,
    plt,
)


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
    :func:`coland.analysis.metrics.compute_metrics` does). Markers: end of each agent's flight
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
