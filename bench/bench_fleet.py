"""Cost per agent-tick of a fleet's flight against its size: N = 3 … 50 agents on chain, ring,
star and geometric graphs, side by side in one run.

Each configuration flies the first ``--duration`` seconds (60 s: every agent still on its
approach, so every tick steps every agent) of a fleet abreast on lanes 60 m apart, altitudes
cycling 560/460/510 m (N = 3 is scenario 1's fleet; the same layout as
``tests/harness/fleet_support.py``), consensus with the gain fitted to the graph
(``consensus_time_s = 10``), geometric radius 130 m. Timed: ``Simulator.run()`` on FDMs reused
from a warm-up flight (compiled kernels, loaded aircraft, cached trims), without telemetry and
with it (the recorder, then the telemetry table). The cost per agent-tick is the wall time
over N × FDM steps, wall and CPU. Rounds are interleaved (one flight of every configuration
per round, so a change in the machine's load touches them all alike); medians are printed with
the ratio to N = 3 on the same graph, of the CPU time: on a machine shared with other work the
wall time also counts the time the process waited for a core (measured here: wall 9.7–17.3 µs
where CPU was 9.4–11.5), the CPU time is what the flight itself costs, cache misses included.
Goal: every ratio within 1.2 (the coordination may grow with the graph's edges, nothing else
faster than N).

``--orders agent,tick`` also times the tick-by-tick loop (every agent one FDM step, then the
next tick; what the simulator did before agent-major periods, coland/harness/period.py) in the
same rounds.

    python bench/bench_fleet.py [--sizes 3,5,10,20,50] [--graphs chain,ring,star,geometric]
                                [--repeat 3] [--duration 60] [--orders agent]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from coland.harness.fleet import Fleet
from coland.harness.scenario import AgentIC, Scenario, load_scenario
from coland.harness.simulator import Simulator

GOAL = 1.2
LANE_SPACING_M = 60.0
ALTITUDES_M = (560.0, 460.0, 510.0)
RADIUS_M = 130.0
CONSENSUS_TIME_S = 10.0


def fleet(n: int, graph: str, duration_s: float) -> Scenario:
    """Scenario 1 with n agents abreast on lanes 60 m apart over ``graph``."""
    sc = load_scenario("scenario1")
    agents = tuple(AgentIC(id=f"A{i + 1}", altitude_m=ALTITUDES_M[i % 3],
                           lane_offset_m=LANE_SPACING_M * (i - (n - 1) / 2.0))
                   for i in range(n))
    c = dataclasses.replace(sc.coordination, graph=graph, consensus_time_s=CONSENSUS_TIME_S,
                            radius_m=RADIUS_M if graph == "geometric" else 0.0)
    return sc.replace(name=f"fleet{n}-{graph}", agents=agents, coordination=c,
                      duration_s=duration_s)


def fly(sc: Scenario, fdms: Fleet, record: bool, order: str) -> tuple[float, float, int]:
    """(wall [s], CPU [s], agent-ticks) of one flight on reused FDMs."""
    w0, c0 = time.perf_counter(), time.process_time()
    sim = Simulator(sc, fleet=fdms, record=record)
    if order == "agent":
        sim.run()
    else:  # tick by tick: one FDM step of every agent per call
        sim.reset()
        tick = 0
        while not sim._advance(tick) and tick < sc.n_ticks:
            tick += 1
        sim._tick = tick + 1
        sim._close()
    if record:
        sim.telemetry()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    out = sim.outcome()
    return wall, cpu, sum(min(t, sc.n_ticks) for t in out.end_tick)  # FDM steps taken


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="3,5,10,20,50")
    ap.add_argument("--graphs", default="chain,ring,star,geometric")
    ap.add_argument("--repeat", type=int, default=3, help="rounds (medians are printed)")
    ap.add_argument("--duration", type=float, default=60.0, help="flight time [s]")
    ap.add_argument("--orders", default="agent", help="agent, tick or agent,tick")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    graphs = args.graphs.split(",")
    orders = args.orders.split(",")
    configs = [(n, g, rec, o) for o in orders for g in graphs for n in sizes
               for rec in (False, True)]
    scenarios = {(n, g): fleet(n, g, args.duration) for g in graphs for n in sizes}
    fdms = {}
    for (n, _g), sc in scenarios.items():  # warm-up: compile, load, trim; FDMs kept per size
        fdms.setdefault(n, Fleet.for_scenario(sc))
        fly(sc, fdms[n], True, "agent")
    times: dict[tuple, list[tuple[float, float]]] = {c: [] for c in configs}
    for _ in range(args.repeat):
        for c in configs:
            n, g, rec, o = c
            wall, cpu, agent_ticks = fly(scenarios[n, g], fdms[n], rec, o)
            times[c].append((wall / agent_ticks * 1e6, cpu / agent_ticks * 1e6))
    med = {c: (statistics.median(w for w, _ in v), statistics.median(p for _, p in v))
           for c, v in times.items()}
    print(f"cost per agent-tick [µs], {args.duration:g} s flights, median of {args.repeat} "
          f"interleaved rounds (wall / CPU); ratio = CPU / CPU at N = {sizes[0]}")
    print(f"{'order':6} {'graph':10} {'N':>3}  {'no telemetry':>14} {'ratio':>6}  "
          f"{'telemetry':>14} {'ratio':>6}")
    worst = 0.0
    for o in orders:
        for g in graphs:
            base = {rec: med[sizes[0], g, rec, o][1] for rec in (False, True)}
            for n in sizes:
                cells = []
                for rec in (False, True):
                    w, p = med[n, g, rec, o]
                    ratio = p / base[rec]
                    if o == "agent":
                        worst = max(worst, ratio)
                    cells.append(f"{w:6.2f} / {p:5.2f} {ratio:6.2f}")
                print(f"{o:6} {g:10} {n:3d}  {cells[0]}  {cells[1]}")
    if "agent" in orders:
        verdict = "meets" if worst <= GOAL else "misses"
        print(f"largest ratio {worst:.2f}: {verdict} the goal (<= {GOAL})")


if __name__ == "__main__":
    main()
