"""The Pareto figure (Figure 2) on a synthetic history shaped like the shipped optimisation's:
the chosen point is drawn and named, the axes just cover the points (no empty decade).

The shipped run's folder (9480 evaluations, 72 min on 2 cores) is not in the repository, so
docs/figures/pareto.png cannot be redrawn by the tests; this checks the drawing code.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from pareto_support import pareto_front

from coland.plots import pareto, style

F_FAIL = 1.0e12


def _history(n: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Feasible/infeasible evaluations around a front from (10, 200) to (50, 1e-3), a few far
    dominated ones up to J1 ~ 1e3, and failed flights at F_FAIL."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 1.0, n)
    j1 = (10.0 + 40.0 * u**1.5) * np.exp(np.abs(rng.normal(0.0, 0.25, n)))
    j2 = 10.0 ** (2.3 - 5.3 * u**1.2) * np.exp(np.abs(rng.normal(0.0, 1.0, n)))
    far = rng.uniform(0.0, 1.0, n) < 0.03
    j1[far] *= rng.uniform(2.0, 30.0, far.sum())
    feasible = rng.uniform(0.0, 1.0, n) > 0.27
    fail = np.arange(n) % 97 == 5
    j1[fail] = j2[fail] = F_FAIL
    feasible[fail] = False
    return pd.DataFrame({"eval": np.arange(n), "generation": np.arange(n) // 60, "F_J1": j1,
                         "F_J2": j2, "feasible": feasible})


@pytest.fixture(scope="module")
def drawn():
    h = _history()
    front = pareto_front(h)
    chosen = front.iloc[len(front) // 2]
    fig = pareto.pareto_figure(h, front, chosen, fail_value=F_FAIL)
    yield h, front, chosen, fig
    style.plt.close(fig)


def test_the_chosen_point_is_drawn_on_the_front_and_named(drawn):
    _, front, chosen, fig = drawn
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"chosen (eval {int(chosen['eval'])})" in labels, f"named in the legend: {labels}"
    stars = [c for c in ax.collections if c.get_gid() == "chosen"]
    assert len(stars) == 1, "one star"
    np.testing.assert_array_equal(stars[0].get_offsets(), [[chosen["F_J1"], chosen["F_J2"]]],
                                  err_msg="at the chosen row's (J1, J2)")
    assert stars[0].get_zorder() > max(c.get_zorder() for c in ax.collections
                                       if c is not stars[0]), "on top of every point"
    assert (chosen["F_J1"], chosen["F_J2"]) in set(zip(front["F_J1"], front["F_J2"],
                                                       strict=True)), "test setup: on front"
    lo, hi = ax.get_xlim()
    assert lo < chosen["F_J1"] < hi, "inside the axes"
    texts = [t.get_text() for t in ax.texts]
    assert any(f"{chosen['F_J1']:.4g}" in t and f"{chosen['F_J2']:.4g}" in t for t in texts), (
        f"its J1 and J2 written next to it: {texts}")
    assert f"Pareto front ({len(front)})" in labels and any("failed" in s for s in labels)


def test_axes_cover_the_points_without_empty_decades(drawn):
    h, _, _, fig = drawn
    ax = fig.axes[0]
    ok = (h["F_J1"] < F_FAIL) & (h["F_J2"] < F_FAIL)
    for col, scale, lim in (("F_J1", ax.get_xscale(), ax.get_xlim()),
                            ("F_J2", ax.get_yscale(), ax.get_ylim())):
        v = h.loc[ok, col].to_numpy()
        assert scale == "log", f"{col} spans {v.max() / v.min():.0f}x: log axis"
        lo, hi = np.log10(lim)
        assert lo <= np.log10(v.min()) and hi >= np.log10(v.max()), f"{col}: every point shown"
        margin = max(np.log10(v.min()) - lo, hi - np.log10(v.max()))
        span = np.log10(v.max()) - np.log10(v.min())
        assert margin <= 0.05 * span + 1e-9, (
            f"{col}: at most 5 % of the span beyond the points (got {margin:.2f} decades)")


def test_linear_axes_when_the_values_span_less_than_two_decades():
    h = pd.DataFrame({"eval": range(5), "F_J1": [20.0, 22.0, 25.0, 30.0, 40.0],
                      "F_J2": [5.0, 4.0, 3.0, 2.5, 2.0], "feasible": [True] * 5})
    fig = pareto.pareto_figure(h, pareto_front(h), (25.0, 3.0))
    try:
        ax = fig.axes[0]
        assert ax.get_xscale() == ax.get_yscale() == "linear", "linear"
        x0, x1 = ax.get_xlim()
        assert x0 < 20.0 and x1 > 40.0 and x1 - x0 <= 1.1 * 20.0, "just covers 20 … 40"
        assert "chosen" in [t.get_text() for t in ax.get_legend().get_texts()], "a tuple too"
    finally:
        style.plt.close(fig)
