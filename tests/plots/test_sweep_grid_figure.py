"""figures/sweep.png of a grid campaign: heat maps of success (Clopper–Pearson in each cell)
and p95 touchdown spread over two swept fields, from a hand-made runs.csv table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from coland.plots import sweep_grid
from coland.plots.style import plt

LAT, LOSS = "coordination.links.latency_s", "coordination.links.loss"
N = 10


def _runs() -> pd.DataFrame:
    """3 latencies (given out of order) x 2 losses, 10 runs a cell: successes 10 - 3·i_lat -
    j_loss; spreads 0.1 (i + 1) + 0.5 j + run/100 s, none in the (1, 0.5) cell."""
    rows = []
    for lat in (0.5, 0.0, 1.0):
        i = [0.0, 0.5, 1.0].index(lat)
        for j, loss in enumerate((0.0, 0.5)):
            k = N - 3 * i - j
            for r in range(N):
                spread = np.nan if (lat, loss) == (1.0, 0.5) else 0.1 * (i + 1) + 0.5 * j + r / 100
                rows.append({"run": len(rows), "outcome": "ok", "success": int(r < k),
                             f"sweep.{LAT}": lat, f"sweep.{LOSS}": loss,
                             "fleet.touchdown_spread_s": spread})
    return pd.DataFrame(rows)


def test_grid_table_counts_each_cell_and_takes_numpys_p95():
    t = sweep_grid.grid_table(_runs(), [LAT, LOSS])
    assert list(zip(t["x"], t["y"], strict=True)) == [
        (0.0, 0.0), (0.0, 0.5), (0.5, 0.0), (0.5, 0.5), (1.0, 0.0), (1.0, 0.5)], (
        "x-major, values sorted")
    assert t["runs"].tolist() == [N] * 6
    assert t["successes"].tolist() == [10, 9, 7, 6, 4, 3]
    for _, row in t.iterrows():
        if (row["x"], row["y"]) == (1.0, 0.5):
            assert row["spread_n"] == 0 and np.isnan(row["p95_spread_s"])
            continue
        i, j = [0.0, 0.5, 1.0].index(row["x"]), [0.0, 0.5].index(row["y"])
        v = 0.1 * (i + 1) + 0.5 * j + np.arange(N) / 100
        assert row["p95_spread_s"] == pytest.approx(np.percentile(v, 95, method="linear"))
    with pytest.raises(ValueError, match="two swept names"):
        sweep_grid.grid_table(_runs(), [LAT])


def test_heat_maps_write_the_interval_and_the_spread_in_each_cell(tmp_path):
    fig = sweep_grid.draw_sweep_grid(_runs(), [LAT, LOSS])
    try:
        ax_s, ax_p = fig.axes[0], fig.axes[1]
        assert len(fig.axes) == 4, "two panels and a colour bar each"
        for ax in (ax_s, ax_p):
            assert ax.get_xlabel() == f"{LAT} [s]" and ax.get_ylabel() == f"{LOSS} [fraction]"
            assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "0.5", "1"]
        texts = [t.get_text() for t in ax_s.texts if t.get_gid() == "success-text"]
        ci = binomtest(6, N).proportion_ci(confidence_level=0.95, method="exact")
        assert f"60 %\n({100 * ci.low:.0f}–{100 * ci.high:.0f})" in texts, texts
        assert "100 %\n(69–100)" in texts, "10/10: Clopper–Pearson 69.2–100 %"
        ptexts = [t.get_text() for t in ax_p.texts if t.get_gid() == "spread-text"]
        assert "–" in ptexts, "the cell without a spread"
        assert "0.19" in ptexts, "p95 of 0.10..0.19 s is 0.1855 s"
        mesh = next(c for c in ax_p.collections if c.get_gid() == "spread")
        assert np.ma.count_masked(mesh.get_array()) == 1, "that cell is not coloured"
        mesh_s = next(c for c in ax_s.collections if c.get_gid() == "success")
        assert mesh_s.norm.vmin == 0 and mesh_s.norm.vmax == 100, "fixed 0-100 % scale"
        goals = [ln.get_ydata()[0] for cax in fig.axes[2:] for ln in cax.lines
                 if ln.get_gid() == "goal"]
        assert goals == [99.0, 1.0], "the goals on the colour bars"
        assert fig.axes[2].get_position().x1 < ax_p.get_position().x0, (
            "(a)'s colour bar left of (b)")
    finally:
        plt.close(fig)
    out = sweep_grid.sweep_grid_figure(_runs(), [LAT, LOSS], tmp_path / "sweep.png")
    assert out.stat().st_size > 20_000
