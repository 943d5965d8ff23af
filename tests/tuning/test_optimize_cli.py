"""``coland optimize``: a tiny run and its resume, one-line errors with exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from coland.tuning import history as hist

COLAND = Path(sys.executable).parent / "coland"


def _entry(argv, capsys):
    from tuning_support import cli_entry

    return cli_entry(argv, capsys)


def test_tiny_run_then_resume(short_file, tmp_path, capsys):
    out = tmp_path / "opt"
    code, stdout, err = _entry(["optimize", "--scenario", str(short_file), "--pop", "4",
                                "--gens", "1", "--seed", "3", "--workers", "1", "--out",
                                str(out), "--no-progress"], capsys)
    assert code == 0, err
    assert f"optimize folder: {out}" in stdout
    assert "no feasible evaluation" in stdout, "20 s flights never land"
    h = hist.read_history(out / hist.HISTORY)
    assert len(h) == 4 and h["reason"].str.contains("time_limit").all()
    code, stdout, err = _entry(["optimize", "--resume", str(out), "--gens", "1",
                                "--workers", "1"], capsys)
    assert code == 0, err
    assert "generations 2, evaluations 8" in stdout
    state = json.loads((out / hist.STATE).read_text())
    assert state["settings"]["pop_size"] == 4 and state["settings"]["seed"] == 3
    assert state["settings"]["eta_c"] == 15.0 and state["settings"]["prob_mutation_var"] == 0.1


@pytest.mark.parametrize("args,mentions", [
    (["--pop", "1"], "--pop: expected an integer >= 2"),
    (["--gens", "0"], "--gens: expected an integer >= 1"),
    (["--workers", "0"], "--workers: expected an integer >= 1"),
    (["--pm", "1.5"], "--pm: expected a number in [0.0, 1.0]"),
    (["--eta-c", "nan"], "must be a finite number"),
    (["--scenario", "nowhere.toml"], "nowhere.toml: no such scenario file"),
    (["--resume", "nowhere"], "nowhere: no such optimisation folder"),
    (["--resume", "x", "--pop", "4"], "--pop: cannot be given with --resume"),
    (["--pop", "many"], "'many' is not a valid integer"),
])
def test_bad_options_exit_2_with_one_line(args, mentions, tmp_path, capsys):
    code, stdout, err = _entry(["optimize", "--out", str(tmp_path / "o"), *args]
                               if "--resume" not in args else ["optimize", *args], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("coland: error: "), err
    assert mentions in err, err
    assert not (tmp_path / "o").exists(), "no folder for a refused command"


def test_existing_out_folder_is_refused(tmp_path, capsys):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "keep").write_text("x")
    code, _, err = _entry(["optimize", "--out", str(tmp_path / "o"), "--gens", "1"], capsys)
    assert code == 2 and "not an empty folder" in err, err
    assert (tmp_path / "o" / "keep").read_text() == "x"


def test_console_script_lists_the_options(tmp_path):
    res = subprocess.run([str(COLAND), "optimize", "--help"], capture_output=True, text=True,
                         timeout=60, check=False, cwd=tmp_path)
    assert res.returncode == 0
    for opt_name in ("--scenario", "--pop", "--gens", "--seed", "--workers", "--out",
                     "--resume", "--eta-c", "--eta-m", "--pm", "--pc", "--dask"):
        assert opt_name in res.stdout, opt_name


@pytest.mark.parametrize("args,mentions", [
    (["--dask", "tcp://127.0.0.1:1"], "dask tcp://127.0.0.1:1: cannot start or connect"),
    (["--dask", "tcp://127.0.0.1:1", "--workers", "2"],
     "--workers: cannot be given with --dask tcp://127.0.0.1:1"),
    (["--dask", " "], "--dask: expected 'local' or a scheduler address"),
])
def test_bad_dask_exits_2_with_one_line(args, mentions, quick_connect, tmp_path, capsys):
    code, _, err = _entry(["optimize", "--out", str(tmp_path / "o"), "--gens", "1", *args],
                          capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("coland: error: "), err
    assert mentions in err, err
    assert not (tmp_path / "o").exists()


def test_dask_local_run_equals_one_process(short_file, tmp_path, capsys):
    histories = {}
    for name, extra in (("w1", ["--workers", "1"]), ("dask", ["--dask", "local", "--workers",
                                                               "2"])):
        out = tmp_path / name
        code, _, err = _entry(["optimize", "--scenario", str(short_file), "--pop", "4",
                               "--gens", "1", "--seed", "3", "--out", str(out),
                               "--no-progress", *extra], capsys)
        assert code == 0, err
        histories[name] = hist.read_history(out / hist.HISTORY).drop(columns="wall_s")
    import pandas as pd

    pd.testing.assert_frame_equal(histories["w1"], histories["dask"], check_exact=True)
