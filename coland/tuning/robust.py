"""One evaluation of an issue-13 problem (:mod:`.problem_spec`): nominal scenarios + robust set.

:func:`evaluate_spec` flies the nominal scenarios and the spec's robust samples with the fuzzy
allocator on ``x[:10]`` and the extra decision variables written into every scenario, then:

* F[k] = Σ over groups (one per nominal scenario) of the group's score (mean, p95 or nominal)
  of the flights' J_k; a group is its nominal flight and its samples;
* G = Table 2 on the nominal flights (:func:`coland.analysis.requirements.assess`), then
  ``G_tracking = ISE_h / bound − 1`` (tracking on), ``G_lag = raw_hdot_lag / LAG_SLACK − 1``
  (lag_bound on: the worst nominal scenario's peak |ḣ − ḣ_ref| over the hand-tuned vector's)
  and ``G_robust = landed_ref − landed`` (samples present), in
  :attr:`ProblemSpec.extra_constraints` order;
* raw: Table 2's raw values and ``ise_h`` [m²·s] (group-scored like F), ``landed`` (samples).

With the paper's spec it is :func:`.evaluation.evaluate_one` (the caller dispatches there), so
old runs' numbers do not move. Failures are infeasible evaluations with their reason, as there.
Everything depends on ``x`` and the recorded spec only (FDMs reset per flight).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from coland.analysis import requirements as cons
from coland.api import simulate
from coland.harness.scenario import Scenario
from coland.tuning.evaluation import (
    _FLEETS,
    F_FAIL,
    OBJECTIVES,
    Evaluation,
    FleetCache,
    _fleet_for,
)
from coland.tuning.problem_spec import LAG_SLACK, ProblemSpec, sample_scenarios, with_extras

N_FUZZY = 10


def ise_h(telemetry: pd.DataFrame) -> float:
    """∫(h − h_ref)² dt over airborne rows, per agent summed [m²·s] (rectangle rule on each
    agent's logged times; a row's weight is the time to its agent's next row)."""
    total = 0.0
    for _, df in telemetry.groupby("agent", sort=True):
        t = df["time_s"].to_numpy(float)
        if len(t) < 2:
            continue
        dt = np.diff(t)
        e = (df["h_m"].to_numpy(float) - df["h_ref_m"].to_numpy(float))[:-1]
        air = (df["status"].to_numpy()[:-1] == "flying")
        total += float(np.sum(np.where(air, e * e * dt, 0.0)))
    return total


def hdot_lag(telemetry: pd.DataFrame) -> float:
    """Whole-flight peak |ḣ − ḣ_ref| over airborne rows [m/s] (the gate's tracking measure)."""
    air = telemetry[telemetry["status"] == "flying"]
    return float((air["hdot_mps"] - air["hdot_ref_mps"]).abs().max())


def score(values: Sequence[float], how: str) -> float:
    """A group's score of its flights' values (the nominal flight first): mean, the linear 95th
    percentile, or the nominal flight's value alone (``nominal``: the samples then count only in
    ``G_robust``, as landings)."""
    a = np.asarray(values, dtype=float)
    if len(a) == 1 or how == "nominal":
        return float(a[0])
    return float(np.mean(a) if how == "mean" else np.percentile(a, 95.0))


def _landed(metrics: dict) -> bool:
    return bool(metrics["fleet"].get("landed_all"))


def evaluate_spec(x: np.ndarray, scenarios: Sequence[Scenario], sp: ProblemSpec,
                  fleet_cache: FleetCache | None = None) -> Evaluation:
    """Evaluate ``x`` (len(sp.names)) on the nominal ``scenarios`` and the spec's samples."""
    t0 = time.perf_counter()
    cache = _FLEETS if fleet_cache is None else fleet_cache
    x = np.asarray(x, dtype=float).copy()
    landed = 0
    raw_extra = {"ise_h": math.nan, "landed": math.nan, "hdot_lag": math.nan}
    try:
        flights = []
        lags: list[float] = []
        values: list[tuple[float, ...]] = []
        jobs = [(g, sc, True) for g, sc in enumerate(scenarios)]
        jobs += [(g, sc, False) for g, sc in zip(sp.groups, sample_scenarios(sp), strict=True)]
        for _, sc, nominal in jobs:
            sc = with_extras(sc, sp, x)
            key, fleet = _fleet_for(sc, cache)
            try:
                res = simulate(sc, params=x[:N_FUZZY], fleet=fleet)
            except Exception:
                cache.pop(key, None)
                raise
            f = res.metrics["fleet"]
            js = [math.nan if f[f"{n}_total"] is None else f[f"{n}_total"] for n in OBJECTIVES]
            values.append((*js, ise_h(res.telemetry)))
            if nominal:
                flights.append((sc.name, res.telemetry, res.metrics))
                lags.append(hdot_lag(res.telemetry))
            else:
                landed += _landed(res.metrics)
        assessment = cons.assess(flights)
        per_flight = np.array(values, dtype=float)
        groups = [g for g, _, _ in jobs]
        F, ise = combine(per_flight, groups, sp)
        raw_extra = {"ise_h": ise, "landed": float(landed) if sp.samples else math.nan,
                     "flights": per_flight, "hdot_lags": lags,
                     "hdot_lag": _lag_ratio(lags, sp)}
    except Exception as exc:  # noqa: BLE001 - any failure is an infeasible evaluation
        msg = " ".join(str(exc).split())
        assessment = cons.failed_assessment(f"error: {type(exc).__name__}: {msg}")
        F = np.full(len(OBJECTIVES), math.nan)
    G_extra, why = _extra_g(sp, raw_extra, assessment.failure != "")
    if not np.all(np.isfinite(F)):
        F = np.where(np.isfinite(F), F, F_FAIL)
        if not assessment.failure:
            assessment = cons.Assessment(raw=assessment.raw, G=cons.G_FAIL + np.maximum(
                assessment.G, 0.0), failure="not a number: J1/J2")
    reason = assessment.reason
    if why and not assessment.failure:  # the extra rows join Table 2's violated ones
        reason = (f"{reason}, {why.removeprefix('violated: ')}" if reason else why)
    G = np.concatenate([assessment.G, G_extra])
    raw = {**assessment.raw, **raw_extra}
    return Evaluation(x=x, F=F, G=G, raw=raw, reason=reason, wall_s=time.perf_counter() - t0)


def combine(per_flight: np.ndarray, groups: Sequence[int], sp: ProblemSpec
            ) -> tuple[np.ndarray, float]:
    """F and ISE_h of the flights' (J1, J2, ISE_h) rows (nominal flights first, one per group).

    Without a per-flight reference: Σ over groups of the group's score. With one (the
    hand-tuned vector's rows, ``reference["flights"]``): Σ over groups of the group's nominal
    reference value × the score of the flights' ratios to their reference values, so that a
    turbulent flight (J ~9 × the nominal one's) counts as much as the nominal flight, and the
    units and the nominal-only value stay those of the paper's F.
    """
    ref = None if not sp.reference else sp.reference.get("flights")
    g = np.asarray(groups)
    n_groups = int(g.max()) + 1
    out = np.zeros(per_flight.shape[1])
    if ref is None:
        for k in range(n_groups):
            for c in range(per_flight.shape[1]):
                out[c] += score(per_flight[g == k, c], sp.score)
    else:
        ref = np.asarray(ref, dtype=float)
        ratio = per_flight / ref
        for k in range(n_groups):
            nominal = int(np.flatnonzero(g == k)[0])
            for c in range(per_flight.shape[1]):
                out[c] += ref[nominal, c] * score(ratio[g == k, c], sp.score)
    return out[:len(OBJECTIVES)], float(out[len(OBJECTIVES)])


def _lag_ratio(lags: Sequence[float], sp: ProblemSpec) -> float:
    """The worst nominal scenario's peak ḣ lag over the hand-tuned vector's (NaN without a
    reference: the reference's own flight)."""
    ref = (sp.reference or {}).get("hdot_lags")
    if not sp.lag_bound or ref is None:
        return math.nan
    return float(max(a / b for a, b in zip(lags, ref, strict=True)))


def _extra_g(sp: ProblemSpec, raw: dict[str, float], failed: bool) -> tuple[np.ndarray, str]:
    """The extra G columns and the reason they give ("" when they hold)."""
    ref = sp.reference or {}
    g: list[float] = []
    bad: list[str] = []
    if sp.tracking:
        bound = float(ref.get("ise_h", math.nan)) * sp.tracking_slack
        v = raw["ise_h"] / bound - 1.0 if bound > 0 else math.nan
        g.append(cons.G_FAIL if failed or not math.isfinite(v) else v)
        if not g[-1] <= 0.0:
            bad.append("tracking")
    if sp.lag_bound:
        v = raw["hdot_lag"] / LAG_SLACK - 1.0
        g.append(cons.G_FAIL if failed or not math.isfinite(v) else v)
        if not g[-1] <= 0.0:
            bad.append("lag")
    if sp.samples:
        v = float(ref.get("landed", 0.0)) - raw["landed"]
        g.append(cons.G_FAIL if failed or not math.isfinite(v) else v)
        if not g[-1] <= 0.0:
            bad.append("robust")
    return np.array(g, dtype=float), (f"violated: {', '.join(bad)}" if bad else "")


def measure_reference(scenarios: Sequence[Scenario], sp: ProblemSpec, x_ref: np.ndarray
                      ) -> dict[str, float | list[float]]:
    """The hand-tuned vector's F, ISE_h and landed samples on the spec's set (the bound)."""
    e = evaluate_spec(x_ref, scenarios, ProblemSpec(
        decision=sp.decision, robust=sp.robust, score=sp.score, samples=sp.samples,
        groups=sp.groups, reference={"landed": 0.0}))
    if "flights" not in e.raw:
        raise ValueError(f"problem: the hand-tuned vector cannot be flown on the set "
                         f"({e.reason})")
    flights = np.asarray(e.raw["flights"], dtype=float)
    if not np.all(np.isfinite(flights)) or not np.all(flights > 0):
        raise ValueError("problem: the hand-tuned vector's J1, J2 or ISE_h is not a positive "
                         "number on every flight of the set")
    n = len(scenarios)
    return {"x": [float(v) for v in x_ref], "F": [float(v) for v in flights[:n, :2].sum(0)],
            "ise_h": float(flights[:n, 2].sum()),
            "landed": float(e.raw["landed"]) if sp.samples else 0.0,
            "flights": flights.tolist(), "reason": e.reason,
            **({"hdot_lags": [float(v) for v in e.raw["hdot_lags"]]} if sp.lag_bound else {})}


@dataclass(frozen=True)
class FlySpec:
    """The executors' task for a spec: ``FlySpec(scs, sp)(x) == evaluate_spec(x, scs, sp)``."""

    scenarios: tuple[Scenario, ...]
    spec: ProblemSpec

    def __call__(self, x: np.ndarray) -> Evaluation:
        """Evaluate ``x``."""
        return evaluate_spec(x, self.scenarios, self.spec)


__all__ = ["FlySpec", "evaluate_spec", "hdot_lag", "ise_h", "measure_reference", "score"]
