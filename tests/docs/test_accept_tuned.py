"""docs/accept_tuned.py: the gate that let the tuned vector replace the hand-tuned default."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from coland.controllers.fuzzy import spec
from coland.records.params import load_params
from coland.tuning.history import X_COLUMNS

SCRIPT = Path(__file__).resolve().parents[2] / "docs" / "accept_tuned.py"


def _history(folder: Path, rows: list[tuple[int, list[float], float, float, bool]]) -> None:
    recs = []
    for ev, x, j1, j2, feasible in rows:
        rec = {"generation": 0, "eval": ev, "F_J1": j1, "F_J2": j2, "feasible": feasible}
        rec.update(zip(X_COLUMNS, x, strict=True))
        recs.append(rec)
    pd.DataFrame(recs).to_csv(folder / "history.csv", index=False)


@pytest.mark.slow
def test_the_shipped_tuned_vector_passes_the_gate_and_infeasible_rows_are_not_candidates(
        tmp_path):
    _, prov = load_params("tuned")
    opt = tmp_path / "opt"
    opt.mkdir()
    # an infeasible row even cheaper (never a candidate), then the shipped vector at its cost
    _history(opt, [(0, list(spec.LOWER), 1.0, 1.0, False),
                   (1, list(spec.TUNED), prov["J1_deg2s"], prov["J2_deg2s"], True)])
    out = tmp_path / "chosen.json"
    res = subprocess.run([sys.executable, str(SCRIPT), str(opt), "--workers", "1",
                          "--out", str(out)], capture_output=True, text=True, timeout=600,
                         check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 feasible evaluations cheaper" in res.stdout
    x, got = load_params(out)
    assert x.tobytes() == spec.TUNED.tobytes() and got["eval"] == 1
    assert got["gate"] == prov["gate"], "the gate values recorded in tuned.json are reproduced"
    assert json.loads(json.dumps(got["hand_tuned_gate"])) == prov["hand_tuned_gate"]
