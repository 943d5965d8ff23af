"""Backends: Dask (a LocalCluster on 127.0.0.1) equals one process exactly; dead workers.

Worker death is injected by the ``dying_executor`` fixture (conftest, ``worker_faults.py``):
the chosen evaluation's task exits its worker process (``os._exit(1)``) on its first
attempt(s); nothing in the library reads a test hook.
"""

import json
import multiprocessing
import os
import signal
import time

import numpy as np
import pandas as pd
import pytest

from coland.controllers.fuzzy import spec
from coland.tuning import history as hist
from coland.tuning.checkpoint import CHECKPOINT
from coland.tuning.evaluation import F_FAIL, WORKER_DIED, FlyScenarios
from coland.tuning.executors import InProcessExecutor, PoolExecutor
from coland.tuning.optimize import OptimizeError, Settings, load_algorithm, optimize, resume
from coland.tuning.problem import LandingProblem, evaluations

SETTINGS = Settings(pop_size=4, n_gen=2, seed=5)
NO_WALL = list(hist.REPRODUCIBLE_COLUMNS)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory):
    from tuning_support import low_scenario

    out = tmp_path_factory.mktemp("backends") / "w1"
    return optimize([low_scenario()], SETTINGS, out, workers=1, progress=False)


@pytest.mark.slow
def test_dask_local_history_equals_one_process(one_process, low, tmp_path):
    res = optimize([low], SETTINGS, tmp_path / "dask", workers=2, dask="local", progress=False)
    a = hist.read_history(one_process.history)[NO_WALL]
    b = hist.read_history(res.history)[NO_WALL]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    # the checkpoint holds no executor (client, cluster or pool); optimize.json names the
    # backend; a resume in one process carries on
    blob = (res.out / CHECKPOINT).read_bytes()
    assert b"distributed" not in blob and b"coland.tuning.executors" not in blob
    with np.load(res.out / CHECKPOINT, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files), "plain data"
    _, algo, _ = load_algorithm(res.out)
    assert isinstance(algo.problem.executor, InProcessExecutor)
    state = json.loads((res.out / hist.STATE).read_text())
    assert state["backend"] == {"dask": "local", "workers": 2}
    again = resume(res.out, more_gens=1, workers=1, progress=False)
    assert again.generations == 3 and again.n_eval == 12


def _population():
    rng = np.random.default_rng(7)
    X = spec.LOWER + rng.random((4, 10)) * (spec.UPPER - spec.LOWER)
    X[2] = spec.DEFAULT
    return X


def _evaluate(problem, X):
    return evaluations(X, problem.evaluate(X, return_as_dictionary=True))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pool", "dask"])
def test_a_dead_worker_is_retried_once_then_infeasible(kind, low, dying_executor):
    X = _population()
    ref = _evaluate(LandingProblem([low]), X)
    # evaluation 1 dies once (retried: same result); evaluation 2 dies twice (infeasible)
    ex = dying_executor(kind, {1: 1, 2: 2})
    got = _evaluate(LandingProblem([low], executor=ex), X)
    # 1 dies on its first attempt and is flown on its retry. 2 dies on its retry, alone: its
    # first attempt either started and died, or it was lost unstarted with 1's dying worker
    # (1 died as 0 finished and 2 was queued: seen in CI), which counts as its first death
    # too, since a broken pool does not tell whose task killed it.
    assert ex.attempts_at(1) == 2, "1: died, flown on its retry"
    assert ex.attempts_at(2) in (1, 2), "2: died (or lost with 1), died on its retry"
    for i in (0, 1, 3):
        np.testing.assert_array_equal(got[i].F, ref[i].F, f"row {i}: F")
        np.testing.assert_array_equal(got[i].G, ref[i].G, f"row {i}: G")
        assert got[i].reason == ref[i].reason
    assert got[2].reason == WORKER_DIED and not got[2].feasible
    assert got[2].x.tolist() == X[2].tolist()
    assert np.all(got[2].F == F_FAIL)


@pytest.mark.slow
def test_optimisation_survives_a_dying_worker(one_process, low, tmp_path, dying_executor):
    ex = dying_executor("pool", {0: 1, 3: 2})
    res = optimize([low], Settings(pop_size=4, n_gen=1, seed=5), tmp_path / "o", executor=ex,
                   progress=False)
    h = hist.read_history(res.history)
    assert len(h) == 4
    assert h.loc[3, "reason"] == WORKER_DIED and not h.loc[3, "feasible"]
    assert WORKER_DIED not in h.loc[0, "reason"], "died once, retried, flown"
    # the other rows are generation 1 of the same seed in one process, exactly
    ref = hist.read_history(one_process.history)
    pd.testing.assert_frame_equal(h.loc[:2, NO_WALL], ref.loc[:2, NO_WALL], check_exact=True)


def _gone(pid, timeout_s=30.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if pid not in {p.pid for p in multiprocessing.active_children()}:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.slow
def test_a_pool_worker_killed_between_batches_is_replaced(low):
    X = _population()
    ref = _evaluate(LandingProblem([low]), X)
    with PoolExecutor(2) as ex:
        problem = LandingProblem([low], executor=ex)
        _evaluate(problem, X[:2])
        pids = ex.worker_pids()
        assert len(pids) == 2, pids
        os.kill(pids[0], signal.SIGKILL)
        assert _gone(pids[0])
        got = _evaluate(problem, X)
        assert pids[0] not in ex.worker_pids()
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_array_equal(g.F, r.F)
        np.testing.assert_array_equal(g.G, r.G)
        assert g.reason == r.reason


def test_an_interrupt_terminates_the_running_evaluations(low):
    from worker_faults import SlowOrInterrupt

    X = _population()
    task = SlowOrInterrupt(FlyScenarios((low,)), slow=X[0].tobytes(), interrupt=X[1].tobytes())
    with PoolExecutor(2) as ex:
        ex.map(FlyScenarios((low,)), X[2:])  # both processes started
        pids = ex.worker_pids()
        assert len(pids) == 2, pids
        t0 = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            ex.map(task, X)
        assert time.monotonic() - t0 < 60.0, "the 120 s evaluation was not waited for"
        assert all(_gone(pid, 5.0) for pid in pids), "the running evaluation was terminated"


def test_unreachable_scheduler_is_an_error_before_the_folder(low, tmp_path, quick_connect):
    with pytest.raises(OptimizeError, match=r"^dask tcp://127.0.0.1:1: cannot start or connect"):
        optimize([low], SETTINGS, tmp_path / "o", dask="tcp://127.0.0.1:1", progress=False)
    assert not (tmp_path / "o").exists()
