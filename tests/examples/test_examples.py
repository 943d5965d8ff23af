"""Every shipped example runs (with a short time limit) and produces what it says."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.slow
def test_lane_spacing_study_runs_and_saves_its_figure(tmp_path):
    res = subprocess.run(
        [sys.executable, str(EXAMPLES / "lane_spacing_study.py"), "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, f"example failed:\n{res.stderr}"
    rows = [ln.split() for ln in res.stdout.splitlines() if ln.strip()[:1].isdigit()]
    assert [r[0] for r in rows] == ["40", "80", "120"], "one metrics row per lane spacing"
    for r in rows:
        # the defaults coordinate: heights agree, so the closest approach is one lane spacing
        # (never less: the lanes are parallel and every agent flies at the same speed)
        assert float(r[0]) - 0.5 <= float(r[1]) <= float(r[0]) + 2.0, f"min separation: {r}"
        assert r[3] == "yes" and float(r[2]) <= 1.0, f"all land within 1 s of each other: {r}"
        assert float(r[4]) > 0.0, f"the elevator works: {r}"
    png = tmp_path / "lane_spacing_trajectories.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", "a PNG was saved"


# The flare (coordination.touchdown_sink_mps) aims for 0.3 m/s; an aircraft that does not follow
# it touches down at the glide's ≈ 2.4 m/s (46 m/s · sin 3°), close to the 3 m/s crash limit.
# 1 m/s is well clear of both: the controller flew the flare, with room for platform jitter.
GENTLE_SINK_MPS = 1.0


@pytest.mark.slow
def test_own_controller_lands_every_agent_gently_both_ways():
    res = subprocess.run([sys.executable, str(EXAMPLES / "own_controller.py")],
                         capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, f"example failed:\n{res.stdout}\n{res.stderr}"
    assert "Traceback" not in res.stderr
    assert "Python instance and scenario file fly the same flight: True" in res.stdout
    rows = {}
    for line in res.stdout.splitlines():
        words = line.split()
        if len(words) == 7 and words[1] in ("GammaPD", "fuzzy"):
            rows[words[0], words[1]] = words[2:]
    assert sorted(rows) == [(a, c) for a in ("A1", "A2", "A3") for c in ("GammaPD", "fuzzy")], \
        f"one row per agent and controller:\n{res.stdout}"
    for (agent, ctl), (termination, _t_td, sink, j1, j2) in rows.items():
        assert termination == "landed", f"{agent} ({ctl}) landed:\n{res.stdout}"
        assert 0.0 < float(sink) <= GENTLE_SINK_MPS, f"{agent} ({ctl}) sink {sink} m/s"
        if ctl == "GammaPD":
            assert float(j2) == 0.0, "GammaPD holds the TVC at trim: no J2"
            assert float(j1) > 0.0
    assert "fleet GammaPD  landed_all True" in res.stdout
