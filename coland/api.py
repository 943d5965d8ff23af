"""The Python API: fly a scenario, get telemetry, metrics and a run folder.

>>> from coland import run_scenario, load_scenario
>>> sc = load_scenario("scenario1").replace(duration_s=60.0)
>>> result = run_scenario(sc, out="runs/demo")          # doctest: +SKIP
>>> result.metrics["fleet"]["landed_all"]               # doctest: +SKIP

A run folder holds ``figures/`` (drawn from the telemetry), ``telemetry.csv`` (long format,
one row per agent per logged tick), ``manifest.json`` (the scenario as resolved, seed, versions,
git commit, wall time, termination reasons, trim points) and ``metrics.json``
(:func:`coland.analysis.metrics.compute_metrics` of the telemetry table, so a replay of the CSV
gives the same numbers). It is written as ``<name>.partial`` and renamed when complete
(:class:`.rundir.RunDir`).
"""

from __future__ import annotations

import dataclasses
import functools
import platform
import subprocess
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import jsbsim
import numpy as np
import pandas as pd

from coland import __version__
from coland.analysis.metrics import compute_metrics
from coland.harness.scenario import Scenario, ScenarioError, load_scenario, params_from_vector
from coland.harness.simulator import Fleet, Outcome, fly
from coland.harness.stack import build_stack
from coland.harness.telemetry import EXTRA_COLUMNS, TelemetryLog
from coland.records.rundir import RunDir, default_run_dir, partial_path, write_json
from coland.records.telemetry_csv import write_csv

DEFAULT_RUNS_ROOT = Path("runs")


@dataclass
class RunResult:
    """Everything a run produced."""

    scenario: Scenario
    telemetry: pd.DataFrame
    metrics: dict[str, Any]
    manifest: dict[str, Any]
    run_dir: Path | None


def apply_overrides(scenario: Scenario, *, controller: str | None = None,
                    duration_s: float | None = None, rate_hz: int | None = None,
                    params: np.ndarray | None = None) -> Scenario:
    """The scenario with command-line style overrides applied (and validated again).

    ``params`` (the 10 fuzzy decision variables, spec order) replaces the fuzzy sets and, unless
    ``controller`` says otherwise, makes the fuzzy allocator fly.
    """
    changes: dict[str, Any] = {}
    if duration_s is not None:
        changes["duration_s"] = duration_s
    if rate_hz is not None:
        changes["rate_hz"] = rate_hz
    ctl = scenario.controller
    if params is not None:
        fz = dataclasses.replace(ctl.fuzzy, params=params_from_vector(params))
        ctl = dataclasses.replace(ctl, fuzzy=fz, longitudinal="fuzzy")
    if controller is not None:
        ctl = dataclasses.replace(ctl, longitudinal=controller)
    if ctl is not scenario.controller:
        changes["controller"] = ctl
    return scenario.replace(**changes) if changes else scenario


def run_scenario(scenario: Scenario | str | Path, *, out: str | Path | None = None,
                 runs_root: str | Path = DEFAULT_RUNS_ROOT, write: bool = True,
                 controller: str | None = None, duration_s: float | None = None,
                 rate_hz: int | None = None, params: np.ndarray | None = None,
                 fleet: Fleet | None = None, figures: bool = True) -> RunResult:
    """Fly ``scenario`` (an object, a file path or a shipped name) and return its result.

    Args:
        scenario: A :class:`Scenario`, a TOML file, or ``"scenario1"`` / ``"scenario2"``.
        out: Run folder to create (must not exist); default ``runs_root/<UTC stamp>-<name>``.
        runs_root: Parent of the default run folder.
        write: When False nothing is written (``run_dir`` is None).
        controller, duration_s, rate_hz: Overrides of the scenario's fields.
        params: Fuzzy decision vector (10 values, ``controllers.fuzzy.spec`` order) to fly.
        fleet: FDMs to reuse (same aircraft, agent count and dt); built when None.
        figures: Also draw the figures into ``<run folder>/figures/`` (when writing).

    Raises:
        ScenarioError: invalid scenario or override (the message names file and field).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = apply_overrides(sc, controller=controller, duration_s=duration_s, rate_hz=rate_hz,
                         params=params)
    if fleet is None or len(fleet.agents) != len(sc.agents) or fleet.dt_s != sc.dt_s:
        try:
            fleet = Fleet(sc.aircraft, len(sc.agents), sc.dt_s)
        except ValueError as exc:
            raise ScenarioError(f"scenario {sc.name!r}: aircraft: {exc}") from None
    if write and out is not None and (Path(out).exists() or partial_path(Path(out)).exists()):
        raise FileExistsError(f"{out}: run folder already exists (choose another --out)")
    stack = build_stack(sc)
    log = TelemetryLog(sc.agent_ids, extra_columns=EXTRA_COLUMNS)
    t0 = time.perf_counter()
    outcome = fly(fleet, sc, stack, log)
    wall = time.perf_counter() - t0
    df = log.to_frame()
    metrics = metrics_for(df, sc)
    manifest = _manifest(sc, outcome, wall)
    run_dir: Path | None = None
    if write:
        final = Path(out) if out is not None else default_run_dir(Path(runs_root), sc.name)
        with RunDir(final) as rd:
            write_csv(df, rd.path / "telemetry.csv")
            write_json(metrics, rd.path / "metrics.json")
            write_json(manifest, rd.path / "manifest.json")
            if figures:
                write_figures(df, sc, rd.path / "figures")
        run_dir = rd.path
    return RunResult(scenario=sc, telemetry=df, metrics=metrics, manifest=manifest,
                     run_dir=run_dir)


def metrics_for(df: pd.DataFrame, scenario: Scenario) -> dict[str, Any]:
    """The metrics of a telemetry table flown under ``scenario``: the one call that both a run
    and a replay of its CSV make, so the two give identical metrics.json."""
    return compute_metrics(df, separation_threshold_m=scenario.limits.separation_threshold_m
                           or None, obstacle=scenario.obstacle)


def write_figures(df: pd.DataFrame, sc: Scenario, folder: Path) -> list[Path]:
    """Draw the run's figures from its telemetry into ``folder`` (PNG, 150 dpi).

    Files: ``states.png`` (the paper's Figures 3/5), ``actuators.png`` (Figures 4/6) and
    ``trajectory.png`` (x–h with the obstacle). Existing files are replaced.

    Returns:
        The paths written, in that order.
    """
    from coland.plots.flight import actuators_figure, states_figure, trajectory_figure
    from coland.plots.style import save_figure

    folder.mkdir(parents=True, exist_ok=True)
    title = f"{sc.name}: {sc.description}" if sc.description else sc.name
    draw = {"states.png": lambda: states_figure(df, title=title),
            "actuators.png": lambda: actuators_figure(df, title=title),
            "trajectory.png": lambda: trajectory_figure(df, sc.obstacle, title=title)}
    paths = []
    for name, make in draw.items():  # one open figure at a time
        save_figure(make(), folder / name, dpi=150)
        paths.append(folder / name)
    return paths


@functools.cache
def _git_commit() -> str | None:
    """The git commit of the coland source, once per process (None outside a checkout)."""
    here = Path(__file__).resolve().parent
    try:
        res = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() or None if res.returncode == 0 else None


def _manifest(sc: Scenario, outcome: Outcome, wall_s: float) -> dict[str, Any]:
    return {
        "coland_version": __version__,
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "scenario": sc.to_dict(),
        "seed": sc.seed,
        "versions": {"coland": __version__, "jsbsim": jsbsim.__version__,
                     "numpy": np.__version__, "pandas": pd.__version__,
                     "python": platform.python_version()},
        "git_commit": _git_commit(),
        "wall_time_s": round(wall_s, 3),
        "termination": dict(zip(sc.agent_ids, outcome.termination, strict=True)),
        "end_time_s": {a: t * sc.dt_s for a, t in zip(sc.agent_ids, outcome.end_tick,
                                                       strict=True)},
        "trim": {a: tp._asdict() for a, tp in zip(sc.agent_ids, outcome.trims, strict=True)},
    }
