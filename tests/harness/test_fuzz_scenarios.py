"""Mutated shipped scenarios never crash coland: a scenario file that is a wrong type, out of
range, NaN or inf, has unknown, missing or duplicate keys, is cut off at any byte or holds bytes
that are not UTF-8 either flies (here 1 s) into a complete run folder, or ends in exit 2 with
exactly one line on stderr, no traceback, and no run folder or ``*.partial`` left behind.

Most examples run in process: :func:`load_scenario` (a ScenarioError is one line naming the
file) and ``coland run FILE --duration 1 --no-figures`` through click's CliRunner. A few run the
installed ``coland`` executable, to prove the no-traceback guarantee end to end. The examples
are derandomized (a fixed sequence, no example database), so CI sees the same inputs.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from coland.cli import main as cli
from coland.harness.scenario import ScenarioError, load_scenario, read_source

COLAND = Path(sys.executable).parent / "coland"
SOURCES = {name: read_source(name)[0] for name in ("scenario1", "scenario2")}
RUN_FILES = ("manifest.json", "metrics.json", "telemetry.csv")

_KEY_LINE = re.compile(r"^(?P<key>[A-Za-z_][\w-]*)\s*=\s*(?P<value>.*?)\s*(?P<comment>#.*)?$")
_HEADER = re.compile(r"^\[\[?[\w.]+\]\]?\s*$")

WRONG_TYPES = ['"x"', '""', "true", "[1, 2]", "[]", "{ a = 1 }", "1979-05-27", "3", "3.5",
               '"460"', "[[1]]"]
EXTREMES = ["-1", "0", "-0.0", "1e-9", "0.1", "5.0", "1e9", "1e308", "-1e308",
            "9223372036854775807", "-9223372036854775808", "100000", "2"]
NON_FINITE = ["nan", "inf", "-inf", "+nan", "+inf"]
UNKNOWN_KEYS = ["colour", "altitude", "Altitude_m", "speed", "x", "agents", "glide"]
# Fields an [[agents]] table may set that the shipped files leave at their defaults; most of
# these values are in range, so the start is flown or refused by JSBSim's trimmer.
AGENT_FIELDS = ["speed_mps", "alpha_deg", "theta_deg", "beta_deg", "phi_deg", "psi_deg",
                "p_degps", "q_degps", "r_degps", "x_m", "offset_m", "altitude_m"]
AGENT_VALUES = ["5.0", "12.0", "25.0", "120.0", "200.0", "0.1", "0.5", "-40.0", "30.0", "60.0",
                "-60.0", "359.0", "360.0", "1e4", "-1e4", "0.0", "nan", "inf", '"1"']


def _key_lines(lines: list[str]) -> list[int]:
    return [i for i, ln in enumerate(lines) if _KEY_LINE.match(ln)]


def _set_value(line: str, value: str) -> str:
    m = _KEY_LINE.match(line)
    assert m is not None
    return f"{m['key']} = {value}"


@st.composite
def text_mutation(draw, lines: list[str]) -> list[str]:
    """One mutation of the TOML lines."""
    keys = _key_lines(lines)
    kind = draw(st.sampled_from(["type", "range", "nonfinite", "unknown", "missing",
                                 "drop_header", "duplicate", "swap", "duplicate_table",
                                 "agent_field", "agent_field"]))
    out = list(lines)
    i = draw(st.sampled_from(keys))
    if kind == "type":
        out[i] = _set_value(out[i], draw(st.sampled_from(WRONG_TYPES)))
    elif kind == "range":
        out[i] = _set_value(out[i], draw(st.sampled_from(EXTREMES)))
    elif kind == "nonfinite":
        out[i] = _set_value(out[i], draw(st.sampled_from(NON_FINITE)))
    elif kind == "unknown":
        at = draw(st.integers(0, len(out)))
        out.insert(at, f"{draw(st.sampled_from(UNKNOWN_KEYS))} = 1")
    elif kind == "missing":
        del out[i]
    elif kind == "drop_header":
        headers = [j for j, ln in enumerate(out) if _HEADER.match(ln)]
        del out[draw(st.sampled_from(headers))]
    elif kind == "duplicate":
        out.insert(i + 1, out[i] if draw(st.booleans()) else _set_value(out[i], "1"))
    elif kind == "swap":
        j = draw(st.sampled_from(keys))
        m = _KEY_LINE.match(lines[j])
        assert m is not None
        out[i] = _set_value(out[i], m["value"])
    elif kind == "agent_field":  # a known field with an extreme value, in one [[agents]]
        agents = [j for j, ln in enumerate(out) if ln.strip() == "[[agents]]"]
        if agents:
            out.insert(draw(st.sampled_from(agents)) + 1,
                       f"{draw(st.sampled_from(AGENT_FIELDS))} = "
                       f"{draw(st.sampled_from(AGENT_VALUES))}")
    else:  # duplicate_table: a whole [table] or [[agents]] block again, at the end
        headers = [j for j, ln in enumerate(out) if _HEADER.match(ln)]
        start = draw(st.sampled_from(headers))
        end = next((j for j in headers if j > start), len(out))
        out += out[start:end]
    return out


@st.composite
def mutants(draw) -> bytes:
    """A shipped scenario with 1-3 text mutations and perhaps one byte-level one."""
    lines = SOURCES[draw(st.sampled_from(sorted(SOURCES)))].splitlines()
    for _ in range(draw(st.integers(1, 3))):
        lines = draw(text_mutation(lines))
    data = ("\n".join(lines) + "\n").encode("utf-8")
    byte_kind = draw(st.sampled_from(["none"] * 6 + ["truncate", "not_utf8"]))
    if byte_kind == "truncate":
        data = data[: draw(st.integers(0, len(data) - 1))]
    elif byte_kind == "not_utf8":
        at = draw(st.integers(0, len(data)))
        data = data[:at] + bytes([draw(st.integers(0x80, 0xFF))]) + data[at:]
    return data


def _check_outcome(folder: Path, scenario: Path, out: Path, code: int, stdout: str,
                   stderr: str) -> str:
    """The shared invariant; returns "ran" or "bad input"."""
    assert "Traceback" not in stderr and "Traceback" not in stdout, f"no traceback: {stderr}"
    partials = [p for p in folder.rglob("*") if p.name.endswith(".partial")]
    assert partials == [], f"no .partial left behind: {partials}"
    if code == 0:
        assert sorted(p.name for p in out.iterdir()) == list(RUN_FILES), (
            f"a completed run has its files: {sorted(out.iterdir())}")
        return "ran"
    assert code == 2, f"exit 0 or 2, got {code}: {stderr}"
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"exactly one line on stderr: {lines}"
    assert lines[0].startswith("coland: error: "), f"coland's error line: {lines[0]!r}"
    assert str(scenario) in lines[0], f"the line names the file: {lines[0]!r}"
    assert not out.exists(), f"no run folder after bad input: {out}"
    return "bad input"


@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutants())
def test_mutated_scenario_loads_flies_or_is_one_line_in_process(data: bytes):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = folder / "mutant.toml"
        scenario.write_bytes(data)
        try:
            load_scenario(scenario)
        except ScenarioError as exc:
            msg = str(exc)
            assert "\n" not in msg, f"a loader error is one line: {msg!r}"
            assert msg.startswith(f"{scenario}: "), f"it starts with the file: {msg!r}"
        out = folder / "out"
        res = CliRunner().invoke(cli.main, ["run", str(scenario), "--duration", "1",
                                            "--no-figures", "--out", str(out)])
        assert res.exception is None or isinstance(res.exception, SystemExit), (
            f"no uncaught exception from coland run: {res.exception!r}\ninput:\n{data!r}")
        event(_check_outcome(folder, scenario, out, res.exit_code, res.stdout, res.stderr))


@pytest.mark.slow
@settings(max_examples=10, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutants())
def test_mutated_scenario_through_the_installed_command(data: bytes):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = folder / "mutant.toml"
        scenario.write_bytes(data)
        out = folder / "out"
        res = subprocess.run([str(COLAND), "run", str(scenario), "--duration", "1",
                              "--no-figures", "--out", str(out)], capture_output=True,
                             text=True, timeout=120, check=False, cwd=folder)
        outcome = _check_outcome(folder, scenario, out, res.returncode, res.stdout, res.stderr)
        event(outcome)
        if outcome == "bad input":
            assert res.stdout == "", f"nothing on stdout (no JSBSim chatter): {res.stdout!r}"


def test_unknown_aircraft_names_the_file(tmp_path):
    scenario = tmp_path / "mutant.toml"
    scenario.write_text(SOURCES["scenario1"].replace('aircraft = "aerosonde_tvc"',
                                                     'aircraft = "x"'))
    res = CliRunner().invoke(cli.main, ["run", str(scenario), "--duration", "1",
                                        "--no-figures", "--out", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert str(scenario) in res.stderr, f"names the file: {res.stderr!r}"
