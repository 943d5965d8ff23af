"""Backends: Dask (a LocalCluster on 127.0.0.1) equals one process exactly; dead workers.

The kill hook (``COLAND_TEST_KILL_ON``, :data:`coland.tuning.problem.KILL_HOOK_ENV`)
makes a chosen evaluation's worker call ``os._exit(1)`` on its first attempt(s).
"""

import pickle

import numpy as np
import pandas as pd
import pytest

from coland.controllers.fuzzy import spec
from coland.tuning import optimize as opt
from coland.tuning.optimize import OptimizeError, Settings, optimize, read_history, resume
from coland.tuning.problem import F_FAIL, KILL_HOOK_ENV, WORKER_DIED, LandingProblem

SETTINGS = Settings(pop_size=4, n_gen=2, seed=5)
NO_WALL = list(opt.REPRODUCIBLE_COLUMNS)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory):
    from conftest import low_scenario

    out = tmp_path_factory.mktemp("backends") / "w1"
    return optimize([low_scenario()], SETTINGS, out, workers=1, progress=False)


def test_dask_local_history_equals_one_process(one_process, low, tmp_path):
    res = optimize([low], SETTINGS, tmp_path / "dask", workers=2, dask="local", progress=False)
    a = read_history(one_process.history)[NO_WALL]
    b = read_history(res.history)[NO_WALL]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    # the checkpoint holds no client or cluster; a resume in one process carries on
    with open(res.out / opt.CHECKPOINT, "rb") as fh:
        problem = pickle.load(fh)["algorithm"].problem
    assert problem._backend is None and problem.dask == "local"
    again = resume(res.out, more_gens=1, workers=1, progress=False)
    assert again.generations == 3 and again.n_eval == 12


def _population():
    rng = np.random.default_rng(7)
    X = spec.LOWER + rng.random((4, 10)) * (spec.UPPER - spec.LOWER)
    X[2] = spec.DEFAULT
    return X


@pytest.mark.parametrize("backend", [{"workers": 2}, {"workers": 2, "dask": "local"}],
                         ids=["pool", "dask"])
def test_a_dead_worker_is_retried_once_then_infeasible(backend, low, monkeypatch):
    X = _population()
    with LandingProblem([low], workers=1) as p:
        ref = p.evaluate_rows(X)
    # evaluation 1 dies once (retried: same result); evaluation 2 dies twice (infeasible)
    monkeypatch.setenv(KILL_HOOK_ENV, "1,2:2")
    with LandingProblem([low], **backend) as p:
        got = p.evaluate_rows(X)
        assert p.n_eval == 4
    for i in (0, 1, 3):
        np.testing.assert_array_equal(got[i].F, ref[i].F, f"row {i}: F")
        np.testing.assert_array_equal(got[i].G, ref[i].G, f"row {i}: G")
        assert got[i].reason == ref[i].reason
    assert got[2].reason == WORKER_DIED and not got[2].feasible
    assert got[2].x.tolist() == X[2].tolist()
    assert np.all(got[2].F == F_FAIL)


def test_optimisation_survives_a_dying_worker(low, tmp_path, monkeypatch):
    monkeypatch.setenv(KILL_HOOK_ENV, "0,3:2")
    res = optimize([low], Settings(pop_size=4, n_gen=1, seed=5), tmp_path / "o", workers=2,
                   progress=False)
    h = read_history(res.history)
    assert len(h) == 4
    assert h.loc[3, "reason"] == WORKER_DIED and not h.loc[3, "feasible"]
    assert WORKER_DIED not in h.loc[0, "reason"], "died once, retried, flown"


def test_the_hook_is_ignored_in_process(low, monkeypatch):
    monkeypatch.setenv(KILL_HOOK_ENV, "0:2")
    with LandingProblem([low], workers=1) as p:
        assert p.evaluate_rows(spec.DEFAULT[None, :])[0].reason != WORKER_DIED


def test_unreachable_scheduler_is_an_error_before_the_folder(low, tmp_path, quick_connect):
    with pytest.raises(OptimizeError, match=r"^dask tcp://127.0.0.1:1: cannot start or connect"):
        optimize([low], SETTINGS, tmp_path / "o", dask="tcp://127.0.0.1:1", progress=False)
    assert not (tmp_path / "o").exists()
