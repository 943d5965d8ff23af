"""Run folders of an optimisation: the Pareto members (DIR/pareto) and --telemetry all (DIR/evals).

The "level" scenario (the tuning scenario with the three agents at the same height: no
consensus step, so no rise-time row) makes random vectors feasible, hence a real front. The
module's optimisation draws the figures; the other tests replace the figures (a second per
folder) by nothing, in this process (:func:`no_figures`), except the writer-pool test.
"""

import dataclasses
import json
import shutil

import numpy as np
import pandas as pd
import pytest

from coland.api import run_scenario
from coland.cli import main as cli  # noqa: F401 - before cli_tuning (it registers the commands)
from coland.harness.scenario import Scenario
from coland.tuning import history as hist
from coland.tuning import runs
from coland.tuning.history import least_violating, read_history
from coland.tuning.optimize import OptimizeError, Settings, optimize, resume

SETTINGS = Settings(pop_size=4, n_gen=1, seed=1)
NO_WALL = list(hist.REPRODUCIBLE_COLUMNS)
RUN_FILES = ("telemetry.csv", "manifest.json", "metrics.json", "figures/states.png",
             "figures/actuators.png", "figures/trajectory.png")


def level_scenario() -> Scenario:
    from tuning_support import low_scenario

    sc = low_scenario()
    agents = tuple(dataclasses.replace(a, altitude_m=35.0) for a in sc.agents)
    return sc.replace(name="level", agents=agents)


def _entry(argv, capsys):
    from tuning_support import cli_entry

    return cli_entry(argv, capsys)


def _x(row: pd.Series) -> np.ndarray:
    return row[list(hist.X_COLUMNS)].to_numpy(dtype=float)


def _partials(folder):
    return [p for p in folder.rglob("*") if p.name.endswith(".partial")]


@pytest.fixture
def no_figures(monkeypatch):
    """run_scenario draws no figures (in this process): the telemetry is the same."""
    from coland import api as run

    monkeypatch.setattr(run, "write_figures", lambda df, sc, folder: [])


@pytest.fixture(scope="module")
def level_opt(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "level"
    return optimize([level_scenario()], SETTINGS, out, workers=1, progress=False)


def test_pareto_folders_hold_each_members_flight(level_opt, tmp_path):
    front = level_opt.pareto
    assert len(front) >= 1 and front["feasible"].all(), "the level scenario has a front"
    root = level_opt.out / runs.PARETO_DIR
    ids = [runs.eval_dirname(e) for e in front["eval"]]
    assert sorted(p.name for p in root.iterdir()) == sorted(ids)
    for name in ids:
        for f in RUN_FILES:
            assert (root / name / "level" / f).is_file(), f"{name}/level/{f}"
    assert not _partials(level_opt.out)
    rep = level_opt.pareto_runs
    assert rep.fallback is None and sorted(rep.written) == sorted(front["eval"].tolist())
    # the bytes a fresh `coland run --params x` writes
    row = front.iloc[0]
    fresh = run_scenario(level_scenario(), out=tmp_path / "fresh", params=_x(row),
                         figures=False)
    got = (root / runs.eval_dirname(row["eval"]) / "level" / "telemetry.csv").read_bytes()
    assert got == (fresh.run_dir / "telemetry.csv").read_bytes()
    manifest = json.loads((root / ids[0] / "level" / "manifest.json").read_text())
    assert manifest["scenario"]["controller"]["longitudinal"] == "fuzzy"


def test_telemetry_all_writes_every_evaluation_and_the_same_history(level_opt, tmp_path,
                                                                  no_figures):
    out = tmp_path / "all"
    res = optimize([level_scenario()], SETTINGS, out, workers=1, progress=False,
                   telemetry="all")
    pd.testing.assert_frame_equal(read_history(level_opt.history)[NO_WALL],
                                  read_history(res.history)[NO_WALL], check_exact=True)
    evals = out / runs.EVALS_DIR
    assert sorted(p.name for p in evals.iterdir()) == [runs.eval_dirname(k) for k in range(4)]
    h = read_history(res.history)
    for _, r in h.iterrows():
        assert (evals / runs.eval_dirname(r["eval"]) / "level" / "telemetry.csv").is_file()
    # each member's Pareto folder holds its evaluation's flight, and the default run's bytes
    for ev in res.pareto["eval"]:
        name = runs.eval_dirname(ev)
        mine = (out / runs.PARETO_DIR / name / "level" / "telemetry.csv").read_bytes()
        assert mine == (evals / name / "level" / "telemetry.csv").read_bytes()
        assert mine == (level_opt.out / runs.PARETO_DIR / name / "level" /
                        "telemetry.csv").read_bytes()
    assert json.loads((out / hist.STATE).read_text())["telemetry"] == "all"
    # a resume keeps the setting: the new generation's folders are written too
    again = resume(out, more_gens=1, workers=1, progress=False)
    assert again.n_eval == 8 and len(list(evals.iterdir())) == 8
    assert not _partials(out)


def test_resume_keeps_none_and_an_old_state_file_resumes_as_pareto(tmp_path, no_figures):
    out = tmp_path / "none"
    res = optimize([level_scenario()], SETTINGS, out, workers=1, progress=False,
                   telemetry="none")
    assert res.pareto_runs is None and not (out / runs.PARETO_DIR).exists()
    resume(out, more_gens=1, workers=1, progress=False)
    assert not (out / runs.PARETO_DIR).exists(), "--telemetry none kept by the resume"
    state = json.loads((out / hist.STATE).read_text())
    del state["telemetry"]  # as written before the setting existed
    (out / hist.STATE).write_text(json.dumps(state))
    again = resume(out, more_gens=1, workers=1, progress=False)
    assert json.loads((out / hist.STATE).read_text())["telemetry"] == "pareto"
    names = sorted(p.name for p in (out / runs.PARETO_DIR).iterdir())
    assert names == sorted(runs.eval_dirname(e) for e in again.pareto["eval"])


def test_pareto_command_rewrites_what_is_missing(level_opt, tmp_path, capsys, no_figures):
    d = tmp_path / "copy"
    shutil.copytree(level_opt.out, d)
    root = d / runs.PARETO_DIR
    members = sorted(p.name for p in root.iterdir())
    gone, kept = members[0], members[1:]
    shutil.rmtree(root / gone)
    (root / (gone + ".partial") / "junk").mkdir(parents=True)  # a killed writer's leftover
    (root / "000999").mkdir()  # no longer on the front
    stamp = {m: (root / m / "level" / "telemetry.csv").stat().st_mtime_ns for m in kept}
    code, out, err = _entry(["pareto", str(d), "--workers", "1", "--no-progress"], capsys)
    assert code == 0, err
    assert sorted(p.name for p in root.iterdir()) == members
    assert f"pareto run folders: {root}: {len(members)} member(s); 1 written, " \
           f"{len(kept)} already complete, 1 stale removed" in out
    for m in kept:
        assert (root / m / "level" / "telemetry.csv").stat().st_mtime_ns == stamp[m]
    assert (root / gone / "level" / "telemetry.csv").read_bytes() == (
        level_opt.out / runs.PARETO_DIR / gone / "level" / "telemetry.csv").read_bytes()
    assert not _partials(d), "the killed writer's leftover is gone"
    code, out, err = _entry(["pareto", str(d), "--workers", "1", "--no-progress"], capsys)
    assert code == 0 and "0 written" in out, err
    code, out, _ = _entry(["pareto", str(d), "--no-runs"], capsys)
    assert code == 0 and "pareto run folders" not in out


def test_no_feasible_writes_the_least_violating(low, tmp_path, capsys, no_figures):
    out = tmp_path / "infeasible"
    res = optimize([low], SETTINGS, out, workers=1, progress=False)
    assert res.pareto.empty
    lv = int(least_violating(read_history(res.history))["eval"])
    assert [p.name for p in (out / runs.PARETO_DIR).iterdir()] == [
        f"{runs.LEAST_VIOLATING}{runs.eval_dirname(lv)}"]
    assert res.pareto_runs.fallback == "no-feasible"
    code, stdout, err = _entry(["pareto", str(out), "--workers", "1", "--no-progress"],
                               capsys)
    assert code == 0, err
    assert f"no feasible evaluation: the least-violating one (eval {lv}) stands in" in stdout
    assert "0 written, 1 already complete" in stdout


def test_interrupt_leaves_no_folder(level_opt, monkeypatch, tmp_path, no_figures):
    """Ctrl-C while the second scenario of a member flies: neither the member nor a partial."""
    sc = level_scenario()
    two = [sc, sc]
    calls = []
    real = runs.run_scenario

    def flaky(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(runs, "run_scenario", flaky)
    history = read_history(level_opt.history)
    with pytest.raises(KeyboardInterrupt):
        runs.write_pareto_runs(tmp_path, history, two, workers=1, progress=False)
    assert list((tmp_path / runs.PARETO_DIR).iterdir()) == []
    assert len(calls) == 2


@pytest.mark.slow
def test_writer_pool_writes_the_same_bytes_as_this_process(level_opt, tmp_path):
    """Two spawn processes (figures drawn there) write what this process wrote."""
    sc = level_scenario()
    front = level_opt.pareto.head(2)
    jobs = [runs.Job(eval=int(r["eval"]), final=tmp_path / runs.eval_dirname(r["eval"]),
                     x=_x(r)) for _, r in front.iterrows()]
    report = runs.WriteReport(root=tmp_path)
    with runs.Writer([sc], workers=2) as w:
        w.write(jobs, report)
    assert sorted(report.written) == sorted(j.eval for j in jobs) and not report.errors
    for j in jobs:
        for f in RUN_FILES:
            assert (j.final / "level" / f).is_file()
        ref = level_opt.out / runs.PARETO_DIR / j.final.name / "level" / "telemetry.csv"
        assert (j.final / "level" / "telemetry.csv").read_bytes() == ref.read_bytes()
    with runs.Writer([sc], workers=2) as w:  # complete: nothing flown (no pool started)
        assert w.write(jobs, runs.WriteReport(root=tmp_path)).skipped == [j.eval for j in jobs]


def test_duplicate_scenarios_get_numbered_folders():
    sc = level_scenario()
    assert runs.scenario_dirnames([sc, sc, sc.replace(name="b")]) == ["level", "level-2", "b"]


def test_invalid_telemetry_is_a_click_error(tmp_path, capsys):
    code, _, err = _entry(["optimize", "--telemetry", "some", "--out", str(tmp_path / "o")],
                          capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("coland: error: "), err
    assert "--telemetry" in err and "'some' is not one of 'pareto', 'all', 'none'" in err
    assert not (tmp_path / "o").exists()
    code, _, err = _entry(["optimize", "--resume", str(tmp_path), "--telemetry", "all"], capsys)
    assert code == 2 and "--telemetry: cannot be given with --resume" in err, err
    with pytest.raises(OptimizeError, match="telemetry: expected one of pareto, all"):
        optimize([level_scenario()], SETTINGS, tmp_path / "p", telemetry="most")


def test_cli_telemetry_choices_match_the_module():
    from coland.cli import tuning as cli_tuning

    assert cli_tuning._TELEMETRY == runs.TELEMETRY_MODES
    assert cli_tuning._TELEMETRY[0] == runs.DEFAULT_TELEMETRY
