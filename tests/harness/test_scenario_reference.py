"""The scenario reference is generated from the schema and current; ``coland scenario new``
writes a file that checks and flies; ``coland scenario check`` validates without flying."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from coland.harness.scenario import Scenario, load_scenario
from coland.harness.scenario.reference import reference_markdown
from coland.harness.scenario.schema import toml_key

ROOT = Path(__file__).resolve().parents[2]
COLAND = Path(sys.executable).with_name("coland")


def _coland(*args, cwd):
    return subprocess.run([str(COLAND), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300, check=False)


def test_docs_scenario_reference_is_current():
    doc = (ROOT / "docs" / "scenario-reference.md").read_text(encoding="utf-8")
    assert doc == reference_markdown(), (
        "docs/scenario-reference.md is stale: coland scenario reference --out "
        "docs/scenario-reference.md")


def _leaf_fields(cls, seen=()):
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        args = [a for a in typing.get_args(tp) if a is not type(None)] or [tp]
        inner = typing.get_args(args[0])[0] if typing.get_origin(args[0]) is tuple else args[0]
        if dataclasses.is_dataclass(inner):
            yield from _leaf_fields(inner)
        else:
            yield f


def test_every_field_is_documented_with_its_meaning():
    doc = reference_markdown()
    for f in _leaf_fields(Scenario):
        assert f"| `{toml_key(f.name)}` |" in doc, f"{f.name} is in the reference"
        assert f.metadata.get("doc"), f"{f.name} declares its meaning"


def test_new_writes_a_file_that_checks_and_flies(tmp_path):
    res = _coland("scenario", "new", "four", "--agents", "4", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    path = tmp_path / "four.toml"
    sc = load_scenario(path)
    assert len(sc.agents) == 4 and sc.controller.longitudinal == "fuzzy"
    assert sc.coordination.mode == "consensus"
    res = _coland("scenario", "check", path, cwd=tmp_path)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr
    again = _coland("scenario", "new", "four", cwd=tmp_path)
    assert again.returncode == 2 and "exists" in again.stderr, "never overwritten"
    res = _coland("run", path, "--duration", "5", "--no-figures", "--out", tmp_path / "r",
                  cwd=tmp_path)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(("text", "mention"), [
    ('name = "x"\naircraft = "c172"\n[[agents]]\nid = "A"\naltitude_m = 500.0\n', "c172"),
    ('name = "x"\n[[agents]]\nid = "A"\naltitude_m = -5.0\n', "agents[0].altitude_m"),
    ('name = "x"\n[controller]\nlongitudinal = "nowhere_mod:C"\n[[agents]]\nid = "A"\n'
     'altitude_m = 500.0\n', "controller.longitudinal"),
])
def test_check_reports_the_first_problem_in_one_line(tmp_path, text, mention):
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    res = _coland("scenario", "check", bad, cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr
    assert mention in lines[0] and "bad.toml" in lines[0], lines
