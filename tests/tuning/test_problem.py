"""The pymoo problem: evaluations, failures as infeasible evaluations, worker-count invariance."""

import math

import numpy as np
import pytest

from coland.analysis import requirements as cons
from coland.controllers.fuzzy import spec
from coland.tuning.problem import F_FAIL, LandingProblem, evaluate_one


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


def test_problem_evaluates_a_population_in_order(low):
    rng = np.random.default_rng(3)
    X = spec.LOWER + rng.random((3, 10)) * (spec.UPPER - spec.LOWER)
    with LandingProblem([low], workers=1) as p:
        out = p.evaluate(X, return_as_dictionary=True)
        evals = p.take_evaluations()
    assert out["F"].shape == (3, 2) and out["G"].shape == (3, cons.N_CONSTR)
    assert [e.x.tolist() for e in evals] == X.tolist(), "one evaluation per row, in row order"
    np.testing.assert_array_equal(out["F"], [e.F for e in evals])


def test_results_do_not_depend_on_the_worker_count(low):
    rng = np.random.default_rng(7)
    X = spec.LOWER + rng.random((4, 10)) * (spec.UPPER - spec.LOWER)
    X[2] = spec.DEFAULT
    res = {}
    for w in (1, 2):
        with LandingProblem([low], workers=w) as p:
            res[w] = p.evaluate(X, return_as_dictionary=True)
    for k in ("F", "G"):
        np.testing.assert_array_equal(res[1][k], res[2][k], f"{k}: 1 vs 2 workers, bit for bit")


def test_workers_must_be_a_positive_integer(low):
    with pytest.raises(ValueError, match="workers: expected an integer >= 1, got 0"):
        LandingProblem([low], workers=0)
    with pytest.raises(ValueError, match="at least one scenario"):
        LandingProblem([], workers=1)
