"""What a tuning run optimises: decision subset, robust set, score, tracking bound (issue 13 §4).

A :class:`ProblemSpec` is recorded in ``optimize.json`` (key ``"problem"``) and rebuilt from it
by a resume; an ``optimize.json`` without it is a run of the paper's problem
(:data:`PAPER`: the ten variables, the nominal scenarios only, F = [J1, J2], Table 2), so old
folders keep loading and resuming unchanged (same history columns).

Choices (and why):

* **Whole-flight tracking is a bound, not a third objective.** The issue's acceptance is "no
  worse whole-flight tracking than the hand-tuned vector", a bound by nature; a bound keeps the
  front two-dimensional (Figure 2, the paper's selection rules and a 2-D hypervolume stay
  meaningful) and makes the rule's lowest-cost pick respect it, where a third objective would
  leave lazy points on the front and need a second rule to reject them. The quantity is the ISE
  of the altitude error, ∫(h − h_ref)² dt over airborne rows [m²·s], per agent summed, scored
  over each scenario's group like J (below). The bound is *measured*, not typed: at the start of
  a run the hand-tuned vector (:data:`coland.controllers.fuzzy.spec.HAND_TUNED`, with the
  scenarios' own damper/guidance/lead values for the extended variables) is flown on the same
  set and its ISE, times :attr:`ProblemSpec.tracking_slack` (1.0: no worse), is the bound; it is
  recorded in ``problem.reference`` so a resume uses the same number (no re-flight). Its G column
  is ``G_tracking = ISE / bound − 1``.
* **The peak ḣ lag is bounded too** (``lag_bound``, G column ``G_lag``): the acceptance gate
  (:mod:`.gate`) requires each nominal scenario's whole-flight max |ḣ − ḣ_ref| to be no worse
  than the hand-tuned vector's (× :data:`LAG_SLACK`, the gate's 1 %), and a search bounded by
  the ISE alone does not look there. Measured on a 51 × 32 run of the issue-13 problem with
  ``--robust none`` and the ISE bound only: its cheapest points reach 0.832 / 0.839 of the
  hand-tuned vector's J1 + J2 on scenario1.v2 / scenario2.v2, but all of the 200-odd front
  points cheaper than the hand-tuned vector fail the gate (peak ḣ lag 0.54–0.70 m/s against
  0.526 on scenario 1); the first to pass, in cost order, is at 0.97. The shipped ``tuned``
  vector itself lags 0.542 m/s there. With the bound on (the same run otherwise), 75
  generations reached 0.863 / 0.860 with the gate passing and a peak lag of 0.85 / 0.93 of the
  hand-tuned vector's (README, Tuning). ``raw_hdot_lag`` is the worst nominal scenario's ratio
  to the hand-tuned value; ``G_lag = raw_hdot_lag / LAG_SLACK − 1``.
* **Robust evaluation**: every nominal scenario forms a *group* with its robust samples (the
  shipped set :data:`ROBUST_SETS` ``"issue13"``: samples 0 and 1 of scenario1-turbulence and of
  scenario2-turbulence, campaign seed = the file's seed, drawn exactly as ``coland campaign``
  draws them, and scenario1 with A3's elevator at 50 % effectiveness below 150 m). Each flight's
  J_k and ISE_h is divided by the hand-tuned vector's on that flight (``reference.flights``,
  measured at the start), the group's ``mean`` (default: every sample counts; a p95 of 3–4
  values is nearly their max and makes the search chase one gust) or ``p95``
  (``numpy.percentile``, linear) of these ratios is taken, times the group's nominal hand-tuned
  value, and the groups are summed (``nominal``: the nominal flight's value alone, so F is the
  nominal effort and the samples act only through ``G_robust``, as landings; the answer to the
  mean's burying the nominal goal, measured below, and to a point that is cheap nominally but
  lost in turbulence, as evaluation 1698 of opt13d was: README, Tuning): F stays in deg²·s and
  equals the paper's sum on the nominal flights when every ratio is 1. Normalising matters:
  measured with the hand-tuned vector, a turbulence sample's J1 is ~9 × the nominal flight's
  (1909 against 212 deg²·s summed) and its ISE_h ~70 × (33 417 against 482 m²·s), so raw sums
  would tune the gust response only. A spec without samples and with ``tracking`` off is the
  paper's problem. Table 2 is judged on the nominal flights only (its limits are for still air);
  the samples must land at least as often as the hand-tuned vector lands them: ``G_robust =
  landed_ref − landed`` (count of samples whose every agent landed; the campaigns' success).
* **Decision subsets** (:data:`DECISION_SETS`): ``paper`` = the ten of spec.VARIABLES;
  ``extended`` adds the pitch-rate damper ``controller.fuzzy.k_q_s`` [0, 2] s (0.5 with
  tuned; 0 = no damper, 4 × that as the top: our choice, not measured), guidance
  ``controller.fuzzy.k_h_degpm`` [0.1, 1.0] (0.3 with tuned; below 0.1 the altitude loop's time
  constant exceeds 10 s, Table 2's settling window ``requirements.SETTLE_S``; above 1.0 our
  choice) and the path lead ``coordination.gamma_lead_s`` [0, 3] s (1.0 with tuned; the schema
  allows [0, 10]; 3 × that is our choice) and the moment allocation's reference thrust
  ``controller.fuzzy.tvc_ref_thrust_n`` [40, 320] N (120 with tuned; the nozzle's moment per
  unit FIS output is l·T_ref, so T_ref sets how much of the pitch moment the nozzle is asked
  for: measured on scenario1.v2 with tuned, J1 + J2 = 17.7 / 15.3 / 14.0 / 15.1 /
  17.1 deg²·s at 80 / 120 / 200 / 260 / 320 N; below 40 N the nozzle is nearly idle, 2 × the
  maximum thrust is the top; it needs ``allocation = "moment"``). They are applied to every
  scenario of the set as overrides of those fields, validated by the scenario schema.
  ``tuned2``'s values are the schema's defaults: 0.852 deg/m, 1.011 s and 112.9 N as tuned, and
  the damper at 0.5 s instead of its tuned 0.24 s (which lost α in turbulence: README, Tuning).
  Per-side spans were not added (the FIS span variables are shared by both sides in spec;
  splitting them means a controller change).

Hypervolume (history's ``hv`` column): pymoo's ``HV`` of the feasible front of every evaluation
so far, on F normalised by the hand-tuned vector's F (``problem.reference.F``), reference point
:data:`HV_REF_POINT` = (1.2, 1.2): a front at least 20 % worse than the hand-tuned vector in
both objectives contributes nothing, the hand-tuned point alone gives 0.04.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from coland.controllers.fuzzy import spec
from coland.harness.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict


class ProblemError(ValueError):
    """A problem record or option that cannot be used (one line naming the field)."""


@dataclass(frozen=True)
class ExtraVariable:
    """A decision variable applied as a scenario field override (``path`` in the TOML dict)."""

    name: str
    path: tuple[str, ...]
    lower: float
    upper: float
    doc: str


EXTRA_VARIABLES: tuple[ExtraVariable, ...] = (
    ExtraVariable("k_q_s", ("controller", "fuzzy", "k_q_s"), 0.0, 2.0,
                  "pitch-rate damper under the allocator [s]"),
    ExtraVariable("k_h_degpm", ("controller", "fuzzy", "k_h_degpm"), 0.1, 1.0,
                  "altitude error -> gamma command [deg/m]"),
    ExtraVariable("gamma_lead_s", ("coordination", "gamma_lead_s"), 0.0, 3.0,
                  "path-reference lead [s]"),
    ExtraVariable("tvc_ref_thrust_n", ("controller", "fuzzy", "tvc_ref_thrust_n"), 40.0, 320.0,
                  "moment allocation's reference thrust T_ref [N]"),
)

DECISION_SETS: dict[str, tuple[ExtraVariable, ...]] = {"paper": (), "extended": EXTRA_VARIABLES}
"""Decision subsets: the ten fuzzy variables plus these scenario fields."""

SCORES = ("mean", "p95", "nominal")

# (base scenario, what to fly): ("sample", file, index) or ("fault", fault table)
_FAULT_A3 = {"agent": "A3", "actuator": "elevator", "kind": "loss_of_effectiveness",
             "loss_fraction": 0.5, "below_height_m": 150.0}
ROBUST_SETS: dict[str, tuple[tuple[str, str, Any], ...]] = {
    "none": (),
    "issue13": (("scenario1", "sample", ("scenario1-turbulence.v2", 0)),
                ("scenario1", "sample", ("scenario1-turbulence.v2", 1)),
                ("scenario2", "sample", ("scenario2-turbulence.v2", 0)),
                ("scenario2", "sample", ("scenario2-turbulence.v2", 1)),
                ("scenario1", "fault", _FAULT_A3)),
}
"""Named robust sets; an entry is used when its base scenario is among the run's scenarios."""

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"scenarios": ("scenario1.v1",), "decision": "paper", "robust": "none",
              "score": "mean", "tracking": False, "lag_bound": False, "initial": ()},
    "issue13": {"scenarios": ("scenario1.v2", "scenario2.v2"), "decision": "extended",
                "robust": "none", "score": "mean", "tracking": True, "lag_bound": True,
                "initial": ("tuned", "hand-tuned")},
}
"""Named problems of ``coland optimize --problem``: ``paper`` is what the shipped vector
``tuned`` (``controllers/fuzzy/params/tuned.json``, optimised before issue 13) was tuned on;
``issue13`` is what the default vector ``tuned2`` (``params/tuned2.json``) was tuned on: both
scenarios, the tracking bounds, the extended vector, no robust samples (``--robust issue13``
adds them; :data:`DEFAULT_PRESET` says why they are off).
The scenarios and samples are pinned to versions: ``paper`` to scenario1.v1 (the configuration
the shipped ``tuned`` vector was tuned on), ``issue13`` to the v2 files (the moment allocation
and speed brake with the scenario schema's default gains, where the hand-tuned reference is
flown); an unversioned name would move to a newer file, and a problem would change under its
recorded command.
``initial`` names the shipped vectors (:data:`coland.controllers.fuzzy.spec.SHIPPED`) put into
the first population (:func:`initial_x`; the rest is uniform random as in the paper): issue 13's
run starts from what is known to fly, so its front can only improve on it (measured: from a
random start, none of 48 evaluations of the issue-13 problem reached the hand-tuned vector's F).
The paper's problem keeps a random start (Table 3)."""

DEFAULT_PRESET = "issue13"
"""``coland optimize``'s default problem: the one the shipped default vector (``tuned2``) was
tuned on. ``issue13`` flies no robust samples by default (``--robust issue13`` adds them):
measured on 5 generations × 24 of the robust problem (mean score), its best point was the
vector ``tuned`` itself (F = 79.5 against the hand-tuned 84.3), while a point at 0.85 of the
hand-tuned vector's nominal J1 + J2 on both scenarios (``tuned`` with T_ref 200 N and k_q
0.35 s) scores 91.7 there: on the robust mean the turbulence samples outweigh the nominal
flight 4 : 1, so it does not optimise the goal's nominal effort, and an evaluation costs 7
flights (12.5 s) instead of 2 (2.2 s). The samples' landings are checked afterwards, by
campaigns (README, Tuning)."""

LAG_SLACK = 1.01
"""Slack of the peak-ḣ-lag bound: the gate's (``gate.SLACK``; a test checks they agree)."""

HV_REF_POINT = (1.2, 1.2)
"""Hypervolume reference point in F / F_hand-tuned (module doc)."""


@dataclass(frozen=True)
class ProblemSpec:
    """The problem of one run (module doc). ``reference`` is filled by :func:`measure_reference`
    when the run starts: ``{"F": [..], "ise_h": .., "landed": ..}`` of the hand-tuned vector."""

    decision: str = "paper"
    robust: str = "none"
    score: str = "mean"
    tracking: bool = False
    tracking_slack: float = 1.0
    lag_bound: bool = False
    samples: tuple[dict[str, Any], ...] = ()
    groups: tuple[int, ...] = ()
    reference: dict[str, Any] | None = field(default=None)

    def check(self) -> ProblemSpec:
        """Raise ProblemError (one line naming the field) for an unusable spec."""
        if self.decision not in DECISION_SETS:
            raise ProblemError(f"decision: expected one of {', '.join(DECISION_SETS)}, got "
                               f"{self.decision!r}")
        if self.robust not in ROBUST_SETS:
            raise ProblemError(f"robust: expected one of {', '.join(ROBUST_SETS)}, got "
                               f"{self.robust!r}")
        if self.score not in SCORES:
            raise ProblemError(f"score: expected one of {', '.join(SCORES)}, got {self.score!r}")
        for name in ("tracking", "lag_bound"):
            if not isinstance(getattr(self, name), bool):
                raise ProblemError(f"{name}: expected true or false, got "
                                   f"{getattr(self, name)!r}")
        s = self.tracking_slack
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) \
                or s < 1.0:
            raise ProblemError(f"tracking_slack: expected a number >= 1, got {s!r}")
        if len(self.samples) != len(self.groups):
            raise ProblemError("samples: one group index per sample expected")
        return self

    @property
    def extras(self) -> tuple[ExtraVariable, ...]:
        """The decision variables beyond the fuzzy ten."""
        return DECISION_SETS[self.decision]

    @property
    def names(self) -> tuple[str, ...]:
        """Every decision variable, in x order."""
        return (*spec.NAMES, *(v.name for v in self.extras))

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of x."""
        return np.concatenate([spec.LOWER, [v.lower for v in self.extras]])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of x."""
        return np.concatenate([spec.UPPER, [v.upper for v in self.extras]])

    @property
    def extra_constraints(self) -> tuple[str, ...]:
        """G columns beyond Table 2's."""
        return (("tracking",) if self.tracking else ()) + (("lag",) if self.lag_bound else ()) \
            + (("robust",) if self.samples else ())

    @property
    def is_paper(self) -> bool:
        """The paper's problem (history columns as before issue 13)."""
        return self == PAPER

    def to_json(self) -> dict[str, Any]:
        """The ``optimize.json`` record."""
        d = asdict(self)
        d["samples"], d["groups"] = list(self.samples), list(self.groups)
        return d


PAPER = ProblemSpec()
"""The paper's problem (and that of every ``optimize.json`` without a ``problem`` record)."""


def from_json(doc: Any, where: str) -> ProblemSpec:
    """The spec of an ``optimize.json`` ``problem`` record; ProblemError naming ``where``."""
    if doc is None:
        return PAPER
    if not isinstance(doc, Mapping):
        raise ProblemError(f"{where}: expected a table, got {type(doc).__name__}")
    known = set(ProblemSpec.__dataclass_fields__)
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ProblemError(f"{where}: unknown field {unknown[0]!r}")
    try:
        sp = ProblemSpec(**{**doc, "samples": tuple(doc.get("samples", ())),
                            "groups": tuple(doc.get("groups", ()))})
        return sp.check()
    except (TypeError, ProblemError) as exc:
        raise ProblemError(f"{where}: {exc}") from None


def make_spec(scenarios: Sequence[Scenario], *, decision: str = "paper", robust: str = "none",
              score: str = "mean", tracking: bool = False,
              tracking_slack: float = 1.0, lag_bound: bool = False) -> ProblemSpec:
    """A spec for ``scenarios`` with the robust set's samples drawn (resolved dicts).

    Raises:
        ProblemError: an unknown option value, or a sample the scenario schema refuses.
    """
    ProblemSpec(decision=decision, robust=robust, score=score, tracking=tracking,
                tracking_slack=tracking_slack, lag_bound=lag_bound).check()
    from coland.harness.scenario.dispersion import sample_scenario

    if any(v.name == "tvc_ref_thrust_n" for v in DECISION_SETS[decision]):
        for sc in scenarios:
            if sc.controller.fuzzy.allocation != "moment":
                raise ProblemError(
                    f"decision {decision!r}: tvc_ref_thrust_n needs allocation = \"moment\"; "
                    f"{sc.name} has {sc.controller.fuzzy.allocation!r} (use --decision paper "
                    f"or a scenario with moment allocation)")
    names = [sc.name for sc in scenarios]
    samples: list[dict[str, Any]] = []
    groups: list[int] = []
    for base, kind, what in ROBUST_SETS[robust]:
        if base not in names:
            continue
        nominal = scenarios[names.index(base)]
        try:
            if kind == "sample":
                file, index = what
                src = load_scenario(file)
                sc = sample_scenario(src, src.seed, index).scenario
            else:
                d = nominal.to_dict()
                d["faults"] = [*d.get("faults", []), dict(what)]
                d["name"] = f"{base}-fault"
                sc = scenario_from_dict(d, f"robust set {robust!r}: {base} with a fault",
                                        resolved=True)
        except ScenarioError as exc:
            raise ProblemError(f"robust set {robust!r}: {exc}") from None
        samples.append(sc.to_dict())
        groups.append(names.index(base))
    return ProblemSpec(decision=decision, robust=robust, score=score, tracking=tracking,
                       tracking_slack=tracking_slack, lag_bound=lag_bound,
                       samples=tuple(samples), groups=tuple(groups)).check()


def sample_scenarios(sp: ProblemSpec) -> list[Scenario]:
    """The robust samples as scenarios (from their recorded, resolved dicts)."""
    try:
        return [scenario_from_dict(d, source=f"problem.samples[{i}]", resolved=True)
                for i, d in enumerate(sp.samples)]
    except ScenarioError as exc:
        raise ProblemError(str(exc)) from None


def hand_tuned_x(sp: ProblemSpec, scenario: Scenario) -> np.ndarray:
    """The hand-tuned vector in ``sp``'s x order (extras: ``scenario``'s own values)."""
    d = scenario.to_dict()
    extra = []
    for v in sp.extras:
        node: Any = d
        for key in v.path:
            node = node[key]
        extra.append(float(node))
    return np.concatenate([spec.HAND_TUNED, extra])


def initial_x(sp: ProblemSpec, scenario: Scenario, names: Sequence[str]) -> np.ndarray:
    """The shipped vectors ``names`` in ``sp``'s x order, one row each (extras: the gains the
    vector was tuned with, :func:`spec.shipped_scenario_fields`, else ``scenario``'s own
    values, as for :func:`hand_tuned_x`).

    Raises:
        ProblemError: an unknown name, a repeated one, or a row outside the decision bounds.
    """
    rows = []
    for name in names:
        if name not in spec.SHIPPED:
            raise ProblemError(f"initial: unknown vector {name!r} (expected one of "
                               f"{', '.join(spec.SHIPPED)})")
        if names.count(name) > 1:
            raise ProblemError(f"initial: {name!r} given twice")
        x = hand_tuned_x(sp, scenario)
        x[:len(spec.NAMES)] = spec.shipped_vector(name)
        own = spec.shipped_scenario_fields(name)
        for k, v in enumerate(sp.extras):
            x[len(spec.NAMES) + k] = own.get(".".join(v.path), x[len(spec.NAMES) + k])
        bad = [n for n, v, lo, hi in zip(sp.names, x, sp.lower, sp.upper, strict=True)
               if not lo <= v <= hi]
        if bad:
            raise ProblemError(f"initial: {name!r}: {bad[0]} is outside its bounds")
        rows.append(x)
    return np.array(rows, dtype=float).reshape(len(rows), len(sp.names))


def decision_of(n_var: int) -> ProblemSpec:
    """A spec whose decision subset has ``n_var`` variables (run folders of a history row)."""
    for name, extras in DECISION_SETS.items():
        if len(spec.NAMES) + len(extras) == n_var:
            return ProblemSpec(decision=name)
    raise ProblemError(f"no decision subset has {n_var} variables")


def with_extras(sc: Scenario, sp: ProblemSpec, x: np.ndarray) -> Scenario:
    """``sc`` with the extra decision variables of ``x`` written into its fields."""
    if not sp.extras:
        return sc
    d = sc.to_dict()
    for v, value in zip(sp.extras, x[len(spec.NAMES):], strict=True):
        node: Any = d
        for key in v.path[:-1]:
            node = node[key]
        node[v.path[-1]] = float(value)
    return scenario_from_dict(d, source=f"{sc.name} with decision overrides", resolved=True)


__all__ = ["DECISION_SETS", "DEFAULT_PRESET", "EXTRA_VARIABLES", "HV_REF_POINT", "LAG_SLACK",
           "PAPER",
           "PRESETS", "ROBUST_SETS", "SCORES", "ExtraVariable", "ProblemError", "ProblemSpec",
           "decision_of", "from_json", "hand_tuned_x", "initial_x", "make_spec", "sample_scenarios",
           "with_extras"]
