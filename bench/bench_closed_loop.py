"""Closed loop vs bare JSBSim: wall time of the 3-agent scenario, side by side in one run.

closed loop = ``Simulator(scenario1).run()`` (the controller stack, telemetry on)
bare        = the same three FDMs reset at the same ICs and trim, stepped for the same number of
              ticks with constant controls (``fdm.run()`` only).
Every variant (``--variants``: ``pid``, ``fuzzy`` = the fuzzy allocator on its exact ``fast``
engine, ``surface`` = the allocator on the tabulated ``surface`` backend, or ``<controller>`` /
``fuzzy:<backend>``) is flown in the same rounds, interleaved, each round timing its own bare
stepping right after it; the ratio is median(closed) / median(bare) per variant, and the spread
is the least and greatest per-round ratio. Goal (issue 13): fuzzy allocator on the surface
backend <= 1.5 (exact engine 2.10, PID 1.45 when the issue was filed).

``--profile`` adds, per variant, where the closed loop's time goes beyond the bare stepping:
cProfile's own time of the controllers' ``step``, the recorder and the rest, scaled to the
unprofiled closed-loop time (cProfile slows Python calls, so these are shares, not times).

    python bench/bench_closed_loop.py [--duration 60] [--repeat 5] [--variants pid,fuzzy,surface]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import statistics
import time

import profile_groups  # bench/profile_groups.py (the bench folder is on sys.path)

from coland.harness.scenario import load_scenario
from coland.harness.simulator import Fleet, Simulator

CLOCK = time.perf_counter
"""What is timed: wall time; ``--cpu`` switches to this process's CPU time (less sensitive to
other processes taking the core on a shared machine)."""


def closed_loop(fleet: Fleet, sc) -> tuple[float, int]:
    sim = Simulator(sc, fleet=fleet)
    t0 = CLOCK()
    out = sim.run()
    sim.telemetry()
    wall = CLOCK() - t0
    assert all(s == "time_limit" for s in out.termination), out.termination
    return wall, sc.n_ticks


def bare(fleet: Fleet, sc, n_ticks: int) -> float:
    fleet.reset(sc)
    runs = [a.run for a in fleet.agents]
    t0 = CLOCK()
    for _ in range(n_ticks):
        for r in runs:
            r()
    return CLOCK() - t0


def variant(sc, name: str):
    """The scenario flown by variant ``name`` (module doc)."""
    if name == "surface":
        name = "fuzzy:surface"
    controller, _, backend = name.partition(":")
    c = dataclasses.replace(sc.controller, longitudinal=controller)
    if backend:
        c = dataclasses.replace(c, fuzzy=dataclasses.replace(c.fuzzy, backend=backend))
    elif controller == "fuzzy":
        c = dataclasses.replace(c, fuzzy=dataclasses.replace(c.fuzzy, backend="fast"))
    return sc.replace(controller=c)


GROUPS = (("JSBSim stepping", ("harness/period.py", "harness/fdm.py", "jsbsim")),
          ("fuzzy engine/surface", ("fuzzy/engine.py", "fuzzy/surface.py")),
          ("other controllers", ("controllers/",)),
          ("telemetry", ("harness/telemetry.py", "records/")),
          ("pandas/numpy", ("pandas", "numpy")))


def profile_shares(fleet: Fleet, sc) -> dict[str, float]:
    """Shares of the closed loop's profiled own time by where it is spent (:data:`GROUPS`,
    first match of the file name; JSBSim's run is C++ called from harness/period.py, so its
    time is that function's own; the rest is the simulator's loop and Python)."""
    prof = cProfile.Profile()
    prof.enable()
    closed_loop(fleet, sc)
    prof.disable()
    return profile_groups.shares(prof, GROUPS, "simulator loop + rest")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per repeat")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default="scenario1")
    ap.add_argument("--rate-divisor", type=int, default=None,
                    help="controller rate divisor (default: the scenario's)")
    ap.add_argument("--variants", default="pid,fuzzy,surface",
                    help="comma-separated: pid, fuzzy (exact), surface, or fuzzy:<backend>")
    ap.add_argument("--controller", default=None,
                    help="one variant only (as --variants with one name; kept for old commands)")
    ap.add_argument("--profile", action="store_true", help="where the time goes (module doc)")
    ap.add_argument("--cpu", action="store_true", help="time CPU, not wall (CLOCK)")
    args = ap.parse_args()
    if args.cpu:
        global CLOCK
        CLOCK = time.process_time
    sc = load_scenario(args.scenario).replace(duration_s=args.duration)
    if args.rate_divisor is not None:
        sc = sc.replace(controller=dataclasses.replace(sc.controller,
                                                       rate_divisor=args.rate_divisor))
    names = [args.controller] if args.controller else args.variants.split(",")
    scs = {n: variant(sc, n) for n in names}
    fleet = Fleet(sc.aircraft, len(sc.agents), sc.dt_s)
    for s in scs.values():
        closed_loop(fleet, s)  # warm-up (trim cache, compiled kernels, surface tables)
    cl = {n: [] for n in names}
    br = {n: [] for n in names}
    for _ in range(args.repeat):
        for n, s in scs.items():
            w, ticks = closed_loop(fleet, s)
            cl[n].append(w)
            br[n].append(bare(fleet, s, ticks))
    n_ticks = sc.n_ticks
    print(f"scenario {sc.name}: {len(sc.agents)} agents, {n_ticks} ticks at {sc.rate_hz} Hz, "
          f"controller every {sc.controller.rate_divisor} tick(s), log every {sc.log_divisor}; "
          f"{args.repeat} interleaved rounds, medians of {'CPU' if args.cpu else 'wall'} time")
    print(f"{'variant':>16} {'closed [s]':>11} {'us/tick':>8} {'bare [s]':>9} {'ratio':>6} "
          f"{'spread':>11}")
    for n in names:
        c, b = statistics.median(cl[n]), statistics.median(br[n])
        per = [x / y for x, y in zip(cl[n], br[n], strict=True)]
        print(f"{n:>16} {c:11.3f} {c / n_ticks * 1e6:8.1f} {b:9.3f} {c / b:6.2f} "
              f"{min(per):5.2f}-{max(per):5.2f}")
    print("goal: surface <= 1.5")
    if args.profile:
        print("\nprofiled own-time shares of the closed loop (cProfile):")
        for n, s in scs.items():
            sh = profile_shares(fleet, s)
            print(f"{n:>16} " + ", ".join(f"{k} {v:.1%}" for k, v in sh.items()))


if __name__ == "__main__":
    main()
