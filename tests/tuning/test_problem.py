"""The pymoo problem: evaluations, failures as infeasible evaluations, worker-count invariance,
everything through pymoo's ``out``."""

import math
import pickle

import numpy as np
import pytest
from pymoo.core.evaluator import Evaluator
from pymoo.core.population import Population

from coland.analysis import requirements as cons
from coland.controllers.fuzzy import spec
from coland.tuning.evaluation import F_FAIL, evaluate_one
from coland.tuning.executors import (
    DaskExecutor,
    InProcessExecutor,
    PoolExecutor,
    make_executor,
)
from coland.tuning.problem import (
    OUT_KEYS,
    LandingProblem,
    evaluations,
    population_evaluations,
)


def test_evaluation_f_is_the_fleet_effort(low):
    from coland.api import run_scenario

    e = evaluate_one(spec.DEFAULT, [low], {})
    m = run_scenario(low, write=False, params=spec.DEFAULT).metrics["fleet"]
    assert e.F.tolist() == [m["J1_total"], m["J2_total"]], "F = eq. 8 summed over agents"
    assert e.G.shape == (cons.N_CONSTR,)
    assert set(e.raw) == set(cons.NAMES)
    assert e.feasible == (e.reason == ""), "an infeasible evaluation always says why"


def test_two_scenarios_sum_f_and_take_the_max_of_g(low):
    one = evaluate_one(spec.DEFAULT, [low], {})
    two = evaluate_one(spec.DEFAULT, [low, low.replace(name="again")], {})
    np.testing.assert_array_equal(two.F, 2 * one.F, "J summed over the scenarios")
    np.testing.assert_array_equal(two.G, one.G, "max over identical flights is the flight")


def test_crashing_flight_is_infeasible_with_its_reason(low):
    import dataclasses

    strict = low.replace(limits=dataclasses.replace(low.limits, max_sink_rate_mps=0.01))
    e = evaluate_one(spec.DEFAULT, [strict], {})
    assert not e.feasible
    assert e.reason.startswith("not landed:") and "crash_sink_rate" in e.reason, e.reason
    assert np.all(e.G >= cons.G_FAIL)
    assert np.all(np.isfinite(e.F))


def test_impossible_x_is_an_infeasible_evaluation_not_an_exception(low):
    x = spec.DEFAULT.copy()
    x[0] = math.nan  # the simulation refuses it: the exception becomes the reason
    e = evaluate_one(x, [low], {})
    assert not e.feasible
    assert e.reason.startswith("error: ScenarioError:") and "\n" not in e.reason, e.reason
    assert e.F.tolist() == [F_FAIL, F_FAIL]
    assert np.all(e.G == cons.G_FAIL)


def _random(n, seed):
    rng = np.random.default_rng(seed)
    return spec.LOWER + rng.random((n, 10)) * (spec.UPPER - spec.LOWER)


def _same(a, b):
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.G, b.G)
    np.testing.assert_array_equal([a.raw[k] for k in cons.NAMES], [b.raw[k] for k in cons.NAMES])
    assert a.reason == b.reason and a.feasible == b.feasible


def test_problem_evaluates_a_population_in_order_through_out(low):
    X = _random(3, 3)
    X[1] = spec.DEFAULT
    out = LandingProblem([low]).evaluate(X, return_as_dictionary=True)
    assert out["F"].shape == (3, 2) and out["G"].shape == (3, cons.N_CONSTR)
    assert set(OUT_KEYS) <= set(out), "the reason, raw values and wall time go through out"
    assert out["raw"].shape == (3, cons.N_CONSTR) and out["wall_s"].shape == (3,)
    evals = evaluations(X, out)
    assert [e.x.tolist() for e in evals] == X.tolist(), "one evaluation per row, in row order"
    for e, x in zip(evals, X, strict=True):
        _same(e, evaluate_one(x, [low], {}))
        assert e.wall_s > 0.0


def test_pymoos_evaluator_stores_the_evaluations_on_the_individuals(low):
    """The driver's path: pymoo's Evaluator sets every out key on the population."""
    X = _random(2, 5)
    pop = Population.new("X", X)
    Evaluator().eval(LandingProblem([low]), pop)
    got = population_evaluations(pop)
    for e, x in zip(got, X, strict=True):
        _same(e, evaluate_one(x, [low], {}))
    assert [ind.get("reason") for ind in pop] == [e.reason for e in got]


@pytest.mark.slow  # ~2.9 s (spawns a pool)
def test_results_do_not_depend_on_the_worker_count(low):
    X = _random(4, 7)
    X[2] = spec.DEFAULT
    res = {}
    for w in (1, 2):
        with make_executor(w) as ex:
            res[w] = LandingProblem([low], executor=ex).evaluate(X, return_as_dictionary=True)
    for k in ("F", "G", "raw"):
        np.testing.assert_array_equal(res[1][k], res[2][k], f"{k}: 1 vs 2 workers, bit for bit")
    assert res[1]["reason"].tolist() == res[2]["reason"].tolist()


def test_make_executor_and_bad_arguments(low):
    assert isinstance(make_executor(1), InProcessExecutor)
    assert isinstance(make_executor(2), PoolExecutor)
    assert isinstance(make_executor(2, dask="local"), DaskExecutor)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match=rf"workers: expected an integer >= 1, got {bad!r}"):
            make_executor(bad)
    with pytest.raises(ValueError, match="dask: expected 'local' or a scheduler address"):
        make_executor(2, dask=" ")
    with pytest.raises(ValueError, match="at least one scenario"):
        LandingProblem([])


def test_the_problem_pickles_without_its_executor(low):
    ex = PoolExecutor(2)  # never started: pickling must not need it
    p = pickle.loads(pickle.dumps(LandingProblem([low], executor=ex)))
    assert isinstance(p.executor, InProcessExecutor) and p.scenarios == (low,)


def test_a_problem_pickled_with_its_backend_loads_and_evaluates(low):
    """Checkpoints from before the injected executor: the problem owned workers, dask, a
    running count and pending evaluations (and, earlier, a ``_pool``)."""
    state = LandingProblem([low]).__dict__.copy()
    del state["executor"]
    state.update(workers=2, dask="local", n_eval=8, _backend=None, _pending=[], _pool=None)
    old = LandingProblem.__new__(LandingProblem)
    old.__setstate__(state)
    for key in ("workers", "dask", "n_eval", "_backend", "_pending", "_pool"):
        assert not hasattr(old, key), key
    x = spec.DEFAULT[None, :]
    _same(evaluations(x, old.evaluate(x, return_as_dictionary=True))[0],
          evaluate_one(spec.DEFAULT, [low], {}))
