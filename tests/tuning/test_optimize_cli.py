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
    code, stdout, err = _entry(["optimize", "--problem", "paper",
                                "--scenario", str(short_file), "--pop", "4",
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
    # after the resume the folder shows the total, not the first call's count
    assert state["generations_done"] == 2 and state["target_generations"] == 2
    assert state["settings"]["n_gen"] == 2
    assert [c["command"] for c in state["calls"]] == ["optimize", "resume"]
    code, stdout, err = _entry(["pareto", str(out), "--choose", "--no-runs"], capsys)
    assert code == 0, err
    assert "8 evaluations in 2 generation(s)" in stdout
    prov = json.loads((out / "chosen_params.json").read_text())["provenance"]
    assert prov["generations"] == 2 and prov["budget"]["generations"] == 2
    assert prov["budget"]["planned_generations"] == 2 and prov["budget"]["calls"] == 2
    assert " --gens 2 " in prov["optimize_command"] + " ", prov["optimize_command"]
    assert "--pop 4" in prov["optimize_command"] and "--seed 3" in prov["optimize_command"]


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


@pytest.mark.slow
def test_dask_local_run_equals_one_process(short_file, tmp_path, capsys):
    histories = {}
    for name, extra in (("w1", ["--workers", "1"]), ("dask", ["--dask", "local", "--workers",
                                                               "2"])):
        out = tmp_path / name
        code, _, err = _entry(["optimize", "--problem", "paper",
                               "--scenario", str(short_file), "--pop", "4",
                               "--gens", "1", "--seed", "3", "--out", str(out),
                               "--no-progress", *extra], capsys)
        assert code == 0, err
        histories[name] = hist.read_history(out / hist.HISTORY).drop(columns="wall_s")
    import pandas as pd

    pd.testing.assert_frame_equal(histories["w1"], histories["dask"], check_exact=True)


# --- --out that cannot be a folder ------------------------------------------------------------

@pytest.mark.parametrize("where,mentions", [
    ("file", "is a file, not a folder"),
    ("file/x", "cannot create it: {tmp}/file is a file, not a folder"),
    ("file/x/y", "cannot create it: {tmp}/file is a file, not a folder"),
])
def test_out_that_cannot_be_created_exits_2_with_one_line(where, mentions, tmp_path, capsys):
    (tmp_path / "file").write_text("keep")
    code, _, err = _entry(["optimize", "--out", str(tmp_path / where), "--pop", "4", "--gens",
                           "1", "--workers", "1", "--no-progress"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("coland: error: "), err
    assert mentions.format(tmp=tmp_path) in err, err
    assert (tmp_path / "file").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"], "nothing created"


# --- interrupts -------------------------------------------------------------------------------

def _interrupt_at_call(monkeypatch, n):
    """Ctrl-C at the ``n``-th population evaluation (1: during generation 1)."""
    from coland.tuning.problem import LandingProblem

    real, calls = LandingProblem._evaluate, []

    def evaluate(self, X, out, *args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real(self, X, out, *args, **kwargs)

    monkeypatch.setattr(LandingProblem, "_evaluate", evaluate)


def _straight(short_file, tmp_path, capsys, gens):
    ref = tmp_path / f"straight{gens}"
    code, _, err = _entry(["optimize", "--problem", "paper",
                           "--scenario", str(short_file), "--pop", "4", "--gens",
                           str(gens), "--seed", "3", "--workers", "1", "--out", str(ref),
                           "--no-progress", "--telemetry", "none"], capsys)
    assert code == 0, err
    return hist.read_history(ref / hist.HISTORY).drop(columns="wall_s")


@pytest.mark.parametrize("at_call,done", [(1, 0), (2, 1)])
def test_an_interrupt_prints_the_resume_command_and_it_loses_nothing(
        at_call, done, short_file, tmp_path, capsys, monkeypatch):
    """Ctrl-C during generation 1 (no checkpoint yet) or 2: the message names the exact
    command; running it finishes the run as an uninterrupted one would; a fresh start into the
    same --out is pointed to it."""
    import shlex

    import pandas as pd

    out = tmp_path / "opt"
    args = ["optimize", "--problem", "paper",
            "--scenario", str(short_file), "--pop", "4", "--gens", "2", "--seed",
            "3", "--workers", "1", "--out", str(out), "--no-progress", "--telemetry", "none"]
    _interrupt_at_call(monkeypatch, at_call)
    code, _, err = _entry(args, capsys)
    monkeypatch.undo()
    assert code == 130
    assert err.count("\n") == 1, err
    command = f"coland optimize --resume {shlex.quote(str(out))} --workers 1"
    assert err == (f"coland: interrupted: {out}: {done} of 2 generation(s) done; continue "
                   f"with `{command}`\n")
    code, _, err = _entry(args, capsys)
    assert code == 2 and f"continue it with `coland optimize --resume {out}`" in err, err
    if done == 0:
        code, _, err = _entry(["pareto", str(out)], capsys)
        assert code == 2 and err.count("\n") == 1, err
        assert f"continue it with `coland optimize --resume {out}`" in err, err
    code, stdout, err = _entry(shlex.split(command)[1:] + ["--no-progress"], capsys)
    assert code == 0, err
    assert "generations 2, evaluations 8" in stdout
    pd.testing.assert_frame_equal(hist.read_history(out / hist.HISTORY).drop(columns="wall_s"),
                                  _straight(short_file, tmp_path, capsys, 2), check_exact=True)


def test_an_interrupted_resume_continues_to_its_new_total(short_file, tmp_path, capsys,
                                                          monkeypatch):
    import pandas as pd

    out = tmp_path / "opt"
    code, _, err = _entry(["optimize", "--problem", "paper",
                           "--scenario", str(short_file), "--pop", "4", "--gens",
                           "1", "--seed", "3", "--workers", "1", "--out", str(out),
                           "--no-progress", "--telemetry", "none"], capsys)
    assert code == 0, err
    _interrupt_at_call(monkeypatch, 1)
    code, _, err = _entry(["optimize", "--resume", str(out), "--gens", "2", "--no-progress"],
                          capsys)
    monkeypatch.undo()
    assert code == 130 and "1 of 3 generation(s) done" in err, err
    assert f"continue with `coland optimize --resume {out}`" in err, err
    code, stdout, err = _entry(["optimize", "--resume", str(out), "--workers", "1",
                                "--no-progress"], capsys)
    assert code == 0 and "generations 3, evaluations 12" in stdout, err
    pd.testing.assert_frame_equal(hist.read_history(out / hist.HISTORY).drop(columns="wall_s"),
                                  _straight(short_file, tmp_path, capsys, 3), check_exact=True)


@pytest.mark.slow
def test_sigterm_stops_cleanly_and_the_resume_loses_nothing(short_file, tmp_path, capsys):
    """A real SIGTERM to ``coland optimize`` on a 2-process pool, after its first generation:
    exit 143, the resume command on stderr, no worker left behind; resuming one more
    generation gives the straight run's history."""
    import signal
    import time

    import pandas as pd

    out = tmp_path / "opt"
    proc = subprocess.Popen([str(COLAND), "optimize", "--problem", "paper",
                             "--scenario", str(short_file), "--pop",
                             "4", "--gens", "100", "--seed", "3", "--workers", "2", "--out",
                             str(out), "--no-progress", "--telemetry", "none"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not (out / "checkpoint.npz").exists():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no generation within 120 s"
            time.sleep(0.05)
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"coland: terminated (SIGTERM): {out}: "), err
    assert lines[0].endswith(f"continue with `coland optimize --resume {out} --workers 2`")
    assert workers, "the pool's processes were seen"
    deadline = time.monotonic() + 10
    while [p for p in workers if _alive(p)] and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)], "no worker process left behind"
    state = json.loads((out / hist.STATE).read_text())
    done = state["generations_done"]
    assert done >= 1 and f"{done} of 100 generation(s) done" in lines[0]
    code, _, err = _entry(["optimize", "--resume", str(out), "--gens", "1", "--workers", "1",
                           "--no-progress"], capsys)
    assert code == 0, err
    pd.testing.assert_frame_equal(hist.read_history(out / hist.HISTORY).drop(columns="wall_s"),
                                  _straight(short_file, tmp_path, capsys, done + 1),
                                  check_exact=True)


def _children(pid):
    """The pids of ``pid``'s child processes (from /proc)."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


# --- help -------------------------------------------------------------------------------------

def test_help_shows_every_default_and_the_cost_of_a_paper_scale_run(tmp_path):
    res = subprocess.run([str(COLAND), "optimize", "--help"], capture_output=True, text=True,
                         timeout=60, check=False, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    blocks: list[str] = []  # one per option: its line and the indented lines that follow
    for ln in res.stdout.split("Options:", 1)[1].splitlines():
        if ln.startswith("  -"):
            blocks.append(ln)
        elif blocks:
            blocks[-1] += " " + ln.strip()
    options = [b for b in blocks if "--help" not in b]
    assert len(options) == 22, blocks
    for b in options:
        assert "[default: " in b, b
    for shown in ("--pop INTEGER", "[default: 60]", "[default: 1000]", "[default: 15.0]",
                  "[default: 0.1]", "[default: 0.9]", "[default: pareto]"):
        assert shown in " ".join(res.stdout.split()), shown  # rewrapped
    text = " ".join(res.stdout.split())
    assert "[default: (the --problem's: scenario1.v1 (paper)" in text
    assert "[default: issue13]" in text
    assert "60 × 1000" in text and "bench/bench_tuning.py" in text and "2-core" in text
