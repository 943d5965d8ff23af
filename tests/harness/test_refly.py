"""Runs that re-fly exactly: the manifest holds the fully resolved configuration, and
``coland run RUN/manifest.json --out NEW`` gives byte-identical telemetry at the same code."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from coland.api import run_scenario
from coland.controllers.fuzzy import spec
from coland.harness.scenario import load_scenario

COLAND = Path(sys.executable).with_name("coland")
SHORT_S = 40.0  # long enough for the consensus join to move every agent off its IC


def _coland(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(COLAND), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300, check=False)


def _fields(obj) -> set[str]:
    """Every dotted field path of a dataclass tree (tuples of dataclasses by their first)."""
    out = set()
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out |= {f"{f.name}.{s}" for s in _fields(v)}
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            out |= {f"{f.name}.{s}" for s in _fields(v[0])}
        else:
            out.add(f.name)
    return out


def _paths(doc: dict, prefix: str = "") -> set[str]:
    out = set()
    for k, v in doc.items():
        if isinstance(v, dict) and v and k not in ("custom",):
            out |= _paths(v, f"{prefix}{k}.")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out |= _paths(v[0], f"{prefix}{k}.")
        else:
            out.add(prefix + k)
    return out


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("refly")
    res = run_scenario("scenario2", out=root / "first", duration_s=SHORT_S, figures=False)
    return root, res


def test_manifest_holds_every_field_of_every_component(first_run):
    _, res = first_run
    m = json.loads((res.run_dir / "manifest.json").read_text(encoding="utf-8"))
    sc = load_scenario("scenario2")
    # None in scenario2: absent from the document
    optional = {"obstacle", "sensors", "agents.sensor_bias", "coordination.links",
                "coordination.max_jerk_mps3"}  # omitted: the feedback's default bound
    assert _paths(m["scenario"]) >= _fields(sc) - optional | {"obstacle.x_m"}, (
        "every field of every component is in the manifest, defaults included")
    assert m["scenario_source"] == "scenario2.v3", "the shipped version it came from (latest)"
    p = m["params"]
    assert p["name"] == "tuned2" and p["sha256"] == spec.vector_sha256(spec.DEFAULT)
    assert list(p["values"].values()) == spec.DEFAULT.tolist(), "the vector itself"
    assert len(m["aircraft"]["sha256"]) == 64 and m["aircraft"]["name"] == "aerosonde_tvc"


def test_refly_from_the_manifest_is_byte_identical(first_run):
    root, res = first_run
    out = root / "again"
    proc = _coland("run", res.run_dir / "manifest.json", "--out", out, "--no-figures", cwd=root)
    assert proc.returncode == 0, proc.stderr
    a = (res.run_dir / "telemetry.csv").read_bytes()
    b = (out / "telemetry.csv").read_bytes()
    assert a == b, "the re-flown telemetry equals the first run's, byte for byte"
    again = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    first = json.loads((res.run_dir / "manifest.json").read_text(encoding="utf-8"))
    assert again["scenario"] == first["scenario"], "the same resolved configuration"
    assert again["scenario_source"] == "manifest manifest.json"


def test_refly_with_another_aircraft_file_is_refused(first_run, tmp_path):
    _, res = first_run
    m = json.loads((res.run_dir / "manifest.json").read_text(encoding="utf-8"))
    m["aircraft"]["sha256"] = "0" * 64
    bad = tmp_path / "manifest.json"
    bad.write_text(json.dumps(m), encoding="utf-8")
    proc = _coland("run", bad, "--out", tmp_path / "x", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "aircraft.sha256" in lines[0], lines
    assert not (tmp_path / "x").exists(), "no run folder"


@pytest.mark.parametrize(("text", "mention"), [
    ("{not json", "not valid JSON at line 1"),
    ('{"scenario": 3}', "'scenario' object"),
    ('{"scenario": {"name": "x"}}', "agents"),
])
def test_bad_manifest_is_one_line(tmp_path, text, mention):
    bad = tmp_path / "manifest.json"
    bad.write_text(text, encoding="utf-8")
    proc = _coland("run", bad, "--out", tmp_path / "x", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and mention in lines[0] and "manifest.json" in lines[0], lines


def test_a_pinned_hash_that_no_longer_matches_fails_to_load(tmp_path):
    from coland.harness.scenario import read_source

    text = read_source("scenario1")[0]
    assert text.count('params_sha256 = "') == 1
    start = text.index('params_sha256 = "') + len('params_sha256 = "')
    bad = tmp_path / "pinned.toml"
    bad.write_text(text[:start] + "f" * 64 + text[start + 64:], encoding="utf-8")
    proc = _coland("run", bad, "--out", tmp_path / "x", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip().splitlines()
    assert len(line) == 1 and "controller.fuzzy.params_sha256" in line[0], line
    assert "new scenario version" in line[0]


def test_names_resolve_to_versions():
    from coland.harness.scenario import resolve_shipped, shipped_scenarios

    for name, versions in shipped_scenarios().items():
        assert resolve_shipped(name) == f"{name}.v{versions[-1]}", "the name is the latest"
        for v in versions:
            assert resolve_shipped(f"{name}.v{v}") == f"{name}.v{v}"
    assert resolve_shipped("scenario1.v99") is None
