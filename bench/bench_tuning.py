"""Tuning throughput, exact engine vs surface backend, and the paper-scale projection.

evaluation  = ``evaluation.evaluate_one(spec.DEFAULT, scenarios)``: the scenarios (default both
              shipped ones) flown to touchdown by the default controller, in this process with
              warm FDMs, with the fuzzy backend ``fast`` (the exact engine) and ``surface``
              side by side: ``--repeat`` interleaved rounds, medians, spread = least and
              greatest per-round ratio. Before every surface evaluation the table cache is
              emptied, so each one pays its tables' build, as every new vector of an
              optimisation does. Goal (issue 13): surface <= 0.7 x exact.
generation  = ``LandingProblem(scenarios, executor=...).evaluate(X)`` (pymoo's call, as NSGA-II's
              evaluator makes it) of one random population X (uniform in the spec bounds,
              ``--seed``) with the surface backend, on 1 worker, ``--workers`` spawn workers
              and a Dask LocalCluster of ``--workers`` processes on this machine
              (``coland optimize --dask local``), timed cold (first call: spawn, imports, FDMs)
              and warm (second call, what every later generation costs). Speedup =
              warm(1) / warm(w). Concurrency = sum of the evaluations' own wall times / warm
              wall; per-task overhead = (w x warm - sum of the evaluations' times) / pop.
projection  = pop x gens evaluations x t_eval / speedup on this machine (goal <= 10 h), t_eval
              the larger of the default vector's evaluation and the random generation's mean
              (random vectors often end early); on a cluster of n cores
              gens x ceil(pop / n) x (t_eval + Dask's measured per-task overhead): the generation
              is a barrier (the next one needs all ``pop`` results), evaluations are assumed to
              take equal time, and beyond n = pop cores nothing is gained. T / n beside it.

    python bench/bench_tuning.py [--pop 8] [--workers 2] [--repeat 3] [--seed 0] [--no-dask]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import time

import numpy as np
import profile_groups  # bench/profile_groups.py (the bench folder is on sys.path)

from coland.controllers.fuzzy import spec, surface
from coland.harness.scenario import load_scenario
from coland.tuning.evaluation import evaluate_one
from coland.tuning.executors import make_executor
from coland.tuning.problem import LandingProblem, evaluations


def with_backend(sc, backend: str):
    """``sc`` with its fuzzy allocator on ``backend``."""
    c = sc.controller
    return sc.replace(controller=dataclasses.replace(
        c, fuzzy=dataclasses.replace(c.fuzzy, backend=backend)))


def generation(scenarios, X: np.ndarray, workers: int, dask: str | None = None
               ) -> tuple[float, float, int, float, float, float]:
    """Cold and warm wall time of evaluating X, the feasible count, the concurrency, the
    per-task overhead [s] of the warm call (module doc) and this process's CPU time of the warm
    call (the evaluations' own CPU when ``workers == 1``: they run here)."""
    with make_executor(workers, dask) as executor:
        problem = LandingProblem(scenarios, executor=executor)
        t0 = time.perf_counter()
        problem.evaluate(X)
        cold = time.perf_counter() - t0
        surface._CACHE.clear()  # the warm call builds its tables again, as new vectors would
        t0, c0 = time.perf_counter(), time.process_time()
        evals = evaluations(X, problem.evaluate(X, return_as_dictionary=True))
        warm, cpu = time.perf_counter() - t0, time.process_time() - c0
    own = sum(e.wall_s for e in evals)
    return (cold, warm, sum(e.feasible for e in evals), own / warm,
            max(0.0, (workers * warm - own) / len(X)), cpu)


def side_by_side(scenarios, repeat: int) -> tuple[dict[str, list[float]], dict[str, list[float]],
                                                   list[float]]:
    """Wall and CPU time of one evaluation of spec.DEFAULT per backend, interleaved rounds,
    and the fraction of table tiles each surface evaluation built."""
    scs = {b: [with_backend(s, b) for s in scenarios] for b in ("fast", "surface")}
    cache: dict = {}
    for b in scs:  # warm-up: FDMs, compiled kernels
        evaluate_one(spec.DEFAULT, scs[b], cache)
    walls: dict[str, list[float]] = {b: [] for b in scs}
    cpus: dict[str, list[float]] = {b: [] for b in scs}
    tiles = []
    for _ in range(repeat):
        for b, s in scs.items():
            surface._CACHE.clear()  # every evaluation builds its tables (module doc)
            c0 = time.process_time()
            walls[b].append(evaluate_one(spec.DEFAULT, s, cache).wall_s)
            cpus[b].append(time.process_time() - c0)
            if b == "surface":
                tiles.append(float(np.mean([t.built.mean() for t in surface._CACHE.values()])))
    return walls, cpus, tiles


GROUPS = (("JSBSim stepping", ("harness/period.py", "harness/fdm.py", "jsbsim")),
          ("fuzzy engine/surface", ("fuzzy/engine.py", "fuzzy/surface.py")),
          ("other controllers", ("controllers/",)),
          ("telemetry", ("harness/telemetry.py", "records/")),
          ("metrics + constraints", ("analysis/", "tuning/")),
          ("pandas/numpy", ("pandas", "numpy")))


def profile(scenarios, backend: str) -> dict[str, float]:
    """Shares of one evaluation's profiled own time by where it is spent (:data:`GROUPS`,
    first match of the file name; the rest is the harness's loop and Python)."""
    import cProfile

    scs = [with_backend(s, backend) for s in scenarios]
    cache: dict = {}
    evaluate_one(spec.DEFAULT, scs, cache)
    surface._CACHE.clear()
    prof = cProfile.Profile()
    prof.enable()
    evaluate_one(spec.DEFAULT, scs, cache)
    prof.disable()
    return profile_groups.shares(prof, GROUPS, "harness loop + rest")


def hms(s: float) -> str:
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pop", type=int, default=8, help="population of the timed generation")
    ap.add_argument("--workers", type=int, default=2, help="parallel workers compared with 1")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the side-by-side evaluation")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios", default="scenario1,scenario2")
    ap.add_argument("--paper-pop", type=int, default=60)
    ap.add_argument("--paper-gens", type=int, default=1000)
    ap.add_argument("--cluster-cores", type=int, default=32)
    ap.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster")
    ap.add_argument("--profile", action="store_true",
                    help="where one evaluation's time goes, per backend (cProfile shares)")
    ap.add_argument("--no-generation", action="store_true",
                    help="only the side-by-side evaluation (and --profile)")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} logical cores, load average (1 min) "
          f"{os.getloadavg()[0]:.2f} at start")
    names = args.scenarios.split(",")
    scenarios = [load_scenario(n) for n in names]

    print(f"\none evaluation of spec.DEFAULT over {'+'.join(names)}, {args.repeat} interleaved "
          "rounds (this process, warm FDMs; surface: tables built in each):")
    walls, cpus, tiles = side_by_side(scenarios, args.repeat)
    med = {b: statistics.median(w) for b, w in walls.items()}
    for clock, d in (("wall", walls), ("CPU", cpus)):
        m = {b: statistics.median(w) for b, w in d.items()}
        per = [x / y for x, y in zip(d["surface"], d["fast"], strict=True)]
        for b, w in d.items():
            print(f"  {clock:4s} {b:8s} {m[b]:.3f} s  (rounds {', '.join(f'{x:.3f}' for x in w)})")
        r = m["surface"] / m["fast"]
        print(f"  {clock:4s} surface / exact = {r:.3f}  (spread {min(per):.3f}-{max(per):.3f}; "
              f"goal <= 0.7: {'met' if r <= 0.7 else 'NOT met'})")
    print(f"  table tiles built per surface evaluation: {statistics.mean(tiles):.1%} of them")
    surface._CACHE.clear()
    t0 = time.perf_counter()
    bl = spec.split(spec.DEFAULT[None])
    surface.table(spec.TVC, bl["tvc"][0])
    surface.table(spec.ELEVATOR, bl["elevator"][0])
    print(f"  whole tables of both FIS (all tiles): {time.perf_counter() - t0:.3f} s")
    if args.profile:
        print("  profiled own-time shares of one evaluation (cProfile):")
        for b in ("fast", "surface"):
            sh = profile(scenarios, b)
            print(f"  {b:8s} " + ", ".join(f"{k} {v:.1%}" for k, v in sh.items()))
    if args.no_generation:
        return

    rng = np.random.default_rng(args.seed)
    X = spec.LOWER + rng.random((args.pop, len(spec.LOWER))) * (spec.UPPER - spec.LOWER)
    print(f"\none generation over {'+'.join(names)}, population {args.pop} (random, seed "
          f"{args.seed}); surface unless said:")
    res = {}
    backends = [("exact, workers 1", 1, None, "fast"), ("workers 1", 1, None, "surface"),
                (f"workers {args.workers}", args.workers, None, "surface")]
    if not args.no_dask:
        backends.append((f"dask local {args.workers}", args.workers, "local", "surface"))
    for label, w, dask, backend in backends:
        scs = [with_backend(s, backend) for s in scenarios]
        cold, warm, n_feas, conc, over, cpu = generation(scs, X, w, dask)
        res[label] = (warm, over, cpu)
        extra = f", CPU {cpu / args.pop:.3f} s/eval" if w == 1 else ""
        print(f"  {label:16s}: cold {cold:7.2f} s, warm {warm:7.2f} s "
              f"({warm / args.pop:.3f} s/eval{extra}, {n_feas}/{args.pop} feasible, "
              f"concurrency {conc:.2f}, overhead {over * 1e3:.0f} ms/task)")
    w1, _, cpu1 = res["workers 1"]
    print(f"  random generation, surface / exact: wall {w1 / res['exact, workers 1'][0]:.3f}, "
          f"CPU {cpu1 / res['exact, workers 1'][2]:.3f}")
    speedup = w1 / res[f"workers {args.workers}"][0]
    print(f"  speedup warm(1)/warm({args.workers}) = {speedup:.2f}")
    dask_over = res.get(f"dask local {args.workers}", (0.0, 0.0))[1]
    if not args.no_dask:
        print(f"  dask speedup warm(1)/warm(dask {args.workers}) = "
              f"{w1 / res[f'dask local {args.workers}'][0]:.2f}")
    shared = os.getloadavg()[0] > 1.0
    how = "measured"
    if shared:
        how = "assumed"
        print(f"  the machine was shared (load {os.getloadavg()[0]:.1f}): the projections use "
              "CPU times and the 2-worker speedup measured on the quiet machine, 1.94 (README)")
        speedup = 1.94
        med = {b: statistics.median(c) for b, c in cpus.items()}
        w1 = cpu1

    n = args.paper_pop * args.paper_gens
    t = max(med["surface"], w1 / args.pop)
    serial = n * t
    local = serial / speedup
    clock = "CPU" if shared else "wall"
    print(f"\nprojection of the paper-scale run over {'+'.join(names)}, surface backend: "
          f"{args.paper_pop} x {args.paper_gens} = {n} evaluations, t_eval {t:.3f} s {clock} "
          f"(default vector {med['surface']:.3f} s, random generation {w1 / args.pop:.3f} s)")
    print(f"  1 core {hms(serial)}; this machine ({args.workers} workers, {how} speedup "
          f"{speedup:.2f}) {hms(local)} (goal <= 10 h: "
          f"{'met' if local <= 10 * 3600 else 'NOT met'}); with the default vector's t_eval "
          f"alone {hms(n * med['surface'] / speedup)}")
    t_exact = max(med["fast"], res["exact, workers 1"][2 if shared else 0] / args.pop)
    print(f"  (exact engine, t_eval {t_exact:.3f} s: {hms(n * t_exact / speedup)})")
    for cores in sorted({4, 8, 16, args.cluster_cores, 60}):
        barrier = args.paper_gens * math.ceil(args.paper_pop / cores) * (t + dask_over)
        print(f"  {cores:3d} cores (Dask, +{dask_over * 1e3:.0f} ms/task): {hms(barrier):>9} "
              f"with the generation barrier (T/n = {hms(serial / cores)})")
    print(f"\nload average (1 min) {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
