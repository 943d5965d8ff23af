"""The ``coland`` command: help, bad input (exit 2, one line, no folder), good runs, trim."""

import json
import re
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

import pytest
from click.testing import CliRunner

import coland.api as run_mod
from coland.api import run_scenario
from coland.cli import main as cli
from coland.harness.scenario import load_scenario, read_source
from coland.records.rundir import partial_path

COLAND = Path(sys.executable).parent / "coland"

SHORT_S = "5"  # 600 ticks at 120 Hz, a multiple of the log divisor: the last row is logged once
STAMP_RE = re.compile(r"^\d{8}T\d{6}Z-scenario1$")


def _coland(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(COLAND), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, check=False)


def _shipped_text(name: str = "scenario1") -> str:
    return read_source(name)[0]


def _bad_file(tmp_path: Path, old: str, new: str) -> str:
    """scenario1 with ``old`` replaced by ``new`` (once, and it must be there), as a file."""
    text = _shipped_text()
    assert text.count(old) == 1, f"test setup: {old!r} occurs once in scenario1"
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    return str(path)


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip()]


@pytest.mark.parametrize(("args", "mentions"), [
    ((), ["run", "trim", "--version"]),
    (("run",), ["SCENARIO", "--out", "--controller", "--duration", "--rate"]),
    (("trim",), ["--altitude", "--speed", "--gamma", "--aircraft"]),
], ids=["main", "run", "trim"])
def test_help_exits_0_and_lists_options(tmp_path: Path, args, mentions):
    res = _coland(*args, "--help", cwd=tmp_path)
    assert res.returncode == 0, f"coland {' '.join(args)} --help exits 0: {res.stderr}"
    for word in mentions:
        assert word in res.stdout, f"help of coland {' '.join(args)} mentions {word}"


# extra CLI args (a function of tmp_path) and what the one error line must name
BAD_INPUT = [
    pytest.param(lambda t: [_bad_file(t, "seed = 0\n", 'seed = 0\ncolour = "red"\n')],
                 ["bad.toml", "colour", "unknown key"], id="unknown-key"),
    pytest.param(lambda t: [_bad_file(t, "altitude_m = 460.0", 'altitude_m = "460"')],
                 ["bad.toml", "agents[1].altitude_m", "expected a number"], id="wrong-type"),
    pytest.param(lambda t: [_bad_file(t, "altitude_m = 460.0", "altitude_m = -460.0")],
                 ["bad.toml", "agents[1].altitude_m", "must be > 0"], id="negative-altitude"),
    pytest.param(lambda t: [_bad_file(t, "altitude_m = 460.0", "altitude_m = nan")],
                 ["bad.toml", "agents[1].altitude_m", "finite"], id="nan-value"),
    pytest.param(lambda t: [str(t / "nosuch.toml")], ["nosuch.toml", "no such"],
                 id="missing-file"),
    pytest.param(lambda t: ["scenario1", "--duration", "nan"], ["--duration", "finite"],
                 id="duration-nan"),
    pytest.param(lambda t: ["scenario1", "--duration", "-5"],
                 ["scenario1", "duration_s", "must be > 0"], id="duration-negative"),
    pytest.param(lambda t: ["scenario1", "--rate", "7"],
                 ["scenario1", "rate_hz", "not a multiple of the controllers' rate 40 Hz"],
                 id="rate-not-dividing"),
    pytest.param(lambda t: ["scenario1", "--rate", "60"],
                 ["scenario1", "rate_hz", "choose a multiple of 40 Hz"],
                 id="rate-below-the-controllers"),
    pytest.param(lambda t: ["scenario1", "--controller", "nosuch"],
                 ["scenario1", "controller.longitudinal", "nosuch"], id="controller-unknown"),
]


@pytest.mark.parametrize(("make_args", "mentions"), BAD_INPUT)
def test_bad_input_exits_2_with_one_line_and_no_folder(tmp_path: Path, make_args, mentions):
    out = tmp_path / "out"
    res = _coland("run", *make_args(tmp_path), "--out", str(out), cwd=tmp_path)
    assert res.returncode == 2, f"bad input exits 2 (got {res.returncode}): {res.stderr}"
    assert "Traceback" not in res.stderr, "no traceback"
    lines = _error_lines(res.stderr)
    assert len(lines) == 1, f"exactly one error line on stderr: {lines}"
    for word in mentions:
        assert word in lines[0], f"error line names {word!r}: {lines[0]!r}"
    assert "run folder:" not in res.stdout, "no run reported"
    assert not out.exists() and not partial_path(out).exists(), "no run folder, no .partial"
    runs = tmp_path / "runs"
    assert not runs.exists() or not any(runs.iterdir()), "no default run folder either"


def test_out_pointing_at_existing_folder_exits_2_and_keeps_it(tmp_path: Path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("earlier run")
    res = _coland("run", "scenario1", "--duration", "0.5", "--out", str(out), cwd=tmp_path)
    assert res.returncode == 2, f"existing --out exits 2: {res.stderr}"
    assert "Traceback" not in res.stderr, "no traceback"
    lines = _error_lines(res.stderr)
    assert len(lines) == 1 and str(out) in lines[0] and "already exists" in lines[0], (
        f"one line naming the folder: {lines}")
    assert [p.name for p in out.iterdir()] == ["keep.txt"], "existing folder left untouched"
    assert (out / "keep.txt").read_text() == "earlier run", "its file is not overwritten"
    assert not partial_path(out).exists(), "no .partial sibling left"
    assert not (tmp_path / "runs").exists(), "no default run folder"


def test_bad_input_in_process_exit_code_and_single_line():
    res = CliRunner().invoke(cli.main, ["run", "scenario1", "--controller", "nosuch"])
    assert res.exit_code == 2, f"exit 2 in process: {res.output}"
    assert res.stderr.strip().splitlines() == [
        "coland: error: scenario 'scenario1': controller.longitudinal: must be one of pid, "
        "fuzzy or 'package.module:ClassName' (got 'nosuch')"], (
            "one line: program, field, expected, found")
    assert res.stdout == "", "nothing on stdout"


def test_good_run_writes_complete_folder_and_summary(tmp_path: Path):
    out = tmp_path / "r1"
    res = _coland("run", "scenario1", "--duration", SHORT_S, "--out", str(out), cwd=tmp_path)
    assert res.returncode == 0, f"good run exits 0: {res.stderr}"
    lines = res.stdout.splitlines()
    assert lines[0] == f"run folder: {out}", "first line names the run folder"
    rows = {ln.split()[0]: ln.split() for ln in lines[2:] if ln.split()[0] in ("A1", "A2", "A3")}
    assert sorted(rows) == ["A1", "A2", "A3"], "summary has a row per agent"
    assert all(r[1] == "time_limit" for r in rows.values()), "a 5 s run ends at the time limit"
    fleet = [ln for ln in lines if ln.startswith("fleet: ")]
    assert fleet and fleet[0].startswith("fleet: landed_all no"), "fleet line, nobody landed"
    assert any(ln.startswith("headline: ") and "Table 2" in ln for ln in lines), "the headline"
    assert lines[-1].startswith("verdict: FAILED — A1: did not land (time_limit)"), (
        "the verdict, last: a 5 s flight lands nobody")
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    assert files == ["figures", "figures/actuators.png", "figures/consensus.png",
                     "figures/states.png", "figures/trajectory.png", "manifest.json",
                     "metrics.json", "telemetry.csv"], "telemetry, manifest, metrics and figures"
    assert not partial_path(out).exists(), "no .partial sibling"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["scenario"]["duration_s"] == float(SHORT_S), "manifest has the override"
    assert sorted(manifest["termination"]) == ["A1", "A2", "A3"], "termination keyed by id"
    metrics = json.loads((out / "metrics.json").read_text())
    assert sorted(metrics["agents"]) == ["A1", "A2", "A3"], "metrics keyed by agent id"
    csv = (out / "telemetry.csv").read_text().splitlines()
    assert csv[0].startswith("tick,time_s,agent"), "telemetry columns start tick,time_s,agent"
    last_ticks = [ln.split(",")[0] for ln in csv[-3:]]
    assert last_ticks == ["600"] * 3, "one last row per agent, at tick 600 (5 s at 120 Hz)"
    assert len(csv) == 1 + 3 * (600 // 6 + 1), "one row per agent every 6 ticks, 0..600"


def test_default_run_folder_is_utc_stamp_and_scenario_name(tmp_path: Path):
    before = datetime.now(UTC).replace(microsecond=0)
    res = _coland("run", "scenario1", "--duration", SHORT_S, "--no-figures", cwd=tmp_path)
    after = datetime.now(UTC)
    assert res.returncode == 0, f"good run exits 0: {res.stderr}"
    made = list((tmp_path / "runs").iterdir())
    assert len(made) == 1, f"exactly one folder under runs/: {made}"
    name = made[0].name
    assert STAMP_RE.match(name), f"name is <UTC stamp>-scenario1: {name}"
    stamp = datetime.strptime(name[:16], "%Y%m%dT%H%M%SZ").replace(tzinfo=UTC)
    assert before <= stamp <= after, f"stamp {stamp} is the UTC time of the run"
    assert res.stdout.splitlines()[0] == f"run folder: {Path('runs') / name}", "folder printed"
    assert (made[0] / "metrics.json").is_file(), "default folder holds the run"


def test_path_like_scenario_name_is_bad_input(tmp_path: Path):
    path = _bad_file(tmp_path, 'name = "scenario1"', 'name = "a/b"')
    res = _coland("run", path, "--duration", "0.5", cwd=tmp_path)
    assert "Traceback" not in res.stderr, "no traceback"
    assert res.returncode == 2, "a name that is not a folder name is bad input"


def _trim_rows(stdout: str) -> dict[float, list[float]]:
    rows = {}
    for line in stdout.splitlines():
        parts = line.split()
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            continue  # title and header lines
        rows[nums[0]] = nums[1:]
    return rows


def test_trim_table_alpha_at_510_m(tmp_path: Path):
    res = _coland("trim", cwd=tmp_path)
    assert res.returncode == 0, f"trim exits 0: {res.stderr}"
    assert "alpha [deg]" in res.stdout, "table has an alpha column"
    rows = _trim_rows(res.stdout)
    assert sorted(rows) == [460.0, 510.0, 560.0], "default altitudes are Table 4's"
    alpha = rows[510.0][0]
    assert abs(alpha - 8.2) <= 0.3, f"trim alpha at 510 m within 8.2 +- 0.3 deg (got {alpha})"
    theta = rows[510.0][1]
    assert abs((theta - alpha) - (-3.0)) <= 1e-3, "theta - alpha is the requested gamma -3 deg"


def test_trim_negative_altitude_exits_2(tmp_path: Path):
    res = _coland("trim", "--altitude", "-5", cwd=tmp_path)
    assert res.returncode == 2, f"negative altitude exits 2: {res.stderr}"
    assert "Traceback" not in res.stderr, "no traceback"
    lines = _error_lines(res.stderr)
    assert len(lines) == 1 and "--altitude" in lines[0], f"one line naming --altitude: {lines}"
    assert res.stdout == "", "no table printed"


@pytest.mark.parametrize("use_out", [True, False], ids=["out", "default-folder"])
def test_interrupted_run_leaves_no_complete_looking_folder(tmp_path: Path, monkeypatch,
                                                           use_out):
    seen = {}

    def interrupted_write_csv(df, path):
        path.write_text("tick,time_s,agent\n")  # half a file in the folder being written
        seen["folder"] = path.parent
        raise KeyboardInterrupt

    monkeypatch.setattr(run_mod, "write_csv", interrupted_write_csv)
    sc = load_scenario("scenario1").replace(duration_s=0.5)
    out = tmp_path / "r1" if use_out else None
    root = tmp_path / "runs"
    with pytest.raises(KeyboardInterrupt):
        run_scenario(sc, out=out, runs_root=root)
    assert seen["folder"].name.endswith(".partial"), "the interrupt hit while writing .partial"
    assert not seen["folder"].exists(), "the .partial folder is removed"
    everything = [p.relative_to(tmp_path) for p in tmp_path.rglob("*")]
    assert all("r1" not in p.name and "scenario1" not in p.name for p in everything), (
        f"nothing named like the final folder exists: {everything}")


def test_ctrl_c_exits_130(monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_mod, "run_scenario", interrupted)
    monkeypatch.setattr(sys, "argv", ["coland", "run", "scenario1"])
    with pytest.raises(SystemExit) as info:
        cli.entry()
    assert info.value.code == 130, "Ctrl-C exits 130"
    assert "coland: interrupted" in capsys.readouterr().err, "and says so"


def test_trim_takes_several_altitudes_after_one_option(tmp_path: Path):
    res = _coland("trim", "--altitude", "460", "510", "560", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    heights = [ln.split()[0] for ln in res.stdout.splitlines()[2:]]
    assert heights == ["460.0", "510.0", "560.0"], "one row per altitude, in order"
