"""The ``coland`` command: a thin layer over the Python API (:mod:`coland.harness.run`).

Bad input (unknown scenario key, wrong type, impossible value, missing file, NaN) ends with one
line on stderr naming the file and the field, exit code 2, no traceback and no run folder.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import click

from .. import __version__
from .scenario import ScenarioError

BAD_INPUT = 2


class _Fail(click.ClickException):
    exit_code = BAD_INPUT

    def show(self, file: Any = None) -> None:
        click.echo(f"coland: error: {self.format_message()}", err=True)


def _finite(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    vals = value if isinstance(value, tuple) else (value,)
    for v in vals:
        if v is not None and isinstance(v, float) and not math.isfinite(v):
            raise click.BadParameter(f"must be a finite number (got {v})", ctx=ctx, param=param)
    return value


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="coland")
def main() -> None:
    """coland: coordinated landing of several thrust-vectoring aircraft on JSBSim."""


@main.command("run")
@click.argument("scenario")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Run folder to create (default: runs/<UTC stamp>-<scenario>).")
@click.option("--controller", type=str, default=None,
              help="Longitudinal controller (overrides the scenario): fuzzy or pid.")
@click.option("--params", "params_file", type=click.Path(path_type=Path), default=None,
              help="Fuzzy parameter file (JSON, see `coland fis`); flies the fuzzy allocator.")
@click.option("--duration", "duration_s", type=float, default=None, callback=_finite,
              help="Simulated time limit [s] (overrides the scenario).")
@click.option("--rate", "rate_hz", type=int, default=None,
              help="Base simulation rate [Hz] (overrides the scenario).")
@click.option("--no-figures", is_flag=True, help="Do not draw figures into the run folder.")
def run_cmd(scenario: str, out: Path | None, controller: str | None, params_file: Path | None,
            duration_s: float | None, rate_hz: int | None, no_figures: bool) -> None:
    """Fly SCENARIO (a .toml file, or a shipped name: scenario1, scenario2).

    Writes telemetry.csv, manifest.json, metrics.json and figures/ into the run folder, prints
    the folder and a summary table.
    """
    from .params import ParamsError, load_params
    from .run import run_scenario

    try:
        params = load_params(params_file)[0] if params_file is not None else None
        result = run_scenario(scenario, out=out, controller=controller, duration_s=duration_s,
                              rate_hz=rate_hz, params=params, figures=not no_figures)
    except (ScenarioError, FileExistsError, ParamsError) as exc:
        raise _Fail(str(exc)) from None
    click.echo(f"run folder: {result.run_dir}")
    click.echo(format_summary(result.metrics))


@main.command("compare")
@click.argument("runs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--markdown", is_flag=True, help="Print a Markdown table.")
@click.option("--plot", "plot_path", type=click.Path(path_type=Path), default=None,
              help="Also draw the runs overlaid (altitude, fleet effort) into this .png file.")
def compare_cmd(runs: tuple[Path, ...], markdown: bool, plot_path: Path | None) -> None:
    """Compare the headline metrics of several RUNS (run folders), one row each."""
    from .compare import CompareError, format_table, summarize

    try:
        rows = [summarize(Path(r)) for r in runs]
    except CompareError as exc:
        raise _Fail(str(exc)) from None
    if plot_path is not None and plot_path.suffix.lower() != ".png":
        raise _Fail(f"--plot {plot_path}: expected a .png file name")
    tables = _compare_telemetry(runs) if plot_path is not None else None
    click.echo(format_table(rows, markdown=markdown))
    if plot_path is not None and tables is not None:
        _write_compare_plot(tables, plot_path)


@main.command("trim")
@click.option("--altitude", "altitudes", type=float, multiple=True, callback=_finite,
              help="Height above the ground [m]; repeat for several (default 460 510 560).")
@click.option("--speed", "speed_mps", type=float, default=46.0, show_default=True,
              callback=_finite, help="True airspeed [m/s].")
@click.option("--gamma", "gamma_deg", type=float, default=-3.0, show_default=True,
              callback=_finite, help="Flight-path angle [deg].")
@click.option("--aircraft", default="aerosonde_tvc", show_default=True, help="Aircraft name.")
def trim_cmd(altitudes: tuple[float, ...], speed_mps: float, gamma_deg: float,
             aircraft: str) -> None:
    """Print JSBSim's trim (alpha, theta, elevator, throttle, thrust) at each altitude."""
    from .fdm import AircraftNotFoundError
    from .trim import TrimError, trim_table

    alts = list(altitudes) or [460.0, 510.0, 560.0]
    for h in alts:
        if h <= 0:
            raise _Fail(f"--altitude: must be > 0 (got {h})")
    if speed_mps <= 0:
        raise _Fail(f"--speed: must be > 0 (got {speed_mps})")
    try:
        table = trim_table(aircraft, alts, speed_mps, gamma_deg)
    except (AircraftNotFoundError, TrimError) as exc:
        raise _Fail(str(exc)) from None
    click.echo(f"trim of {aircraft} at V = {speed_mps:g} m/s, gamma = {gamma_deg:g} deg")
    click.echo(f"{'h [m]':>8} {'alpha [deg]':>12} {'theta [deg]':>12} {'elevator [deg]':>15} "
               f"{'throttle':>9} {'thrust [N]':>11}")
    for tp in table:
        click.echo(f"{tp.altitude_m:8.1f} {tp.alpha_deg:12.3f} {tp.theta_deg:12.3f} "
                   f"{tp.elevator_deg:15.3f} {tp.throttle:9.4f} {tp.thrust_n:11.3f}")


# --- coland fis: export, import and plot the two fuzzy inference systems ---------------------
# (formats in coland/harness/fis_io.py and coland/harness/params.py, figures in plots.py)

def _fis_params(path: Path | None) -> tuple[Any, str]:
    """The 10-vector of ``--params`` (or the built-in defaults) and where it came from."""
    from .params import ParamsError, default_params, load_params

    if path is None:
        return default_params(), "the built-in defaults (spec.DEFAULT)"
    try:
        x, _ = load_params(path)
    except ParamsError as exc:
        raise _Fail(str(exc)) from None
    return x, str(path)


_PARAMS_HELP = "Parameter file (JSON, format coland-fuzzy-params); default: the built-in defaults."


@main.group("fis")
def fis_group() -> None:
    """Export, import and plot the two fuzzy inference systems (TVC and elevator)."""


@fis_group.command("export")
@click.option("--params", "params_path", type=click.Path(path_type=Path), default=None,
              help=_PARAMS_HELP)
@click.option("--format", "fmt", type=click.Choice(["fis", "json"]), default="fis",
              show_default=True,
              help="fis: MATLAB Fuzzy Logic Toolbox files (readfis); json: full description.")
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="Folder for tvc.<format> and elevator.<format> (created if missing; existing "
                   "files are replaced).")
def fis_export_cmd(params_path: Path | None, fmt: str, out: Path) -> None:
    """Write both FIS as MATLAB .fis files or as JSON, and print their paths.

    The .fis files carry the exact parameters as % comment lines (MATLAB skips them), so
    `coland fis import` gives back bit-identical parameters.
    """
    from .fis_io import export_fis

    x, _ = _fis_params(params_path)
    _out_folder(out, "--out ")
    try:
        paths = export_fis(x, out, fmt)
    except OSError as exc:
        raise _Fail(f"--out {out}: cannot write: {exc}") from None
    for p in paths:
        click.echo(str(p))


@fis_group.command("import")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--params", "params_path", type=click.Path(path_type=Path), default=None,
              help="Parameter file supplying the system not among FILES (default: the built-in "
                   "defaults).")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Parameter file to write (replaced if it exists); default: print it.")
def fis_import_cmd(files: tuple[Path, ...], params_path: Path | None, out: Path | None) -> None:
    """Read FILE.fis [FILE.fis] into a parameter file (JSON).

    Each file is identified by its [System] Name ('tvc' or 'elevator') and must be one of
    coland's systems. With a single file, the other system comes from --params (or the
    defaults) and a note on stderr says so.
    """
    from datetime import UTC, datetime

    from ..controllers.fuzzy import spec
    from .fis_io import FisFormatError, import_fis, read_fis
    from .params import params_document, save_params

    if len(files) > len(spec.SYSTEMS):
        raise _Fail(f"expected one or two .fis files, got {len(files)}")
    base, base_source = _fis_params(params_path)
    try:
        x = import_fis(files, base=base)
        sources = {read_fis(f)[0].name: str(f) for f in files}
    except FisFormatError as exc:
        raise _Fail(str(exc)) from None
    for fis in spec.SYSTEMS:
        if fis.name not in sources:
            sources[fis.name] = base_source
            click.echo(f"coland: note: no {fis.name} system among FILES; its parameters come "
                       f"from {base_source}", err=True)
    provenance = {"command": "coland fis import", "sources": sources,
                  "coland_version": __version__,
                  "date_utc": datetime.now(UTC).isoformat(timespec="seconds")}
    if out is None:
        import json

        click.echo(json.dumps(params_document(x, provenance), indent=2, allow_nan=False))
        return
    try:
        save_params(out, x, provenance)
    except OSError as exc:
        raise _Fail(f"--out {out}: cannot write: {exc}") from None
    click.echo(f"wrote {out}")


@fis_group.command("plot")
@click.option("--params", "params_path", type=click.Path(path_type=Path), default=None,
              help=_PARAMS_HELP)
@click.option("--out", type=click.Path(path_type=Path), default=Path("fis_figures"),
              show_default=True,
              help="Folder for the PNG files (created if missing; existing files are replaced).")
def fis_plot_cmd(params_path: Path | None, out: Path) -> None:
    """Draw the membership functions of every variable (the paper's Figure 1) and the control
    surface of both FIS: membership_<fis>.png and surface_<fis>.png."""
    from ..controllers.fuzzy import spec
    from .plots import membership_figure, save_figure, surface_figure

    x, _ = _fis_params(params_path)
    _out_folder(out, "--out ")
    blocks = spec.split(x[None, :])
    for fis in spec.SYSTEMS:
        block = blocks[fis.name]
        figures = {"membership": membership_figure(spec.sample(fis, block)),
                   "surface": surface_figure(fis, block[0])}
        for kind, fig in figures.items():
            path = out / f"{kind}_{fis.name}.png"
            try:
                save_figure(fig, path)
            except OSError as exc:
                raise _Fail(f"--out {out}: cannot write {path.name}: {exc}") from None
            click.echo(str(path))

# --- end of coland fis ------------------------------------------------------------------------


# --- coland plot / replay and compare --plot: figures and metrics again, from the files ------
# A run folder's telemetry.csv is its one record: these commands read it (and the scenario in
# manifest.json), never the simulation. Figures in plots.py, the metrics call in run.py.

def _run_files(target: Path, allow_csv: bool) -> tuple[Path, Path]:
    """The telemetry CSV and manifest of a run folder (or, if allowed, of a CSV file)."""
    if not target.exists():
        what = "run folder or telemetry CSV" if allow_csv else "run folder"
        raise _Fail(f"{target}: no such {what}")
    if target.is_dir():
        csv = target / "telemetry.csv"
        if not csv.is_file():
            raise _Fail(f"{target}: no telemetry.csv (not a coland run folder)")
    elif allow_csv:
        csv = target
    else:
        raise _Fail(f"{target}: is a file, expected a run folder")
    manifest = csv.parent / "manifest.json"
    if not manifest.is_file():
        raise _Fail(f"{csv}: no manifest.json next to it (it holds the scenario the run was "
                    "flown with, which the metrics and figures need)")
    return csv, manifest


def _load_run(csv: Path, manifest: Path) -> tuple[Any, Any]:
    """The telemetry table of ``csv`` and the scenario recorded in ``manifest``."""
    import json

    from .scenario import scenario_from_dict
    from .telemetry import TelemetryError, read_telemetry

    try:
        doc = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _Fail(f"{manifest}: cannot be read as JSON: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise _Fail(f"{manifest}: expected an object with a 'scenario' object, found none")
    try:
        sc = scenario_from_dict(doc["scenario"], source=f"{manifest}: scenario")
        df = read_telemetry(csv)
    except (ScenarioError, TelemetryError) as exc:
        raise _Fail(str(exc)) from None
    except OSError as exc:
        raise _Fail(f"{csv}: cannot be read: {exc}") from None
    return df, sc


def _out_folder(folder: Path, label: str = "") -> None:
    """Create output folder ``folder`` (``label``, e.g. "--out ", prefixes the messages)."""
    if folder.exists() and not folder.is_dir():
        raise _Fail(f"{label}{folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _Fail(f"{label}{folder}: cannot create the folder: {exc}") from None


def _write_run_figures(df: Any, sc: Any, folder: Path) -> list[Path]:
    from .run import write_figures

    _out_folder(folder)
    try:
        return write_figures(df, sc, folder)
    except OSError as exc:
        raise _Fail(f"{folder}: cannot write the figures: {exc}") from None


def _leaves(obj: Any, path: str = "") -> dict[str, Any]:
    """Every leaf of a JSON document by its dotted path (list items as ``[i]``)."""
    if isinstance(obj, dict) and obj:
        out: dict[str, Any] = {}
        for k, v in obj.items():
            out.update(_leaves(v, f"{path}.{k}" if path else str(k)))
        return out
    if isinstance(obj, list) and obj:
        out = {}
        for i, v in enumerate(obj):
            out.update(_leaves(v, f"{path}[{i}]"))
        return out
    return {path: obj}


def metrics_diff(recorded: dict[str, Any], replayed: dict[str, Any]) -> list[str]:
    """One line per leaf where two metrics documents differ (value or JSON type); [] if equal."""
    a, b = _leaves(recorded), _leaves(replayed)
    lines = []
    for key in list(dict.fromkeys([*a, *b])):
        if key not in b:
            lines.append(f"{key}: recorded {a[key]!r}, missing in the replay")
        elif key not in a:
            lines.append(f"{key}: not recorded, replayed {b[key]!r}")
        elif type(a[key]) is not type(b[key]) or a[key] != b[key]:
            lines.append(f"{key}: recorded {a[key]!r}, replayed {b[key]!r}")
    return lines


@main.command("plot")
@click.argument("run_dir", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder for the PNG files (default: RUN_DIR/figures; files are replaced).")
def plot_cmd(run_dir: Path, out: Path | None) -> None:
    """Redraw the figures of RUN_DIR from its telemetry.csv and manifest.json.

    Writes states.png (the paper's Figures 3/5), actuators.png (Figures 4/6) and
    trajectory.png, and prints their paths.
    """
    csv, manifest = _run_files(run_dir, allow_csv=False)
    df, sc = _load_run(csv, manifest)
    for path in _write_run_figures(df, sc, out if out is not None else run_dir / "figures"):
        click.echo(str(path))


@main.command("replay")
@click.argument("target", metavar="RUN_DIR_OR_CSV", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder for metrics.json and figures/ (default: replay/ in the run folder).")
def replay_cmd(target: Path, out: Path | None) -> None:
    """Recompute a run's metrics and figures from its telemetry CSV alone.

    The scenario comes from the manifest.json next to the CSV. If the run's metrics.json is
    there, the recomputed metrics are compared with it exactly: exit 0 when equal, 1 with one
    line per difference otherwise.
    """
    import json

    from .run import metrics_for
    from .rundir import write_json

    csv, manifest = _run_files(target, allow_csv=True)
    df, sc = _load_run(csv, manifest)
    try:  # the JSON form, as metrics.json holds it: tuples become lists
        metrics = json.loads(json.dumps(metrics_for(df, sc), allow_nan=False))
    except ValueError as exc:
        raise _Fail(f"{csv}: cannot compute metrics: {exc}") from None
    folder = out if out is not None else csv.parent / "replay"
    _out_folder(folder)
    try:
        write_json(metrics, folder / "metrics.json")
    except OSError as exc:
        raise _Fail(f"{folder}: cannot write metrics.json: {exc}") from None
    figures = _write_run_figures(df, sc, folder / "figures")
    click.echo(f"replay of {csv}: scenario {sc.name}, {df['agent'].nunique()} agents, "
               f"{len(df)} rows")
    click.echo(format_summary(metrics))
    for path in [folder / "metrics.json", *figures]:
        click.echo(f"wrote {path}")
    recorded_path = csv.parent / "metrics.json"
    if not recorded_path.is_file():
        click.echo(f"metrics: no {recorded_path} to compare with")
        return
    try:
        recorded = json.loads(recorded_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _Fail(f"{recorded_path}: cannot be read as JSON: {exc}") from None
    diff = metrics_diff(recorded, metrics)
    if not diff:
        click.echo(f"metrics: identical to {recorded_path}")
        return
    click.echo(f"metrics: {len(diff)} difference(s) from {recorded_path}:")
    for line in diff:
        click.echo(f"  {line}")
    raise click.exceptions.Exit(1)


def _compare_telemetry(runs: tuple[Path, ...]) -> list[tuple[str, Any]]:
    """``(label, telemetry table)`` of each run folder; labels are the folder names, or the
    paths as given when two folders share a name."""
    from .telemetry import TelemetryError, read_telemetry

    names = [Path(r).name for r in runs]
    unique = len(set(names)) == len(names)
    tables = []
    for r, name in zip(runs, names, strict=True):
        csv = Path(r) / "telemetry.csv"
        if not csv.is_file():
            raise _Fail(f"{r}: no telemetry.csv (needed by --plot)")
        try:
            tables.append((name if unique else str(r), read_telemetry(csv)))
        except TelemetryError as exc:
            raise _Fail(str(exc)) from None
        except OSError as exc:
            raise _Fail(f"{csv}: cannot be read: {exc}") from None
    return tables


def _write_compare_plot(tables: list[tuple[str, Any]], path: Path) -> None:
    from .plots import compare_figure, save_figure

    try:
        fig = compare_figure(tables)
    except ValueError as exc:
        raise _Fail(f"--plot: {exc}") from None
    try:
        save_figure(fig, path, dpi=150)
    except OSError as exc:
        raise _Fail(f"--plot {path}: cannot write: {exc}") from None
    click.echo(f"wrote {path}")

# --- end of coland plot / replay / compare --plot ---------------------------------------------


# --- coland optimize: NSGA-II tuning of the fuzzy sets (coland/harness/tuning) ----------------

_TABLE3 = {"pop": 60, "gens": 1000, "eta_c": 15.0, "eta_m": 15.0, "pm": 0.10, "pc": 0.9,
           "seed": 0}


@main.command("optimize")
@click.option("--scenario", "scenarios", multiple=True, metavar="S",
              help="Scenario to fly in every evaluation (repeatable; a .toml file or a shipped "
                   "name). Default: scenario1.")
@click.option("--pop", type=int, default=None, help="Population size (Table 3: 60).")
@click.option("--gens", type=int, default=None,
              help="Generations (Table 3: 1000); with --resume: generations to add "
                   "(default: what is left of the planned total).")
@click.option("--seed", type=int, default=None, help="Random seed (default 0).")
@click.option("--eta-c", "eta_c", type=float, default=None, callback=_finite,
              help="SBX distribution index η_c (Table 3: 15).")
@click.option("--eta-m", "eta_m", type=float, default=None, callback=_finite,
              help="Polynomial mutation distribution index η_m (Table 3: 15).")
@click.option("--pm", type=float, default=None, callback=_finite,
              help="Mutation probability per variable (Table 3: 0.10).")
@click.option("--pc", type=float, default=None, callback=_finite,
              help="Crossover probability per mating (default 0.9; the paper gives none).")
@click.option("--workers", type=int, default=None,
              help="Evaluation processes (default: all local cores; results do not depend on "
                   "it).")
@click.option("--dask", "dask", metavar="ADDRESS", default=None,
              help="Evaluate on a Dask distributed cluster: a scheduler address "
                   "(tcp://host:8786; its workers are used, --workers is refused) or 'local' "
                   "(a LocalCluster of --workers processes on 127.0.0.1, closed at exit).")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder to create (default: runs/<UTC stamp>-optimize).")
@click.option("--resume", "resume_dir", type=click.Path(path_type=Path), default=None,
              help="Continue the optimisation in this folder from its checkpoint.")
@click.option("--no-progress", is_flag=True, help="Do not show the progress bar.")
def optimize_cmd(scenarios: tuple[str, ...], pop: int | None, gens: int | None,
                 seed: int | None, eta_c: float | None, eta_m: float | None, pm: float | None,
                 pc: float | None, workers: int | None, dask: str | None, out: Path | None,
                 resume_dir: Path | None, no_progress: bool) -> None:
    """Tune the 10 fuzzy parameters with NSGA-II: minimise J1, J2 under Table 2's constraints.

    Writes optimize.json, history.csv (one row per evaluation, appended every generation),
    checkpoint.pkl (every generation) and, at the end, pareto.csv into the folder. Resume with
    --resume DIR [--gens N]: the result equals an uninterrupted run. With --dask the
    evaluations run on a Dask cluster; results are the same on every backend. A worker process
    that dies is survived: its evaluation is retried once, then infeasible ("worker died
    (twice)").
    """
    from .rundir import default_run_dir
    from .scenario import load_scenario
    from .tuning.optimize import OptimizeError, Settings, optimize, resume

    if workers is not None and workers < 1:
        raise _Fail(f"--workers: expected an integer >= 1, got {workers}")
    if gens is not None and gens < 1:
        raise _Fail(f"--gens: expected an integer >= 1, got {gens}")
    if dask is not None:
        dask = dask.strip()
        if not dask:
            raise _Fail("--dask: expected 'local' or a scheduler address, got ''")
        if dask != "local" and workers is not None:
            raise _Fail(f"--workers: cannot be given with --dask {dask} (the cluster's workers "
                        "are used; --workers sizes only --dask local)")
    try:
        if resume_dir is not None:
            fixed = {"--scenario": scenarios or None, "--pop": pop, "--seed": seed,
                     "--eta-c": eta_c, "--eta-m": eta_m, "--pm": pm, "--pc": pc, "--out": out}
            given = [k for k, v in fixed.items() if v is not None]
            if given:
                raise _Fail(f"{given[0]}: cannot be given with --resume (the run's settings "
                            f"are in {resume_dir / 'optimize.json'})")
            res = resume(resume_dir, more_gens=gens, workers=workers, dask=dask,
                         progress=not no_progress)
        else:
            v = {k: _TABLE3[k] if val is None else val for k, val in
                 (("pop", pop), ("gens", gens), ("seed", seed), ("eta_c", eta_c),
                  ("eta_m", eta_m), ("pm", pm), ("pc", pc))}
            settings = Settings(pop_size=v["pop"], n_gen=v["gens"], eta_c=v["eta_c"],
                                eta_m=v["eta_m"], prob_mutation_var=v["pm"],
                                prob_crossover=v["pc"], seed=v["seed"])
            _check_settings(settings)
            scs = [load_scenario(s) for s in (scenarios or ("scenario1",))]
            folder = out if out is not None else default_run_dir(Path("runs"), "optimize")
            res = optimize(scs, settings, folder, workers=workers, dask=dask,
                           progress=not no_progress)
    except (ScenarioError, OptimizeError) as exc:
        raise _Fail(str(exc)) from None
    feasible = int(res.pareto["feasible"].sum()) if len(res.pareto) else 0
    click.echo(f"optimize folder: {res.out}")
    click.echo(f"generations {res.generations}, evaluations {res.n_eval}, pareto.csv "
               f"{feasible} feasible non-dominated solution(s)"
               + ("" if feasible else " (no feasible evaluation yet: see history.csv reasons)"))


def _check_settings(settings: Any) -> None:
    """Settings errors with the option names of the command line."""
    from .tuning.optimize import OptimizeError

    option = {"pop_size": "--pop", "n_gen": "--gens", "eta_c": "--eta-c", "eta_m": "--eta-m",
              "prob_mutation_var": "--pm", "prob_crossover": "--pc", "seed": "--seed"}
    try:
        settings.check()
    except OptimizeError as exc:
        field, _, rest = str(exc).partition(": ")
        raise _Fail(f"{option.get(field, field)}: {rest}") from None

# --- end of coland optimize -------------------------------------------------------------------


# --- coland pareto: the front of an optimisation and the operating point (tuning/decision.py) -

_PARETO_METHODS = ("lowest-cost", "pseudo-weights", "high-tradeoff", "asf")  # decision.METHODS


@main.command("pareto")
@click.argument("opt_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--choose", "do_choose", is_flag=True,
              help="Choose the operating point (lowest cost without oscillation near the "
                   "ground, flying the candidates) and write it as a parameter file.")
@click.option("--method", type=click.Choice(_PARETO_METHODS), default="lowest-cost",
              show_default=True, help="Order in which the front is tried (with --choose).")
@click.option("--weights", nargs=2, type=float, default=(0.5, 0.5), show_default=True,
              callback=_finite, help="J1, J2 weights of pseudo-weights and asf.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Parameter file to write with --choose (default: DIR/chosen_params.json).")
def pareto_cmd(opt_dir: Path, do_choose: bool, method: str, weights: tuple[float, float],
               out: Path | None) -> None:
    """Print the Pareto front of the optimisation in DIR and draw DIR/pareto.png (Figure 2).

    The front is recomputed from history.csv (non-dominated feasible evaluations). With
    --choose, front points are flown again in the --method order on the optimisation's
    scenarios and the first that lands without oscillating near the ground is written as a
    parameter file for `coland run --params`. With no feasible evaluation, the least-violating
    one is written instead, and the output and the file's provenance say so.
    """
    from .plots import pareto_figure, save_figure
    from .tuning.decision import (
        NO_FEASIBLE,
        DecisionError,
        choose,
        front_table,
        load_run,
        write_choice,
    )

    if out is not None and not do_choose:
        raise _Fail("--out: only with --choose")
    try:
        run = load_run(opt_dir)
        decision = choose(run, method=method, weights=weights) if do_choose else None
    except DecisionError as exc:
        raise _Fail(str(exc)) from None
    for note in run.notes:
        click.echo(f"note: {note}")
    n_feas = int(run.history["feasible"].sum())
    click.echo(f"{opt_dir}: {len(run.history)} evaluations in {run.generations} generation(s), "
               f"{n_feas} feasible, front of {len(run.front)}")
    if len(run.front):
        click.echo(front_table(run.front, decision.eval if decision is not None else None))
    chosen = decision.row if decision is not None else None
    png = opt_dir / "pareto.png"
    try:
        title = (f"{opt_dir.name}: no feasible evaluation (star: least-violating)"
                 if decision is not None and decision.fallback == NO_FEASIBLE else "")
        save_figure(pareto_figure(run.history, run.front, chosen, title=title), png, dpi=150)
    except OSError as exc:
        raise _Fail(f"{png}: cannot write: {exc}") from None
    click.echo(f"wrote {png}")
    if decision is None:
        return
    for ck in decision.checks:
        click.echo(f"checked {ck.summary()}")
    for note in decision.notes:
        click.echo(f"note: {note}")
    if decision.fallback == NO_FEASIBLE:
        click.echo("coland: warning: no feasible evaluation; the written point is the "
                   "least-violating one, not a Pareto point", err=True)
    elif decision.fallback is not None:
        click.echo(f"coland: warning: {decision.notes[-1]}", err=True)
    path = out if out is not None else opt_dir / "chosen_params.json"
    command = " ".join(["coland pareto", str(opt_dir), "--choose", "--method", method,
                        "--weights", *(f"{w:g}" for w in weights),
                        *(["--out", str(out)] if out is not None else [])])
    try:
        write_choice(path, run, decision, command)
    except OSError as exc:
        raise _Fail(f"--out {path}: cannot write: {exc}") from None
    r = decision.row
    click.echo(f"chosen: eval {decision.eval} (generation {int(r['generation'])}), J1 "
               f"{r['F_J1']:.6g}, J2 {r['F_J2']:.6g} deg2 s, method {method}"
               + (f", fallback {decision.fallback}" if decision.fallback else ""))
    click.echo(f"wrote {path}")

# --- end of coland pareto ---------------------------------------------------------------------


def _fmt(v: Any, spec: str) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, spec)


def format_summary(metrics: dict[str, Any]) -> str:
    """A short per-agent table of a run's metrics, then the fleet line."""
    cols = [("termination", "termination", "s", 16), ("touchdown_time_s", "t_td [s]", ".2f", 9),
            ("touchdown_x_m", "x_td [m]", ".1f", 9),
            ("touchdown_sink_rate_mps", "sink [m/s]", ".2f", 10),
            ("J1", "J1 [deg2 s]", ".2f", 11), ("J2", "J2 [deg2 s]", ".2f", 11),
            ("max_abs_elevator_deg", "|de|max", ".2f", 8), ("max_abs_tvc_deg", "|dT|max", ".2f", 8),
            ("max_load_factor_g", "nz max", ".2f", 7)]
    lines = [f"{'agent':<6}" + "".join(f" {h:>{w}}" for _, h, _, w in cols)]
    for aid, m in metrics["agents"].items():
        lines.append(f"{aid:<6}" + "".join(f" {_fmt(m[k], s):>{w}}" for k, _, s, w in cols))
    f = metrics["fleet"]
    lines.append(f"fleet: landed_all {_fmt(f['landed_all'], '')}, touchdown spread "
                 f"{_fmt(f['touchdown_spread_s'], '.2f')} s, min separation "
                 f"{_fmt(f['min_separation_m'], '.1f')} m, J1 total "
                 f"{_fmt(f['J1_total'], '.2f')}, J2 total {_fmt(f['J2_total'], '.2f')}, "
                 f"separation events {len(f['separation_events'])}")
    return "\n".join(lines)


def entry(argv: list[str] | None = None) -> None:
    """Console-script entry: every usage or input error is one line and exit 2; Ctrl-C is 130.

    click's standalone mode prints usage errors as a three-line block and turns Ctrl-C into
    "Aborted!" with exit 1; here both are handled by coland.
    """
    try:
        code = main.main(args=argv, prog_name="coland", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("coland: interrupted", err=True)
        sys.exit(130)
    except click.exceptions.NoArgsIsHelpError as exc:  # bare `coland`: show the help
        click.echo(exc.format_message())
        sys.exit(0)
    except click.ClickException as exc:
        click.echo(f"coland: error: {exc.format_message()}", err=True)
        sys.exit(BAD_INPUT)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["main", "format_summary", "metrics_diff"]
