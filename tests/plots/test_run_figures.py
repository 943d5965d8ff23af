"""The run figures show their claims: deviation panels, touchdown times, agents that stay
distinguishable, visible references, one title.

Structural checks on the figure objects of the full shipped flights (``shipped_flights``, flown
once per session): the plotted data are the telemetry's, the markers sit where the table says.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex

from coland.plots import flight as plots
from coland.plots import style

SCENARIOS = ("scenario1", "scenario2")
# The touchdown-time cases were measured on the v1 configuration (no speed brake, angle
# allocation, no jerk limit): scenario2.v1's leader lands 0.7 s before the others, scenario1.v1
# lands all at once at 245.4 s. The default (v2) flights land within 0.07 s of each other, too
# close for a case of "agents that land apart", so those two tests fly the v1 files by name.
V1 = {"scenario1": "scenario1.v1", "scenario2": "scenario2.v1"}


@pytest.fixture(scope="module")
def tables(shipped_flights) -> dict[str, pd.DataFrame]:
    return {name: shipped_flights[name].telemetry for name in SCENARIOS}


def _run_figures(flights, names) -> dict:
    out = {}
    for name in names:
        f = flights[name]
        df, sc = f.telemetry, f.scenario
        out[name] = {"states": plots.states_figure(df, title=sc.description),
                     "actuators": plots.actuators_figure(df, title=sc.description),
                     "trajectory": plots.trajectory_figure(df, sc.obstacle,
                                                           title=sc.description)}
    return out


def _close(out: dict) -> None:
    for figs in out.values():
        for fig in figs.values():
            style.plt.close(fig)


@pytest.fixture(scope="module")
def figures(shipped_flights):
    """states, actuators and trajectory figures of both full flights, titled as a run's."""
    out = _run_figures(shipped_flights, SCENARIOS)
    yield out
    _close(out)


@pytest.fixture(scope="module")
def v1_figures(shipped_flights):
    """The same figures of the v1 flights (the touchdown-time cases), keyed by V1's values."""
    out = _run_figures(shipped_flights, V1.values())
    yield out
    _close(out)


def _by_gid(ax, gid: str) -> list:
    return [ln for ln in ax.get_lines() if ln.get_gid() == gid]


def _touchdown_groups(df: pd.DataFrame) -> dict[float, list[str]]:
    """Touchdown time (to 0.01 s) -> agents, from the table: last rows with status landed."""
    ends = df.groupby("agent", sort=False).tail(1)
    landed = ends[ends["status"] == "landed"]
    out: dict[float, list[str]] = {}
    for a, t in zip(landed["agent"], landed["time_s"], strict=True):
        out.setdefault(round(float(t), 2), []).append(str(a))
    return out


# --- (b), (c): deviation panels ----------------------------------------------------------------

@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize(("panel", "gid", "ref"), [(1, "h-h_cons", "h_cons_m"),
                                                     (2, "h-h_ref", "h_ref_m")])
def test_deviation_panels_plot_h_minus_the_target(tables, figures, name, panel, gid, ref):
    df = tables[name]
    ax = figures[name]["states"].axes[panel]
    lines = _by_gid(ax, gid)
    assert len(lines) == df["agent"].nunique(), f"one {gid} line per agent in {ax.get_title()}"
    for line, (agent, d) in zip(lines, df.groupby("agent", sort=False), strict=True):
        np.testing.assert_array_equal(line.get_xdata(), d["time_s"].to_numpy(),
                                      err_msg=f"{agent}: every logged time")
        np.testing.assert_array_equal(line.get_ydata(), (d["h_m"] - d[ref]).to_numpy(),
                                      err_msg=f"{agent}: the data are h_m - {ref}")
    assert any(np.all(np.asarray(ln.get_ydata(), dtype=float) == 0.0) for ln in ax.get_lines()
               if ln.get_gid() is None and len(ln.get_xdata()) == 2), "a zero line"


def test_consensus_panel_reads_both_the_gap_and_the_settled_error(figures, tables):
    ax = figures["scenario1"]["states"].axes[1]
    assert ax.get_yscale() == "symlog", "symlog: the 100 m gaps and the sub-metre errors"
    lo, hi = ax.get_ylim()
    df = tables["scenario1"]
    err = (df["h_m"] - df["h_cons_m"]).to_numpy()
    assert lo <= np.nanmin(err) and hi >= np.nanmax(err), "every deviation is inside the axis"


# --- touchdown times --------------------------------------------------------------------------

@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.parametrize("fig_name", ["states", "actuators"])
def test_every_time_axis_marks_the_touchdown_times(tables, figures, name, fig_name):
    df = tables[name]
    groups = _touchdown_groups(df)
    assert groups, "test setup: the shipped flights land"
    styles = style.agent_styles(style._agents(df))
    fig = figures[name][fig_name]
    time_axes = [ax for ax in fig.axes if ax.get_xlabel() == "time [s]"]
    assert len(time_axes) == (7 if fig_name == "states" else 4), "every time axis"
    for ax in time_axes:
        marks = _by_gid(ax, "touchdown")
        assert sorted(round(float(ln.get_xdata()[0]), 2) for ln in marks) == sorted(groups), (
            f"{ax.get_title()}: one vertical line per touchdown time {sorted(groups)}")
        for ln in marks:
            agents = groups[round(float(ln.get_xdata()[0]), 2)]
            want = styles[agents[0]].color if len(agents) == 1 else "0.25"
            assert ln.get_color() == want, f"{agents}: agent colour alone, dark grey shared"
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    expected = style.touchdown_label(df)
    assert expected in legend, f"the legend gives the touchdown times: {legend}"
    for t in groups:
        assert f"{t:.2f} s" in expected, f"{t:.2f} s in {expected!r}"


def test_touchdown_close_up_separates_agents_that_land_apart(shipped_flights, v1_figures):
    f = shipped_flights[V1["scenario2"]]
    td = {a: m["touchdown_time_s"] for a, m in f.metrics["agents"].items()}
    assert td["A1"] < td["A2"] == td["A3"], "test setup: scenario2.v1's leader lands first"
    ax = v1_figures[V1["scenario2"]]["trajectory"].axes[2]
    assert ax.get_xlabel() == "time [s]", "panel (c) is against time"
    lo, hi = ax.get_xlim()
    assert lo <= min(td.values()) - 12.0 and hi > max(td.values()), "window: 12 s before"
    spread = f.metrics["fleet"]["touchdown_spread_s"]
    assert spread / (hi - lo) > 0.03, "0.7 s is at least 3 % of the window (≥ 10 px)"
    texts = [t.get_text() for t in ax.texts]
    for a, t in td.items():
        assert f"{a} {t:.2f} s" in texts, f"{a}'s touchdown time written in (c): {texts}"
    assert f"spread {spread:.2f} s" in texts, "and the spread, as metrics.json has it"
    ends = {ln.get_color(): float(ln.get_xdata()[0]) for ln in _by_gid(ax, "end")}
    styles = style.agent_styles(["A1", "A2", "A3"])
    assert {a: ends[styles[a].color] for a in td} == pytest.approx(td), (
        "each agent's end marker at its touchdown time")


def test_agents_that_land_together_are_one_line_and_one_label(shipped_flights, v1_figures):
    df = shipped_flights[V1["scenario1"]].telemetry
    assert len(_touchdown_groups(df)) == 1, "test setup: scenario1.v1 lands all at once"
    ax = v1_figures[V1["scenario1"]]["states"].axes[0]
    marks = _by_gid(ax, "touchdown")
    assert len(marks) == 1 and marks[0].get_color() == "0.25", "one shared (grey) line"
    assert style.touchdown_label(df).startswith("touchdown, all at 245.4"), "says all at once"


# --- agents stay distinguishable --------------------------------------------------------------

@pytest.mark.parametrize("fig_name", ["states", "actuators", "trajectory"])
def test_agents_differ_in_width_marker_and_draw_order(tables, figures, fig_name):
    df = tables["scenario1"]
    agents = style._agents(df)
    styles = style.agent_styles(agents)
    assert len({styles[a].marker for a in agents}) == len(agents), "one marker shape each"
    widths = [styles[a].lw for a in agents]
    assert widths == sorted(widths, reverse=True) and len(set(widths)) == len(agents), (
        "the first agent widest, each thinner")
    ax = figures["scenario1"][fig_name].axes[0]
    data = [ln for ln in ax.get_lines() if ln.get_gid() is None and len(ln.get_xdata()) > 2]
    by_color = {styles[a].color: a for a in agents}
    order = [by_color[ln.get_color()] for ln in data if ln.get_color() in by_color]
    assert order == agents, f"agents drawn in order (first underneath): {order}"
    zs = [ln.get_zorder() for ln in data]
    assert zs == sorted(zs) and len(set(zs)) == len(zs), "later agents on top"
    markers = _by_gid(ax, "agent-marker")
    assert len(markers) == len(agents), "a marker series per agent"
    assert min(m.get_zorder() for m in markers) > max(zs), "markers above every line"
    times = {}
    for m in markers:
        x = np.asarray(m.get_xdata(), dtype=float)
        assert len(x) >= 5, f"{m.get_markerfacecolor()}: markers along the whole flight"
        times[by_color[to_hex(m.get_markerfacecolor())]] = x
    # on coinciding lines the markers of different agents sit apart (staggered)
    a, b = times[agents[0]], times[agents[1]]
    gap = np.min(np.abs(a[:, None] - b[None, :]))
    span = float(np.ptp(a))
    assert gap > 0.02 * span, f"agents' markers staggered (closest {gap:.3g} of {span:.3g})"


def test_landed_end_markers_are_concentric_not_hidden(figures):
    ax = figures["scenario1"]["states"].axes[0]
    ends = _by_gid(ax, "end")
    assert len(ends) == 3, "an end marker per landed agent"
    sizes = [ln.get_markersize() for ln in ends]
    assert sizes == sorted(sizes, reverse=True) and len(set(sizes)) == 3, (
        "first agent's marker largest and drawn first: markers at one point nest")
    assert all(ln.get_markeredgecolor() == "k" for ln in ends), "black edge = landed"
    assert [ln.get_marker() for ln in ends] == ["o", "s", "^"], "each agent's own marker"


# --- references visible -----------------------------------------------------------------------

@pytest.mark.parametrize(("fig_name", "panel", "column"), [
    ("states", 0, "h_ref_m"), ("states", 7, "alpha_trim_deg"), ("actuators", 0,
                                                                 "elevator_trim_deg"),
    ("trajectory", 0, "h_ref_m"), ("trajectory", 1, "h_ref_m")])
def test_references_are_bands_under_the_data(tables, figures, fig_name, panel, column):
    df = tables["scenario2"]
    ax = figures["scenario2"][fig_name].axes[panel]
    refs = _by_gid(ax, "reference")
    assert len(refs) == df["agent"].nunique(), f"a reference per agent in {ax.get_title()}"
    for ln, (_, d) in zip(refs, df.groupby("agent", sort=False), strict=True):
        np.testing.assert_array_equal(ln.get_ydata(), d[column].to_numpy(),
                                      err_msg=f"the band is {column}")
    data = [ln for ln in ax.get_lines() if ln.get_gid() is None and len(ln.get_xdata()) > 2]
    assert min(r.get_linewidth() for r in refs) >= 2.0 * max(ln.get_linewidth() for ln in data), (
        "the band is at least twice as wide as the widest data line: it shows beside it")
    assert all(r.get_alpha() < 0.5 for r in refs), "pale, so the data line reads over it"
    assert max(r.get_zorder() for r in refs) < min(ln.get_zorder() for ln in data), (
        "under the data")


# --- one clear title ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", SCENARIOS)
def test_one_title_the_description(shipped_flights, figures, name):
    sc = shipped_flights[name].scenario
    for fig_name, fig in figures[name].items():
        assert fig.get_suptitle() == sc.description, f"{fig_name}: the description, once"
        assert not fig.get_suptitle().startswith(f"{sc.name}:"), "not 'scenario1: Paper ...'"
        assert all(sc.description not in ax.get_title() for ax in fig.axes), (
            f"{fig_name}: no panel repeats it")


def test_write_figures_titles_with_the_description_or_the_name(monkeypatch, tmp_path,
                                                               shipped_flights):
    from coland import api
    from coland.plots import runfigs

    seen = []
    monkeypatch.setattr(runfigs, "write_run_figures",
                        lambda df, ob, title, folder, dpi=150, **kw: seen.append(title) or [])
    f = shipped_flights["scenario1"]
    api.write_figures(f.telemetry, f.scenario, tmp_path / "a")
    api.write_figures(f.telemetry, f.scenario.replace(description=""), tmp_path / "b")
    assert seen == [f.scenario.description, "scenario1"], "description, else the name"
