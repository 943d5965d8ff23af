"""The fixed layout (no layout engine) keeps every text inside the figure and off the other
panels, and a PNG is drawn once; the run figures are written the same in a forked process.

Each figure is drawn once here (``draw_without_rendering``) and its text extents measured: the
panels' decorations (tick labels, axis labels, titles), the legend and the figure title must
lie inside the canvas and must not overlap one another.
"""

from __future__ import annotations

import itertools
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox
from pareto_support import pareto_front

from coland.controllers.fuzzy import spec
from coland.plots import compare, fuzzy, pareto, runfigs, style
from coland.plots import flight as plots

TOL_PX = 1.0


def _synthetic_history(n: int = 400, seed: int = 3) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 1.0, n)
    j1 = (10.0 + 40.0 * u**1.5) * np.exp(np.abs(rng.normal(0.0, 0.3, n)))
    j2 = 10.0 ** (2.3 - 5.3 * u**1.2) * np.exp(np.abs(rng.normal(0.0, 1.0, n)))
    return pd.DataFrame({"eval": np.arange(n), "generation": np.arange(n) // 40, "F_J1": j1,
                         "F_J2": j2, "feasible": rng.uniform(0.0, 1.0, n) > 0.3})


def _make(kind: str, flights) -> Figure:
    f1, f2 = flights["scenario1"], flights["scenario2"]
    if kind == "states":
        return plots.states_figure(f2.telemetry, title=f2.scenario.description)
    if kind == "actuators":
        return plots.actuators_figure(f2.telemetry, title=f2.scenario.description)
    if kind == "trajectory":
        return plots.trajectory_figure(f2.telemetry, f2.scenario.obstacle,
                                       title=f2.scenario.description)
    if kind == "compare":
        return compare.compare_figure([("one", f1.telemetry), ("two", f2.telemetry)],
                                      title="two runs")
    if kind == "membership":
        return fuzzy.membership_figure(spec.sample(spec.TVC, spec.DEFAULT[None, :5]))
    if kind == "surface":
        return fuzzy.surface_figure(spec.ELEVATOR, spec.DEFAULT[5:], n=21)
    h = _synthetic_history()
    return pareto.pareto_figure(h, pareto_front(h), chosen=pareto_front(h).iloc[3])


KINDS = ("states", "actuators", "trajectory", "compare", "membership", "surface", "pareto")


@pytest.mark.parametrize("kind", KINDS)
def test_texts_inside_the_figure_and_off_other_panels(shipped_flights, kind):
    fig = _make(kind, shipped_flights)
    try:
        assert fig.get_layout_engine() is None, "a fixed layout: no layout engine"
        assert fig.get_figwidth() <= style.PAPER_WIDTH_IN, "at most a paper page wide"
        fig.draw_without_rendering()
        r = fig.canvas.get_renderer()
        canvas = Bbox.from_bounds(0, 0, fig.bbox.width, fig.bbox.height).padded(TOL_PX)
        boxes = {f"panel {ax.get_title() or ax.get_ylabel()!r}":
                 ax.get_tightbbox(r, bbox_extra_artists=[]) for ax in fig.axes}
        for k, leg in enumerate(fig.legends):
            boxes[f"figure legend {k}"] = leg.get_window_extent(r)
        for ax in fig.axes:
            if ax.get_legend() is not None:
                boxes[f"legend of {ax.get_title()!r}"] = ax.get_legend().get_window_extent(r)
        if fig.get_suptitle():
            boxes["figure title"] = fig._suptitle.get_window_extent(r)
        for name, box in boxes.items():
            assert canvas.contains(box.x0, box.y0) and canvas.contains(box.x1, box.y1), (
                f"{kind}: {name} inside the figure ({box.bounds} in {canvas.bounds})")
        for (a, ba), (b, bb) in itertools.combinations(boxes.items(), 2):
            if "legend of" in a and b.startswith("panel") or "legend of" in b and \
                    a.startswith("panel"):
                continue  # an axes legend is its panel's
            inter = Bbox.intersection(ba.padded(-TOL_PX), bb.padded(-TOL_PX))
            assert inter is None, f"{kind}: {a} and {b} overlap ({ba.bounds}, {bb.bounds})"
    finally:
        style.plt.close(fig)


@pytest.mark.parametrize("kind", ["states", "membership", "pareto"])
def test_a_png_is_drawn_once(shipped_flights, kind, tmp_path, monkeypatch):
    fig = _make(kind, shipped_flights)
    calls = []
    real = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: calls.append(1) or
                        real(self, renderer))
    style.save_figure(fig, tmp_path / "f.png")
    assert calls == [1], f"savefig drew {kind} {len(calls)} time(s)"


def test_membership_labels_do_not_overlap_and_colours_do_not_repeat():
    s = spec.sample(spec.TVC, spec.DEFAULT[None, :5])
    fig = fuzzy.membership_figure(s)
    try:
        fig.draw_without_rendering()
        r = fig.canvas.get_renderer()
        for ax in fig.axes:
            boxes = [t.get_window_extent(r) for t in ax.texts]
            panel = ax.get_window_extent(r).padded(TOL_PX)
            for t, b in zip(ax.texts, boxes, strict=True):
                assert panel.contains(b.x0, b.y0) and panel.contains(b.x1, b.y1), (
                    f"{t.get_text()} inside its panel")
            for (ta, ba), (tb, bb) in itertools.combinations(zip(ax.texts, boxes,
                                                                 strict=True), 2):
                assert Bbox.intersection(ba, bb) is None, (
                    f"{ax.get_title()}: labels {ta.get_text()} and {tb.get_text()} overlap")
            colours = [tuple(ln.get_color()) for ln in ax.get_lines()]
            assert len(set(colours)) == len(colours), "one colour per set, none repeated"
            assert [tuple(t.get_color()) for t in ax.texts] == colours, "label = curve colour"
    finally:
        style.plt.close(fig)


# --- write_run_figures: the forked worker ---------------------------------------------------

def test_forked_and_serial_figures_are_the_same_files(shipped_flights, tmp_path):
    f = shipped_flights["scenario2"]
    a, b = tmp_path / "fork", tmp_path / "serial"
    a.mkdir()
    b.mkdir()
    pa = runfigs.write_run_figures(f.telemetry, f.scenario.obstacle, "t", a, parallel=True)
    pb = runfigs.write_run_figures(f.telemetry, f.scenario.obstacle, "t", b, parallel=False)
    assert [p.name for p in pa] == [p.name for p in pb] == list(runfigs.FIGURES), "3 files"
    for x, y in zip(pa, pb, strict=True):
        assert x.read_bytes() == y.read_bytes(), f"{x.name}: identical bytes from the child"


@pytest.mark.parametrize("parallel", [True, False])
def test_an_error_drawing_a_figure_is_raised_here(shipped_flights, tmp_path, parallel):
    f = shipped_flights["scenario1"]
    (tmp_path / "states.png").mkdir()  # cannot be written as a file
    with pytest.raises(IsADirectoryError, match="states.png"):
        runfigs.write_run_figures(f.telemetry, None, "t", tmp_path, parallel=parallel)
    if parallel:
        assert (tmp_path / "actuators.png").is_file(), "this process drew the other two"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
def test_no_fork_inside_a_worker_process_or_beside_threads(monkeypatch):
    import multiprocessing
    import threading

    monkeypatch.setattr(runfigs, "_cores", lambda: 2)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert runfigs.parallel_default() is True, "test setup: two cores, one thread: forks"
    monkeypatch.setattr(multiprocessing, "parent_process", lambda: object())
    assert runfigs.parallel_default() is False, "a pool's worker draws its figures itself"
    monkeypatch.undo()
    monkeypatch.setattr(runfigs, "_cores", lambda: 2)
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert runfigs.parallel_default() is False, "no fork while another thread runs"
