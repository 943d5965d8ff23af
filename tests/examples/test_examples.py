"""Every shipped example runs (with a short time limit) and produces what it says."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_lane_spacing_study_runs_and_saves_its_figure(tmp_path):
    res = subprocess.run(
        [sys.executable, str(EXAMPLES / "lane_spacing_study.py"), "--duration", "20",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, f"example failed:\n{res.stderr}"
    rows = [ln.split() for ln in res.stdout.splitlines() if ln.strip()[:1].isdigit()]
    assert [r[0] for r in rows] == ["40", "80", "120"], "one metrics row per lane spacing"
    # neighbours are one lane and 50 m of height apart, and all glide at the same slope
    for r in rows:
        expected = (float(r[0]) ** 2 + 50.0**2) ** 0.5
        assert abs(float(r[1]) - expected) < 1.0, f"min separation = hypot(lane, 50 m): {r}"
    png = tmp_path / "lane_spacing_trajectories.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", "a PNG was saved"
