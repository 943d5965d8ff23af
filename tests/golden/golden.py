"""Golden files: what each shipped scenario version must keep producing, and what it flies.

Per shipped version (``coland/scenarios/<name>.v<k>.toml``): ``<name>.v<k>.json`` holds its
landing metrics and ``<name>.v<k>.resolved.json`` its fully resolved configuration (every field
of every component, defaults included, the parameter vector's values). ``tests/test_golden.py``
compares both: a changed metric is a change of behaviour; a changed resolved configuration is a
code default that a shipped scenario relies on, changed under its name. Both call for a new
scenario version (a new file), never an edit of the old one or of its golden files.
``python tests/golden/golden.py --write`` writes the files of versions that have none yet
(``--force`` overwrites, for a deliberate regeneration).

Tolerances (per metric name) and why: the simulation is deterministic, so on one machine the
numbers repeat exactly; across platforms and library versions floating-point differences of
~1e-12 grow through a closed-loop flight of 30 000 ticks. They are set well above that drift and
well below what a real change of behaviour moves:

* times: 2 FDM ticks (1/60 s) — touchdown is resolved to one tick;
* positions along track: 1 m (46 m/s × 1/60 s ≈ 0.8 m), across it the same;
* sink rate: 0.02 m/s (the flare decelerates ≈0.3 m/s² near touchdown: 1/60 s ≈ 0.005 m/s);
* heights, separations, clearances: 0.2 m;
* angles: 0.05 deg; load factor: 0.01 g;
* control effort J1, J2 and its moment-weighted forms J1_moment, J2_moment: 2 % relative (an
  integral of squares over the whole flight);
* the nozzle's share of the incremental pitching moment: 0.005 (a ratio of two such integrals);
* normalised responses (overshoot, steady-state error): 0.5 % points / 0.005; rise time 0.5 s.
Strings, booleans, lists (the verdict's failures) and None must match exactly.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent


def versions() -> list[str]:
    """Every shipped scenario version (``scenario1.v1``, …)."""
    from coland.harness.scenario import shipped_scenarios

    return [f"{n}.v{v}" for n, vs in shipped_scenarios().items() for v in vs]


SCENARIOS = tuple(versions())

ABS = {"touchdown_time_s": 1 / 60, "touchdown_spread_s": 1 / 60, "duration_s": 1 / 60,
       "touchdown_x_m": 1.0, "touchdown_y_m": 1.0, "touchdown_sink_rate_mps": 0.02,
       "min_separation_m": 0.2,
       "min_obstacle_clearance_m": 0.2, "consensus_error_rms_m": 0.2,
       "max_abs_elevator_deg": 0.05, "max_abs_tvc_deg": 0.05, "max_alpha_dev_deg": 0.05,
       "max_load_factor_g": 0.01, "min_load_factor_g": 0.01, "overshoot_pct": 0.5,
       "steady_state_error": 0.005, "rise_time_s": 0.5, "tvc_moment_share": 0.005}
REL = {"J1": 0.02, "J2": 0.02, "J1_total": 0.02, "J2_total": 0.02, "J1_moment": 0.02,
       "J2_moment": 0.02, "J1_moment_total": 0.02, "J2_moment_total": 0.02}
SKIP = {"separation_events"}


def current(name: str) -> dict[str, Any]:
    """The metrics of a fresh run of shipped scenario ``name`` (nothing written)."""
    from coland.api import run_scenario

    return run_scenario(name, write=False).metrics


def resolved(name: str) -> dict[str, Any]:
    """The fully resolved configuration of shipped scenario version ``name``."""
    from coland.harness.scenario import load_scenario

    return json.loads(json.dumps(load_scenario(name).to_dict()))


def compare(golden: dict[str, Any], got: dict[str, Any], path: str = "") -> list[tuple]:
    """(field, golden, got, allowed) for every metric that moved beyond its tolerance."""
    moved = []
    for key, want in golden.items():
        if key in SKIP:
            continue
        here = f"{path}.{key}" if path else key
        have = got.get(key, "<missing>") if isinstance(got, dict) else "<missing>"
        if isinstance(want, dict):
            moved += compare(want, have if isinstance(have, dict) else {}, here)
        elif isinstance(want, bool | list) or want is None or isinstance(want, str):
            if have != want:
                moved.append((here, want, have, "exact"))
        elif isinstance(have, int | float) and not isinstance(have, bool):
            if key in REL:
                allowed = REL[key] * max(abs(want), 1e-9)
                tol = f"{REL[key]:.0%} rel"
            else:
                allowed = ABS.get(key, 1e-6)
                tol = f"±{allowed:g}"
            if not math.isfinite(have) or abs(have - want) > allowed:
                moved.append((here, want, have, tol))
        else:
            moved.append((here, want, have, "type"))
    return moved


def table(moved: list[tuple]) -> str:
    """A readable table of what moved."""
    lines = [f"{'metric':<45} {'golden':>14} {'now':>14}  tolerance"]
    for field, want, have, tol in moved:
        def f(v: Any) -> str:
            return f"{v:.6g}" if isinstance(v, float) else str(v)
        lines.append(f"{field:<45} {f(want):>14} {f(have):>14}  {tol}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description="check or regenerate the golden metrics")
    ap.add_argument("--write", action="store_true",
                    help="write the golden files of versions that have none")
    ap.add_argument("--force", action="store_true", help="with --write: overwrite them too")
    args = ap.parse_args()
    for name in SCENARIOS:
        got = current(name)
        path = HERE / f"{name}.json"
        if args.write:
            for p, doc in ((path, got), (HERE / f"{name}.resolved.json", resolved(name))):
                if p.exists() and not args.force:
                    print(f"kept {p.name} (exists; --force overwrites)")
                    continue
                p.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
                print(f"wrote {p.name}")
        else:
            moved = compare(json.loads(path.read_text(encoding="utf-8")), got)
            print(f"{name}: " + ("unchanged" if not moved else "\n" + table(moved)))


if __name__ == "__main__":
    main()
