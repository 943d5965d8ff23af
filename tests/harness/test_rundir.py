"""Run folders appear complete or not at all; JSON files are written atomically."""

import os
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pytest

from coland.records.rundir import RunDir, default_run_dir, write_json

NOW = datetime(2026, 12, 13, 14, 42, 10, tzinfo=UTC)


def test_clean_exit_renames_partial_to_final(tmp_path: Path):
    final = tmp_path / "runs" / "r1"
    with RunDir(final) as run:
        assert run.path == tmp_path / "runs" / "r1.partial", "writes go to the partial folder"
        assert run.path.is_dir() and not final.exists(), "final absent while writing"
        (run.path / "telemetry.csv").write_text("x\n")
    assert (final / "telemetry.csv").read_text() == "x\n", "files moved with the rename"
    assert run.path == final, "path points at the final folder after success"
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["r1"], "no partial left"


@pytest.mark.parametrize("exc_type", [ValueError, KeyboardInterrupt])
def test_exception_removes_partial_and_propagates(tmp_path: Path, exc_type):
    final = tmp_path / "r1"
    with pytest.raises(exc_type):
        with RunDir(final) as run:
            (run.path / "half.csv").write_text("partial data")
            raise exc_type("boom")
    assert list(tmp_path.iterdir()) == [], f"{exc_type.__name__}: nothing left behind"
    with pytest.raises(RuntimeError):
        _ = run.path  # a failed run has no folder to point to


def test_refuses_existing_final_and_stale_partial(tmp_path: Path):
    (tmp_path / "done").mkdir()
    with pytest.raises(FileExistsError, match="done"):
        RunDir(tmp_path / "done").__enter__()
    assert not (tmp_path / "done.partial").exists(), "refusal creates nothing"
    (tmp_path / "r2.partial").mkdir()
    with pytest.raises(FileExistsError, match=r"r2\.partial"):
        RunDir(tmp_path / "r2").__enter__()


def test_default_run_dir_uses_utc_timestamp_and_scenario_name(tmp_path: Path):
    assert default_run_dir(tmp_path, "approach", NOW) == tmp_path / "20261213T144210Z-approach"
    plus2 = NOW.astimezone(timezone(timedelta(hours=2)))
    assert default_run_dir(tmp_path, "approach", plus2).name == "20261213T144210Z-approach", (
        "an aware non-UTC time is converted to UTC"
    )
    assert default_run_dir(tmp_path, "approach").name.endswith("Z-approach"), "default now"


def test_default_run_dir_appends_counter_when_taken(tmp_path: Path):
    (tmp_path / "20261213T144210Z-a").mkdir()
    assert default_run_dir(tmp_path, "a", NOW).name == "20261213T144210Z-a-2", "first free: -2"
    (tmp_path / "20261213T144210Z-a-2.partial").mkdir()
    assert default_run_dir(tmp_path, "a", NOW).name == "20261213T144210Z-a-3", (
        "a run still being written also takes its name"
    )


def test_default_run_dir_rejects_naive_time_and_path_like_names(tmp_path: Path):
    with pytest.raises(ValueError, match="timezone"):
        default_run_dir(tmp_path, "a", datetime(2026, 1, 1))
    for bad in ("", "..", "a/b"):
        with pytest.raises(ValueError, match="scenario_name"):
            default_run_dir(tmp_path, bad, NOW)


def test_write_json_format_order_and_trailing_newline(tmp_path: Path):
    path = tmp_path / "m.json"
    write_json({"z": 1, "a": [1.5, None], "m": {"k": True}}, path)
    expected = '{\n  "z": 1,\n  "a": [\n    1.5,\n    null\n  ],\n  "m": {\n    "k": true\n  }\n}\n'
    assert path.read_text() == expected, "indent=2, insertion order, trailing newline"


def test_write_json_replaces_atomically_and_refuses_nan(tmp_path: Path):
    path = tmp_path / "m.json"
    write_json({"v": 1}, path)
    write_json({"v": 2}, path)
    assert path.read_text() == '{\n  "v": 2\n}\n', "second write replaces the first"
    with pytest.raises(ValueError):
        write_json({"v": float("nan")}, path)
    assert path.read_text() == '{\n  "v": 2\n}\n', "a failed write leaves the old file intact"
    assert os.listdir(tmp_path) == ["m.json"], "no temporary files left behind"
