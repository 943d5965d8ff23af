"""Build a scenario in code, vary it, fly it, print metrics, save one plot.

Four agents (one more than the paper) start from 550-400 m on lanes whose spacing is varied and
fly the defaults: the tuned fuzzy allocator, consensus over a complete graph led by the first
(highest) agent, the flare. Each run's minimum separation and touchdown spread are printed (the
agents agree on their height, so the closest approach is the lane spacing, and they touch down
together) and the trajectories of the closest-spaced run are saved as a figure.

    python examples/lane_spacing_study.py [--duration S] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from coland import AgentIC, Scenario, run_scenario
from coland.plots.flight import trajectory_figure
from coland.plots.style import save_figure


def make_scenario(spacing_m: float, duration_s: float) -> Scenario:
    """Four agents on parallel lanes ``spacing_m`` apart, Table 4 speeds and attitudes; every
    other field takes its default (the recommended configuration)."""
    agents = tuple(
        AgentIC(id=f"U{k + 1}", altitude_m=550.0 - 50.0 * k, lane_offset_m=spacing_m * (k - 1.5))
        for k in range(4)
    )
    return Scenario(name=f"lanes{spacing_m:g}", agents=agents, duration_s=duration_s,
                    description=f"four agents, lanes {spacing_m:g} m apart")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=260.0, help="time limit per run [s]")
    ap.add_argument("--out", type=Path, default=Path("runs/examples"),
                    help="where the figure goes")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = make_scenario(40.0, args.duration)
    print(f"{'lanes [m]':>9} {'min sep [m]':>11} {'spread [s]':>10} {'landed':>6} "
          f"{'J1 [deg2 s]':>11}")
    closest = None
    for spacing in (40.0, 80.0, 120.0):
        sc = base.replace(name=f"lanes{spacing:g}", agents=tuple(
            dataclasses.replace(a, lane_offset_m=spacing * (k - 1.5))
            for k, a in enumerate(base.agents)))
        res = run_scenario(sc, write=False)
        f = res.metrics["fleet"]
        spread = f["touchdown_spread_s"]
        print(f"{spacing:9.0f} {f['min_separation_m']:11.1f} "
              f"{'-' if spread is None else format(spread, '.1f'):>10} "
              f"{'yes' if f['landed_all'] else 'no':>6} {f['J1_total']:11.2f}")
        closest = closest or res
    fig = trajectory_figure(closest.telemetry, title=closest.scenario.description)
    path = args.out / "lane_spacing_trajectories.png"
    save_figure(fig, path)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
