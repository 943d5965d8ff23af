"""Figures of a run and its replay from the files: coland plot, coland replay, compare --plot.

Two short runs (scenario1 and scenario2, 20 s each) are flown once per module; every test reads
their folders. The replay must give back the run's metrics.json exactly (dict equality).
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from matplotlib.figure import Figure
from PIL import Image

from coland.api import run_scenario
from coland.cli import files as cli_files
from coland.cli import main as cli
from coland.harness.scenario import scenario_from_dict
from coland.plots import compare as plots_compare
from coland.plots import flight as plots
from coland.plots import style as plots_style
from coland.records.telemetry_csv import read_telemetry, write_csv

COLAND = Path(sys.executable).parent / "coland"
DURATION_S = 20.0
FIGURES = ("states.png", "actuators.png", "trajectory.png")
DPI = 150


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """A 20 s run folder of each shipped scenario (scenario2 has the obstacle)."""
    root = tmp_path_factory.mktemp("runs")
    return {name: run_scenario(name, duration_s=DURATION_S, out=root / name).run_dir
            for name in ("scenario1", "scenario2")}


def _copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _invoke(*args: str):
    return CliRunner().invoke(cli.main, [str(a) for a in args])


def _one_error_line(res) -> str:
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"exactly one line on stderr: {lines}"
    assert lines[0].startswith("coland: error: "), f"coland's error prefix: {lines[0]!r}"
    return lines[0]


def _labels_have_units(fig: Figure) -> None:
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert "[" in label and label.endswith("]"), (
                f"axis label with a unit in brackets: {label!r} ({ax.get_title()!r})")


# --- figures ---------------------------------------------------------------------------------

def test_run_writes_three_pngs_of_paper_width(runs):
    for name, run in runs.items():
        for fname in FIGURES:
            path = run / "figures" / fname
            assert path.is_file(), f"{name}: figures/{fname} written by the run"
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{fname} is a PNG"
            with Image.open(path) as im:
                im.verify()
            with Image.open(path) as im:
                w, h = im.size
            assert w == round(plots_style.PAPER_WIDTH_IN * DPI), (
                f"{name}/{fname}: {plots_style.PAPER_WIDTH_IN} in at {DPI} dpi is "
                f"{round(plots_style.PAPER_WIDTH_IN * DPI)} px wide (got {w})")
            assert 300 <= h <= 1500, f"{name}/{fname}: sensible height (got {h} px)"
            assert path.stat().st_size > 20_000, f"{name}/{fname}: not an empty canvas"


@pytest.mark.parametrize(("make", "n_axes", "letters"), [
    (lambda df, sc: plots.states_figure(df), 8, "abcdefgh"),  # + h - h_cons, h - h_ref
    (lambda df, sc: plots.actuators_figure(df), 4, "abcd"),
    (lambda df, sc: plots.trajectory_figure(df, sc.obstacle), 3, "abc"),  # + touchdown vs t
    (lambda df, sc: plots_compare.compare_figure([("one", df), ("two", df)]), 2, "ab"),
], ids=["states", "actuators", "trajectory", "compare"])
def test_figure_axes_panel_letters_and_unit_labels(runs, make, n_axes, letters):
    run = runs["scenario2"]
    df = read_telemetry(run / "telemetry.csv")
    sc = scenario_from_dict(json.loads((run / "manifest.json").read_text())["scenario"],
                            resolved=True)
    fig = make(df, sc)
    try:
        assert len(fig.axes) == n_axes, f"{n_axes} panels (got {len(fig.axes)})"
        titles = [ax.get_title() for ax in fig.axes]
        assert [t[:3] for t in titles] == [f"({c})" for c in letters], (
            f"panels lettered (a), (b), ... in order: {titles}")
        _labels_have_units(fig)
        assert fig.get_figwidth() == plots_style.PAPER_WIDTH_IN, "paper width"
        assert len(fig.legends) == 1, "one figure legend"
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert {"A1", "A2", "A3"} <= set(legend), f"legend names every agent: {legend}"
    finally:
        plots_style.plt.close(fig)


def test_agent_colour_is_the_same_in_every_figure(runs):
    df = read_telemetry(runs["scenario1"] / "telemetry.csv")
    figs = [plots.states_figure(df), plots.actuators_figure(df), plots.trajectory_figure(df)]
    try:
        expected = plots.agent_colors(["A1", "A2", "A3"])
        for fig in figs:
            first_line = {}
            for line in fig.axes[0].get_lines():  # the agents' lines, in agent order
                first_line.setdefault(line.get_color(), line)
            colours = list(first_line)[:3]
            assert colours == list(expected.values()), (
                f"A1, A2, A3 drawn in {list(expected.values())} (got {colours})")
    finally:
        for fig in figs:
            plots_style.plt.close(fig)


def test_trajectory_draws_the_obstacle_and_its_margin(runs):
    run = runs["scenario2"]
    df = read_telemetry(run / "telemetry.csv")
    sc = scenario_from_dict(json.loads((run / "manifest.json").read_text())["scenario"],
                            resolved=True)
    ob = sc.obstacle
    fig = plots.trajectory_figure(df, ob)
    try:
        x_h = [ax for ax in fig.axes if ax.get_xlabel().endswith("x [km]")]
        assert len(x_h) == 2, "the whole run and the close-up are x-h panels"
        for ax in x_h:  # (c) is the touchdown against time
            rects = [(p.get_x(), p.get_width(), p.get_height()) for p in ax.patches]
            assert ((ob.x_m - ob.length_m / 2) / 1000, ob.length_m / 1000, ob.top_m) in [
                pytest.approx(r) for r in rects], f"obstacle [km, m] in {ax.get_title()!r}"
            assert any(r[2] == pytest.approx(ob.top_m + ob.clearance_margin_m) for r in rects), (
                f"clearance-margin outline top + margin in {ax.get_title()!r}")
    finally:
        plots_style.plt.close(fig)


def test_plot_command_redraws_into_out(runs, tmp_path):
    out = tmp_path / "figs"
    res = _invoke("plot", runs["scenario2"], "--out", out)
    assert res.exit_code == 0, f"plot exits 0: {res.output}"
    drawn = [*FIGURES, "consensus.png"]  # a coordinated run: its consensus error too
    assert res.stdout.splitlines() == [str(out / f) for f in drawn], "prints the four paths"
    assert all((out / f).stat().st_size > 20_000 for f in drawn), "four drawn PNGs"


# --- replay ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_replay_metrics_equal_metrics_json_exactly(runs, tmp_path, name):
    run = _copy_run(runs[name], tmp_path / name)
    res = _invoke("replay", run)
    assert res.exit_code == 0, f"replay of an untouched run exits 0: {res.output}"
    recorded = json.loads((run / "metrics.json").read_text())
    replayed = json.loads((run / "replay" / "metrics.json").read_text())
    assert replayed == recorded, "replayed metrics.json equals the run's, value for value"
    assert f"metrics: identical to {run / 'metrics.json'}" in res.stdout, "says so"
    assert "fleet: landed_all" in res.stdout, "prints the summary table"
    assert all((run / "replay" / "figures" / f).is_file() for f in FIGURES), "and the figures"


def test_replay_of_a_csv_path_with_out(runs, tmp_path):
    run = _copy_run(runs["scenario1"], tmp_path / "r")
    out = tmp_path / "elsewhere"
    res = _invoke("replay", run / "telemetry.csv", "--out", out)
    assert res.exit_code == 0, f"replay of the CSV exits 0: {res.output}"
    assert json.loads((out / "metrics.json").read_text()) == json.loads(
        (run / "metrics.json").read_text()), "metrics written into --out equal the run's"
    assert not (run / "replay").exists(), "nothing written into the run folder"


def test_replay_of_tampered_csv_lists_the_difference_and_exits_1(runs, tmp_path):
    run = _copy_run(runs["scenario1"], tmp_path / "tampered")
    csv = run / "telemetry.csv"
    df = read_telemetry(csv)
    # A1 starts 100 m above A2 on a lane 60 m away: bring it down to A2's height at tick 0,
    # so the minimum separation becomes the 60 m lane spacing.
    a1 = df.index[(df["agent"] == "A1") & (df["tick"] == 0)][0]
    a2 = df.index[(df["agent"] == "A2") & (df["tick"] == 0)][0]
    before = csv.read_text().splitlines()
    df.loc[a1, "h_m"] = df.loc[a2, "h_m"]
    write_csv(df, csv)
    after = csv.read_text().splitlines()
    changed = [i for i, (x, y) in enumerate(zip(before, after, strict=True)) if x != y]
    assert changed == [a1 + 1], "test setup: exactly one CSV line (one h_m value) changed"
    res = _invoke("replay", run)
    assert res.exit_code == 1, f"a replay that differs exits 1: {res.output}"
    diff = [ln.strip() for ln in res.stdout.splitlines() if ln.startswith("  ")]
    assert any(ln.startswith("fleet.min_separation_m: recorded ") for ln in diff), (
        f"the diff lists the changed minimum separation: {diff}")
    assert "difference(s) from" in res.stdout, "says that the metrics differ"
    replayed = json.loads((run / "replay" / "metrics.json").read_text())
    assert replayed["fleet"]["min_separation_m"] == pytest.approx(60.0, abs=0.1), (
        "replayed minimum separation is the lane spacing, 60 m")


def test_metrics_diff_is_type_strict_and_names_paths():
    a = {"fleet": {"landed_all": True, "events": [{"t": 1.0}]}, "x": 1.0}
    assert cli_files.metrics_diff(a, json.loads(json.dumps(a))) == [], "equal documents: no lines"
    b = {"fleet": {"landed_all": 1, "events": [{"t": 2.0}]}, "y": 0.0}
    assert cli_files.metrics_diff(a, b) == [
        "fleet.landed_all: recorded True, replayed 1",
        "fleet.events[0].t: recorded 1.0, replayed 2.0",
        "x: recorded 1.0, missing in the replay",
        "y: not recorded, replayed 0.0",
    ], "one line per differing leaf, by dotted path; True is not 1"


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["plot", "replay"])
def test_missing_folder_exits_2_one_line(tmp_path, command):
    res = _invoke(command, tmp_path / "nosuch")
    assert res.exit_code == 2, f"{command} of a missing folder exits 2: {res.output}"
    line = _one_error_line(res)
    assert "nosuch" in line and "no such" in line, f"names the path: {line!r}"
    assert res.stdout == "", "nothing on stdout"


def test_replay_csv_without_manifest_exits_2_one_line(runs, tmp_path):
    csv = tmp_path / "lone.csv"
    shutil.copy(runs["scenario1"] / "telemetry.csv", csv)
    res = _invoke("replay", csv)
    assert res.exit_code == 2, f"a CSV without manifest exits 2: {res.output}"
    line = _one_error_line(res)
    assert "lone.csv" in line and "manifest.json" in line, f"names CSV and manifest: {line!r}"
    assert not (tmp_path / "replay").exists(), "nothing written"


def test_plot_of_a_csv_or_folder_without_manifest_exits_2(runs, tmp_path):
    res = _invoke("plot", runs["scenario1"] / "telemetry.csv")
    assert res.exit_code == 2 and "expected a run folder" in _one_error_line(res), (
        "plot takes a run folder, not a CSV")
    run = _copy_run(runs["scenario1"], tmp_path / "nomanifest")
    (run / "manifest.json").unlink()
    res = _invoke("plot", run)
    assert res.exit_code == 2 and "manifest.json" in _one_error_line(res), "manifest required"


def test_entry_point_replay_bad_input_is_one_line_no_traceback(tmp_path):
    res = subprocess.run([str(COLAND), "replay", str(tmp_path / "nosuch.csv")],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 2, f"the installed command exits 2: {res.stderr}"
    assert "Traceback" not in res.stderr, "no traceback"
    assert len([ln for ln in res.stderr.splitlines() if ln.strip()]) == 1, "one line"


# --- compare --plot --------------------------------------------------------------------------

def test_compare_plot_writes_the_overlay(runs, tmp_path):
    out = tmp_path / "cmp.png"
    res = _invoke("compare", runs["scenario1"], runs["scenario2"], "--plot", out)
    assert res.exit_code == 0, f"compare --plot exits 0: {res.output}"
    assert res.stdout.splitlines()[-1] == f"wrote {out}", "reports the file"
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] == round(plots_style.PAPER_WIDTH_IN * DPI), (
            "a paper-width PNG")


def test_compare_plot_rejects_a_non_png_name(runs, tmp_path):
    res = _invoke("compare", runs["scenario1"], "--plot", tmp_path / "cmp.pdf")
    assert res.exit_code == 2 and ".png" in _one_error_line(res), "asks for a .png name"
    assert res.stdout == "", "no table printed before the error"
