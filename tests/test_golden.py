"""Golden regression: the shipped scenarios' metrics stay within their physical tolerances.

Regenerate deliberately with ``python tests/golden/golden.py --write`` (see its docstring for
the tolerances and why).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
import golden  # noqa: E402


@pytest.mark.parametrize("name", golden.SCENARIOS)
def test_metrics_match_golden(name):
    want = json.loads((golden.HERE / f"{name}.json").read_text(encoding="utf-8"))
    moved = golden.compare(want, golden.current(name))
    assert not moved, f"{name}: metrics moved beyond tolerance:\n{golden.table(moved)}"


def test_compare_reports_what_moved():
    want = {"agents": {"A1": {"touchdown_time_s": 100.0, "J1": 10.0, "termination": "landed"}}}
    got = {"agents": {"A1": {"touchdown_time_s": 100.01, "J1": 10.5, "termination": "crash"}}}
    moved = {m[0] for m in golden.compare(want, got)}
    assert moved == {"agents.A1.J1", "agents.A1.termination"}, (
        "within 2 ticks passes; 5 % on J1 and a changed termination are reported")
