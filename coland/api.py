"""The Python API: fly a scenario (:func:`simulate`), keep its run folder (:func:`write_run`).

>>> from coland import load_scenario, simulate, write_run
>>> sc = load_scenario("scenario1").replace(duration_s=60.0)
>>> flight = simulate(sc)                                # doctest: +SKIP
>>> flight.metrics["fleet"]["landed_all"]                # doctest: +SKIP
>>> write_run(flight, "runs/demo")                       # doctest: +SKIP

:func:`run_scenario` does both. A run folder holds ``figures/`` (drawn from the telemetry),
``telemetry.csv`` (long format, one row per agent per logged tick), ``manifest.json`` (what
re-flies the run: the fully resolved scenario, the parameter vector with its name and content
hash, the aircraft file's hash, versions, git commit, wall time, outcome per agent, trim points)
and ``metrics.json`` (:func:`coland.analysis.metrics.compute_metrics` of the telemetry table, so
a replay of the CSV gives the same numbers). It is written as ``<name>.partial`` and renamed
when complete (:class:`coland.records.rundir.RunDir`). ``coland run RUN/manifest.json`` re-flies
a run; at the same code version its telemetry is byte-identical. ``simulate(sc, sample=K)``
flies the K-th sample of the scenario's ``[dispersion]`` table (campaign seed: the scenario's
``seed`` unless ``campaign_seed`` is given), exactly as run K of ``coland campaign``; its
manifest holds the sampled scenario (so it re-flies the sample) and the sample's record.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from coland.analysis.metrics import Metrics, compute_metrics
from coland.controllers.base import Controller
from coland.controllers.fuzzy.config import params_from_vector
from coland.harness.fdm import AircraftNotFoundError, aircraft_file
from coland.harness.scenario import Scenario, ScenarioError, load_scenario
from coland.harness.scenario.schema import BUILTIN_LONGITUDINAL
from coland.harness.simulator import Fleet, Outcome, Simulator, StepResult
from coland.harness.stack import load_controller
from coland.harness.trim import TrimError, explain_trim_error
from coland.records.manifest import build_manifest, read_manifest, scenario_of_manifest
from coland.records.rundir import RunDir, check_run_folder, default_run_dir, write_json
from coland.records.telemetry_csv import write_csv

DEFAULT_RUNS_ROOT = Path("runs")


@dataclass(frozen=True)
class AgentOutcome:
    """How one agent's flight ended."""

    termination: str
    end_time_s: float
    terminated: bool  # ended by itself: landed, crash, strike, divergence
    truncated: bool  # stopped by the time limit


@dataclass(frozen=True)
class Flight:
    """One flown scenario: what :func:`simulate` returns (nothing written yet)."""

    scenario: Scenario
    telemetry: pd.DataFrame
    metrics: Metrics
    outcome: Outcome
    wall_time_s: float
    source: str = ""
    #: ``module:Class`` of the controller instance that flew (passed from Python), else ""
    controller_instance: str = ""
    #: the dispersion sample flown (``simulate(..., sample=K)``): ``index``, ``campaign_seed``,
    #: ``seed`` (the sampled scenario's) and ``values`` (every sampled offset), else None
    sample: dict[str, Any] | None = None

    @property
    def agents(self) -> dict[str, AgentOutcome]:
        """Outcome per agent id."""
        sc = self.scenario
        return {a: AgentOutcome(termination=r, end_time_s=t * sc.dt_s,
                                terminated=r not in ("flying", "time_limit"),
                                truncated=r == "time_limit")
                for a, r, t in zip(sc.agent_ids, self.outcome.termination,
                                   self.outcome.end_tick, strict=True)}

    @functools.cached_property
    def manifest(self) -> dict[str, Any]:
        """The manifest that re-flies this flight (``manifest.json``), built once: the file
        written and the :class:`RunResult` returned hold the same document.

        A flight of a controller instance records its class as ``controller_instance`` (and
        ``params.flown`` false): the scenario's own controller did not fly, and the manifest
        cannot rebuild the instance, so :func:`simulate` refuses to re-fly it without one.
        """
        manifest = build_manifest(self.scenario, self.outcome, self.wall_time_s, self.source)
        if self.controller_instance:
            manifest["controller_instance"] = self.controller_instance
            manifest["params"]["flown"] = False
        if self.sample is not None:
            manifest["sample"] = self.sample
        return manifest


@dataclass
class RunResult:
    """A flight and the run folder it was written to (None when nothing was written)."""

    scenario: Scenario
    telemetry: pd.DataFrame
    metrics: dict[str, Any]
    manifest: dict[str, Any]
    run_dir: Path | None
    flight: Flight | None = None


def resolve(scenario: Scenario | str | Path) -> tuple[Scenario, str]:
    """A scenario object and where it came from: a :class:`Scenario`, a TOML file, a shipped
    name (``scenario1``, ``scenario1.v1``) or a run's ``manifest.json`` (re-flies that run)."""
    if isinstance(scenario, Scenario):
        return scenario, "python"
    if Path(scenario).name == "manifest.json" or str(scenario).endswith(".json"):
        return scenario_of_manifest(Path(scenario)), f"manifest {Path(scenario).name}"
    from coland.harness.scenario import resolve_shipped

    shipped = resolve_shipped(str(scenario))
    return load_scenario(scenario), (shipped or str(scenario))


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
    ctl = scenario.controller
    if rate_hz is not None:  # a new FDM rate keeps the controllers' and the log's rates in Hz
        control_hz = scenario.rate_hz / ctl.rate_divisor
        log_hz = scenario.rate_hz / scenario.log_divisor
        for what, hz in (("controllers", control_hz), ("telemetry", log_hz)):
            if not isinstance(rate_hz, int) or rate_hz <= 0 or rate_hz % hz:
                raise ScenarioError(f"rate_hz: {rate_hz} Hz is not a multiple of the {what}' "
                                    f"rate {hz:g} Hz in scenario {scenario.name!r} (choose a "
                                    f"multiple of {math.lcm(int(control_hz), int(log_hz))} Hz)")
        changes["rate_hz"] = rate_hz
        changes["log_divisor"] = round(rate_hz / log_hz)
        ctl = dataclasses.replace(ctl, rate_divisor=round(rate_hz / control_hz))
    if params is not None and controller not in (None, "fuzzy"):
        raise ScenarioError(f"params: a fuzzy parameter vector flies the fuzzy allocator; it "
                            f"cannot be combined with controller {controller!r}")
    if params is not None:
        try:
            values = params_from_vector(params)
        except ValueError as exc:
            raise ScenarioError(f"params: {exc}") from None
        fz = dataclasses.replace(ctl.fuzzy, params=values, params_name="", params_sha256="")
        ctl = dataclasses.replace(ctl, fuzzy=fz, longitudinal="fuzzy")
    if controller is not None:
        ctl = dataclasses.replace(ctl, longitudinal=controller)
    if ctl.longitudinal in BUILTIN_LONGITUDINAL and ctl.custom:
        # the user's controller's arguments do not apply to the built-in one flown instead
        ctl = dataclasses.replace(ctl, custom={})
    if ctl is not scenario.controller:
        changes["controller"] = ctl
    return scenario.replace(**changes) if changes else scenario


def simulate(scenario: Scenario | str | Path, *, controller: str | Controller | None = None,
             duration_s: float | None = None, rate_hz: int | None = None,
             params: np.ndarray | None = None, fleet: Fleet | None = None,
             progress: Callable[[StepResult], None] | None = None,
             sample: int | None = None, campaign_seed: int | None = None) -> Flight:
    """Fly ``scenario`` and return the :class:`Flight` (nothing is written).

    Args:
        scenario: A :class:`Scenario`, a TOML file, a shipped name or a run's manifest.json.
        controller: ``"fuzzy"``, ``"pid"``, ``"package.module:ClassName"`` or a controller
            instance (``coland.controllers.base.Controller``) to fly as the longitudinal one.
        duration_s, rate_hz: Overrides of the scenario's fields.
        params: Fuzzy decision vector (10 values, ``controllers.fuzzy.spec`` order) to fly.
        fleet: FDMs to reuse; used only when they fit (same aircraft, agent count, time step).
        progress: Called with every :class:`StepResult` (one per controller period), e.g. to
            show simulated time and the agents still flying; it must not change anything.
        sample: Fly the ``sample``-th dispersion sample of the scenario (its ``[dispersion]``
            table; :func:`coland.harness.scenario.dispersion.sample_scenario`) instead of the
            nominal scenario, exactly as ``coland campaign`` flies its run ``sample``; the
            overrides apply to the sampled scenario. ``Flight.sample`` and the manifest record
            it; the manifest's scenario is the sampled one, so it re-flies the sample.
        campaign_seed: The campaign seed of ``sample`` (default: the scenario's ``seed``).

    Raises:
        ScenarioError: invalid scenario, override or controller, or a sample that leaves a
            field's range (the message names the field).
    """
    sc, source = resolve(scenario)
    instance = None if controller is None or isinstance(controller, str) else controller
    if instance is None:
        _check_refly(scenario)
    drawn = None
    if sample is not None:
        sc, drawn = _sample(sc, sample, campaign_seed)
        source = f"{source}, {_sample_label(drawn)}"
    sc = apply_overrides(sc, controller=controller if isinstance(controller, str) else None,
                         duration_s=duration_s, rate_hz=rate_hz, params=params)
    longitudinal = instance if instance is not None else prepare(scenario, sc)
    try:
        sim = Simulator(sc, fleet=fleet, longitudinal=longitudinal)
        t0 = time.perf_counter()
        outcome = _fly(sim, progress)
    except TrimError as exc:  # an untrimmable start: name the file and the agent's field
        raise ScenarioError(f"{_where(scenario, sc)}: {explain_trim_error(exc, sc.agents)}"
                            ) from None
    wall = time.perf_counter() - t0

    df = sim.telemetry()
    metrics = metrics_for(df, sc)
    links = getattr(sim.stack.reference, "link_stats", None)
    if links is not None and links():  # measured feedback: what every link carried
        metrics["links"] = links()
    return Flight(scenario=sc, telemetry=df, metrics=metrics, outcome=outcome,
                  wall_time_s=wall, source=source if instance is None else "python controller",
                  controller_instance="" if instance is None else _class_name(instance),
                  sample=drawn)


def _sample(sc: Scenario, index: int, campaign_seed: int | None) -> tuple[Scenario, dict]:
    """The scenario of dispersion sample ``index`` of ``sc`` and its record (Flight.sample)."""
    from coland.harness.scenario.dispersion import sample_scenario

    seed = sc.seed if campaign_seed is None else campaign_seed
    for name, v in (("sample", index), ("campaign_seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ScenarioError(f"{name}: expected an integer >= 0, got {v!r}")
    drawn = sample_scenario(sc, seed, index)
    return drawn.scenario, {"index": drawn.index, "campaign_seed": seed, "seed": drawn.seed,
                            "values": dict(drawn.values)}


def _sample_label(sample: dict[str, Any]) -> str:
    return f"dispersion sample {sample['index']} (campaign seed {sample['campaign_seed']})"


def prepare(scenario: Scenario | str | Path, sc: Scenario) -> Controller | None:
    """What must be sound before ``sc`` flies, checked with errors that name the file
    ``scenario`` came from: the aircraft exists, and a user's controller imports and builds
    (returned; None for the built-in ones).

    Raises:
        ScenarioError: one line naming the file and the field.
    """
    try:
        aircraft_file(sc.aircraft)
    except AircraftNotFoundError as exc:
        raise ScenarioError(f"{_where(scenario, sc)}: aircraft: {exc}") from None
    if not sc.controller.is_custom:
        return None
    return load_controller(sc.controller.longitudinal, sc.controller.custom,
                           f"{_where(scenario, sc)}: controller")


def _fly(sim: Simulator, progress: Callable[[StepResult], None] | None) -> Outcome:
    if progress is None:
        return sim.run()
    res = sim.reset()
    while not res.done:
        res = sim.step()
        progress(res)
    return sim.outcome()


def _where(scenario: Scenario | str | Path, sc: Scenario) -> str:
    """How errors name the scenario: its file, shipped version or manifest (else its name)."""
    if isinstance(scenario, Scenario):
        return f"scenario {sc.name!r}"
    if str(scenario).endswith(".json"):
        return f"{scenario}: scenario"
    from coland.harness.scenario import resolve_shipped

    return resolve_shipped(str(scenario)) or str(scenario)


def _class_name(obj: object) -> str:
    return f"{type(obj).__module__}:{type(obj).__qualname__}"


def _check_refly(scenario: Scenario | str | Path) -> None:
    """ScenarioError when ``scenario`` is the manifest of a flight of a controller instance."""
    if isinstance(scenario, Scenario) or not str(scenario).endswith(".json"):
        return
    name = read_manifest(Path(scenario)).get("controller_instance")
    if name:
        raise ScenarioError(f"{scenario}: controller_instance: the run was flown by a Python "
                            f"controller instance ({name}), which a manifest cannot rebuild; "
                            "pass one: simulate(manifest, controller=obj)")


def write_run(flight: Flight, out: str | Path | None = None, *,
              runs_root: str | Path = DEFAULT_RUNS_ROOT, figures: bool = True) -> Path:
    """Write ``flight``'s run folder (``out``, default ``runs_root/<UTC stamp>-<name>``),
    atomically; return its path.

    Raises:
        FileExistsError: ``out`` (or its ``.partial``) exists (the message says which, and how
            to clear an interrupted run's leftover).
        OSError: ``out`` cannot be created (one-line message).
    """
    sc = flight.scenario
    final = Path(out) if out is not None else default_run_dir(Path(runs_root), sc.name)
    check_run_folder(final)
    with RunDir(final) as rd:
        write_csv(flight.telemetry, rd.path / "telemetry.csv")
        write_json(flight.metrics, rd.path / "metrics.json")
        write_json(flight.manifest, rd.path / "manifest.json")
        if figures:
            write_figures(flight.telemetry, sc, rd.path / "figures")
    return rd.path


def run_scenario(scenario: Scenario | str | Path, *, out: str | Path | None = None,
                 runs_root: str | Path = DEFAULT_RUNS_ROOT, write: bool = True,
                 controller: str | Controller | None = None, duration_s: float | None = None,
                 rate_hz: int | None = None, params: np.ndarray | None = None,
                 fleet: Fleet | None = None, figures: bool = True,
                 progress: Callable[[StepResult], None] | None = None,
                 sample: int | None = None, campaign_seed: int | None = None) -> RunResult:
    """:func:`simulate`, then (unless ``write`` is False) :func:`write_run`.

    Raises:
        ScenarioError: invalid scenario or override (the message names file and field).
        FileExistsError: the run folder exists (checked before flying).
    """
    if write and out is not None:
        check_run_folder(Path(out))  # before flying: a long flight must not end in an error
    flight = simulate(scenario, controller=controller, duration_s=duration_s, rate_hz=rate_hz,
                      params=params, fleet=fleet, progress=progress, sample=sample,
                      campaign_seed=campaign_seed)
    run_dir = write_run(flight, out, runs_root=runs_root, figures=figures) if write else None
    return RunResult(scenario=flight.scenario, telemetry=flight.telemetry,
                     metrics=flight.metrics, manifest=flight.manifest, run_dir=run_dir,
                     flight=flight)


def metrics_for(df: pd.DataFrame, scenario: Scenario) -> Metrics:
    """The metrics of a telemetry table flown under ``scenario``: the one call that both a run
    and a replay of its CSV make, so the two give identical metrics.json."""
    return compute_metrics(df, separation_threshold_m=scenario.limits.separation_threshold_m
                           or None, obstacle=scenario.obstacle)


def write_figures(df: pd.DataFrame, sc: Scenario, folder: Path) -> list[Path]:
    """Draw the run's figures from its telemetry into ``folder`` (PNG, 150 dpi).

    Files: ``states.png`` (the paper's Figures 3/5, with h − h_cons and h − h_ref),
    ``actuators.png`` (Figures 4/6) and ``trajectory.png`` (x–h with the obstacle, and the
    touchdown against time), titled with the scenario's description (else its name). Existing
    files are replaced. With two or more cores on Linux, ``states.png`` is drawn in a forked
    process at the same time as the other two (:mod:`coland.plots.runfigs`).

    Returns:
        The paths written, in that order.
    """
    from coland.plots.runfigs import write_run_figures  # matplotlib only when drawing

    folder.mkdir(parents=True, exist_ok=True)
    return write_run_figures(df, sc.obstacle, sc.description or sc.name, folder, dpi=150,
                             scenario=sc)
