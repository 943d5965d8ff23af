"""The checkpoint as data: exact restore into a fresh NSGA-II, never a pickle on resume.

The exactness tests on a toy problem (no flights: milliseconds per generation) checkpoint and
restore at *every* generation of a run whose populations mix feasible individuals (ranked, with
crowding) and infeasible ones (neither), so every state the next generation reads is exercised;
the flown equivalents (2 + 2 == 4 straight) are in test_optimize.py.
"""

import json
import os
import pickle
import shutil
import sys

import numpy as np
import pytest
from pymoo.core.problem import Problem
from pymoo.termination.max_gen import MaximumGenerationTermination

from coland.tuning import checkpoint as ck
from coland.tuning import history as hist
from coland.tuning import legacy
from coland.tuning import optimize as opt
from coland.tuning.algorithm import Settings, make_algorithm
from coland.tuning.optimize import OptimizeError, load_algorithm, optimize, resume

NO_WALL = list(hist.REPRODUCIBLE_COLUMNS)


class Toy(Problem):
    """2 objectives, 2 constraints (about half the space infeasible), and the extra outputs the
    landing problem puts in pymoo's ``out`` (an array, a str object array, a float)."""

    def __init__(self):
        super().__init__(n_var=5, n_obj=2, n_ieq_constr=2, xl=0.0, xu=1.0, vtype=float)

    def _evaluate(self, X, out, *args, **kwargs):
        f1 = X[:, 0]
        g = 1.0 + 9.0 * X[:, 1:].mean(axis=1)
        out["F"] = np.column_stack([f1, g * (1.0 - np.sqrt(f1 / g))])
        out["G"] = np.column_stack([X[:, 1] - 0.6, 0.2 - X[:, 2]])
        out["raw"] = X[:, :3] * 2.0
        out["reason"] = np.array(["" if (x[1] <= 0.6 and x[2] >= 0.2) else "violated"
                                  for x in X], dtype=object)
        out["wall_s"] = X[:, 4] * 1e-3


def _fresh(seed=5, pop=12):
    algo = make_algorithm(Settings(pop_size=pop, n_gen=1000, seed=seed))
    algo.setup(Toy(), termination=MaximumGenerationTermination(1000), seed=seed)
    return algo


def _roundtrip(algo, path, settings=None):
    ck.write_checkpoint(algo, path, settings=settings)
    fresh = _fresh()
    return ck.restore(fresh, ck.read_checkpoint(path))


def _types(algo):
    return [{k: type(v).__name__ for k, v in ind.data.items()} for ind in algo.pop]


def test_restore_at_every_generation_equals_a_straight_run(tmp_path):
    straight, chained = _fresh(), _fresh()
    path = tmp_path / "ck.npz"
    saw_ranked = saw_unranked = False
    for gen in range(1, 31):
        straight.next()
        chained.next()
        np.testing.assert_array_equal(chained.off.get("X"), straight.off.get("X"))
        np.testing.assert_array_equal(chained.off.get("F"), straight.off.get("F"))
        meta, arrays = ck.algorithm_state(straight)
        chained = _roundtrip(chained, path)
        meta2, arrays2 = ck.algorithm_state(chained)
        assert json.dumps(meta2) == json.dumps(meta), f"generation {gen}: meta"
        assert sorted(arrays2) == sorted(arrays)
        for k in arrays:
            np.testing.assert_array_equal(arrays2[k], arrays[k], err_msg=f"gen {gen}: {k}")
        assert _types(chained) == _types(straight), "data values keep their types"
        assert chained.n_iter == straight.n_iter == gen + 1
        assert chained.evaluator.n_eval == straight.evaluator.n_eval
        if "has_rank" in arrays:
            saw_ranked |= bool(arrays["has_rank"].any())
            saw_unranked |= bool((~arrays["has_rank"]).any())
    assert saw_ranked and saw_unranked, "the run mixed ranked (feasible) and unranked members"
    assert chained.random_state.bit_generator.state == straight.random_state.bit_generator.state


def test_pymoo_never_draws_from_numpys_global_generator():
    """So the algorithm's own Generator is the whole random state to keep."""
    np.random.seed(1234)
    before = np.random.get_state()
    algo = _fresh()
    for _ in range(5):
        algo.next()
    after = np.random.get_state()
    assert before[0] == after[0] and np.array_equal(before[1], after[1])
    assert before[2:] == after[2:]


def test_a_fresh_algorithm_checkpoints_as_generation_zero(tmp_path):
    algo = _fresh()
    ck.write_checkpoint(algo, tmp_path / "ck.npz")
    c = ck.read_checkpoint(tmp_path / "ck.npz")
    assert c.generations_done == 0 and not c.meta["is_initialized"] and not c.arrays
    again = ck.restore(_fresh(), c)
    algo.next()
    again.next()
    np.testing.assert_array_equal(again.off.get("X"), algo.off.get("X"))


# --- the flown run's folder -----------------------------------------------------------------

@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    from tuning_support import low_scenario

    out = tmp_path_factory.mktemp("ck") / "straight"
    return optimize([low_scenario()], Settings(pop_size=4, n_gen=2, seed=11), out, workers=1,
                    progress=False)


def test_the_state_files_are_plain_data(straight):
    path = straight.out / ck.CHECKPOINT
    assert not (straight.out / ck.LEGACY_CHECKPOINT).exists(), "no pickle is written"
    with np.load(path, allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    assert all(a.dtype != object for a in members.values())
    meta = json.loads(str(members.pop("meta")[()]))
    assert meta["format"] == ck.FORMAT and meta["generations_done"] == 2
    assert meta["n_eval"] == 8 and meta["random_state"]["bit_generator"] == "PCG64"
    assert members["pop_X"].shape == (4, 10) and members["pop_G"].shape == (4, 12)
    state = json.loads((straight.out / opt.STATE).read_text())
    assert state["generations_done"] == 2


class _Evil:
    """Pickles to a call that writes ``marker``: what a hostile checkpoint.pkl would hold."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('pwned')",))


def _evil_pickle(path, marker):
    blob = {"format": "coland-optimize", "version": 1, "generations_done": 2,
            "algorithm": _Evil(marker)}
    path.write_bytes(pickle.dumps(blob))
    assert not marker.exists()


def test_a_malicious_pickle_is_never_executed_on_resume(straight, tmp_path, capsys):
    from tuning_support import cli_entry

    out = tmp_path / "received"
    shutil.copytree(straight.out, out)
    marker = tmp_path / "pwned"
    saved = (out / ck.CHECKPOINT).read_bytes()
    (out / ck.CHECKPOINT).unlink()
    _evil_pickle(out / ck.LEGACY_CHECKPOINT, marker)
    with pytest.raises(OptimizeError, match="pickled checkpoints are no longer read") as info:
        resume(out, more_gens=1, workers=1, progress=False)
    assert "\n" not in str(info.value)
    assert "python -m coland.tuning.legacy convert" in str(info.value), "the way out"
    code, _, err = cli_entry(["optimize", "--resume", str(out), "--gens", "1",
                              "--workers", "1", "--no-progress"], capsys)
    assert code == 2 and err.count("\n") == 1, err
    assert f"{out / ck.LEGACY_CHECKPOINT}: pickled checkpoints are no longer read" in err
    assert not marker.exists(), "the pickle did not run"
    # beside a checkpoint.npz, the pickle is ignored: the resume continues exactly
    (out / ck.CHECKPOINT).write_bytes(saved)
    res = resume(out, more_gens=1, workers=1, progress=False)
    assert res.generations == 3 and res.n_eval == 12
    assert not marker.exists()
    h = hist.read_history(res.history)
    assert h.iloc[:8][NO_WALL].equals(hist.read_history(straight.history)[NO_WALL])


def test_a_checkpoint_member_that_needs_pickle_is_refused(straight, tmp_path):
    out = tmp_path / "objects"
    shutil.copytree(straight.out, out)
    marker = tmp_path / "pwned"
    with np.load(out / ck.CHECKPOINT, allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    members["pop_X"] = np.array([_Evil(marker)], dtype=object)
    np.savez(out / ck.CHECKPOINT, **members)  # savez pickles the object array
    with pytest.raises(OptimizeError, match="cannot be read as a checkpoint archive"):
        resume(out, more_gens=1, workers=1, progress=False)
    assert not marker.exists()


@pytest.mark.parametrize("edit,match", [
    (lambda m, a: m.update(version=99), "version: expected 1, got 99"),
    (lambda m, a: m.update(n_iter=7), "n_iter: expected generations_done"),
    (lambda m, a: m["random_state"].update(bit_generator="MT19937"), "random_state"),
    (lambda m, a: a.update(pop_F=a["pop_F"][:2]), "pop_F: expected 4 rows"),
    (lambda m, a: a.update(extra=np.zeros(3)), "unknown member extra"),
    (lambda m, a: m["settings"].update(seed=12), "bred with other settings"),
])
def test_a_bad_checkpoint_is_one_line_naming_the_file(straight, tmp_path, edit, match):
    out = tmp_path / "bad"
    shutil.copytree(straight.out, out)
    with np.load(out / ck.CHECKPOINT, allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    meta = json.loads(str(members.pop("meta")[()]))
    edit(meta, members)
    np.savez(out / ck.CHECKPOINT, meta=np.array(json.dumps(meta)), **members)
    with pytest.raises(OptimizeError, match=match) as info:
        resume(out, more_gens=1, workers=1, progress=False)
    assert str(out / ck.CHECKPOINT) in str(info.value) and "\n" not in str(info.value)


def test_a_custom_controller_recorded_in_optimize_json_is_not_imported(straight, tmp_path):
    """The evaluations fly the fuzzy allocator whatever the recorded scenario's controller, so
    a received optimize.json naming ``os:system`` runs nothing either."""
    out = tmp_path / "custom"
    shutil.copytree(straight.out, out)
    marker = tmp_path / "pwned"
    state = json.loads((out / opt.STATE).read_text())
    ctl = state["scenarios"][0]["controller"]
    ctl["longitudinal"] = "os:system"
    ctl["custom"] = {"command": f"touch {marker}"}
    (out / opt.STATE).write_text(json.dumps(state))
    res = resume(out, more_gens=1, workers=1, progress=False)
    assert res.generations == 3 and not marker.exists()


def test_an_old_pickled_checkpoint_converts_for_its_owner_and_resumes_exactly(
        straight, tmp_path, monkeypatch):
    """A checkpoint.pkl of the ``coland.harness.tuning`` layout (its problem pickled under that
    module, with the backend attributes it owned then), converted knowingly with
    ``python -m coland.tuning.legacy convert DIR``, resumes as the run would have."""
    from coland.tuning import problem as problem_module

    out = tmp_path / "old"
    shutil.copytree(straight.out, out)
    _, algo, done = load_algorithm(out)
    problem = algo.problem
    old = {k: v for k, v in problem.__dict__.items() if k != "executor"}
    old.update(workers=2, dask=None, n_eval=8, _backend=None, _pending=[])
    cls = type(problem)
    monkeypatch.setitem(sys.modules, "coland.harness.tuning.problem", problem_module)
    monkeypatch.setattr(cls, "__module__", "coland.harness.tuning.problem")
    monkeypatch.setattr(cls, "__getstate__", lambda self: old)
    raw = pickle.dumps({"format": "coland-optimize", "version": 1, "generations_done": done,
                        "algorithm": algo}, protocol=pickle.HIGHEST_PROTOCOL)
    monkeypatch.undo()
    assert b"coland.harness.tuning.problem" in raw
    (out / ck.CHECKPOINT).unlink()
    (out / ck.LEGACY_CHECKPOINT).write_bytes(raw)
    with pytest.raises(OptimizeError, match="no longer read"):
        resume(out, more_gens=1, workers=1, progress=False)
    assert legacy.main(["convert", str(out)]) == 0
    assert not (out / ck.LEGACY_CHECKPOINT).exists() and (out / ck.CHECKPOINT).is_file()
    with np.load(out / ck.CHECKPOINT, allow_pickle=False) as z, \
            np.load(straight.out / ck.CHECKPOINT, allow_pickle=False) as y:
        for k in y.files:
            if k != "meta":
                np.testing.assert_array_equal(z[k], y[k], err_msg=k)
    res = resume(out, more_gens=1, workers=1, progress=False)
    assert res.generations == 3 and res.n_eval == 12
    h = hist.read_history(res.history)
    assert h.iloc[:8][NO_WALL].equals(hist.read_history(straight.history)[NO_WALL])


def test_convert_without_a_pickle_is_one_line(tmp_path, capsys):
    assert legacy.main(["convert", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "checkpoint.pkl: no such file" in err
    assert legacy.main([]) == 2


def test_the_conversion_command_runs_as_a_module(tmp_path):
    import subprocess

    res = subprocess.run([sys.executable, "-m", "coland.tuning.legacy", "convert",
                          str(tmp_path)], capture_output=True, text=True, timeout=120,
                         check=False, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert res.returncode == 2 and "no such file" in res.stderr
