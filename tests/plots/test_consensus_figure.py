"""figures/consensus.png: each follower's actual altitude minus its target against time, from
the telemetry's h_m (not h_cons_m); the series checked on hand-made tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from coland.harness.scenario import load_scenario, scenario_from_dict
from coland.plots import consensus, runfigs
from coland.plots.style import plt

DT = 0.25


def _table(t_end: float = 60.0, drop_leader_tick: int | None = 7) -> pd.DataFrame:
    """A1 descends 2 m/s from 100 m; A2 starts 30 m above it, the gap halving every 5 s;
    A3 flies 4 m below it. x grows 50 m/s from 0. One leader row is missing."""
    t = np.arange(0.0, t_end + DT / 2, DT)
    ticks = np.arange(t.size) * 3
    h1 = 100.0 - 2.0 * t
    rows = []
    for agent, h in (("A1", h1), ("A2", h1 + 30.0 * 0.5 ** (t / 5.0)), ("A3", h1 - 4.0)):
        for k in range(t.size):
            if agent == "A1" and k == drop_leader_tick:
                continue
            rows.append({"tick": ticks[k], "time_s": t[k], "agent": agent, "h_m": h[k],
                         "x_m": 50.0 * t[k], "h_cons_m": -999.0})
    return pd.DataFrame(rows)


def _scenario(mode: str = "consensus", offsets: dict[str, float] | None = None,
              leader: str = ""):
    d = load_scenario("scenario1").to_dict()
    d["coordination"]["mode"] = mode
    d["coordination"]["leader"] = leader
    if mode == "leader_follower":
        d["coordination"]["feedback"] = "measured"
    for a in d["agents"]:
        a["offset_m"] = (offsets or {}).get(a["id"], 0.0)
    return scenario_from_dict(d, source="test", resolved=True)


def test_error_is_actual_altitude_minus_the_leaders_at_the_same_tick():
    df = _table()
    err = consensus.consensus_error(df, "A1", {"A2": 0.0, "A3": 0.0})
    t = np.arange(0.0, 60.0 + DT / 2, DT)
    keep = np.arange(t.size) != 7
    a2 = err[err["agent"] == "A2"]
    assert np.allclose(a2["time_s"], t[keep]), "a tick without the leader's row is left out"
    assert np.allclose(a2["error_m"], 30.0 * 0.5 ** (t[keep] / 5.0), atol=1e-12)
    a3 = err[err["agent"] == "A3"]
    assert np.allclose(a3["error_m"], -4.0, atol=1e-12)
    assert list(dict.fromkeys(err["agent"])) == ["A2", "A3"], "followers in the given order"
    assert not np.isclose(err["target_m"], -999.0).any(), "h_cons_m is not used"


def test_leader_follower_target_adds_the_followers_offset():
    df = _table()
    sc = _scenario("leader_follower", {"A2": 10.0, "A3": -4.0})
    leader, offsets = consensus.targets(sc)
    assert (leader, offsets) == ("A1", {"A2": 10.0, "A3": -4.0})
    err = consensus.consensus_error(df, leader, offsets)
    a3 = err[err["agent"] == "A3"]["error_m"].to_numpy()
    assert np.allclose(a3, 0.0, atol=1e-12), "A3 flies exactly in its slot 4 m below"
    a2 = err[err["agent"] == "A2"]
    assert np.allclose(a2["error_m"], 30.0 * 0.5 ** (a2["time_s"] / 5.0) - 10.0, atol=1e-12)


def test_targets_follow_the_coordination():
    assert consensus.targets(_scenario("consensus", {"A2": 10.0})) == (
        "A1", {"A2": 0.0, "A3": 0.0}), "consensus ignores the offsets; the first agent leads"
    assert consensus.targets(_scenario("consensus", leader="A2"))[0] == "A2"
    assert consensus.targets(_scenario("none")) is None
    assert runfigs.figure_names(_scenario("none")) == runfigs.FIGURES
    assert runfigs.figure_names(_scenario()) == (*runfigs.FIGURES, "consensus.png")
    assert runfigs.figure_names(None) == runfigs.FIGURES


def test_flare_entry_is_the_first_row_below_the_flare_height_past_the_obstacle():
    df = _table(t_end=50.0)  # A1 reaches wheel height 25 m at h = 25.32 m: t = 37.34 s
    t = consensus.flare_entry(df, "A1", gear_height_m=0.32, flare_height_m=25.0)
    assert t == pytest.approx(37.5), "the first logged row below (0.25 s rows)"
    tt = np.arange(0.0, 50.0 + DT / 2, DT)
    w2 = 100.0 - 2.0 * tt + 30.0 * 0.5 ** (tt / 5.0) - 0.32
    assert consensus.flare_entry(df, "A2", 0.32, 25.0) == tt[np.argmax(w2 < 25.0)]
    assert consensus.flare_entry(_table(t_end=40.0), "A1", 0.32, 1.0) is None, (
        "never below 1 m by 40 s (20 m)")
    ob = load_scenario("scenario2").obstacle
    far = (ob.x_m + 0.5 * ob.length_m) / 50.0  # [s] when x passes the obstacle's far edge
    late = _table(t_end=far + 2.0)
    t_ob = consensus.flare_entry(late, "A3", 0.32, 25.0, ob)
    assert t_ob is not None and far < t_ob <= far + DT, "not before the obstacle is passed"


def test_figure_draws_each_followers_error_and_flare_with_rms(tmp_path):
    df = _table(t_end=50.0)
    sc = _scenario()
    fig = consensus.draw_consensus(df, sc, title="t")
    try:
        ax = fig.axes[0]
        err = consensus.consensus_error(df, "A1", {"A2": 0.0, "A3": 0.0})
        for agent in ("A2", "A3"):
            line = next(ln for ln in ax.lines if ln.get_gid() == f"error-{agent}")
            e = err[err["agent"] == agent]
            assert np.allclose(line.get_ydata(), e["error_m"]), f"{agent}'s error series"
            flare = next(ln for ln in ax.lines if ln.get_gid() == f"flare-{agent}")
            t_f = consensus.flare_entry(df, agent, sc.coordination.gear_height_m,
                                        sc.coordination.flare_height_m)
            assert flare.get_xdata()[0] == pytest.approx(t_f)
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        e2 = err[err["agent"] == "A2"]["error_m"].to_numpy()
        assert labels[0].startswith(f"A2: RMS {np.sqrt(np.mean(e2 ** 2)):.3g} m"), labels
        assert labels[1].startswith("A3: RMS 4 m, 4 m in the 30 s before its flare"), labels
        assert ax.get_yscale() == "symlog" and ax.get_xlabel() == "time [s]"
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="has no consensus figure"):
        consensus.draw_consensus(df, _scenario("none"))


def test_write_run_figures_adds_consensus_png_and_keeps_the_three(tmp_path):
    from coland.api import simulate

    f = simulate("scenario1", duration_s=8.0)
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    pa = runfigs.write_run_figures(f.telemetry, None, "t", a, parallel=False)
    pb = runfigs.write_run_figures(f.telemetry, None, "t", b, parallel=False,
                                   scenario=f.scenario)
    assert [p.name for p in pa] == list(runfigs.FIGURES)
    assert [p.name for p in pb] == [*runfigs.FIGURES, "consensus.png"]
    for name in runfigs.FIGURES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), f"{name} unchanged"
    assert (b / "consensus.png").stat().st_size > 20_000
    c = tmp_path / "c"
    c.mkdir()
    none = f.scenario.to_dict()
    none["coordination"]["mode"] = "none"
    sc = scenario_from_dict(none, source="test", resolved=True)
    assert [p.name for p in runfigs.write_run_figures(f.telemetry, None, "t", c,
                                                      parallel=False, scenario=sc)] == list(
        runfigs.FIGURES), "no coordination, no consensus figure"
