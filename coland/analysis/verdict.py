"""The run's verdict: did the fleet land safely? Computed from the metrics alone.

A run **passes** when every agent landed (``termination == "landed"``), no pair of agents came
closer than the scenario's separation threshold (``separation_events`` empty) and every agent
that reached an obstacle cleared it by its clearance margin. Anything else fails, with one
reason per finding, in this order: an agent that ended otherwise (a crash at touchdown —
``crash_sink_rate``, ``nose_gear_first`` —, a ``tail_strike`` / ``nose_strike``, a
``crash_obstacle``, a divergence, or still flying at the ``time_limit``), an obstacle passed
below the margin, a loss of separation.

``coland run`` prints it; ``coland run --check`` makes the exit code follow it (0 passed,
1 failed; 2 stays bad input).
"""

from __future__ import annotations

from typing import Any

LANDED = "landed"


def verdict(agents: dict[str, Any], fleet: dict[str, Any],
            clearance_margin_m: float | None) -> dict[str, Any]:
    """``{"passed": bool, "failures": [reason, ...]}`` of a run's per-agent and fleet metrics."""
    failures: list[str] = []
    for a, m in agents.items():
        if m["termination"] != LANDED:
            what = "did not land" if m["termination"] == "time_limit" else "ended"
            failures.append(f"{a}: {what} ({m['termination']})")
    if clearance_margin_m is not None:
        for a, m in agents.items():
            c = m.get("min_obstacle_clearance_m")
            if c is not None and c < clearance_margin_m and m["termination"] != "crash_obstacle":
                failures.append(f"{a}: cleared the obstacle by {c:.1f} m, less than the margin "
                                f"{clearance_margin_m:g} m")
    for e in fleet.get("separation_events") or []:
        a, b = e["agents"]
        failures.append(f"{a}-{b}: loss of separation ({e['distance_m']:.1f} m at "
                        f"{e['time_s']:.1f} s)")
    return {"passed": not failures, "failures": failures}
