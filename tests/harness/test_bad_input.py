"""Bad input is one line on stderr naming the file and the field, exit 2, no traceback, nothing
half-written (README, "One line, exit 2"): untrimmable starts, unwritable or taken --out
folders, an interrupted run's leftover, truncated or corrupt run files, binary .fis files,
NaN options, and --out into folders that do not exist yet (which works).

Most cases run in process (click's CliRunner on ``coland.cli.main.main``); those about what
reaches the terminal (JSBSim's console, tracebacks) run the installed ``coland`` executable.
"""

from __future__ import annotations

import errno
import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import jsbsim
import pytest
from click.testing import CliRunner

import coland.api as api_mod
from coland.api import run_scenario
from coland.cli import main as cli
from coland.harness.scenario import read_source
from coland.harness.trim import TrimError, trim_point
from coland.records.rundir import RunDir, partial_path
from coland.records.telemetry_csv import TelemetryError, read_telemetry

COLAND = Path(sys.executable).parent / "coland"


def _coland(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(COLAND), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120, check=False)


def _invoke(*args: object):
    return CliRunner().invoke(cli.main, [str(a) for a in args])


def _entry(capsys, *args: object) -> tuple[int, str, str]:
    """``coland ARGS`` through the console-script entry in process: (exit code, out, err).
    Usage errors (click's BadParameter) are formatted there, not by the command."""
    with pytest.raises(SystemExit) as info:
        cli.entry([str(a) for a in args])
    captured = capsys.readouterr()
    return info.value.code, captured.out, captured.err


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _one_line(stderr: str) -> str:
    assert "Traceback" not in stderr, f"no traceback: {stderr}"
    lines = _lines(stderr)
    assert len(lines) == 1, f"exactly one line on stderr: {lines}"
    assert lines[0].startswith("coland: error: "), f"coland's error line: {lines[0]!r}"
    return lines[0]


def _bad_input(res, *mentions: str) -> str:
    """Check a CliRunner result is bad input (exit 2, one line) naming ``mentions``."""
    assert res.exception is None or isinstance(res.exception, SystemExit), (
        f"no uncaught exception: {res.exception!r}")
    assert res.exit_code == 2, f"exit 2 (got {res.exit_code}): {res.output}"
    line = _one_line(res.stderr)
    for word in mentions:
        assert word in line, f"the error line names {word!r}: {line!r}"
    return line


def _scenario_file(tmp_path: Path, old: str, new: str) -> Path:
    text = read_source("scenario1")[0]
    assert text.count(old) == 1, f"test setup: {old!r} occurs once in scenario1"
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def _leftovers(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.name.endswith(".partial"))


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    """A 2 s run of scenario1 (telemetry.csv, manifest.json, metrics.json, no figures)."""
    out = tmp_path_factory.mktemp("good") / "run"
    run_scenario("scenario1", out=out, duration_s=2.0, figures=False)
    return out


def _copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


# --- untrimmable starts ----------------------------------------------------------------------

UNTRIMMABLE = [
    pytest.param("altitude_m = 560.0", "altitude_m = 0.1", "agents[0].altitude_m",
                 id="altitude-0.1"),
    pytest.param('id = "A1"\n', 'id = "A1"\nspeed_mps = 5.0\n', "agents[0].speed_mps",
                 id="speed-5"),
    pytest.param('id = "A2"\n', 'id = "A2"\ntheta_deg = -40.0\n', "agents[1].theta_deg",
                 id="gamma-steep"),
]


@pytest.mark.parametrize(("old", "new", "field"), UNTRIMMABLE)
def test_untrimmable_start_is_one_quiet_line_naming_file_and_field(tmp_path, old, new, field):
    path = _scenario_file(tmp_path, old, new)
    out = tmp_path / "out"
    res = _coland("run", path, "--duration", "1", "--no-figures", "--out", out, cwd=tmp_path)
    assert res.returncode == 2, f"exit 2 (got {res.returncode}): {res.stderr}"
    line = _one_line(res.stderr)
    assert str(path) in line and field in line, f"names the file and {field}: {line!r}"
    assert "trim" in line, f"says that the trim failed: {line!r}"
    assert res.stdout == "", f"nothing on stdout (no JSBSim console output): {res.stdout!r}"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"], "no run folder"


def test_trim_failure_prints_nothing_and_keeps_jsbsims_words(capfd):
    before = jsbsim.get_logger()
    with pytest.raises(TrimError) as err:
        trim_point("aerosonde_tvc", 460.0, 5.0, -3.0)
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == "", (
        f"JSBSim's trimmer writes nothing to fd 1/2: {captured}")
    assert "wdot doesn't appear to be trimmable" in str(err.value), (
        f"what JSBSim said is in the error instead: {err.value}")
    assert err.value.speed_mps == 5.0 and err.value.altitude_m == 460.0, "condition kept"
    assert jsbsim.get_logger() is before, "JSBSim's logger is restored after the trim"


def test_trim_error_names_the_field_alone_or_all_and_the_schedule_height():
    from types import SimpleNamespace as Agent

    from coland.harness.trim import explain_trim_error

    fleet = [Agent(altitude_m=560.0, speed_mps=46.0, gamma_deg=-3.0),
             Agent(altitude_m=0.1, speed_mps=5.0, gamma_deg=-3.0)]
    with pytest.raises(TrimError) as err:
        trim_point("aerosonde_tvc", 0.1, 5.0, -3.0)
    msg = explain_trim_error(err.value, fleet)
    assert msg.startswith("agents[1].altitude_m, speed_mps: "), (
        f"neither value alone at the paper's makes it trim: both are named: {msg!r}")
    climber = [Agent(altitude_m=560.0, speed_mps=30.0, gamma_deg=-3.0)]
    with pytest.raises(TrimError) as err:  # the trim schedule's lowest point
        trim_point("aerosonde_tvc", 2.0, 30.0, -3.0)
    msg = explain_trim_error(err.value, climber)
    assert msg.startswith("agents[0].speed_mps: ") and "h 2 m" in msg and "schedule" in msg, (
        f"a schedule height names the speed and says which height: {msg!r}")
    assert explain_trim_error(err.value, fleet) == str(err.value), "no such agent: as it was"


@pytest.mark.parametrize(("args", "mentions"), [
    (["--speed", "5"], ["--speed 5", "trim"]),
    (["--altitude", "0.1"], ["--altitude 0.1", "trim"]),
], ids=["speed-5", "altitude-0.1"])
def test_trim_command_untrimmable_is_one_quiet_line(tmp_path, args, mentions):
    res = _coland("trim", *args, cwd=tmp_path)
    assert res.returncode == 2, f"exit 2: {res.stderr}"
    line = _one_line(res.stderr)
    assert all(m in line for m in mentions), f"names {mentions}: {line!r}"
    assert res.stdout == "", f"nothing on stdout: {res.stdout!r}"


@pytest.mark.parametrize("args", [["--altitude", "nan"], ["--altitude", "inf"],
                                  ["--speed", "nan"], ["--gamma", "-inf"]],
                         ids=["altitude-nan", "altitude-inf", "speed-nan", "gamma-inf"])
def test_trim_command_non_finite_option_is_one_line(capsys, args):
    code, out, err = _entry(capsys, "trim", *args)
    assert code == 2 and out == "", f"exit 2, no table: {code} {out!r}"
    line = _one_line(err)
    assert args[0] in line and "finite" in line, f"names {args[0]}: {line!r}"


# --- --out that cannot be written ------------------------------------------------------------

def _no_flight(monkeypatch) -> None:
    """Make flying fail loudly: the --out checks must come before the flight."""
    def refuse(*a, **k):
        raise AssertionError("flew before checking --out")
    monkeypatch.setattr(api_mod, "simulate", refuse)


def test_out_under_a_file_says_the_parent_is_a_file(tmp_path, monkeypatch):
    (tmp_path / "afile").write_text("not a folder")
    _no_flight(monkeypatch)
    line = _bad_input(_invoke("run", "scenario1", "--out", tmp_path / "afile" / "x"),
                      str(tmp_path / "afile"), "is a file")
    assert "Errno" not in line, f"plain words, not errno text: {line!r}"
    deep = tmp_path / "afile" / "a" / "b"
    _bad_input(_invoke("run", "scenario1", "--out", deep), str(tmp_path / "afile"), "is a file")
    assert (tmp_path / "afile").read_text() == "not a folder", "the file is left alone"


def test_out_that_is_a_file_says_so(tmp_path, monkeypatch):
    (tmp_path / "afile").write_text("not a folder")
    _no_flight(monkeypatch)
    line = _bad_input(_invoke("run", "scenario1", "--out", tmp_path / "afile"),
                      str(tmp_path / "afile"), "is a file")
    assert "run folder already exists" not in line, f"not called a run folder: {line!r}"
    assert _leftovers(tmp_path) == [], "no .partial"


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder on a read-only filesystem: a read-only tmpfs when this process may mount one
    (root in a container), else a chmod 555 folder when not root (where chmod is obeyed)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)
        return
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                             capture_output=True, check=False).returncode == 0
    if not mounted:
        pytest.skip("root without permission to mount a read-only tmpfs")
    try:
        yield ro
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True, check=False)


def test_out_on_a_read_only_filesystem_is_one_line_before_flying(read_only_dir, monkeypatch):
    _no_flight(monkeypatch)
    out = read_only_dir / "runs" / "r1"
    _bad_input(_invoke("run", "scenario1", "--out", out), str(read_only_dir), "not writable")
    assert not any(read_only_dir.iterdir()), "nothing created"


def test_out_under_sysfs_is_one_line_no_traceback(tmp_path):
    if not Path("/sys/kernel").is_dir():
        pytest.skip("no sysfs")
    out = Path("/sys/coland-bad-input-test/run")
    res = _coland("run", "scenario1", "--duration", "1", "--no-figures", "--out", out,
                  cwd=tmp_path)
    assert res.returncode == 2, f"exit 2: {res.stderr}"
    line = _one_line(res.stderr)
    assert "--out" in line and str(out) in line, f"names --out and the folder: {line!r}"
    assert not out.parent.exists(), "nothing created"


def test_write_failure_after_the_flight_is_one_line_and_no_partial(tmp_path, monkeypatch):
    def disk_full(df, path):
        path.write_text("tick,time_s\n0,")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(api_mod, "write_csv", disk_full)
    out = tmp_path / "r1"
    line = _bad_input(_invoke("run", "scenario1", "--duration", "0.5", "--no-figures",
                              "--out", out), str(out), "No space left on device")
    assert "Errno" not in line, f"the reason in words: {line!r}"
    assert list(tmp_path.iterdir()) == [], "no run folder and no .partial left behind"


def test_default_runs_root_that_is_a_file_is_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("runs").write_text("a file where the runs go")
    _no_flight(monkeypatch)
    _bad_input(_invoke("run", "scenario1"), "runs", "is a file")


# --- an interrupted run's leftover -----------------------------------------------------------

def test_hard_killed_run_leftover_names_it_and_the_command_that_clears_it(tmp_path):
    final = tmp_path / "runs" / "k"
    killer = ("import os, signal, sys\nfrom pathlib import Path\n"
              "from coland.records.rundir import RunDir\n"
              "rd = RunDir(Path(sys.argv[1])).__enter__()\n"
              "(rd.path / 'telemetry.csv').write_text('tick,time_s\\n0,')\n"
              "os.kill(os.getpid(), signal.SIGKILL)\n")
    subprocess.run([sys.executable, "-c", killer, str(final)], check=False, timeout=60)
    assert partial_path(final).is_dir() and not final.exists(), "test setup: a killed run"
    res = _coland("run", "scenario1", "--duration", "0.5", "--no-figures", "--out", final,
                  cwd=tmp_path)
    assert res.returncode == 2, f"exit 2: {res.stderr}"
    line = _one_line(res.stderr)
    assert "interrupted" in line and str(partial_path(final)) in line, (
        f"says what the leftover is: {line!r}")
    command = f"rm -r {shlex.quote(str(partial_path(final)))}"
    assert command in line, f"and the command that clears it ({command}): {line!r}"
    assert (partial_path(final) / "telemetry.csv").is_file(), "the leftover is kept as it was"
    subprocess.run(shlex.split(command), check=True, cwd=tmp_path)
    res = _coland("run", "scenario1", "--duration", "0.5", "--no-figures", "--out", final,
                  cwd=tmp_path)
    assert res.returncode == 0, f"after that command the run goes through: {res.stderr}"


def test_partial_being_written_is_not_called_a_leftover(tmp_path, monkeypatch):
    final = tmp_path / "k"
    _no_flight(monkeypatch)
    with RunDir(final):
        line = _bad_input(_invoke("run", "scenario1", "--out", final), str(final))
    assert "being written" in line and "rm -r" not in line, (
        f"a run in progress is not a leftover to remove: {line!r}")


def test_run_folder_checks_lock_and_messages(tmp_path):
    from coland.records.rundir import (
        check_run_folder,
        creatable_message,
        partial_in_use,
        taken_message,
    )

    final = tmp_path / "r"
    assert taken_message(final) is None and creatable_message(final) is None, "free name"
    with RunDir(final) as rd:
        assert partial_in_use(rd.path), "a run holds its partial folder's lock while writing"
        with pytest.raises(FileExistsError, match="being written"):
            check_run_folder(final)
        (rd.path / "manifest.json").write_text("{}\n")
    assert not partial_in_use(final), "released after the rename"
    with pytest.raises(FileExistsError, match="run folder already exists"):
        check_run_folder(final)  # the finished run
    (tmp_path / "d").mkdir()
    assert "not a coland run" in taken_message(tmp_path / "d"), "any other folder"
    (tmp_path / "f").write_text("x")
    with pytest.raises(OSError, match=r"f is a file, not a folder"):
        check_run_folder(tmp_path / "f" / "deeper" / "r")
    assert "is a file" in taken_message(tmp_path / "f")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f", "r"], "checks create nothing"


def test_existing_run_folder_is_still_named_as_such(tmp_path, good_run, monkeypatch):
    _no_flight(monkeypatch)
    _bad_input(_invoke("run", "scenario1", "--out", good_run), str(good_run), "already exists")


# --- truncated and corrupt run files ---------------------------------------------------------

def _cut(csv: Path, keep: int) -> int:
    """Keep the first ``keep`` bytes of ``csv``; return the line number the cut falls on."""
    data = csv.read_bytes()[:keep]
    csv.write_bytes(data)
    return data.count(b"\n") + 1


@pytest.mark.parametrize("where", ["mid-row", "mid-last-field", "after-a-comma", "mid-header"])
def test_truncated_csv_says_truncated_at_which_line(tmp_path, good_run, where):
    run = _copy_run(good_run, tmp_path / "run")
    csv = run / "telemetry.csv"
    data = csv.read_bytes()
    start = data.index(b"\n", len(data) // 2) + 1  # a row in the middle of the file
    end = data.index(b"\n", start)
    keep = {"mid-row": (start + end) // 2, "mid-last-field": end - 2,
            "after-a-comma": data.index(b",", start) + 1, "mid-header": 40}[where]
    line_no = _cut(csv, keep)
    line = _bad_input(_invoke("replay", run), str(csv), "truncated", f"line {line_no}")
    assert "non-integral" not in line, f"not a misleading column message: {line!r}"
    assert not (run / "replay").exists(), "nothing written"
    with pytest.raises(TelemetryError, match=rf"truncated.*line {line_no}"):
        read_telemetry(csv)


def test_csv_cut_at_a_line_end_is_a_shorter_valid_file(tmp_path, good_run):
    run = _copy_run(good_run, tmp_path / "run")
    csv = run / "telemetry.csv"
    text = csv.read_text()
    csv.write_text(text[: text.index("\n", len(text) // 2) + 1])
    assert len(read_telemetry(csv)) > 0, "whole lines: a valid (shorter) telemetry file"


def test_csv_with_a_short_row_inside_names_its_line(tmp_path, good_run):
    run = _copy_run(good_run, tmp_path / "run")
    csv = run / "telemetry.csv"
    lines = csv.read_text().splitlines(keepends=True)
    lines[5] = lines[5][: len(lines[5]) // 2] + "\n"
    csv.write_text("".join(lines))
    _bad_input(_invoke("replay", run), str(csv), "line 6")


def test_csv_with_bytes_that_are_not_utf8_names_the_line(tmp_path, good_run):
    run = _copy_run(good_run, tmp_path / "run")
    csv = run / "telemetry.csv"
    data = bytearray(csv.read_bytes())
    at = data.index(b"flying", len(data) // 2)
    data[at:at + 2] = b"\xff\xfe"
    csv.write_bytes(bytes(data))
    line_no = data[:at].count(b"\n") + 1
    _bad_input(_invoke("replay", run), str(csv), "UTF-8", f"line {line_no}")
    _bad_input(_invoke("plot", run), str(csv), "UTF-8", f"line {line_no}")
    assert not (run / "replay").exists() and not (run / "figures").exists(), "nothing written"


def test_csv_with_a_bad_value_names_line_and_column(tmp_path, good_run):
    run = _copy_run(good_run, tmp_path / "run")
    csv = run / "telemetry.csv"
    lines = csv.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    row = lines[7].rstrip("\n").split(",")
    row[header.index("h_m")] = "high"
    lines[7] = ",".join(row) + "\n"
    csv.write_text("".join(lines))
    _bad_input(_invoke("replay", run), str(csv), "line 8", "'h_m'", "'high'")


CORRUPT = [
    pytest.param("metrics.json", b'{"agents": {"A1": ', ["metrics.json", "not valid JSON"],
                 ("replay",), id="metrics-truncated"),
    pytest.param("metrics.json", b"", ["metrics.json", "empty"], ("replay",), id="metrics-empty"),
    pytest.param("metrics.json", b"[1, 2]", ["metrics.json", "expected a JSON object"],
                 ("replay",), id="metrics-not-an-object"),
    pytest.param("manifest.json", b'{"scenario": {"name": ', ["manifest.json", "not valid JSON"],
                 ("replay", "plot"), id="manifest-truncated"),
    pytest.param("manifest.json", b"", ["manifest.json", "empty"], ("replay", "plot"),
                 id="manifest-empty"),
    pytest.param("manifest.json", b'\xff\xfe{"x": 1}', ["manifest.json", "UTF-8"],
                 ("replay", "plot"), id="manifest-not-utf8"),
    pytest.param("manifest.json", b'{"scenario": {"name": 3}}', ["manifest.json", "name"],
                 ("replay", "plot"), id="manifest-wrong-type"),
    pytest.param("telemetry.csv", b"", ["telemetry.csv", "empty"], ("replay", "plot"),
                 id="csv-empty"),
    pytest.param("telemetry.csv", b"\x00\x01\x02\x03\xff" * 50, ["telemetry.csv"],
                 ("replay", "plot"), id="csv-binary"),
]


@pytest.mark.parametrize(("name", "content", "mentions", "commands"), CORRUPT)
def test_corrupt_run_file_is_one_line_and_nothing_written(tmp_path, good_run, name, content,
                                                          mentions, commands):
    run = _copy_run(good_run, tmp_path / "run")
    (run / name).write_bytes(content)
    for command in commands:
        _bad_input(_invoke(command, run), *mentions)
    assert sorted(p.name for p in run.iterdir()) == sorted(p.name for p in good_run.iterdir()), (
        "no replay/ or figures/ written before the error")


# --- .fis and parameter files ----------------------------------------------------------------

def test_fis_import_of_a_binary_file_is_one_line(tmp_path):
    path = tmp_path / "tvc.fis"
    path.write_bytes(bytes(range(256)) * 4)
    line = _bad_input(_invoke("fis", "import", path), str(path), "not UTF-8 text")
    assert "codec" not in line, f"plain words: {line!r}"
    params = tmp_path / "p.json"
    params.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(64))
    _bad_input(_invoke("fis", "export", "--params", params, "--out", tmp_path / "x"),
               str(params), "not UTF-8 text")
    assert not (tmp_path / "x").exists(), "nothing written"


# --- --out into folders that do not exist yet ------------------------------------------------

def test_every_out_into_a_deep_new_path_works(tmp_path, good_run):
    deep = tmp_path / "a" / "b" / "c"
    ok = [
        ("run", "scenario1", "--duration", "0.5", "--no-figures", "--out", deep / "run"),
        ("plot", good_run, "--out", deep / "plot"),
        ("replay", good_run, "--out", deep / "replay"),
        ("fis", "export", "--out", deep / "fis"),
        ("fis", "import", deep / "fis" / "tvc.fis", "--out", deep / "imp" / "p.json"),
        ("compare", good_run, "--plot", deep / "cmp" / "c.png"),
    ]
    for args in ok:
        res = _invoke(*args)
        assert res.exit_code == 0, f"coland {args[0]} into a new deep path: {res.output}"
    assert (deep / "run" / "metrics.json").is_file() and (deep / "imp" / "p.json").is_file()
    assert (deep / "cmp" / "c.png").is_file() and (deep / "plot" / "states.png").is_file()
    assert _leftovers(tmp_path) == [], "no .partial"


def test_every_out_under_a_file_is_one_line(tmp_path, good_run):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    fis_dir = tmp_path / "fis"
    assert _invoke("fis", "export", "--out", fis_dir).exit_code == 0
    bad = [
        ("run", "scenario1", "--duration", "0.5", "--out", blocker / "run"),
        ("plot", good_run, "--out", blocker / "plot"),
        ("replay", good_run, "--out", blocker / "replay"),
        ("fis", "export", "--out", blocker / "fis"),
        ("fis", "plot", "--out", blocker / "fis"),
        ("fis", "import", fis_dir / "tvc.fis", "--out", blocker / "p.json"),
        ("compare", good_run, "--plot", blocker / "c.png"),
    ]
    for args in bad:
        res = _invoke(*args)
        line = _bad_input(res, str(blocker), "is a file")
        assert "Errno" not in line, f"coland {args[0]}: plain words: {line!r}"
    assert blocker.read_text() == "x"
    assert json.loads((good_run / "metrics.json").read_text()), "the run is untouched"
