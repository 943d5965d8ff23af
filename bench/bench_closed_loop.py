"""Closed loop vs bare JSBSim: wall time of the 3-agent scenario, side by side in one run.

closed loop = ``Simulator(scenario1).run()`` (baseline controller stack, telemetry on)
bare        = the same three FDMs reset at the same ICs and trim, stepped for the same number of
              ticks with constant controls (``fdm.run()`` only).
Prints both medians (of ``--repeat`` interleaved repeats) and the ratio. Goal: ratio <= 1.5.

    python bench/bench_closed_loop.py [--duration 60] [--repeat 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from coland.harness.scenario import load_scenario
from coland.harness.simulator import Fleet, Simulator


def closed_loop(fleet: Fleet, sc) -> tuple[float, int]:
    sim = Simulator(sc, fleet=fleet)
    t0 = time.perf_counter()
    out = sim.run()
    sim.telemetry()
    wall = time.perf_counter() - t0
    assert all(s == "time_limit" for s in out.termination), out.termination
    return wall, sc.n_ticks


def bare(fleet: Fleet, sc, n_ticks: int) -> float:
    fleet.reset(sc)
    runs = [a.run for a in fleet.agents]
    t0 = time.perf_counter()
    for _ in range(n_ticks):
        for r in runs:
            r()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per repeat")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default="scenario1")
    ap.add_argument("--rate-divisor", type=int, default=None,
                    help="controller rate divisor (default: the scenario's)")
    ap.add_argument("--controller", default=None, help="fuzzy or pid (default: the scenario's)")
    args = ap.parse_args()
    sc = load_scenario(args.scenario).replace(duration_s=args.duration)
    if args.controller is not None:
        sc = sc.replace(controller=dataclasses.replace(sc.controller,
                                                       longitudinal=args.controller))
    if args.rate_divisor is not None:
        sc = sc.replace(controller=dataclasses.replace(sc.controller,
                                                       rate_divisor=args.rate_divisor))
    fleet = Fleet(sc.aircraft, len(sc.agents), sc.dt_s)
    closed_loop(fleet, sc)  # warm-up (trim cache, first-call costs)
    cl, br = [], []
    for _ in range(args.repeat):
        w, n = closed_loop(fleet, sc)
        cl.append(w)
        br.append(bare(fleet, sc, n))
    c, b = statistics.median(cl), statistics.median(br)
    n = sc.n_ticks
    print(f"scenario {sc.name} ({sc.controller.longitudinal}): {len(sc.agents)} agents, "
          f"{n} ticks at {sc.rate_hz} Hz, "
          f"controller every {sc.controller.rate_divisor} tick(s), log every {sc.log_divisor}")
    print(f"closed loop: {c:.3f} s  ({c / n * 1e6:.1f} us/tick)")
    print(f"bare JSBSim: {b:.3f} s  ({b / n * 1e6:.1f} us/tick)")
    print(f"ratio closed/bare: {c / b:.2f}  (goal <= 1.5)")


if __name__ == "__main__":
    main()
