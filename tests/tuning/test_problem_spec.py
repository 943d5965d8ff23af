"""Issue-13 problems (tuning/problem_spec.py, tuning/robust.py): records, scoring, columns, HV."""

import math

import numpy as np
import pytest

from coland.controllers.fuzzy import spec
from coland.harness.scenario import load_scenario
from coland.tuning import history as hist
from coland.tuning.evaluation import evaluate_one
from coland.tuning.problem_spec import (
    HV_REF_POINT,
    PAPER,
    PRESETS,
    ProblemError,
    ProblemSpec,
    decision_of,
    from_json,
    hand_tuned_x,
    make_spec,
    with_extras,
)
from coland.tuning.robust import combine, evaluate_spec, ise_h, score


def test_a_record_without_problem_is_the_paper_and_a_spec_round_trips():
    assert from_json(None, "optimize.json: problem") is PAPER
    assert PAPER.is_paper and PAPER.names == spec.NAMES and not PAPER.extra_constraints
    sp = ProblemSpec(decision="extended", score="p95", tracking=True,
                     samples=({"name": "x"},), groups=(0,), reference={"ise_h": 1.0})
    back = from_json(sp.to_json(), "p")
    assert back == sp and not back.is_paper
    assert back.extra_constraints == ("tracking", "robust")
    lag = ProblemSpec(decision="extended", tracking=True, lag_bound=True,
                      samples=({"name": "x"},), groups=(0,))
    assert from_json(lag.to_json(), "p") == lag
    assert lag.extra_constraints == ("tracking", "lag", "robust")
    cols = hist.history_columns(lag)
    assert "G_lag" in cols and "raw_hdot_lag" in cols and "raw_hdot_lag" not in \
        hist.history_columns(back)
    assert back.names[-4:] == ("k_q_s", "k_h_degpm", "gamma_lead_s", "tvc_ref_thrust_n")
    assert back.lower.shape == back.upper.shape == (14,) and np.all(back.lower < back.upper)


@pytest.mark.parametrize(("doc", "msg"), [
    ({"decision": "wide"}, r"p: decision: expected one of paper, extended, got 'wide'"),
    ({"score": "max"}, r"p: score: expected one of mean, p95"),
    ({"tracking_slack": 0.5}, r"p: tracking_slack: expected a number >= 1"),
    ({"tracking_slack": math.nan}, r"p: tracking_slack"),
    ({"colour": 1}, r"p: unknown field 'colour'"),
    ({"samples": [{}], "groups": []}, r"p: samples: one group index per sample"),
    ([1, 2], r"p: expected a table, got list"),
])
def test_bad_problem_records_are_one_line_errors_naming_the_field(doc, msg):
    with pytest.raises(ProblemError, match=msg):
        from_json(doc, "p")


def test_the_shipped_robust_set_is_drawn_deterministically_per_base_scenario():
    s1 = load_scenario("scenario1")
    a = make_spec([s1], robust="issue13")
    b = make_spec([s1], robust="issue13")
    assert a == b, "same scenarios, same samples (drawn from the files' seeds)"
    assert a.groups == (0, 0, 0), "scenario2's samples are left out without scenario2"
    assert [d["faults"] for d in a.samples][-1][0]["loss_fraction"] == 0.5
    assert a.samples[0] != a.samples[1], "two different turbulence samples"
    assert PRESETS["issue13"]["scenarios"] == ("scenario1.v2", "scenario2.v2")
    assert PRESETS["paper"]["scenarios"] == ("scenario1.v1",), "what tuned.json was tuned on"


def test_the_cli_default_problem_is_the_documented_one():
    from coland.cli import tuning as cli
    from coland.tuning.problem_spec import DEFAULT_PRESET

    assert cli._DEFAULT_PRESET == DEFAULT_PRESET and set(cli._PRESETS) == set(PRESETS)


def test_extras_are_written_into_the_scenario_fields(low):
    sp = ProblemSpec(decision="extended")
    x = np.concatenate([spec.HAND_TUNED, [1.25, 0.45, 2.0, 210.0]])
    sc = with_extras(low, sp, x)
    assert sc.controller.fuzzy.k_q_s == 1.25 and sc.controller.fuzzy.k_h_degpm == 0.45
    assert sc.coordination.gamma_lead_s == 2.0 and sc.controller.fuzzy.tvc_ref_thrust_n == 210.0
    assert with_extras(low, PAPER, spec.HAND_TUNED) is low
    ref = hand_tuned_x(sp, low)
    assert list(ref[10:]) == [low.controller.fuzzy.k_q_s, low.controller.fuzzy.k_h_degpm,
                              low.coordination.gamma_lead_s,
                              low.controller.fuzzy.tvc_ref_thrust_n]
    assert decision_of(14).decision == "extended" and decision_of(10).is_paper
    with pytest.raises(ProblemError, match="no decision subset has 11 variables"):
        decision_of(11)


def test_group_scores_sum_over_groups_and_normalise_by_the_reference():
    rows = np.array([[10.0, 1.0, 5.0], [30.0, 3.0, 50.0], [20.0, 2.0, 20.0], [4.0, 4.0, 4.0]])
    groups = [0, 1, 0, 0]  # nominal 0, nominal 1, samples of 0
    F, ise = combine(rows, groups, ProblemSpec())
    assert F.tolist() == pytest.approx([np.mean([10, 20, 4]) + 30, np.mean([1, 2, 4]) + 3])
    assert ise == pytest.approx(np.mean([5, 20, 4]) + 50)
    # normalised by themselves: every ratio is 1 -> the nominal sums
    F, ise = combine(rows, groups, ProblemSpec(reference={"flights": rows.tolist()}))
    assert F.tolist() == pytest.approx([40.0, 4.0]) and ise == pytest.approx(55.0)
    # twice the reference on one sample of group 0: mean ratio (1 + 2 + 1) / 3
    worse = rows.copy()
    worse[2] *= 2
    F, _ = combine(worse, groups, ProblemSpec(reference={"flights": rows.tolist()}))
    assert F[0] == pytest.approx(10.0 * 4 / 3 + 30.0)
    F95, _ = combine(worse, groups, ProblemSpec(score="p95",
                                                reference={"flights": rows.tolist()}))
    assert F95[0] == pytest.approx(10.0 * np.percentile([1, 2, 1], 95) + 30.0)
    assert score([3.0], "p95") == 3.0
    # nominal: F is the nominal flights' alone, whatever the samples (they count as landings)
    for reference in (None, {"flights": rows.tolist()}):
        F, ise = combine(worse, groups, ProblemSpec(score="nominal", reference=reference))
        assert F.tolist() == pytest.approx([40.0, 4.0]) and ise == pytest.approx(55.0)


def test_ise_h_integrates_the_airborne_altitude_error_per_agent():
    import pandas as pd

    t = np.arange(5) * 0.5
    df = pd.concat([pd.DataFrame({"agent": a, "time_s": t, "h_m": 10.0 + e, "h_ref_m": 10.0,
                                  "status": ["flying"] * 4 + ["landed"]})
                    for a, e in (("A1", 2.0), ("A2", -1.0))])
    assert ise_h(df) == pytest.approx((4.0 + 1.0) * 4 * 0.5)


def test_history_columns_and_hypervolume():
    assert hist.history_columns(PAPER) == hist.HISTORY_COLUMNS
    cols = hist.history_columns(ProblemSpec(decision="extended", tracking=True,
                                            samples=({},), groups=(0,)))
    assert "x_gamma_lead_s" in cols and "G_tracking" in cols and "G_robust" in cols
    assert cols[-2:] == ("hv", "wall_s") and "raw_ise_h" in cols
    ref = [10.0, 2.0]
    # the hand-tuned point alone: (1.2 - 1) ** 2
    assert hist.hypervolume(np.array([ref]), ref) == pytest.approx(0.04)
    assert hist.hypervolume(np.array([[13.0, 1.0]]), ref) == 0.0, "beyond the reference point"
    assert hist.hypervolume(np.empty((0, 2)), ref) == 0.0
    two = hist.hypervolume(np.array([[5.0, 2.0], [10.0, 1.0]]), ref)
    assert two == pytest.approx(0.14 + 0.14 - 0.04), "two rectangles less their overlap"
    assert HV_REF_POINT == (1.2, 1.2)


def test_a_nominal_only_spec_flies_the_papers_numbers_and_its_bounds(low):
    e0 = evaluate_one(spec.HAND_TUNED, [low])
    ref = {"ise_h": 1.0e9, "flights": None}
    e = evaluate_spec(spec.HAND_TUNED, [low], ProblemSpec(tracking=True, reference=ref))
    np.testing.assert_array_equal(e.F, e0.F)
    np.testing.assert_array_equal(e.G[:-1], e0.G)
    assert e.G[-1] == pytest.approx(e.raw["ise_h"] / 1.0e9 - 1.0) and e.G[-1] < 0
    assert e.reason == e0.reason
    tight = ProblemSpec(tracking=True, reference={"ise_h": e.raw["ise_h"] / 2})
    e2 = evaluate_spec(spec.HAND_TUNED, [low], tight)
    assert e2.G[-1] == pytest.approx(1.0) and "tracking" in e2.reason and not e2.feasible


def test_robust_samples_count_landings_against_the_reference(low):
    d = low.to_dict()
    d["duration_s"] = 3.0  # a sample cut short: nobody lands
    sp = ProblemSpec(samples=(low.to_dict(), d), groups=(0, 0), reference={"landed": 2.0})
    e = evaluate_spec(spec.HAND_TUNED, [low], sp)
    assert e.raw["landed"] == 1.0 and e.G[-1] == 1.0 and "robust" in e.reason


@pytest.mark.slow  # ~2.5 s (spawns a pool)
def test_same_x_same_evaluation_in_a_process_pool_and_in_process(low):
    from coland.tuning.executors import InProcessExecutor, PoolExecutor
    from coland.tuning.robust import FlySpec

    d = low.to_dict()
    d["faults"] = [{"agent": "A1", "actuator": "tvc", "kind": "zero", "at_time_s": 5.0}]
    sp = ProblemSpec(decision="extended", tracking=True, samples=(d,), groups=(0,),
                     reference={"ise_h": 1.0, "landed": 1.0})
    rng = np.random.default_rng(3)
    X = [sp.lower + rng.random(14) * (sp.upper - sp.lower) for _ in range(2)]
    a = InProcessExecutor().map(FlySpec((low,), sp), X)
    pool = PoolExecutor(2)
    pool.start()
    try:
        b = pool.map(FlySpec((low,), sp), X)
    finally:
        pool.close()
    for ea, eb in zip(a, b, strict=True):
        assert ea.F.tobytes() == eb.F.tobytes() and ea.G.tobytes() == eb.G.tobytes()
        assert ea.reason == eb.reason and ea.raw["ise_h"] == eb.raw["ise_h"]


def test_the_pareto_figure_draws_the_hypervolume_per_generation_when_given():
    import pandas as pd

    from coland.plots.pareto import pareto_figure

    h = pd.DataFrame({"F_J1": [3.0, 2.0, 1.0], "F_J2": [1.0, 2.0, 3.0],
                      "feasible": [True, True, False], "generation": [1, 2, 2],
                      "hv": [0.01, 0.03, 0.03]})
    hv = h.groupby("generation")["hv"].last()
    fig = pareto_figure(h, h[h["feasible"]], hv=hv)
    insets = [a for ax in fig.axes for a in ax.child_axes if a.get_gid() == "hypervolume"]
    assert len(insets) == 1
    assert insets[0].lines[0].get_ydata().tolist() == [0.01, 0.03]
    plain = pareto_figure(h, h[h["feasible"]])
    assert not [a for ax in plain.axes for a in ax.child_axes]
