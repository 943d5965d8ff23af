"""coland optimize with an issue-13 problem: reference, columns, hypervolume, resume, choice."""

import json

import numpy as np
import pandas as pd
import pytest
from tuning_support import cli_entry

from coland.records.params import load_params
from coland.tuning import history as hist
from coland.tuning.optimize import OptimizeError, Settings, load_algorithm, optimize, resume
from coland.tuning.problem_spec import ProblemSpec

SETTINGS = Settings(pop_size=4, n_gen=2, seed=3)


def _spec(low):
    d = low.to_dict()
    d["faults"] = [{"agent": "A2", "actuator": "elevator", "kind": "loss_of_effectiveness",
                    "loss_fraction": 0.3, "below_height_m": 25.0}]
    d["name"] = "scenario1_low-fault"
    return ProblemSpec(decision="extended", tracking=True, samples=(d,), groups=(0,))


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    from tuning_support import low_scenario

    low = low_scenario()
    out = tmp_path_factory.mktemp("problem") / "straight"
    res = optimize([low], Settings(pop_size=4, n_gen=3, seed=3), out, workers=1,
                   progress=False, telemetry="none", problem=_spec(low))
    return res


def test_the_run_records_its_problem_and_the_hand_tuned_reference(straight):
    state = json.loads((straight.out / hist.STATE).read_text())
    p = state["problem"]
    assert p["decision"] == "extended" and p["tracking"] is True and len(p["samples"]) == 1
    ref = p["reference"]
    assert len(ref["x"]) == 14 and ref["landed"] in (0.0, 1.0)
    assert np.array(ref["flights"]).shape == (2, 3), "nominal and sample: J1, J2, ISE_h"
    assert ref["F"] == pytest.approx(np.array(ref["flights"])[0, :2].tolist())
    h = hist.read_history(straight.history)
    assert list(h.columns) == list(hist.history_columns(_spec_cols()))
    assert h["x_k_q_s"].between(0.0, 2.0).all() and h["x_gamma_lead_s"].between(0, 3).all()
    # hypervolume: one value per generation, never decreasing (the front only improves)
    per_gen = h.groupby("generation")["hv"]
    assert (per_gen.nunique() == 1).all()
    hv = per_gen.first().to_numpy()
    assert np.all(hv >= 0) and np.all(np.diff(hv) >= 0)
    feas = h[h["feasible"]]
    assert (feas["G_tracking"] <= 0).all() and (feas["G_robust"] <= 0).all()


def _spec_cols():
    return ProblemSpec(decision="extended", tracking=True, samples=({},), groups=(0,))


@pytest.mark.slow  # ~3.7 s; the paper problem's resume equality stays in the default suite
def test_two_plus_one_resumed_generations_equal_three_straight(straight, low, tmp_path):
    out = tmp_path / "resumed"
    optimize([low], SETTINGS, out, workers=1, progress=False, telemetry="none",
             problem=_spec(low))
    again = resume(out, more_gens=1, workers=1, progress=False)
    cols = [c for c in hist.history_columns(_spec_cols()) if c != "wall_s"]
    a = hist.read_history(straight.history)[cols]
    b = hist.read_history(again.history)[cols]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    _, algo, _ = load_algorithm(out)
    assert algo.problem.n_var == 14 and algo.problem.spec.reference is not None


def test_a_bad_problem_record_refuses_the_resume_in_one_line(straight, tmp_path):
    import shutil

    out = tmp_path / "bad"
    shutil.copytree(straight.out, out)
    state = json.loads((out / hist.STATE).read_text())
    state["problem"]["score"] = "max"
    (out / hist.STATE).write_text(json.dumps(state))
    with pytest.raises(OptimizeError, match=r"optimize.json: problem: score: expected one of"):
        resume(out, more_gens=1, workers=1, progress=False)


def test_pareto_choose_without_gate_writes_the_ten_and_the_scenario_fields(straight, capsys,
                                                                          tmp_path):
    import shutil

    out = tmp_path / "opt"
    shutil.copytree(straight.out, out)
    code, stdout, err = cli_entry(["pareto", str(out), "--choose", "--no-gate", "--no-runs"],
                                  capsys)
    assert code == 0, stdout + err  # with no feasible evaluation: the least-violating one
    x, prov = load_params(out / "chosen_params.json")
    assert x.shape == (10,)
    assert set(prov["scenario_fields"]) == {"controller.fuzzy.k_q_s",
                                            "controller.fuzzy.k_h_degpm",
                                            "coordination.gamma_lead_s",
                                            "controller.fuzzy.tvc_ref_thrust_n"}
    assert prov["problem"]["decision"] == "extended" and prov["problem"]["n_samples"] == 1
    assert "--no-gate" in prov["command"] and (out / "pareto.png").is_file()
    assert "--decision extended --robust none --score mean --tracking --no-lag-bound" in \
        prov["optimize_command"]


def test_gate_only_with_choose(straight, capsys):
    code, _, err = cli_entry(["pareto", str(straight.out), "--gate", "--no-runs"], capsys)
    assert code == 2 and "--gate: only with --choose" in err


def test_cli_problem_options_reach_optimize_json_and_resume_refuses_them(tmp_path, capsys):
    from importlib import resources

    text = resources.files("coland.scenarios").joinpath("scenario1.v2.toml").read_text()
    short = tmp_path / "short.toml"  # the extended vector's T_ref needs moment allocation (v2)
    short.write_text(text.replace("duration_s = 320.0", "duration_s = 20.0"))
    out = tmp_path / "cli"
    code, stdout, err = cli_entry(["optimize", "--problem", "issue13", "--robust", "none",
                                   "--scenario", str(short), "--pop", "4", "--gens", "1",
                                   "--workers", "1", "--telemetry", "none", "--out", str(out),
                                   "--no-progress"], capsys)
    assert code == 0, stdout + err
    p = json.loads((out / hist.STATE).read_text())["problem"]
    assert (p["decision"], p["robust"], p["tracking"], p["samples"]) == (
        "extended", "none", True, [])
    assert p["reference"]["ise_h"] > 0
    state = json.loads((out / hist.STATE).read_text())
    assert state["initial"]["names"] == ["tuned", "hand-tuned"], "issue13 starts from both"
    code, _, err = cli_entry(["optimize", "--problem", "issue13", "--scenario", "scenario1.v1",
                              "--out", str(tmp_path / "v1"), "--no-progress"], capsys)
    assert code == 2 and 'tvc_ref_thrust_n needs allocation = "moment"' in err
    assert not (tmp_path / "v1").exists()
    code, _, err = cli_entry(["optimize", "--resume", str(out), "--problem", "paper"], capsys)
    assert code == 2 and "--problem: cannot be given with --resume" in err


@pytest.mark.slow
def test_dask_local_history_of_an_issue13_problem_equals_one_process(straight, low, tmp_path):
    sp = _spec(low)
    a = optimize([low], SETTINGS, tmp_path / "one", workers=1, progress=False,
                 telemetry="none", problem=sp)
    b = optimize([low], SETTINGS, tmp_path / "dask", workers=2, dask="local", progress=False,
                 telemetry="none", problem=sp)
    cols = [c for c in hist.history_columns(_spec_cols()) if c != "wall_s"]
    pd.testing.assert_frame_equal(hist.read_history(a.history)[cols],
                                  hist.read_history(b.history)[cols], check_exact=True)


def test_the_lag_bound_measures_the_gates_peak_hdot_lag_against_the_hand_tuned(low, tmp_path):
    """lag_bound: the reference records the hand-tuned vector's peak |ḣ − ḣ_ref| per nominal
    scenario; an evaluation's raw_hdot_lag is its own over that (exactly 1 for the hand-tuned
    vector itself), G_lag = raw / 1.01 − 1 (the gate's slack), and a feasible row holds it."""
    from coland.api import simulate
    from coland.controllers.fuzzy import spec
    from coland.tuning import gate
    from coland.tuning.problem_spec import LAG_SLACK, hand_tuned_x, with_extras
    from coland.tuning.robust import evaluate_spec, hdot_lag

    assert LAG_SLACK == gate.SLACK
    sp = ProblemSpec(decision="extended", tracking=True, lag_bound=True)
    res = optimize([low], Settings(pop_size=4, n_gen=2, seed=5), tmp_path / "lag", workers=1,
                   progress=False, telemetry="none", problem=sp, initial=("hand-tuned",))
    state = json.loads((res.out / hist.STATE).read_text())
    ref = state["problem"]["reference"]
    x_hand = hand_tuned_x(sp, low)
    flown = simulate(with_extras(low, sp, x_hand), params=spec.HAND_TUNED)
    assert ref["hdot_lags"] == [hdot_lag(flown.telemetry)] and ref["hdot_lags"][0] > 0
    h = hist.read_history(res.history)
    assert {"G_lag", "raw_hdot_lag"} <= set(h.columns)
    assert h["raw_hdot_lag"].iloc[0] == 1.0, "row 0 is the hand-tuned vector (--initial)"
    from coland.analysis.requirements import G_FAIL

    finite = h[np.isfinite(h["raw_hdot_lag"]) & (h["G_lag"] < G_FAIL)]  # a failed flight: G_FAIL
    assert len(finite) >= 4
    assert np.allclose(finite["G_lag"], finite["raw_hdot_lag"] / LAG_SLACK - 1.0, rtol=0,
                       atol=1e-12)
    assert (h.loc[h["feasible"], "G_lag"] <= 0).all()
    sp_rec = from_json_problem(state)
    lazy = x_hand.copy()
    lazy[11] /= 3.0  # k_h: a third of the guidance gain, a lazier altitude loop
    ev = evaluate_spec(lazy, [low], sp_rec)
    assert ev.raw["hdot_lag"] != 1.0 and ev.G[-1] == pytest.approx(
        ev.raw["hdot_lag"] / LAG_SLACK - 1.0)


def from_json_problem(state):
    from coland.tuning.problem_spec import from_json

    return from_json(state["problem"], "optimize.json: problem")
