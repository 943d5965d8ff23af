"""Fuzzy allocator costs, side by side in one run (issue 3's three ratios).

(a) one evaluation of both FIS for 3 agents, fast engine vs scikit-fuzzy's
    ``ControlSystemSimulation`` on the same inputs (goal: fast >= 1000x faster);
(b) that fast evaluation vs one JSBSim step of the same 3 aircraft (goal: <= 1.0x);
(c) the closed-loop ratio of bench_closed_loop.py with the fuzzy allocator flying
    (goal: <= 1.5), and with the PID baseline for reference.

    python bench/bench_fuzzy.py [--repeat 5] [--skfuzzy-calls 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
from bench_closed_loop import bare, closed_loop

from coland.controllers.fuzzy import engine, reference, spec
from coland.harness.scenario import load_scenario
from coland.harness.simulator import Fleet


def best_of(fn, repeat: int, inner: int) -> float:
    """Best (least disturbed) mean time per call [s] over ``repeat`` batches of ``inner``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        best = min(best, (time.perf_counter() - t0) / inner)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skfuzzy-calls", type=int, default=10,
                    help="scikit-fuzzy evaluations timed (each is one agent, one FIS)")
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = 3
    blocks = spec.split(spec.DEFAULT[None, :])
    tvc = spec.sample(spec.TVC, blocks["tvc"])
    ele = spec.sample(spec.ELEVATOR, blocks["elevator"])
    both = spec.stack(tvc, ele)
    rows = np.array([0] * n + [1] * n, dtype=np.int64)
    x1 = rng.uniform(-1.0, 1.0, 2 * n)
    x2 = rng.uniform(-1.0, 1.0, 2 * n)
    out = np.empty(2 * n)
    engine.evaluate(both, x1, x2, out, rows)  # compile / warm up
    fast = best_of(lambda: engine.evaluate(both, x1, x2, out, rows), args.repeat, 2000)

    # scikit-fuzzy, plain ControlSystemSimulation (stock rule ordering), same sets and inputs
    from skfuzzy import control as ctrl

    sims = [(ctrl.ControlSystemSimulation(reference.build_system(s, 0)), s.fis)
             for s in (tvc, ele)]
    k = 0
    t0 = time.perf_counter()
    for _ in range(args.skfuzzy_calls):
        sim, fis = sims[k % 2]
        sim.input[fis.inputs[0]] = x1[k % (2 * n)]
        sim.input[fis.inputs[1]] = x2[k % (2 * n)]
        sim.compute()
        k += 1
    sk_one = (time.perf_counter() - t0) / args.skfuzzy_calls
    sk = sk_one * 2 * n  # both FIS for 3 agents

    sc = load_scenario("scenario1").replace(duration_s=args.duration)
    fleet = Fleet(sc.aircraft, n, sc.dt_s)
    fleet.reset(sc)
    runs = [a.run for a in fleet.agents]

    def one_step() -> None:
        for r in runs:
            r()

    step = best_of(one_step, args.repeat, 2000)

    ratios = {}
    for name in ("fuzzy", "pid"):
        s2 = sc.replace(controller=dataclasses.replace(sc.controller, longitudinal=name))
        closed_loop(fleet, s2)  # warm-up
        cl, br = [], []
        for _ in range(args.repeat):
            w, ticks = closed_loop(fleet, s2)
            cl.append(w)
            br.append(bare(fleet, s2, ticks))
        ratios[name] = statistics.median(cl) / statistics.median(br)

    print(f"both FIS, {n} agents, {tvc.uo.shape[1]}-point output universes:")
    print(f"  fast engine            {fast * 1e6:10.2f} us")
    print(f"  scikit-fuzzy           {sk * 1e6:10.0f} us  ({sk_one * 1e3:.1f} ms per compute)")
    print(f"(a) skfuzzy / fast       {sk / fast:10.0f} x   (goal >= 1000)")
    print(f"  one JSBSim step, {n} aircraft {step * 1e6:6.2f} us")
    print(f"(b) fast / JSBSim step   {fast / step:10.2f} x   (goal <= 1.0)")
    print(f"(c) closed loop / bare JSBSim, controllers every {sc.controller.rate_divisor} ticks: "
          f"fuzzy {ratios['fuzzy']:.2f} (goal <= 1.5), pid {ratios['pid']:.2f}")


if __name__ == "__main__":
    main()
