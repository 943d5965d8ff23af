"""Golden regression: every shipped scenario version keeps its metrics (within physical
tolerances) and flies exactly the configuration it was shipped with.

See ``tests/golden/golden.py`` for the tolerances and why, and for writing a new version's files.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import golden  # noqa: E402


@pytest.mark.parametrize("name", golden.SCENARIOS)
def test_metrics_match_golden(name, shipped_flights):
    want = json.loads((golden.HERE / f"{name}.json").read_text(encoding="utf-8"))
    base = name.split(".v")[0]
    from coland.harness.scenario import resolve_shipped

    got = shipped_flights[base].metrics if resolve_shipped(base) == name else \
        golden.current(name)
    moved = golden.compare(want, got)
    assert not moved, f"{name}: metrics moved beyond tolerance:\n{golden.table(moved)}"


@pytest.mark.parametrize("name", golden.SCENARIOS)
def test_shipped_version_flies_its_pinned_configuration(name):
    path = golden.HERE / f"{name}.resolved.json"
    assert path.is_file(), f"{name}: no {path.name}: run python tests/golden/golden.py --write"
    want = json.loads(path.read_text(encoding="utf-8"))
    got = golden.resolved(name)
    diff = golden.compare(want, got)
    assert got == want, (
        f"{name} now resolves to a different configuration (a code default it relies on "
        f"changed): keep the old behaviour under {name} and ship the new one as a new version "
        f"file.\n{golden.table(diff) if diff else ''}")


def test_every_shipped_version_pins_its_fuzzy_parameters():
    from coland.harness.scenario import read_source

    for name in golden.SCENARIOS:
        text = read_source(name)[0]
        assert "params_sha256" in text, f"{name}: pins the parameter vector by hash"


def test_compare_reports_what_moved():
    want = {"agents": {"A1": {"touchdown_time_s": 100.0, "J1": 10.0, "termination": "landed"}}}
    got = {"agents": {"A1": {"touchdown_time_s": 100.01, "J1": 10.5, "termination": "crash"}}}
    moved = {m[0] for m in golden.compare(want, got)}
    assert moved == {"agents.A1.J1", "agents.A1.termination"}, (
        "within 2 ticks passes; 5 % on J1 and a changed termination are reported")
