"""The chosen operating point as a parameter file, with its provenance (``coland pareto --choose``).

:func:`write_choice` writes :attr:`.decision.Decision.x`'s ten fuzzy variables with
:func:`coland.records.params.save_params` and a provenance block (:func:`provenance`): how the
run was made (the ``coland optimize`` command that remakes its history, budget, seed,
scenarios), how the point was chosen (method, rule, checks, fallback) and, for an issue-13 run,
its problem (``problem``), an extended vector's scenario fields (``scenario_fields``: these
are not fuzzy parameters; they go into the scenario files) and the gate's hand-tuned values.
"""

from __future__ import annotations

from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from coland import __version__
from coland.harness.scenario import shipped_version
from coland.records.params import save_params
from coland.tuning.decision import Decision, OptimisationRun
from coland.tuning.history import X_COLUMNS
from coland.tuning.problem_spec import decision_of


def provenance(run: OptimisationRun, decision: Decision, command: str) -> dict[str, Any]:
    """The provenance block of the chosen parameter file."""
    row = decision.row
    settings = dict(run.state["settings"]) if isinstance(run.state.get("settings"), dict) \
        else {}
    if run.state.get("seed") is not None:
        settings.setdefault("seed", run.state["seed"])
    # a shipped scenario by its version, which keeps the command's meaning when a newer
    # version ships (the bare name means the latest); any other by its name field
    names = [shipped_version(s) or s.get("name") for s in run.state.get("scenarios", [])
             if isinstance(s, dict)]
    wall = pd.to_numeric(run.history.get("wall_s"), errors="coerce") \
        if "wall_s" in run.history else pd.Series(dtype=float)
    # the straight run that makes this history: --gens is the generations done (a resumed run
    # equals a straight one of its total), the other settings as recorded
    given = {**settings, "n_gen": run.generations}
    options = (("pop", "pop_size"), ("gens", "n_gen"), ("seed", "seed"), ("eta-c", "eta_c"),
               ("eta-m", "eta_m"), ("pm", "prob_mutation_var"), ("pc", "prob_crossover"))
    planned = run.state.get("target_generations", settings.get("n_gen"))
    p = run.state.get("problem") if isinstance(run.state.get("problem"), dict) else None
    flags = [] if p is None else [
        f"--decision {p.get('decision')}", f"--robust {p.get('robust')}",
        f"--score {p.get('score')}", "--tracking" if p.get("tracking") else "--no-tracking",
        "--lag-bound" if p.get("lag_bound") else "--no-lag-bound"]
    start = run.state.get("initial") if isinstance(run.state.get("initial"), dict) else {}
    flags += [f"--initial {n}" for n in start.get("names", [])]
    return {
        "command": command,
        "optimize_command": " ".join(
            ["coland optimize"] + [f"--scenario {n}" for n in names] + flags
            + [f"--{k} {given[v]}" for k, v in options if v in given]),
        "optimisation_folder": run.folder.name,  # a name, never a path of this machine
        "budget": {"pop_size": settings.get("pop_size"), "generations": run.generations,
                   "planned_generations": planned,
                   "calls": len(run.state["calls"]) if isinstance(run.state.get("calls"),
                                                                  list) else None,
                   "n_evaluations": len(run.history),
                   "evaluation_cpu_h": round(float(wall.sum()) / 3600.0, 3),
                   "started_utc": run.state.get("created_utc")},
        "code": _code_version(),
        "generations": run.generations,
        "n_evaluations": len(run.history),
        "seed": run.state.get("seed"),
        "scenarios": names,
        "method": decision.method,
        "weights": list(decision.weights),
        "rule": ("lowest J1+J2 (in the method's order) whose flights land without oscillation "
                 "near the ground"),
        "oscillation_criteria": asdict(decision.criteria),
        "eval": decision.eval,
        "generation": int(row["generation"]),
        "J1_deg2s": float(row["F_J1"]),
        "J2_deg2s": float(row["F_J2"]),
        "feasible": bool(row["feasible"]),
        "fallback": decision.fallback,
        "notes": list(run.notes) + list(decision.notes),
        "candidates_checked": [c.summary() for c in decision.checks],
        **_problem_provenance(run, decision),
        "front_size": len(run.front),
        "coland_version": __version__,
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _problem_provenance(run: OptimisationRun, decision: Decision) -> dict[str, Any]:
    """What an issue-13 run was tuned on, the extended vector's scenario fields and the gate
    (empty for a paper run without the gate: its provenance keeps its old keys)."""
    out: dict[str, Any] = {}
    p = run.state.get("problem")
    if isinstance(p, dict):
        ref = p.get("reference") or {}
        out["problem"] = {k: p.get(k) for k in ("decision", "robust", "score", "tracking",
                                                "tracking_slack", "lag_bound")}
        out["problem"]["n_samples"] = len(p.get("samples") or [])
        out["problem"]["hand_tuned_reference"] = {k: ref.get(k) for k in ("F", "ise_h",
                                                                          "landed")}
    x = decision.x
    if len(x) > len(X_COLUMNS):
        sp = decision_of(len(x))
        out["scenario_fields"] = {".".join(v.path): float(val)
                                  for v, val in zip(sp.extras, x[len(X_COLUMNS):],
                                                    strict=True)}
    if decision.gate is not None:
        out["hand_tuned_gate"] = decision.gate
        if decision.chosen_gate is not None:
            out["gate"] = decision.chosen_gate
        out["rule"] = ("lowest J1+J2 (in the method's order) whose flights land without "
                       "oscillation near the ground and pass the no-regression gate against "
                       "the hand-tuned vector (coland.tuning.gate)")
    return out


def _code_version() -> str:
    """coland's version, with the git commit of its source tree when it is a checkout."""
    import subprocess

    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty",
                              "--abbrev=12"], capture_output=True, text=True, timeout=10,
                             check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        out = ""
    return f"coland {__version__}" + (f" (git {out})" if out else "")


def write_choice(path: str | Path, run: OptimisationRun, decision: Decision,
                 command: str) -> dict[str, Any]:
    """Write the chosen vector as a parameter file; return its provenance."""
    prov = provenance(run, decision, command)
    save_params(path, decision.x[:len(X_COLUMNS)], prov)
    return prov


__all__ = ["provenance", "write_choice"]
