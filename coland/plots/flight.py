"""The figures of one run, drawn from its telemetry table (never from the live simulation):
``states`` (the paper's Figures 3/5, with the deviation panels), ``actuators`` (Figures 4/6),
``trajectory`` (x–h with the obstacle, and the touchdown against time). Every function takes
the telemetry DataFrame and returns a Figure; saving is the caller's
(:func:`coland.plots.style.save_figure`, or :func:`coland.plots.runfigs.write_run_figures`).

How agents, references, touchdowns and ends are drawn is in :mod:`coland.plots.style`: each
agent a colour, a marker and a width (first widest, underneath), references as pale bands
under the data, each landed agent's touchdown time as a dotted vertical line on every time
axis, the end of each flight as the agent's marker with a black edge (landed) or a cross.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import ScalarFormatter

from coland.harness.scenario import Obstacle
from coland.plots.style import (  # the package-private helpers
    _OBSTACLE_COLOR,
    FLYING,
    PAPER_WIDTH_IN,
    AgentStyle,
    _agents,
    _closeup_window,
    _draw_obstacle,
    _panel,
    _touchdown_groups,
    agent_colors,
    agent_handles,
    agent_styles,
    end_handles,
    end_marker,
    layout,
    mark_touchdowns,
    new_figure,
    plot_agent,
    plot_reference,
    reference_handle,
    touchdown_handle,
    touchdowns,
)

__all__ = ["actuators_figure", "agent_colors", "states_figure", "trajectory_figure"]

CONSENSUS_LINTHRESH_M = 1.0
"""The h − h_cons panel is linear within ±this [m] and logarithmic beyond (symlog): the
initial gaps (tens of metres) and the settled error (below a metre) are both readable."""


def _axes(fig: Figure, n: int) -> list[Axes]:
    return [fig.add_axes((0.0, 0.0, 1.0, 1.0)) for _ in range(n)]


def _span(df: pd.DataFrame) -> tuple[float, float]:
    """The table's time range [s] (the agents' markers are spread over it)."""
    return float(df["time_s"].min()), float(df["time_s"].max())


def _zero_line(ax: Axes) -> None:
    ax.axhline(0.0, color="k", lw=0.6, zorder=1.2)


def _legend(df: pd.DataFrame, styles: dict[str, AgentStyle], reference: str | None,
            ends: bool = True, extra: list | None = None) -> list:
    """Agents, the reference band, the obstacle entries, touchdown, end markers."""
    handles = agent_handles(_agents(df), styles)
    if reference:
        handles.append(reference_handle(reference))
    handles += extra or []
    td = touchdown_handle(df)
    if td is not None:
        handles.append(td)
    if ends:
        handles += end_handles(df)
    return handles


def states_figure(df: pd.DataFrame, title: str = "") -> Figure:
    """The agents' state variables against time (the paper's Figures 3 and 5).

    Panels: (a) altitude h (pale band: its reference h_ref), (b) deviation from the consensus
    target h − h_cons (symlog, linear within ±:data:`CONSENSUS_LINTHRESH_M`), (c) tracking
    error h − h_ref, (d) pitch rate q, (e) x–y position, (f) flight-path angle γ, (g) load
    factor n, (h) angle of attack α (pale band: trim α). The load factor leaves out each
    agent's final contact row (its gear impact spike, as
    :func:`coland.analysis.metrics.compute_metrics` does). Dotted vertical lines: each landed
    agent's touchdown time (the legend gives the times). Markers at the line ends: end of each
    agent's flight (its marker with a black edge: landed; cross: any other termination except
    the time limit).

    Args:
        df: Telemetry table.
        title: Figure title.
    """
    styles = agent_styles(_agents(df))
    span = _span(df)
    fig = new_figure()
    ax_h, ax_c, ax_r, ax_q, ax_xy, ax_g, ax_n, ax_a = _axes(fig, 8)
    for agent, d in df.groupby("agent", sort=False):
        st = styles[str(agent)]
        t = d["time_s"].to_numpy()
        plot_reference(ax_h, t, d["h_ref_m"], st)
        plot_agent(ax_h, t, d["h_m"], st, span=span)
        end_marker(ax_h, d, t, d["h_m"], st)
        plot_agent(ax_c, t, d["h_m"] - d["h_cons_m"], st, span=span).set_gid("h-h_cons")
        plot_agent(ax_r, t, d["h_m"] - d["h_ref_m"], st, span=span).set_gid("h-h_ref")
        plot_agent(ax_q, t, d["q_degps"], st, span=span)
        plot_agent(ax_xy, d["x_m"] / 1000.0, d["y_m"], st, t=t, span=span)
        end_marker(ax_xy, d, d["x_m"] / 1000.0, d["y_m"], st)
        plot_agent(ax_g, t, d["gamma_deg"], st, span=span)
        air = d[d["status"] == FLYING]
        plot_agent(ax_n, air["time_s"], air["nz_g"], st, span=span)
        if "alpha_trim_deg" in d:
            plot_reference(ax_a, t, d["alpha_trim_deg"], st)
        plot_agent(ax_a, t, d["alpha_deg"], st, span=span)
    for ax in (ax_c, ax_r):
        _zero_line(ax)
    if df["h_cons_m"].notna().any():
        ax_c.set_yscale("symlog", linthresh=CONSENSUS_LINTHRESH_M, linscale=0.5)
        ax_c.yaxis.set_major_formatter(ScalarFormatter())
    else:
        ax_c.text(0.5, 0.5, "no consensus target\n(no coordination)", ha="center",
                  va="center", transform=ax_c.transAxes, fontsize=8, color="0.4")
    for ax in (ax_h, ax_c, ax_r, ax_q, ax_g, ax_n, ax_a):
        mark_touchdowns(ax, df, styles)
    _panel(ax_h, "a", "altitude", "time [s]", "altitude h [m]")
    _panel(ax_c, "b", f"from consensus target (log past ±{CONSENSUS_LINTHRESH_M:g} m)",
           "time [s]", r"$h - h_{cons}$ [m]")
    _panel(ax_r, "c", "tracking error", "time [s]", r"$h - h_{ref}$ [m]")
    _panel(ax_q, "d", "pitch rate", "time [s]", "pitch rate q [deg/s]")
    _panel(ax_xy, "e", "x–y position", "along-track x [km]", "cross-track y [m]")
    _panel(ax_g, "f", "flight-path angle", "time [s]", r"flight-path angle $\gamma$ [deg]")
    _panel(ax_n, "g", "load factor (airborne rows)", "time [s]", "load factor n [g]")
    _panel(ax_a, "h", "angle of attack", "time [s]", r"angle of attack $\alpha$ [deg]")
    ax_h.set_ylim(bottom=0.0)
    layout(fig, [[ax_h, ax_c], [ax_r, ax_q], [ax_xy, ax_g], [ax_n, ax_a]], [1.55] * 4,
           title=title, legend=_legend(df, styles, r"reference $h_{ref}$ / trim $\alpha$"))
    return fig


def actuators_figure(df: pd.DataFrame, title: str = "") -> Figure:
    """Actuator angles and cumulative control efforts (the paper's Figures 4 and 6).

    Panels: (a) elevator angle δe (pale band: trim elevator, the origin of J1), (b) TVC angle
    δT, (c) cumulative elevator effort J1 = ∫(δe − δe_trim)² dt, (d) cumulative TVC effort
    J2 = ∫(δT − δT_trim)² dt. Dotted vertical lines: touchdown times.

    Args:
        df: Telemetry table.
        title: Figure title.
    """
    styles = agent_styles(_agents(df))
    span = _span(df)
    fig = new_figure()
    ax_e, ax_t, ax_j1, ax_j2 = _axes(fig, 4)
    for agent, d in df.groupby("agent", sort=False):
        st = styles[str(agent)]
        t = d["time_s"].to_numpy()
        if "elevator_trim_deg" in d:
            plot_reference(ax_e, t, d["elevator_trim_deg"], st)
        for ax, col in ((ax_e, "elevator_deg"), (ax_t, "tvc_deg"), (ax_j1, "J1_cum"),
                        (ax_j2, "J2_cum")):
            plot_agent(ax, t, d[col], st, span=span)
    for ax in (ax_e, ax_t, ax_j1, ax_j2):
        mark_touchdowns(ax, df, styles)
    _panel(ax_e, "a", "elevator angle", "time [s]", r"elevator $\delta_e$ [deg]")
    _panel(ax_t, "b", "thrust-vector angle", "time [s]", r"TVC angle $\delta_T$ [deg]")
    _panel(ax_j1, "c", "elevator control effort", "time [s]",
           r"$J_1$ [deg$^2\!\cdot$s]")
    _panel(ax_j2, "d", "TVC control effort", "time [s]", r"$J_2$ [deg$^2\!\cdot$s]")
    layout(fig, [[ax_e, ax_t], [ax_j1, ax_j2]], [1.95, 1.95], title=title,
           legend=_legend(df, styles, "trim elevator", ends=False))
    return fig


def _touchdown_window(df: pd.DataFrame) -> tuple[str, tuple[float, float]]:
    """Name and time range [s] of the touchdown close-up: from 12 s (or three spreads) before
    the first touchdown to just past the last; without a landing, the last 15 s."""
    td = touchdowns(df)
    if not len(td):
        t_end = float(df["time_s"].max())
        return "end of flight", (max(float(df["time_s"].min()), t_end - 15.0), t_end + 0.5)
    t0, t1 = float(td["time_s"].min()), float(td["time_s"].max())
    lo = t0 - max(12.0, 3.0 * (t1 - t0))
    return "touchdown", (lo, t1 + max(1.5, 0.1 * (t1 - lo)))


def _touchdown_times(ax: Axes, df: pd.DataFrame, styles: dict[str, AgentStyle]) -> None:
    """The touchdown time of each landed agent, one line each, and the spread (top, left of
    the touchdown lines: the window puts them near its right edge)."""
    td = touchdowns(df)
    lines = [(f"{a} {t:.2f} s", styles[str(a)].color)
             for a, t in zip(td["agent"], td["time_s"], strict=True)]
    if len(td) > 1:
        groups = _touchdown_groups(td)
        lines.append((f"spread {groups[-1][0] - groups[0][0]:.2f} s", "k"))
    for k, (text, color) in enumerate(lines):
        ax.annotate(text, xy=(0.8, 0.95), xycoords="axes fraction",
                    xytext=(0.0, -1.25 * 8.0 * k), textcoords="offset points", ha="right",
                    va="top", fontsize=8, color=color, gid="touchdown-time",
                    bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.6})


def trajectory_figure(df: pd.DataFrame, obstacle: Obstacle | None = None,
                      title: str = "") -> Figure:
    """Height against along-track distance, with the obstacle; the touchdown against time.

    Panel (a) is the whole run in x–h; panel (b) a close-up in x–h: around the obstacle when
    there is one, else around the touchdown points (or, if nobody landed, the last fifth of the
    distance); panel (c) the last seconds before the touchdowns against time, with each landed
    agent's touchdown time (dotted line, and listed with the spread). Pale bands are the height
    references, the obstacle is red and its clearance margin a dotted red outline.

    Args:
        df: Telemetry table (``x_m``, ``h_m``, ``h_ref_m``, ``time_s``, ``status``).
        obstacle: The scenario's ground obstacle, if any.
        title: Figure title.
    """
    styles = agent_styles(_agents(df))
    fig = new_figure(PAPER_WIDTH_IN)
    ax1, ax2, ax3 = _axes(fig, 3)
    name, x_range, h_range = _closeup_window(df, obstacle)
    td_name, t_range = _touchdown_window(df)
    inside = df["x_m"].between(1000.0 * x_range[0], 1000.0 * x_range[1])
    span_b = (float(df.loc[inside, "time_s"].min()), float(df.loc[inside, "time_s"].max())
              ) if inside.any() else _span(df)
    h_top = 0.0
    for agent, d in df.groupby("agent", sort=False):
        st = styles[str(agent)]
        x_km = d["x_m"].to_numpy() / 1000.0
        t = d["time_s"].to_numpy()
        for ax, span in ((ax1, _span(df)), (ax2, span_b)):
            plot_reference(ax, x_km, d["h_ref_m"], st)
            plot_agent(ax, x_km, d["h_m"], st, t=t, span=span)
            end_marker(ax, d, x_km, d["h_m"], st)
        w = (t >= t_range[0]) & (t <= t_range[1])
        plot_reference(ax3, t[w], d["h_ref_m"].to_numpy()[w], st)
        plot_agent(ax3, t[w], d["h_m"].to_numpy()[w], st, span=t_range)
        end_marker(ax3, d, t, d["h_m"], st)
        if w.any():
            h_top = max(h_top, float(np.nanmax(d["h_m"].to_numpy()[w])))
    if obstacle is not None:
        for ax in (ax1, ax2):
            _draw_obstacle(ax, obstacle)
    mark_touchdowns(ax3, df, styles)
    _touchdown_times(ax3, df, styles)
    ax2.set_xlim(*x_range)
    ax2.set_ylim(*h_range)
    ax3.set_xlim(*t_range)
    ax3.set_ylim(0.0, 1.1 * h_top if h_top > 0 else 1.0)
    _panel(ax1, "a", "trajectories", "along-track distance x [km]", "height above ground h [m]")
    _panel(ax2, "b", f"close-up: {name}", "along-track distance x [km]",
           "height h [m]")
    _panel(ax3, "c", f"{td_name} against time", "time [s]", "height h [m]")
    ax1.set_ylim(bottom=0.0)
    extra = []
    if obstacle is not None:
        extra += [Patch(color=_OBSTACLE_COLOR, label="obstacle"),
                  Patch(fill=False, ec=_OBSTACLE_COLOR, ls=":", lw=1.0,
                        label=f"clearance margin {obstacle.clearance_margin_m:g} m")]
    layout(fig, [[ax1], [ax2, ax3]], [1.9, 1.75], title=title,
           legend=_legend(df, styles, "reference $h_{ref}$", extra=extra))
    return fig
