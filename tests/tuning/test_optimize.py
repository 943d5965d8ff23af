"""NSGA-II driver: files, exact floats, resume equality (2 + 2 == 4), worker invariance."""

import json
import pickle

import numpy as np
import pandas as pd
import pytest

from coland.controllers.fuzzy import spec
from coland.tuning import history as hist
from coland.tuning import optimize as opt
from coland.tuning.history import pareto_front, read_history
from coland.tuning.optimize import OptimizeError, Settings, optimize, resume

SETTINGS = Settings(pop_size=4, n_gen=4, seed=11)
NO_WALL = list(hist.REPRODUCIBLE_COLUMNS)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    from tuning_support import low_scenario

    out = tmp_path_factory.mktemp("opt") / "straight"
    return optimize([low_scenario()], SETTINGS, out, workers=1, progress=False)


def test_files_and_history_rows(straight):
    out = straight.out
    for name in (opt.HISTORY, opt.CHECKPOINT, opt.STATE, opt.PARETO):
        assert (out / name).is_file(), f"{name} written"
    h = read_history(out / opt.HISTORY)
    assert list(h.columns) == list(hist.HISTORY_COLUMNS)
    assert len(h) == straight.n_eval == 16, "4 evaluations per generation x 4 generations"
    assert h["generation"].tolist() == [g for g in (1, 2, 3, 4) for _ in range(4)]
    assert h["eval"].tolist() == list(range(16))
    assert (h.loc[~h["feasible"], "reason"] != "").all(), "every infeasible row says why"
    state = json.loads((out / opt.STATE).read_text())
    assert state["generations_done"] == 4 and state["finished"] and state["seed"] == 11


def test_history_floats_are_exact(straight):
    """The CSV holds the pymoo population's values bit for bit."""
    with open(straight.out / opt.CHECKPOINT, "rb") as fh:
        algo = pickle.load(fh)["algorithm"]
    h = read_history(straight.out / opt.HISTORY)
    last = h[h["generation"] == 4]
    X = last[list(hist.X_COLUMNS)].to_numpy()
    F = last[list(hist.F_COLUMNS)].to_numpy()
    off = algo.off  # the offspring of generation 4, in evaluation order
    np.testing.assert_array_equal(off.get("X"), X)
    np.testing.assert_array_equal(off.get("F"), F)


def test_resume_two_plus_two_equals_four_straight(straight, low, tmp_path):
    out = tmp_path / "resumed"
    first = optimize([low], Settings(pop_size=4, n_gen=2, seed=11), out, workers=2,
                     progress=False)
    assert first.generations == 2
    again = resume(out, more_gens=2, workers=1, progress=False)
    assert again.generations == 4 and again.n_eval == 16
    a = read_history(straight.history)[NO_WALL]
    b = read_history(again.history)[NO_WALL]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    pd.testing.assert_frame_equal(straight.pareto[NO_WALL], again.pareto[NO_WALL],
                                  check_exact=True)


def test_resume_drops_rows_written_after_the_checkpoint(low, tmp_path):
    out = tmp_path / "killed"
    optimize([low], Settings(pop_size=4, n_gen=1, seed=2), out, workers=1, progress=False)
    h = read_history(out / opt.HISTORY)
    junk = h.assign(generation=2)  # as if killed after appending generation 2's rows
    junk.to_csv(out / opt.HISTORY, mode="a", header=False, index=False, lineterminator="\n")
    res = resume(out, more_gens=1, workers=1, progress=False)
    h2 = read_history(res.history)
    assert len(h2) == 8 and h2["eval"].tolist() == list(range(8))


def test_resume_of_a_finished_run_without_gens_does_nothing(straight, tmp_path):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(straight.out, out)
    res = resume(out, workers=1, progress=False)
    assert res.generations == 4 and res.n_eval == 16


def test_pareto_front_keeps_non_dominated_feasible_rows():
    rows = pd.DataFrame({c: 0.0 for c in hist.HISTORY_COLUMNS}, index=range(5))
    rows["eval"] = range(5)
    rows["x_" + spec.NAMES[0]] = [1.0, 2.0, 3.0, 4.0, 5.0]
    rows["F_J1"] = [1.0, 2.0, 3.0, 0.5, 2.0]
    rows["F_J2"] = [3.0, 2.0, 3.0, 0.1, 1.0]
    rows["feasible"] = [True, True, True, False, True]
    front = pareto_front(rows)
    assert front["eval"].tolist() == [0, 4], "(3,3) and (2,2) dominated; infeasible ignored"


@pytest.mark.parametrize("field,value,match", [
    ("pop_size", 1, "pop_size: expected an integer >= 2"),
    ("n_gen", 0, "n_gen: expected an integer >= 1"),
    ("eta_c", 0.0, r"eta_c: expected a number in \[1.0, 100.0\]"),
    ("prob_mutation_var", 1.5, r"prob_mutation_var: expected a number in \[0.0, 1.0\]"),
    ("seed", -1, "seed: expected an integer >= 0"),
])
def test_invalid_settings_name_the_field(field, value, match):
    with pytest.raises(OptimizeError, match=match):
        Settings(**{field: value}).check()


def test_out_must_be_new_and_resume_needs_a_checkpoint(low, tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(OptimizeError, match="not an empty folder"):
        optimize([low], SETTINGS, tmp_path / "full", workers=1, progress=False)
    with pytest.raises(OptimizeError, match="no checkpoint.pkl"):
        resume(tmp_path / "full", workers=1, progress=False)


def test_a_checkpoint_from_before_the_layout_resumes(straight, tmp_path, monkeypatch):
    """Its problem pickled as ``coland.harness.tuning.problem.LandingProblem``, with the
    backend attributes the problem owned then (workers, dask, n_eval, _backend, _pending)."""
    import shutil
    import sys

    from coland.tuning import problem as problem_module
    from coland.tuning.checkpoint import CHECKPOINT

    out = tmp_path / "old"
    shutil.copytree(straight.out, out)
    blob = pickle.loads((out / CHECKPOINT).read_bytes())
    problem = blob["algorithm"].problem
    old = {k: v for k, v in problem.__dict__.items() if k != "executor"}
    old.update(workers=2, dask=None, n_eval=16, _backend=None, _pending=[])
    cls = type(problem)
    monkeypatch.setitem(sys.modules, "coland.harness.tuning.problem", problem_module)
    monkeypatch.setattr(cls, "__module__", "coland.harness.tuning.problem")
    monkeypatch.setattr(cls, "__getstate__", lambda self: old)
    raw = pickle.dumps(blob, protocol=pickle.HIGHEST_PROTOCOL)
    monkeypatch.undo()
    assert b"coland.harness.tuning.problem" in raw
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(raw)
    (out / CHECKPOINT).write_bytes(raw)
    res = resume(out, more_gens=1, workers=1, progress=False)
    assert res.generations == 5 and res.n_eval == 20
    h = read_history(res.history)
    pd.testing.assert_frame_equal(h.iloc[:16][NO_WALL],
                                  read_history(straight.history)[NO_WALL], check_exact=True)
