"""Fuzzy allocator costs, side by side in one run (issue 3's three ratios).

(a) one evaluation of both FIS for 3 agents, fast engine vs scikit-fuzzy's
    ``ControlSystemSimulation`` on the same inputs (goal: fast >= 1000x faster);
(b) that fast evaluation vs one JSBSim step of the same 3 aircraft (goal: <= 1.0x);
(c) the closed-loop ratio of bench_closed_loop.py with the fuzzy allocator flying
    (goal: <= 1.5), and with the PID baseline for reference.

The ``surface`` backend (issue 13: tables of the exact engine, interpolated) is timed the same
way beside the fast engine, its tables built beforehand (a tuning evaluation pays for them:
bench_tuning.py), and flies (c) too; its largest difference from the fast engine over the timed
inputs is printed.

For (a) both engines are timed the same way: ``--repeat`` batches of ``--calls`` calls, one call
= both FIS for 3 agents, every call on a fresh input set drawn from one seeded generator (the
same sequence for both engines, none seen before, the warm-up included), best batch mean.
``ControlSystemSimulation`` caches the outputs of inputs it has seen, so a repeated input
would time a dictionary lookup instead of an inference.

    python bench/bench_fuzzy.py [--repeat 5] [--calls 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np
from bench_closed_loop import bare, closed_loop

from coland.controllers.fuzzy import engine, reference, spec, surface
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


def best_of_inputs(fn, batches) -> float:
    """Best (least disturbed) mean time per call [s] of ``fn(a, b)`` over the batches of input
    pairs ``batches`` (one call per pair; the same statistic as :func:`best_of`)."""
    best = float("inf")
    for batch in batches:
        t0 = time.perf_counter()
        for a, b in batch:
            fn(a, b)
        best = min(best, (time.perf_counter() - t0) / len(batch))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--calls", type=int, default=10,
                    help="calls per batch for both engines (one call = both FIS, 3 agents)")
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = 3
    blocks = spec.split(spec.DEFAULT[None, :])
    tvc = spec.sample(spec.TVC, blocks["tvc"])
    ele = spec.sample(spec.ELEVATOR, blocks["elevator"])
    both = spec.stack(tvc, ele)
    rows = np.array([0] * n + [1] * n, dtype=np.int64)  # input j uses FIS rows[j] (0 TVC, 1 ele)
    # one fresh input set per call, the warm-up call first: (1 + repeat * calls, 2, 2n)
    x = rng.uniform(-1.0, 1.0, (1 + args.repeat * args.calls, 2, 2 * n))
    for f in (0, 1):  # no (FIS, x1, x2) pair twice: every timed call misses skfuzzy's cache
        pairs = x[:, :, rows == f].transpose(0, 2, 1).reshape(-1, 2)
        assert len(np.unique(pairs, axis=0)) == len(pairs)
    warm = (x[0, 0], x[0, 1])
    batches = [[(x[k, 0], x[k, 1]) for k in range(1 + b * args.calls, 1 + (b + 1) * args.calls)]
               for b in range(args.repeat)]

    out = np.empty(2 * n)
    engine.evaluate(both, *warm, out, rows)  # compile / warm up
    fast = best_of_inputs(lambda a, b: engine.evaluate(both, a, b, out, rows), batches)
    for fis in (spec.TVC, spec.ELEVATOR):  # whole tables: the timed calls build nothing
        surface.table(fis, blocks[fis.name][0])
    surf = surface.for_sampled(blocks["tvc"], blocks["elevator"], both)
    out_s = np.empty(2 * n)
    surf.evaluate(*warm, out_s, rows)
    tab = best_of_inputs(lambda a, b: surf.evaluate(a, b, out_s, rows), batches)
    surf_diff = max(float(np.max(np.abs(surf.evaluate(a, b, np.empty(2 * n), rows)
                                        - engine.evaluate(both, a, b, None, rows))))
                    for a, b in sum(batches, []))

    # scikit-fuzzy, plain ControlSystemSimulation (stock rule ordering), same sets and inputs
    from skfuzzy import control as ctrl

    sims = [(ctrl.ControlSystemSimulation(reference.build_system(s, 0)), s.fis)
            for s in (tvc, ele)]
    sk_out: list[float] = []

    def skfuzzy_call(a: np.ndarray, b: np.ndarray) -> None:
        for j in range(2 * n):
            sim, fis = sims[rows[j]]
            sim.input[fis.inputs[0]] = a[j]
            sim.input[fis.inputs[1]] = b[j]
            sim.compute()
            sk_out.append(sim.output[fis.output])

    skfuzzy_call(*warm)  # warm up, as the fast engine
    sk = best_of_inputs(skfuzzy_call, batches)  # both FIS for 3 agents
    sk_one = sk / (2 * n)
    # both engines computed the same thing (the fast engine matches skfuzzy to 1e-9)
    fast_out = [engine.evaluate(both, a, b, None, rows) for a, b in [warm, *sum(batches, [])]]
    max_diff = float(np.max(np.abs(np.concatenate(fast_out) - np.array(sk_out))))

    sc = load_scenario("scenario1").replace(duration_s=args.duration)
    fleet = Fleet(sc.aircraft, n, sc.dt_s)
    fleet.reset(sc)
    runs = [a.run for a in fleet.agents]

    def one_step() -> None:
        for r in runs:
            r()

    step = best_of(one_step, args.repeat, 2000)

    ratios = {}
    for name in ("fuzzy", "surface", "pid"):
        c = dataclasses.replace(sc.controller, longitudinal="pid" if name == "pid" else "fuzzy")
        c = dataclasses.replace(c, fuzzy=dataclasses.replace(
            c.fuzzy, backend="surface" if name == "surface" else "fast"))
        s2 = sc.replace(controller=c)
        closed_loop(fleet, s2)  # warm-up
        cl, br = [], []
        for _ in range(args.repeat):
            w, ticks = closed_loop(fleet, s2)
            cl.append(w)
            br.append(bare(fleet, s2, ticks))
        ratios[name] = statistics.median(cl) / statistics.median(br)

    print(f"both FIS, {n} agents, {tvc.uo.shape[1]}-point output universes:")
    print(f"  {args.repeat} batches of {args.calls} calls, each on a fresh input set, best batch "
          f"mean; |fast - skfuzzy| <= {max_diff:.1e}")
    print(f"  fast engine            {fast * 1e6:10.2f} us")
    print(f"  scikit-fuzzy           {sk * 1e6:10.0f} us  ({sk_one * 1e3:.1f} ms per compute)")
    print(f"(a) skfuzzy / fast       {sk / fast:10.0f} x   (goal >= 1000)")
    print(f"  one JSBSim step, {n} aircraft {step * 1e6:6.2f} us")
    print(f"  surface backend        {tab * 1e6:10.2f} us  (|surface - fast| <= {surf_diff:.1e}°)")
    print(f"(b) fast / JSBSim step   {fast / step:10.2f} x   (goal <= 1.0)")
    print(f"    surface / JSBSim step{tab / step:10.2f} x")
    print(f"(c) closed loop / bare JSBSim, controllers every {sc.controller.rate_divisor} ticks: "
          f"fuzzy {ratios['fuzzy']:.2f}, surface {ratios['surface']:.2f} (goal <= 1.5), "
          f"pid {ratios['pid']:.2f}")


if __name__ == "__main__":
    main()
