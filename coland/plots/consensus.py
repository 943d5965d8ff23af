"""The consensus error of a run on **actual** altitudes (issue 12 §6): ``figures/consensus.png``.

In reference feedback the coordination laws act on reference states, and the telemetry's
``h_cons_m`` is that reference's target: it says the references agree, not that the aircraft do.
This figure uses the aircraft's altitudes only (``h_m`` of the telemetry, per agent per logged
tick), so it shows how well the fleet agrees in either feedback.

**The error** (:func:`consensus_error`) of follower i at tick k is h_i(k) − target_i(k):

* ``consensus`` (eq. 11): target = h_L(k), the leader's actual altitude at the same tick (the
  consensus value the fleet converges to follows the leader, who guides itself on the glide;
  every follower is compared with the same agent, so the curves are comparable);
* ``leader_follower`` (eq. 12): target = h_L(k) + ``offset_m`` of the follower (its slot above
  the leader, from the run's scenario, i.e. the manifest's).

The leader is ``coordination.leader`` (the first agent when empty) for the whole run (a
handover after a lost leader is not followed). A tick counts when both the follower and the
leader have a row (the series ends when the first of the two touches down or ends). Modes
``none`` (no coordination) and single-agent runs have no figure (:func:`targets` is None).

**The flare entry** of each follower (:func:`flare_entry`) is marked on its curve and as a dotted
vertical line in its colour: the first logged tick at which its wheel height h − ``gear_height_m``
is below ``flare_height_m`` past the obstacle (x > x_obstacle + length/2, or no obstacle), the
controller's rule (:mod:`coland.controllers.flare`) read on the logged, actual altitude (the
controller uses its measured altitude at its own ticks, so with sensor noise or a log divisor
the mark may differ from the latch by a logged tick).

**The legend** gives each follower's RMS error over the whole series and over the
:data:`FINAL_WINDOW_S` before its flare entry (the final approach, once the initial gaps have
closed; over what there is if the series is shorter). The y axis is symlog, linear within
±:data:`LINTHRESH_M` = 1 m as the h − h_cons panel of ``states.png``: the initial gaps of
tens of metres and the metre-sized error in turbulence are both readable (with 0.1 m the
turbulent error's zero crossings looked like jumps of a decade).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator

from coland.harness.scenario import Obstacle, Scenario
from coland.plots.style import FONT_PT, _panel, agent_styles, layout, new_figure, save_figure

MODES = ("consensus", "leader_follower")
"""Coordination modes that have a consensus figure."""
FINAL_WINDOW_S = 30.0
"""The legend's second RMS: over this long before the follower's flare entry [s]."""
LINTHRESH_M = 1.0
"""The y axis is linear within ±this [m], logarithmic beyond."""
_TICKS_M = (1.0, 10.0, 100.0, 1000.0)


def targets(scenario: Scenario) -> tuple[str, dict[str, float]] | None:
    """``(leader, {follower: offset [m]})`` of the run's coordination (module doc), None when
    it has no figure. The offsets are 0 in consensus mode."""
    c = scenario.coordination
    ids = [a.id for a in scenario.agents]
    if c.mode not in MODES or len(ids) < 2:
        return None
    leader = c.leader or ids[0]
    lf = c.mode == "leader_follower"
    return leader, {a.id: (float(a.offset_m) if lf else 0.0) for a in scenario.agents
                    if a.id != leader}


def consensus_error(df: pd.DataFrame, leader: str, offsets: Mapping[str, float]
                    ) -> pd.DataFrame:
    """Per follower and tick both have a row: ``agent``, ``tick``, ``time_s``, ``h_m``,
    ``target_m`` = h_leader + offset and ``error_m`` = h_m − target_m (module doc), followers in
    the order of ``offsets``, each in tick order."""
    need = {"tick", "time_s", "agent", "h_m"}
    if not need <= set(df.columns):
        raise ValueError(f"telemetry: consensus error needs the columns {sorted(need)}")
    lead = df.loc[df["agent"] == leader, ["tick", "h_m"]].rename(columns={"h_m": "h_leader"})
    if lead.empty:
        raise ValueError(f"telemetry: no row of the leader {leader!r}")
    parts = []
    for agent, off in offsets.items():
        f = df.loc[df["agent"] == agent, ["tick", "time_s", "agent", "h_m"]]
        m = f.merge(lead, on="tick", how="inner").sort_values("tick", kind="stable")
        m["target_m"] = m["h_leader"] + float(off)
        m["error_m"] = m["h_m"] - m["target_m"]
        parts.append(m[["agent", "tick", "time_s", "h_m", "target_m", "error_m"]])
    cols = ["agent", "tick", "time_s", "h_m", "target_m", "error_m"]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=cols)


def flare_entry(df: pd.DataFrame, agent: str, gear_height_m: float, flare_height_m: float,
                obstacle: Obstacle | None = None) -> float | None:
    """Time [s] of ``agent``'s first logged row below the flare height past the obstacle
    (module doc); None if it never is."""
    a = df.loc[df["agent"] == agent]
    below = (a["h_m"].to_numpy(float) - gear_height_m) < flare_height_m
    if obstacle is not None and "x_m" in a:
        below &= a["x_m"].to_numpy(float) > obstacle.x_m + 0.5 * obstacle.length_m
    idx = np.flatnonzero(below)
    return float(a["time_s"].to_numpy(float)[idx[0]]) if idx.size else None


def _m(v: float) -> str:
    """A length for the legend: 3 significant digits, ``-`` when there is none."""
    return "-" if not np.isfinite(v) else f"{v:.3g} m"


def rms(values: np.ndarray) -> float:
    """Root mean square of the finite values (NaN when there are none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(np.sqrt(np.mean(v * v))) if v.size else float("nan")


def draw_consensus(df: pd.DataFrame, scenario: Scenario, title: str = "") -> Figure:
    """Each follower's actual altitude minus its target against time (module doc)."""
    tg = targets(scenario)
    if tg is None:
        raise ValueError(f"coordination mode {scenario.coordination.mode!r} has no consensus "
                         "figure")
    leader, offsets = tg
    err = consensus_error(df, leader, offsets)
    c = scenario.coordination
    styles = agent_styles(list(scenario.agent_ids))
    fig = new_figure()
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    handles: list[Line2D] = []
    for agent in offsets:
        e = err[err["agent"] == agent]
        st = styles[agent]
        t, y = e["time_s"].to_numpy(float), e["error_m"].to_numpy(float)
        ax.plot(t, y, color=st.color, lw=1.1, gid=f"error-{agent}")
        t_f = flare_entry(df, agent, c.gear_height_m, c.flare_height_m, scenario.obstacle)
        text = f"{agent}: RMS {_m(rms(y))}"
        if t_f is not None and t.size:
            final = (t >= t_f - FINAL_WINDOW_S) & (t < t_f)
            text += f", {_m(rms(y[final]))} in the {FINAL_WINDOW_S:g} s before its flare"
            ax.axvline(t_f, color=st.color, ls=":", lw=1.0, gid=f"flare-{agent}")
            k = int(np.searchsorted(t, t_f))
            if k < t.size:
                ax.plot([t[k]], [y[k]], marker=st.marker, color=st.color, ms=5, ls="",
                        mec="black", mew=0.6, zorder=4)
        handles.append(Line2D([], [], color=st.color, lw=1.1, label=text))
    handles.append(Line2D([], [], color="0.3", ls=":", lw=1.0, marker="o", ms=4,
                          mfc="0.6", mec="black", label="flare entry"))
    ax.axhline(0.0, color="0.3", lw=0.6, zorder=1)
    ax.set_yscale("symlog", linthresh=LINTHRESH_M, linscale=1.0)
    top = max([LINTHRESH_M, *(np.abs(err["error_m"].to_numpy(float)).tolist())])
    ticks = [v for v in _TICKS_M if v <= 1.5 * top]
    ax.set_yticks([-v for v in ticks[::-1]] + [0.0] + ticks,
                  [f"−{v:g}" for v in ticks[::-1]] + ["0"] + [f"{v:g}" for v in ticks])
    ax.yaxis.set_minor_locator(NullLocator())
    ylabel = ("$h_i - h_L$ [m]" if c.mode == "consensus"
              else "$h_i - (h_L + \\mathrm{offset}_i)$ [m]")
    _panel(ax, "", f"consensus error on actual altitudes: {c.mode.replace('_', '-')}, "
                   f"{c.feedback} feedback, leader L = {leader}", "time [s]", ylabel)
    ax.tick_params(labelsize=FONT_PT)
    layout(fig, [[ax]], [2.6], title=title, legend=handles)
    return fig


def consensus_figure(df: pd.DataFrame, scenario: Scenario, out: Path, title: str = "",
                     dpi: int = 150) -> Path:
    """Write :func:`draw_consensus` to ``out`` (PNG) and return ``out``."""
    save_figure(draw_consensus(df, scenario, title), Path(out), dpi=dpi)
    return Path(out)


__all__ = ["FINAL_WINDOW_S", "LINTHRESH_M", "MODES", "consensus_error", "consensus_figure",
           "draw_consensus", "flare_entry", "rms", "targets"]
