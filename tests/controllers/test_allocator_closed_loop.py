"""The fuzzy allocator in the loop: scenario1 with the default vector, and its telemetry."""

from __future__ import annotations

import numpy as np
import pytest

from coland.api import RunResult, write_run
from coland.controllers.fuzzy import engine, spec, surface
from coland.controllers.fuzzy.config import params_vector
from coland.records.telemetry_csv import read_telemetry


def _written(tmp_path_factory, shipped_flights, name: str) -> RunResult:
    """The shipped flight ``name`` written as a run folder (no figures)."""
    out = tmp_path_factory.mktemp("runs") / name
    flight = shipped_flights[name]
    write_run(flight, out, figures=False)
    return RunResult(flight.scenario, flight.telemetry, flight.metrics, flight.manifest, out,
                     flight)


@pytest.fixture(scope="module")
def fuzzy_run(tmp_path_factory, shipped_flights):
    return _written(tmp_path_factory, shipped_flights, "scenario1")


def test_shipped_scenario1_flies_the_fuzzy_allocator_with_the_default_vector(fuzzy_run):
    fz = fuzzy_run.scenario.controller
    assert fz.longitudinal == "fuzzy", "scenario1 flies the paper's controller"
    assert params_vector(fz.fuzzy.params) == spec.DEFAULT.tolist(), "with the default vector"


def test_actuators_stay_in_range_and_nothing_is_nan(fuzzy_run):
    df = fuzzy_run.telemetry
    num = df.select_dtypes("number").drop(columns=["h_cons_m"])  # NaN without coordination
    assert not num.isna().any().any(), "no NaN anywhere in the fuzzy run's telemetry"
    assert df["tvc_deg"].abs().max() <= 15.0, "|δT| within the paper's Figure 4 range (±15°)"
    assert df["elevator_deg"].abs().max() <= 20.0, "|δe| within the Table 2 limit (±20°)"
    assert fuzzy_run.metrics["fleet"]["landed_all"], "every agent lands"


@pytest.fixture(scope="module")
def exact_run(tmp_path_factory, shipped_flights):
    """scenario1.v1: the same flight on the exact engine (v1 pins backend = "fast")."""
    return _written(tmp_path_factory, shipped_flights, "scenario1.v1")


def _logged(run: RunResult):
    """Per FIS: its definition, its sampled sets and the CSV's inputs and output."""
    df = read_telemetry(run.run_dir / "telemetry.csv")
    blocks = spec.split(np.array([params_vector(run.scenario.controller.fuzzy.params)]))
    for fis, cols in ((spec.TVC, ("fis_tvc_in1", "fis_tvc_in2", "fis_tvc_out_deg")),
                      (spec.ELEVATOR, ("fis_ele_in1", "fis_ele_in2", "fis_ele_out_deg"))):
        yield (fis, blocks, spec.sample(fis, blocks[fis.name]), df[cols[0]].to_numpy(),
               df[cols[1]].to_numpy(), df[cols[2]].to_numpy())


def test_logged_fis_values_equal_the_engine_re_evaluated_offline(exact_run):
    """The exact engine (scenario1.v1, backend = "fast"): the CSV's output is bit for bit the
    engine's output for the CSV's inputs."""
    assert exact_run.scenario.controller.fuzzy.backend == "fast"
    for fis, _, s, x1, x2, logged in _logged(exact_run):
        rows = np.zeros(len(x1), dtype=np.int64)
        again = engine.evaluate(s, x1, x2, rows=rows)
        np.testing.assert_array_equal(
            again, logged,
            err_msg=f"{fis.name}: the CSV's output is the engine's output for the CSV's inputs")
        assert np.abs(again).max() > 0.0, f"{fis.name}: the allocator actually works"


def test_logged_fis_values_equal_the_surface_re_evaluated_offline(fuzzy_run):
    """The default backend (surface, scenario1): the CSV's output is bit for bit the surface
    re-evaluated offline on the CSV's inputs (a table's values do not depend on which tiles
    were built first), and within issue 13's 0.01° of the exact engine (test_surface.py)."""
    assert fuzzy_run.scenario.controller.fuzzy.backend == "surface"
    for fis, blocks, s, x1, x2, logged in _logged(fuzzy_run):
        rows = np.zeros(len(x1), dtype=np.int64)
        table = surface.Surface([(fis, blocks[fis.name][0])], s)
        again = table.evaluate(x1, x2, np.empty(len(x1)), rows)
        np.testing.assert_array_equal(
            again, logged,
            err_msg=f"{fis.name}: the CSV's output is the surface's output for the CSV's inputs")
        exact = engine.evaluate(s, x1, x2, rows=rows)
        assert np.abs(again - exact).max() <= 0.01, f"{fis.name}: within 0.01° of the engine"
        assert np.abs(again).max() > 0.0, f"{fis.name}: the allocator actually works"


def test_fis_inputs_are_the_documented_deviations(fuzzy_run):
    df = fuzzy_run.telemetry
    d = df[df["status"] == "flying"]
    # both FIS see the same flight-path deviation; ḣ deviation ≈ V·(γ deviation in rad)
    np.testing.assert_array_equal(d["fis_tvc_in2"], d["fis_ele_in1"],
                                  err_msg="γ − γ_cmd feeds both FIS")
    approx = d["speed_mps"] * np.radians(d["fis_tvc_in2"])
    assert np.abs(d["fis_tvc_in1"] - approx).max() < 0.05, "ḣ − ḣ_cmd ≈ V (γ − γ_cmd) [m/s]"
