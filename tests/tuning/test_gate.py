"""The no-regression gate of coland pareto --choose (tuning/gate.py)."""

import numpy as np
import pytest

from coland.controllers.fuzzy import spec
from coland.tuning.gate import SLACK, failures, gated_check, gates, passes
from coland.tuning.oscillation import DEFAULT_CRITERIA

REF = {"scenario1_hdot_lag": 0.55, "scenario1_viol": 0.0, "scenario1_landed": True,
       "scenario2_hdot_lag": 0.55, "scenario2_viol": 3.95, "scenario2_landed": True,
       "oscillates": False}


def test_the_gate_passes_the_reference_itself_and_names_each_regression():
    assert passes(dict(REF), REF)
    lazy = {**REF, "scenario1_hdot_lag": 2.48}
    assert failures(lazy, REF, ("scenario1", "scenario2")) == [
        "scenario1: tracking lag 2.48 > 0.55 m/s"]
    within = {**REF, "scenario2_viol": 3.95 * SLACK}
    assert passes(within, REF), "the 1 % slack"
    worse = {**REF, "scenario2_viol": 3.95 * SLACK * 1.001, "scenario2_landed": False}
    assert failures(worse, REF, ("scenario1", "scenario2")) == [
        "scenario2: not landed together", "scenario2: Table 2 violation 3.99 > 3.95"]
    assert failures({**REF, "oscillates": True}, REF, ("scenario1",)) == [
        "oscillates near the ground"]
    stopped = {k: v for k, v in REF.items() if not k.startswith("scenario2")}
    assert failures({**stopped, "oscillates": None}, REF, ("scenario1", "scenario2")) == [
        "scenario2: not flown"]


def test_gated_check_fails_a_candidate_whose_agents_do_not_land_together(low):
    # the low scenario (fast) lands every agent, but its gentle consensus leaves them seconds
    # apart: the gate (spread <= 1 s) rejects even the reference there, naming why
    from coland.api import simulate

    spread = simulate(low, params=spec.HAND_TUNED).metrics["fleet"]["touchdown_spread_s"]
    assert spread > 1.0, "test setup: the low scenario's agents land apart"
    check, ref = gated_check([low], 10)
    assert ref["scenario1_low_landed"] is False and ref["oscillates"] is not None
    ck = check(spec.HAND_TUNED, [low], 0, DEFAULT_CRITERIA)
    assert ck.landed and not ck.ok
    assert ck.error == "gate: scenario1_low: not landed together"
    g = gates(spec.HAND_TUNED, [low])
    assert g["scenario1_low_hdot_lag"] == ref["scenario1_low_hdot_lag"], "deterministic"


@pytest.mark.slow
def test_the_hand_tuned_vector_passes_its_own_gate_on_the_shipped_scenarios():
    from coland.tuning.gate import gate_scenarios

    scs = gate_scenarios()
    check, ref = gated_check(scs, 10)
    ck = check(spec.HAND_TUNED, scs, 0, DEFAULT_CRITERIA)
    assert ck.ok, ck.summary()
    assert np.isfinite(ref["scenario2_viol"])
