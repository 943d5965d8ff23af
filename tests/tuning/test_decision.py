"""Operating-point choice on the Pareto front: order, oscillation test, fallbacks, files, CLI."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from coland.cli import tuning as cli_tuning
from coland.controllers.fuzzy import spec
from coland.records.params import load_params
from coland.tuning import decision as dec
from coland.tuning import history as hist
from coland.tuning import oscillation as osc
from coland.tuning.decision import DecisionError, choose, load_run, rank_front
from coland.tuning.oscillation import CandidateCheck, OscillationCriteria, reversals

COLAND = Path(sys.executable).parent / "coland"

# (J1, J2, feasible): evals 0..6. Front = 0, 1, 2, 3 (5 is dominated by 1, 4 and 6 infeasible)
POINTS = [(1.0, 9.0, True), (2.0, 3.0, True), (4.0, 1.5, True), (8.0, 1.0, True),
          (0.5, 0.5, False), (3.0, 4.0, True), (0.1, 20.0, False)]


def _history(points=POINTS) -> pd.DataFrame:
    rows = []
    for k, (j1, j2, feas) in enumerate(points):
        x = spec.DEFAULT.copy()
        x[0] = spec.LOWER[0] + (spec.UPPER[0] - spec.LOWER[0]) * (k + 1) / 10
        rec = {"generation": 1 + k // 4, "eval": k}
        rec.update(zip(hist.X_COLUMNS, x, strict=True))
        rec.update(F_J1=j1, F_J2=j2)
        rec.update({c: (-0.5 if feas else 0.2 * (k + 1)) for c in hist.G_COLUMNS})
        rec.update({c: 0.0 for c in hist.RAW_COLUMNS})
        rec.update(feasible=feas, reason="" if feas else "violated: h_dev", wall_s=0.1)
        rows.append(rec)
    return pd.DataFrame(rows, columns=list(hist.HISTORY_COLUMNS))


def _folder(tmp_path: Path, points=POINTS, pareto: bool = True) -> Path:
    from tuning_support import low_scenario

    d = tmp_path / "opt"
    d.mkdir()
    h = _history(points)
    h.to_csv(d / hist.HISTORY, index=False, lineterminator="\n")
    if pareto:
        hist.pareto_front(h).to_csv(d / hist.PARETO, index=False, lineterminator="\n")
    state = {"seed": 7, "generations_done": int(h["generation"].max()),
             "scenarios": [low_scenario().to_dict()]}
    (d / hist.STATE).write_text(json.dumps(state))
    return d


def _fake_check(oscillating: set[int], flown: list[int]):
    """A flight check that says 'oscillates' for the evals in ``oscillating``."""
    def check(x, scenarios, eval_index, criteria):
        flown.append(eval_index)
        agent = osc.AgentCheck("s", "A1", "landed", 10, 3 if eval_index in oscillating else 0, 0)
        j = dict(enumerate(POINTS))[eval_index]
        return CandidateCheck(eval=eval_index, agents=(agent,), landed=True,
                              oscillates=eval_index in oscillating, J1=j[0], J2=j[1])
    return check


def test_reversals_count_with_hysteresis():
    assert reversals(np.array([0.0, 0.4, -0.4, 0.3]), 0.5) == 0, "ripple inside the band"
    assert reversals(np.array([0.0, 1.0, 0.2, 0.9]), 0.5) == 0, "one side only"
    assert reversals(np.array([1.0, -1.0]), 0.5) == 1
    assert reversals(np.sin(np.linspace(0, 4 * np.pi, 200)), 0.5) == 3, "two periods"
    assert reversals(np.array([np.nan, 1.0, np.nan, -1.0]), 0.5) == 1


def test_assess_flight_window_and_verdict():
    t = np.arange(0.0, 40.0, 0.05)
    h = np.linspace(60.0, 0.0, t.size)
    q = np.where(t > 30.0, np.sin(2 * np.pi * 0.5 * t), 0.0)  # oscillates in the last 10 s
    df = pd.DataFrame({"agent": "A1", "time_s": t, "h_m": h, "q_degps": 2 * q,
                       "hdot_mps": -1.5, "hdot_ref_mps": -1.5, "status": "flying"})
    df.loc[df.index[-1], "status"] = "landed"
    [a] = osc.assess_flight(df, "s")
    assert a.q_reversals >= 2 and a.hdot_reversals == 0 and a.termination == "landed"
    early = df.assign(q_degps=np.where(t < 10.0, 2 * np.sin(2 * np.pi * 0.5 * t), 0.0))
    [b] = osc.assess_flight(early, "s")
    assert b.q_reversals == 0, "oscillation above 30 m / before the window is not counted"


def test_chosen_is_lowest_cost_non_oscillating_front_point(tmp_path):
    run = load_run(_folder(tmp_path))
    assert sorted(run.front["eval"]) == [0, 1, 2, 3]
    flown: list[int] = []
    # costs: 0 -> 10, 1 -> 5, 2 -> 5.5, 3 -> 9: eval 1 is cheapest but oscillates
    d = choose(run, check=_fake_check({1}, flown))
    assert flown == [1, 2], "tried in J1+J2 order, stopped at the first good one"
    assert d.eval == 2 and d.fallback is None
    assert d.eval in set(run.front["eval"])
    good = run.front[~run.front["eval"].isin([1])]
    assert d.row["F_J1"] + d.row["F_J2"] == (good["F_J1"] + good["F_J2"]).min()


def test_all_oscillating_takes_the_fewest_reversals(tmp_path):
    run = load_run(_folder(tmp_path))
    d = choose(run, check=_fake_check({0, 1, 2, 3}, []))
    assert d.fallback == dec.ALL_OSCILLATE and d.eval == 1
    assert "oscillate" in d.notes[-1]


@pytest.mark.parametrize("method", dec.METHODS)
def test_every_method_orders_the_whole_front(tmp_path, method):
    run = load_run(_folder(tmp_path))
    order, _ = rank_front(run.front, method)
    assert sorted(order.tolist()) == list(range(len(run.front)))
    d = choose(run, method=method, check=_fake_check(set(), []))
    assert d.eval in set(run.front["eval"]) and d.method == method


def test_pseudo_weights_first_is_pymoos_pick(tmp_path):
    from pymoo.mcdm.pseudo_weights import PseudoWeights

    run = load_run(_folder(tmp_path))
    F = run.front[list(hist.F_COLUMNS)].to_numpy(float)
    for w in ((0.5, 0.5), (0.9, 0.1), (0.1, 0.9)):
        order, _ = rank_front(run.front, "pseudo-weights", w)
        assert order[0] == PseudoWeights(np.array(w)).do(F)


def test_empty_front_falls_back_to_the_least_violating(tmp_path, capsys):
    pts = [(1.0, 1.0, False), (2.0, 2.0, False), (0.5, 3.0, False)]
    d = _folder(tmp_path, pts)
    run = load_run(d)
    assert run.front.empty
    dn = choose(run, check=lambda *a: pytest.fail("no flight in the fallback"))
    assert dn.fallback == hist.NO_FEASIBLE and dn.eval == 0, "G = 0.2 is the smallest violation"
    code, out, err = _entry(["pareto", str(d), "--choose"], capsys)
    assert code == 0, err
    assert "fallback no-feasible" in out and "least-violating" in out
    assert "no feasible evaluation" in err
    x, prov = load_params(d / "chosen_params.json")
    assert prov["fallback"] == "no-feasible" and prov["feasible"] is False
    assert any("least-violating" in n for n in prov["notes"])


def test_missing_pareto_csv_is_recomputed(tmp_path):
    run = load_run(_folder(tmp_path, pareto=False))
    assert sorted(run.front["eval"]) == [0, 1, 2, 3]
    assert any("recomputed" in n for n in run.notes)


def _entry(argv, capsys):
    from tuning_support import cli_entry

    return cli_entry(argv, capsys)


def test_cli_choose_flies_writes_params_and_figure(tmp_path, capsys, monkeypatch):
    """Real flights of the low scenario; eval 0 is made to oscillate by patching the test."""
    real = osc.check_candidate

    def check(x, scenarios, eval_index, criteria):
        ck = real(x, scenarios, eval_index, criteria)
        return ck if eval_index != 1 else CandidateCheck(
            eval=1, agents=ck.agents, landed=True, oscillates=True, J1=ck.J1, J2=ck.J2)

    monkeypatch.setattr(dec, "check_candidate", check)
    d = _folder(tmp_path)
    out_file = tmp_path / "chosen.json"
    code, out, err = _entry(["pareto", str(d), "--choose", "--out", str(out_file),
                             "--no-runs"], capsys)  # run folders: test_runs.py
    assert code == 0, err
    assert (d / "pareto.png").stat().st_size > 0
    assert "checked eval 1: oscillates" in out
    x, prov = load_params(out_file)
    run = load_run(d)
    row = run.front.set_index("eval").loc[prov["eval"]]
    np.testing.assert_array_equal(x, row[list(hist.X_COLUMNS)].to_numpy(float))
    assert prov["eval"] != 1 and prov["method"] == "lowest-cost" and prov["seed"] == 7
    assert prov["optimisation_folder"] == d.name, "the folder's name, not a path of this machine"
    assert prov["generations"] == 2 and prov["budget"]["generations"] == 2
    assert prov["budget"]["n_evaluations"] == len(run.history) and prov["code"]
    assert "coland pareto" in prov["command"] and prov["date_utc"]
    assert prov["optimize_command"].startswith("coland optimize --scenario")
    assert "--seed 7" in prov["optimize_command"]
    # the file flies: coland run --params (short run, no figures)
    res = subprocess.run([str(COLAND), "run", "scenario1", "--params", str(out_file),
                          "--duration", "2", "--no-figures", "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r" / "telemetry.csv").is_file()


def test_cli_without_choose_prints_front_and_draws(tmp_path, capsys):
    d = _folder(tmp_path)
    code, out, err = _entry(["pareto", str(d), "--no-runs"], capsys)
    assert code == 0, err
    assert "front of 4" in out and (d / "pareto.png").is_file()
    assert not (d / "chosen_params.json").exists()


@pytest.mark.parametrize("make,args,mentions", [
    (lambda p: p / "nowhere", [], "no such optimisation folder"),
    (lambda p: p, [], "no history.csv"),
    (lambda p: _folder(p), ["--out", "x.json"], "--out: only with --choose"),
    (lambda p: _folder(p), ["--method", "magic"], "'magic' is not one of"),
])
def test_cli_bad_input_one_line_exit_2(tmp_path, capsys, make, args, mentions):
    code, out, err = _entry(["pareto", str(make(tmp_path)), *args], capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("coland: error: "), err
    assert mentions in err, err


def test_cli_empty_history_exit_2(tmp_path, capsys):
    d = tmp_path / "o"
    d.mkdir()
    (d / hist.HISTORY).write_text(",".join(hist.HISTORY_COLUMNS) + "\n")
    code, _, err = _entry(["pareto", str(d)], capsys)
    assert code == 2 and "no evaluations" in err and err.count("\n") == 1


def test_cli_method_list_matches_the_module():
    assert cli_tuning._PARETO_METHODS == dec.METHODS


def test_pareto_figure_marks_the_chosen_point():
    from coland.plots.pareto import pareto_figure

    h = _history()
    h.loc[6, ["F_J1", "F_J2"]] = 1.0e12  # a failed flight: not placed
    fig = pareto_figure(h, hist.pareto_front(h), chosen=h.iloc[2], fail_value=1.0e12)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "chosen (eval 2)" in labels and "Pareto front (4)" in labels
    assert any("1 failed" in s for s in labels)


def test_criteria_defaults_are_documented():
    c = OscillationCriteria()
    assert (c.window_h_m, c.q_band_degps, c.hdot_band_mps, c.max_reversals) == (
        30.0, 0.5, 0.05, 1)
    with pytest.raises(DecisionError, match="method"):
        rank_front(pd.DataFrame(), "nope")
