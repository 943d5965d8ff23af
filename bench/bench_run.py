"""The main commands against the flight they record: wall time side by side in one run.

flight     = ``coland.api.simulate(scenario)`` in this process, warm (numba kernels compiled,
             aircraft loaded, trim cached by a first flight); nothing written
run        = ``coland run SCENARIO --out F``: the whole command, a fresh process (imports,
             flight, telemetry.csv, metrics.json, manifest.json, figures)
no-figures = ``coland run SCENARIO --out F --no-figures``
replay     = ``coland replay F`` (read the CSV, metrics, figures into F/replay)
plot       = ``coland plot F`` (read the CSV, redraw F/figures)

A 5 s ``coland run`` warms the caches first. The commands are repeated ``--repeat`` times,
interleaved (one of each per round, so a change in the machine's load touches them all alike);
medians are printed with the CPU time (user + system, of the process and its children: on a
loaded machine the CPU time is the steadier number) and the ratio of each median wall time to
the flight's. Goal: ratio <= 1.5.

    python bench/bench_run.py [--scenario scenario1] [--repeat 3] [--keep DIR]

To compare two versions of coland side by side, point ``PYTHONPATH`` at a checkout's root (it
comes before the editable install): ``PYTHONPATH=/tmp/old python bench/bench_run.py``.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL = 1.5
COLAND = Path(sys.executable).parent / "coland"


def flight_alone(scenario: str) -> tuple[float, float]:
    """Wall and CPU time [s] of one warm in-process flight (``simulate``, nothing written)."""
    from coland.api import simulate

    w0, c0 = time.perf_counter(), time.process_time()
    simulate(scenario)
    return time.perf_counter() - w0, time.process_time() - c0


def command(args: list[str]) -> tuple[float, float]:
    """Wall and CPU time [s] (user + system of the child and its children) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    res = subprocess.run([str(COLAND), *args], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if res.returncode not in (0, 1):  # replay exits 1 when metrics differ: still timed
        raise SystemExit(f"coland {' '.join(args)} exited {res.returncode}:\n{res.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenario1")
    ap.add_argument("--repeat", type=int, default=3, help="rounds (medians are printed)")
    ap.add_argument("--keep", type=Path, default=None,
                    help="write the run folders here and keep them (default: a temp folder)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench_run_")) if args.keep is None else args.keep
    root.mkdir(parents=True, exist_ok=True)
    flight_alone(args.scenario)  # warm-up: compile, load, trim
    warm = root / "warm-up"  # and the same in a fresh process (numba cache, file cache)
    command(["run", args.scenario, "--duration", "5", "--out", str(warm)])
    names = ("flight", "run", "no-figures", "replay", "plot")
    times: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    try:
        for k in range(args.repeat):
            run, bare = root / f"run{k}", root / f"nofig{k}"
            times["flight"].append(flight_alone(args.scenario))
            times["run"].append(command(["run", args.scenario, "--out", str(run)]))
            times["no-figures"].append(command(["run", args.scenario, "--out", str(bare),
                                                "--no-figures"]))
            times["replay"].append(command(["replay", str(run)]))  # into run/replay
            times["plot"].append(command(["plot", str(run)]))  # redraws run/figures
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    med = {n: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for n, v in times.items()}
    flight_wall = med["flight"][0]
    print(f"scenario {args.scenario}, {args.repeat} round(s), medians; {os.cpu_count()} CPU(s), "
          f"load average {os.getloadavg()[0]:.2f}")
    print(f"{'':<12}{'wall [s]':>10}{'CPU [s]':>10}{'wall / flight':>15}")
    for n in names:
        wall, cpu = med[n]
        ratio = wall / flight_wall
        verdict = "" if n in ("flight", "no-figures") else (
            "  ok" if ratio <= GOAL else f"  over the goal ({GOAL})")
        print(f"{n:<12}{wall:>10.2f}{cpu:>10.2f}{ratio:>15.2f}{verdict}")
    print(f"goal: run, replay and plot <= {GOAL} x the flight alone")


if __name__ == "__main__":
    main()
