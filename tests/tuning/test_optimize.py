"""NSGA-II driver: files, exact floats, resume equality (2 + 2 == 4), worker invariance."""

import json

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
    """The CSV holds the pymoo population's values bit for bit: every member of the
    checkpointed population is a history row, X and F identical."""
    _, algo, done = opt.load_algorithm(straight.out)
    assert done == 4 and len(algo.pop) == 4
    h = read_history(straight.out / opt.HISTORY)
    X = h[list(hist.X_COLUMNS)].to_numpy()
    F = h[list(hist.F_COLUMNS)].to_numpy()
    for x, f in zip(algo.pop.get("X"), algo.pop.get("F"), strict=True):
        rows = np.flatnonzero((X == x).all(axis=1))
        assert len(rows) >= 1, "a population member is a history row"
        assert any(np.array_equal(F[r], f) for r in rows)


@pytest.mark.slow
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


@pytest.mark.slow
def test_resume_drops_rows_written_after_the_checkpoint(low, tmp_path):
    out = tmp_path / "killed"
    optimize([low], Settings(pop_size=4, n_gen=1, seed=2), out, workers=1, progress=False)
    h = read_history(out / opt.HISTORY)
    junk = h.assign(generation=2)  # as if killed after appending generation 2's rows
    junk.to_csv(out / opt.HISTORY, mode="a", header=False, index=False, lineterminator="\n")
    res = resume(out, more_gens=1, workers=1, progress=False)
    h2 = read_history(res.history)
    assert len(h2) == 8 and h2["eval"].tolist() == list(range(8))


@pytest.mark.slow
def test_resume_drops_a_row_cut_by_a_kill(low, tmp_path):
    """A hard kill while a generation's rows were appended leaves part of a row; the resume
    keeps the checkpoint's count of rows and rewrites the rest exactly."""
    straight = optimize([low], Settings(pop_size=4, n_gen=2, seed=2), tmp_path / "s",
                        workers=1, progress=False)
    out = tmp_path / "cut"
    optimize([low], Settings(pop_size=4, n_gen=1, seed=2), out, workers=1, progress=False)
    with open(out / opt.HISTORY, "a", encoding="utf-8") as fh:
        fh.write("1,4,0.5")  # the start of a row, generation field short, no newline
    res = resume(out, more_gens=1, workers=1, progress=False)
    a = read_history(straight.history)[NO_WALL]
    b = read_history(res.history)[NO_WALL]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    text = (out / opt.HISTORY).read_text()
    assert text.count("\n") == 9 and "1,4,0.5\n" not in text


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


def test_out_must_be_new_and_resume_needs_an_optimisation_folder(low, tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(OptimizeError, match="not an empty folder"):
        optimize([low], SETTINGS, tmp_path / "full", workers=1, progress=False)
    with pytest.raises(OptimizeError, match="no optimize.json"):
        resume(tmp_path / "full", workers=1, progress=False)


@pytest.mark.parametrize("make,match", [
    (lambda d: (d / "f").write_text("keep") and d / "f", "f: is a file, not a folder"),
    (lambda d: (d / "f").write_text("keep") and d / "f" / "x",
     "x: cannot create it: .*f is a file, not a folder"),
])
def test_out_that_cannot_be_a_folder_is_refused_before_any_work(low, tmp_path, make, match):
    out = make(tmp_path)
    with pytest.raises(OptimizeError, match=match) as info:
        optimize([low], SETTINGS, out, workers=1, progress=False)
    assert "\n" not in str(info.value)
    assert (tmp_path / "f").read_text() == "keep"


def test_an_optimisation_folder_as_out_points_to_resume(straight, low):
    with pytest.raises(OptimizeError, match="is an optimisation folder already; continue it "
                                            "with `coland optimize --resume "):
        optimize([low], SETTINGS, straight.out, workers=1, progress=False)


@pytest.mark.slow
def test_a_run_stopped_before_its_first_generation_resumes_as_a_fresh_start(low, tmp_path,
                                                                           monkeypatch):
    """Interrupted during generation 1 (no checkpoint yet): ``resume`` starts it from its seed,
    and the result equals the straight run."""
    from coland.tuning.problem import LandingProblem

    real = LandingProblem._evaluate

    def interrupted(self, X, out, *a, **k):
        raise KeyboardInterrupt

    out = tmp_path / "early"
    monkeypatch.setattr(LandingProblem, "_evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        optimize([low], Settings(pop_size=4, n_gen=2, seed=11), out, workers=1,
                 progress=False)
    assert (out / opt.STATE).is_file() and not (out / opt.CHECKPOINT).exists()
    monkeypatch.setattr(LandingProblem, "_evaluate", real)
    with pytest.raises(OptimizeError, match="continue it with `coland optimize --resume"):
        optimize([low], Settings(pop_size=4, n_gen=2, seed=11), out, workers=1,
                 progress=False)
    res = resume(out, more_gens=2, workers=1, progress=False)
    assert res.generations == 2 and res.n_eval == 8
    h = read_history(res.history)[NO_WALL]
    ref = optimize([low], Settings(pop_size=4, n_gen=2, seed=11), tmp_path / "ref",
                   workers=1, progress=False)
    pd.testing.assert_frame_equal(h, read_history(ref.history)[NO_WALL], check_exact=True)


def test_resume_records_the_total_in_optimize_json(straight, tmp_path):
    import shutil

    out = tmp_path / "more"
    shutil.copytree(straight.out, out)
    resume(out, more_gens=1, workers=1, progress=False)
    state = json.loads((out / opt.STATE).read_text())
    assert state["generations_done"] == 5 and state["target_generations"] == 5
    assert state["settings"]["n_gen"] == 5, "the planned total, as a straight run's setting"
    assert [c["command"] for c in state["calls"]] == ["optimize", "resume"]
    assert state["calls"][1]["from_generation"] == 4 and state["calls"][1]["backend"]
