"""Tuning throughput: one NSGA-II generation on 1 and 2 local workers, seconds per evaluation,
and the projected wall time of the paper-scale run (60 x 1000 evaluations).

generation  = ``LandingProblem([scenario1], executor=make_executor(w)).evaluate(X)`` (pymoo's
              call, as NSGA-II's evaluator makes it) of the same random population X (uniform in
              the spec bounds, ``--seed``), as NSGA-II's first generation is; timed cold (first
              call: pool spawn + FDM build in each worker) and warm (second call, what every
              later generation costs). Speedup = warm(1) / warm(w). Goal: speedup >= 1.9 on 2
              cores.
evaluation  = ``evaluation.evaluate_one(spec.DEFAULT, [scenario])`` in this process with a warm FDM
              cache: the full scenario flown to touchdown by the default controller (median of
              ``--repeat``). Random vectors often end early (crash, divergence), so a random
              generation is cheaper per evaluation than a converged one; the projection uses
              the larger of the two per-evaluation times.
projection  = pop x gens evaluations x t_eval / speedup on this machine (goal <= 10 h), and on a
              cluster of n cores gens x ceil(pop / n) x t_eval: the generation is a barrier (the
              next one needs all ``pop`` results), evaluations are assumed to take equal time,
              dispatch overhead is neglected, and beyond n = pop cores nothing is gained.
              T / n is printed beside it for comparison.

    python bench/bench_tuning.py [--pop 8] [--workers 2] [--repeat 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

from coland.controllers.fuzzy import spec
from coland.harness.scenario import load_scenario
from coland.tuning.evaluation import evaluate_one
from coland.tuning.executors import make_executor
from coland.tuning.problem import LandingProblem, evaluations


def generation(scenarios, X: np.ndarray, workers: int) -> tuple[float, float, int, float]:
    """Cold and warm wall time of evaluating X with ``workers``, feasible count and the
    concurrency (sum of the evaluations' own wall times / generation wall time) of the warm one."""
    with make_executor(workers) as executor:
        problem = LandingProblem(scenarios, executor=executor)
        t0 = time.perf_counter()
        problem.evaluate(X)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        evals = evaluations(X, problem.evaluate(X, return_as_dictionary=True))
        warm = time.perf_counter() - t0
    return cold, warm, sum(e.feasible for e in evals), sum(e.wall_s for e in evals) / warm


def per_evaluation(name: str, repeat: int) -> tuple[float, str]:
    sc = load_scenario(name)
    cache: dict = {}
    evaluate_one(spec.DEFAULT, [sc], cache)  # builds the FDMs
    walls, reason = [], ""
    for _ in range(repeat):
        e = evaluate_one(spec.DEFAULT, [sc], cache)
        walls.append(e.wall_s)
        reason = "feasible" if e.feasible else e.reason
    return statistics.median(walls), reason


def hms(s: float) -> str:
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pop", type=int, default=8, help="population of the timed generation")
    ap.add_argument("--workers", type=int, default=2, help="parallel workers compared with 1")
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the per-evaluation time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--paper-pop", type=int, default=60)
    ap.add_argument("--paper-gens", type=int, default=1000)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    print(f"machine: {os.cpu_count()} logical cores, load average (1 min) {load:.2f} at start")
    if load > 0.5:
        print("  warning: other processes are running; the 2-worker time and the speedup are "
              "understated when they take a core")
    sc1 = load_scenario("scenario1")
    rng = np.random.default_rng(args.seed)
    X = spec.LOWER + rng.random((args.pop, len(spec.LOWER))) * (spec.UPPER - spec.LOWER)

    print(f"\none generation of scenario1, population {args.pop} (random, seed {args.seed}):")
    res = {}
    for w in (1, args.workers):
        cold, warm, n_feas, conc = generation([sc1], X, w)
        res[w] = warm
        print(f"  workers {w}: cold {cold:7.2f} s, warm {warm:7.2f} s "
              f"({warm / args.pop:.3f} s/eval, {n_feas}/{args.pop} feasible, "
              f"concurrency {conc:.2f})")
    speedup = res[1] / res[args.workers]
    print(f"  speedup warm(1)/warm({args.workers}) = {speedup:.2f}  (goal >= 1.9: "
          f"{'met' if speedup >= 1.9 else 'NOT met'}; efficiency {speedup / args.workers:.0%})")

    print("\nseconds per evaluation, full scenario flown by spec.DEFAULT (warm FDMs, 1 process):")
    t_eval = {}
    for name in ("scenario1", "scenario2"):
        t, why = per_evaluation(name, args.repeat)
        t_eval[name] = t
        print(f"  {name}: {t:.3f} s/eval ({why})")
    t_gen = res[1] / args.pop
    print(f"  random generation (workers 1): {t_gen:.3f} s/eval")

    n = args.paper_pop * args.paper_gens
    print(f"\nprojection of the paper-scale run: {args.paper_pop} x {args.paper_gens} = {n} "
          "evaluations")
    projected = {}
    for label, names in (("scenario1", ("scenario1",)),
                         ("scenario1+scenario2", ("scenario1", "scenario2"))):
        t = max(sum(t_eval[s] for s in names), t_gen if names == ("scenario1",) else 0.0)
        serial = n * t
        local = serial / speedup
        projected[label] = (t, local)
        print(f"  {label}: t_eval {t:.3f} s -> 1 core {hms(serial)}, this machine "
              f"({args.workers} workers, measured speedup {speedup:.2f}) {hms(local)} "
              f"(goal <= 10 h: {'met' if local <= 10 * 3600 else 'NOT met'})")
        for cores in (4, 8, 16, 32, 60):
            barrier = args.paper_gens * math.ceil(args.paper_pop / cores) * t
            print(f"      {cores:3d} cores: {hms(barrier):>9} with the generation barrier "
                  f"(T/n = {hms(serial / cores)})")
    print(f"\nload average (1 min) {os.getloadavg()[0]:.2f} at the end")
    (t1, h1), (t12, h12) = projected["scenario1"], projected["scenario1+scenario2"]
    print(f"\nfor `coland optimize --help` (coland/cli/tuning.py): a paper-scale run "
          f"({args.paper_pop} x {args.paper_gens} = {n} evaluations) costs about {hms(h1)} "
          f"with scenario1 ({t1:.2f} s per evaluation) and {hms(h12)} with both scenarios "
          f"({t12:.2f} s), {args.workers} workers on this {os.cpu_count()}-core machine")


if __name__ == "__main__":
    main()
