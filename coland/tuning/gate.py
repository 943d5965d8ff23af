"""The acceptance gate of ``coland pareto --choose --gate``: no regression against hand tuning.

Before a vector replaces the hand-tuned default it must not be worse than the hand-tuned vector
(:data:`coland.controllers.fuzzy.spec.HAND_TUNED`; for an extended decision vector, with the
scenarios' own damper/guidance/lead values) where the optimisation may not have looked. Flown
on the gate scenarios (:data:`GATE_SCENARIOS`, the two shipped ones, whatever the optimisation
flew), the candidate must have, with slack :data:`SLACK` (1 %, the run-to-run difference of
nothing: flights are deterministic, the slack only absorbs a tie broken by rounding):

1. on each: whole-flight tracking lag max |ḣ − ḣ_ref| over airborne rows ≤ the hand-tuned's;
2. on each: every agent landed, touchdown spread ≤ 1 s, the obstacle (if any) cleared;
3. on each: Table 2's total violation Σ max(0, G) ≤ the hand-tuned's;
4. no oscillation near the ground (:mod:`.oscillation`).

This is ``docs/accept_tuned.py``'s gate (which the shipped ``tuned.json`` records), moved into
the package; the script now calls it. Candidates failing the gate are reported as failed
checks (``"gate: ..."``) and :func:`.decision.choose` moves on to the next front point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from coland.analysis.requirements import assess
from coland.api import simulate
from coland.controllers.fuzzy import spec
from coland.harness.scenario import Scenario, load_scenario
from coland.tuning.oscillation import (
    DEFAULT_CRITERIA,
    CandidateCheck,
    OscillationCriteria,
    assess_flight,
    check_candidate,
    oscillating,
)
from coland.tuning.problem_spec import decision_of, with_extras
from coland.tuning.robust import hdot_lag

SLACK = 1.01
GATE_SCENARIOS = ("scenario1.v2", "scenario2.v2")
"""The gate's scenarios: the two shipped ones at the version the issue-13 problem is flown on
(problem_spec.PRESETS; the hand-tuned vector with these files' own gains is the reference)."""


def gate_scenarios(names: Sequence[str] = GATE_SCENARIOS) -> list[Scenario]:
    """The gate's scenarios (shipped names or files)."""
    return [load_scenario(n) for n in names]


def _fly(sc: Scenario, x: np.ndarray) -> Any:
    if len(x) > len(spec.NAMES):
        sc = with_extras(sc, decision_of(len(x)), x)
    return simulate(sc, params=np.asarray(x[:len(spec.NAMES)], dtype=float))


def gates(x: np.ndarray, scenarios: Sequence[Scenario], ref: dict | None = None,
          criteria: OscillationCriteria = DEFAULT_CRITERIA) -> dict[str, Any]:
    """The gate values of ``x`` on ``scenarios``, each flown once; with ``ref`` it stops at the
    first scenario failing tracking or landing (``oscillates`` is then None)."""
    x = np.asarray(x, dtype=float)
    out: dict[str, Any] = {}
    agents = []
    for sc in scenarios:
        name = sc.name
        r = _fly(sc, x)
        agents += assess_flight(r.telemetry, name, criteria)
        out[f"{name}_hdot_lag"] = hdot_lag(r.telemetry)
        a = assess([(name, r.telemetry, r.metrics)])
        out[f"{name}_viol"] = float(np.maximum(a.G, 0.0).sum())
        f = r.metrics["fleet"]
        out[f"{name}_J"] = f["J1_total"] + f["J2_total"]
        out[f"{name}_landed"] = bool(f["landed_all"] and (f["touchdown_spread_s"] or 0) <= 1.0
                                     and f.get("obstacle_cleared_all") is not False)
        if ref is not None and not (out[f"{name}_hdot_lag"] <= SLACK * ref[f"{name}_hdot_lag"]
                                    and out[f"{name}_landed"]):
            out["oscillates"] = None
            return out
    out["oscillates"] = oscillating(agents, criteria)
    return out


def failures(g: dict[str, Any], ref: dict[str, Any], names: Sequence[str]) -> list[str]:
    """The gates ``g`` fails against ``ref`` (empty: it passes)."""
    bad = []
    for n in names:
        if f"{n}_hdot_lag" not in g:
            bad.append(f"{n}: not flown")
            continue
        if not g[f"{n}_hdot_lag"] <= SLACK * ref[f"{n}_hdot_lag"]:
            bad.append(f"{n}: tracking lag {g[f'{n}_hdot_lag']:.3g} > "
                       f"{ref[f'{n}_hdot_lag']:.3g} m/s")
        if not g[f"{n}_landed"]:
            bad.append(f"{n}: not landed together")
        if f"{n}_viol" in g and not g[f"{n}_viol"] <= SLACK * ref[f"{n}_viol"]:
            bad.append(f"{n}: Table 2 violation {g[f'{n}_viol']:.3g} > {ref[f'{n}_viol']:.3g}")
    if g.get("oscillates") is None and not bad:
        bad.append("not flown to the end")
    elif g.get("oscillates"):
        bad.append("oscillates near the ground")
    return bad


GATE_NAMES = tuple(n.split(".")[0] for n in GATE_SCENARIOS)
"""The gate scenarios' names (the ``name`` field: the keys of :func:`gates`' values)."""


def passes(g: dict[str, Any], ref: dict[str, Any], names: Sequence[str] = GATE_NAMES
           ) -> bool:
    """Every gate of the module docstring."""
    return not failures(g, ref, names)


def hand_tuned_x(n_var: int, scenario: Scenario) -> np.ndarray:
    """The hand-tuned vector of ``n_var`` variables (extras: ``scenario``'s values)."""
    from coland.tuning.problem_spec import hand_tuned_x as ht

    return ht(decision_of(n_var), scenario)


def gated_check(scenarios: Sequence[Scenario], n_var: int,
                criteria: OscillationCriteria = DEFAULT_CRITERIA
                ) -> tuple[Callable[..., CandidateCheck], dict[str, Any]]:
    """A flight check for :func:`.decision.choose` that also applies the gate, and the
    hand-tuned vector's gate values it compares with (flown here, once). The gate values of
    each candidate that passed are kept in ``check.passed`` (by eval)."""
    ref = gates(hand_tuned_x(n_var, scenarios[0]), scenarios, None, criteria)
    names = [sc.name for sc in scenarios]
    passed: dict[int, dict[str, Any]] = {}

    def check(x: np.ndarray, run_scenarios: Sequence[Scenario], eval_index: int,
              crit: OscillationCriteria) -> CandidateCheck:
        x = np.asarray(x, dtype=float)
        if len(x) > len(spec.NAMES):
            sp = decision_of(len(x))
            run_scenarios = [with_extras(sc, sp, x) for sc in run_scenarios]
        ck = check_candidate(x[:len(spec.NAMES)], run_scenarios, eval_index, crit)
        if not ck.ok:
            return ck
        g = gates(x, scenarios, ref, crit)
        bad = failures(g, ref, names)
        if bad:
            return CandidateCheck(eval=ck.eval, agents=ck.agents, landed=ck.landed,
                                  oscillates=ck.oscillates, J1=ck.J1, J2=ck.J2,
                                  error="gate: " + "; ".join(bad))
        passed[int(eval_index)] = finite_gate(g)
        return ck

    check.passed = passed  # type: ignore[attr-defined]
    return check, ref


def finite_gate(g: dict[str, Any]) -> dict[str, Any]:
    """``g`` with NaN as None (JSON provenance)."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in g.items()}


__all__ = ["GATE_NAMES", "GATE_SCENARIOS", "SLACK", "failures", "finite_gate", "gate_scenarios",
           "gated_check", "gates", "hand_tuned_x", "passes"]
