"""A campaign over a grid of two swept fields (``--sweep`` twice): the cells, their paired
samples, runs.csv, summary.json, the printed table, resume, and bad input in one line."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from campaign_support import cli, write_scenario

from coland.api import resolve
from coland.campaign import runner
from coland.campaign.stats import summarize
from coland.campaign.store import Settings
from coland.campaign.sweep import grid_cells, parse_grid
from coland.harness.scenario import ScenarioError
from coland.parallel import InProcessExecutor

RUNS = 2
K = "coordination.k_consensus_ps"
H = "agents.A1.altitude_m"
GRID = [f"{K}=0.02,0.05", f"{H}=40,45"]
CELLS = [(0.02, 40.0), (0.02, 45.0), (0.05, 40.0), (0.05, 45.0)]


def _rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "runs.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """A 2 x 2 grid of the small scenario, 2 samples per cell (8 runs, ~3 s), in process."""
    root = tmp_path_factory.mktemp("grid")
    sc, source = resolve(write_scenario(root))
    settings = runner.plan(sc, source, runs=RUNS, telemetry="none", sweep=GRID)
    return runner.start(settings, root / "g", InProcessExecutor())


def test_cells_are_the_product_first_name_outer(grid):
    rows = _rows(grid.folder)
    assert len(rows) == RUNS * len(CELLS), "every cell flies --runs samples"
    got = [(float(r[f"sweep.{K}"]), float(r[f"sweep.{H}"])) for r in rows]
    assert got == [c for c in CELLS for _ in range(RUNS)], "run r in cell r // runs"
    header = list(rows[0])
    assert header[5:7] == [f"sweep.{K}", f"sweep.{H}"], "a column per name after success"
    seeds = [r["seed"] for r in rows]
    assert all(seeds[c * RUNS:(c + 1) * RUNS] == seeds[:RUNS] for c in range(len(CELLS))), (
        "paired: sample i has the same seed in every cell")
    offs = [r["sample.agents.A1.altitude_m"] for r in rows]
    assert all(offs[c * RUNS:(c + 1) * RUNS] == offs[:RUNS] for c in range(len(CELLS))), (
        "and the same dispersion offsets")


def test_each_cell_flies_its_values(grid):
    """The swept values reach the flight: A1 starts 5 m higher in the 45 m cells, so with the
    same offsets it touches down later (a 3 degree glide at 46 m/s sinks 2.4 m/s: ~2 s later),
    and the consensus gain changes the followers' flights."""
    rows = _rows(grid.folder)
    td = [float(r["A1.touchdown_time_s"]) for r in rows]
    for outer in (0, 2):
        for i in range(RUNS):
            lo, hi = td[outer * RUNS + i], td[(outer + 1) * RUNS + i]
            assert 0.5 < hi - lo < 6.0, f"A1 from 45 m lands {hi - lo:.2f} s after 40 m"
    a2 = [r["A2.touchdown_time_s"] for r in rows]
    assert a2[:RUNS] != a2[2 * RUNS:3 * RUNS], "k_consensus changes A2's flight"


def test_summary_has_every_cell_with_its_own_statistics(grid):
    summary = json.loads((grid.folder / "summary.json").read_text())
    sw = summary["sweep"]
    assert sw["names"] == [K, H] and sw["values"] == [[0.02, 0.05], [40.0, 45.0]]
    assert [tuple(c["values"][n] for n in (K, H)) for c in sw["cells"]] == CELLS
    rows = json.loads(json.dumps(grid.rows))
    for c, cell in enumerate(sw["cells"]):
        own = summarize(rows[c * RUNS:(c + 1) * RUNS], ["A1", "A2"])
        assert {k: v for k, v in cell.items() if k != "values"} == own, (
            "a cell's summary is the summary of its runs alone")
        s = cell["success"]
        assert s["n"] == RUNS and s["method"].startswith("Clopper-Pearson")
        assert s["ci95_low"] <= s["rate"] <= s["ci95_high"]
    assert summary["runs"] == RUNS * len(CELLS), "and the summary over all runs first"
    doc = json.loads((grid.folder / "campaign.json").read_text())
    assert doc["sweep"] == [{"name": K, "values": [0.02, 0.05]},
                            {"name": H, "values": [40.0, 45.0]}]
    assert doc["total_runs"] == RUNS * len(CELLS)
    back = Settings.from_json(doc, "campaign.json")
    assert back.grid == ((K, (0.02, 0.05)), (H, (40.0, 45.0))) and back.sweep is None


def test_printed_table_has_a_row_per_cell(grid):
    from coland.campaign.report import format_summary

    text = format_summary(grid.summary)
    lines = text.splitlines()
    at = lines.index(f"by {K} x {H}:")
    body = lines[at + 2:at + 2 + len(CELLS)]
    assert len(body) == len(CELLS)
    for line, (k, h), cell in zip(body, CELLS, grid.summary["sweep"]["cells"], strict=True):
        f = line.split()
        assert (float(f[0]), float(f[1])) == (k, h), line
        s = cell["success"]
        assert f[2] == f"{s['k']}/{s['n']}" and f[3] == f"{100 * s['rate']:.1f}", line


class _StopAfter(InProcessExecutor):
    """Interrupts the campaign (as Ctrl-C would) after ``n`` results."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    def imap_unordered(self, fn, items, died):
        for k, out in enumerate(super().imap_unordered(fn, items, died)):
            if k == self.n:
                raise KeyboardInterrupt
            yield out


def test_resume_of_an_interrupted_grid_gives_the_same_files(grid, tmp_path, capsys):
    sc, source = resolve(write_scenario(tmp_path))
    settings = runner.plan(sc, source, runs=RUNS, telemetry="none", sweep=GRID)
    out = tmp_path / "g"
    with pytest.raises(runner.CampaignInterrupted) as info:
        runner.start(settings, out, _StopAfter(3))
    assert info.value.done == 3 and out.with_name("g.partial").is_dir()
    code, _, err = cli(["campaign", "--resume", out, "--sweep", f"{K}=0.1,0.2"], capsys)
    assert code == 2 and err.count("\n") == 1 and "--sweep: cannot be given with --resume" in err
    res = runner.resume(out, InProcessExecutor())
    assert res.flown == RUNS * len(CELLS) - 3
    for name in ("runs.csv", "summary.json"):
        assert (out / name).read_bytes() == (grid.folder / name).read_bytes(), name
    a, b = (json.loads((d / "campaign.json").read_text()) for d in (out, grid.folder))
    assert a["sweep"] == b["sweep"], "the grid is kept in campaign.json"


def test_cli_grid_prints_the_cells_and_draws_the_heat_maps(tmp_path, capsys):
    path = write_scenario(tmp_path, duration=20.0)
    code, out, err = cli(["campaign", path, "--runs", 1, "--workers", 1, "--out", tmp_path / "c",
                          "--sweep", f"{K}=0.02,0.05", "--sweep", f"{H}=40,45,50"], capsys)
    assert code == 0, err
    assert f"by {K} x {H}:" in out
    assert (tmp_path / "c" / "figures" / "sweep.png").stat().st_size > 20_000
    assert len(_rows(tmp_path / "c")) == 6


@pytest.mark.parametrize("sweeps, message", [
    ([f"{K}=0.02,0.05", f"{H}=40,45", "atmosphere.wind.speed_mps=0,5"],
     "--sweep: at most 2 names, got 3"),
    ([f"{K}=0.02,0.05", f"{K}=0.1,0.2"], f"--sweep {K}: given twice"),
    (["agents.altitude_m=40,45", f"{H}=30,35"],
     f"--sweep {H}: sets the same field as --sweep agents.altitude_m"),
    ([f"{K}=0.02,0.05", f"{H}=40,x"], "'x' is not a value"),
    ([f"{K}=0.02,0.05", f"{H}=40,nan"], "not a finite number"),
    ([f"{K}=0.02,0.05", f"{H}=40,40"], "a value is repeated"),
    ([f"{K}=0.02,-1"], K),
])
def test_bad_grids_are_one_line(tmp_path, capsys, sweeps, message):
    path = write_scenario(tmp_path)
    args = [a for s in sweeps for a in ("--sweep", s)]
    code, out, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "c", *args], capsys)
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and message in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "c").exists() and not (tmp_path / "c.partial").exists()


def test_a_cell_is_validated_as_a_scenario(tmp_path):
    """Each value is valid alone, the pair is not: 40 Hz broadcasts fit a 120 Hz simulation's
    40 Hz controller but not a 90 Hz simulation's 30 Hz one; the line names both values."""
    sc, _ = resolve(write_scenario(tmp_path))
    assert grid_cells(parse_grid(GRID, sc)) == CELLS
    links, _ = resolve("scenario1-links")
    with pytest.raises(ScenarioError) as info:
        parse_grid(["rate_hz=120,90", "coordination.links.rate_hz=10,40"], links)
    assert str(info.value).startswith(
        "--sweep rate_hz=90 --sweep coordination.links.rate_hz=40.0: coordination.links."
        "rate_hz: 40 Hz does not divide the controller rate 30 Hz"), info.value


def test_one_sweep_keeps_its_files(tmp_path):
    """One --sweep: the settings and columns of a 1-D sweep, as before the grid."""
    sc, source = resolve(write_scenario(tmp_path))
    settings = runner.plan(sc, source, runs=2, sweep=f"{K}=0.02,0.05")
    assert settings.grid is None and settings.sweep == (K, (0.02, 0.05))
    assert settings.to_json()["sweep"] == {"name": K, "values": [0.02, 0.05]}
    assert runner.plan(sc, source, runs=2, sweep=[f"{K}=0.02,0.05"]) == settings
