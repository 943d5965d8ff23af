"""Bad arguments of coland campaign and coland run --sample: one line, exit 2, nothing
written."""

from __future__ import annotations

import pytest
from campaign_support import cli, write_scenario


@pytest.mark.parametrize("args, message", [
    (["--runs", 0], "--runs: expected an integer >= 1, got 0"),
    ([], "--runs: missing"),
    (["--runs", 2, "--seed", -1], "--seed: expected an integer >= 0"),
    (["--runs", 2, "--workers", 0], "--workers: expected an integer >= 1"),
    (["--runs", 2, "--dask", " "], "--dask: expected 'local' or a scheduler address"),
    (["--runs", 2, "--dask", "tcp://h:1", "--workers", 2], "--workers: cannot be given"),
    (["--runs", 2, "--sweep", "atmosphere.wind.nope=1,2"],
     "--sweep atmosphere.wind.nope: no field 'atmosphere.wind.nope'"),
    (["--runs", 2, "--sweep", "atmosphere.wind.speed_mps"], "expected NAME=v1,v2"),
    (["--runs", 2, "--sweep", "atmosphere.wind.speed_mps=1,x"], "'x' is not a value"),
    (["--runs", 2, "--sweep", "atmosphere.wind.speed_mps=1,nan"], "not a finite number"),
    (["--runs", 2, "--sweep", "atmosphere.wind.speed_mps=1,99"], "speed_mps"),
    (["--runs", 2, "--sweep", "atmosphere.wind.speed_mps=1,1"], "a value is repeated"),
    (["--runs", 2, "--telemetry", "some"], "--telemetry"),
])
def test_bad_arguments_are_one_line(tmp_path, capsys, args, message):
    path = write_scenario(tmp_path)
    code, out, err = cli(["campaign", path, "--out", tmp_path / "c", *args], capsys)
    assert code == 2, (out, err)
    assert err.count("\n") == 1 and message in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "c").exists() and not (tmp_path / "c.partial").exists()


def test_bad_scenario_resume_and_out(tmp_path, capsys):
    path = write_scenario(tmp_path)
    code, _, err = cli(["campaign", tmp_path / "none.toml", "--runs", 2], capsys)
    assert code == 2 and err.count("\n") == 1 and "none.toml" in err
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace('sigma = 1.0,', 'sigma = -1.0,'))
    code, _, err = cli(["campaign", bad, "--runs", 2], capsys)
    assert code == 2 and err.count("\n") == 1 and "sigma" in err and "bad.toml" in err
    code, _, err = cli(["campaign", "--resume", tmp_path / "nothing"], capsys)
    assert code == 2 and "no such campaign folder" in err
    code, _, err = cli(["campaign", path, "--resume", tmp_path / "x"], capsys)
    assert code == 2 and "SCENARIO: cannot be given with --resume" in err
    (tmp_path / "taken").mkdir()
    code, _, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "taken"], capsys)
    assert code == 2 and err.count("\n") == 1 and "already exists" in err
    code, _, err = cli(["campaign", "compare", tmp_path / "taken", tmp_path / "nothing"],
                       capsys)
    assert code == 2 and err.count("\n") == 1 and "not a complete campaign folder" in err


def test_run_sample_bad_arguments(tmp_path, capsys):
    path = write_scenario(tmp_path)
    code, _, err = cli(["run", path, "--sample", -1, "--no-figures"], capsys)
    assert code == 2 and "--sample: expected an integer >= 0" in err
    code, _, err = cli(["run", path, "--campaign-seed", 2, "--no-figures"], capsys)
    assert code == 2 and "--campaign-seed: only with --sample" in err


def test_controller_option_flies_the_same_samples_with_another_controller(tmp_path, capsys):
    """--controller pid: the same samples (compare pairs them), flown by the PID baseline;
    a bad controller or --controller with --resume is one line, exit 2."""
    import json

    path = write_scenario(tmp_path)
    code, out, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "a",
                          "--no-figures", "--workers", 1], capsys)
    assert code == 0, err
    code, out, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "b",
                          "--no-figures", "--workers", 1, "--controller", "pid"], capsys)
    assert code == 0, err
    flown = [json.loads((tmp_path / d / "campaign.json").read_text())
             for d in ("a", "b")]
    assert [f["scenario"]["controller"]["longitudinal"] for f in flown] == ["fuzzy", "pid"]
    assert "--controller pid" in flown[1]["source"]
    code, out, err = cli(["campaign", "compare", tmp_path / "a", tmp_path / "b"], capsys)
    assert code == 0, err
    assert "paired runs 2" in out
    code, _, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "c",
                        "--controller", "nope"], capsys)
    assert code == 2 and err.count("\n") == 1 and "controller.longitudinal" in err
    code, _, err = cli(["campaign", "--resume", tmp_path / "a", "--controller", "pid"],
                       capsys)
    assert code == 2 and "--controller: cannot be given with --resume" in err


def test_params_option_flies_the_same_samples_with_another_vector(tmp_path, capsys):
    """--params hand-tuned: the scenario's samples flown with that vector (its hash pin
    dropped, the source names it); the runs differ from the scenario's own vector's; a missing
    file or --params with --resume is one line, exit 2, nothing written."""
    import json

    import numpy as np

    from coland.controllers.fuzzy import spec

    path = write_scenario(tmp_path)
    for d, extra in (("a", []), ("b", ["--params", "hand-tuned"])):
        code, _, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / d,
                            "--no-figures", "--workers", 1, *extra], capsys)
        assert code == 0, err
    flown = [json.loads((tmp_path / d / "campaign.json").read_text()) for d in ("a", "b")]
    fz = flown[1]["scenario"]["controller"]["fuzzy"]
    assert [fz["params"][n] for n in spec.NAMES] == spec.HAND_TUNED.tolist()
    assert fz["params_sha256"] == "" and "--params hand-tuned" in flown[1]["source"]
    rows = [(tmp_path / d / "runs.csv").read_text() for d in ("a", "b")]
    assert rows[0] != rows[1], "another vector flies other flights"
    assert not np.array_equal([flown[0]["scenario"]["controller"]["fuzzy"]["params"][n]
                               for n in spec.NAMES], spec.HAND_TUNED)
    code, _, err = cli(["campaign", path, "--runs", 2, "--out", tmp_path / "c",
                        "--params", tmp_path / "none.json"], capsys)
    assert code == 2 and err.count("\n") == 1 and "none.json" in err
    assert not (tmp_path / "c").exists() and not (tmp_path / "c.partial").exists()
    code, _, err = cli(["campaign", "--resume", tmp_path / "a", "--params", "tuned"], capsys)
    assert code == 2 and "--params: cannot be given with --resume" in err
