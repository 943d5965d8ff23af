"""``coland plot``, ``coland replay`` and ``coland compare --plot``: figures and metrics again,
from a run's files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from coland.cli.common import Fail, format_summary, out_folder, write_failure
from coland.harness.scenario import ScenarioError

# --- coland plot / replay and compare --plot: figures and metrics again, from the files ------
# A run folder's telemetry.csv is its one record: these commands read it (and the scenario in
# manifest.json), never the simulation. Figures in plots.py, the metrics call in run.py.

def _run_files(target: Path, allow_csv: bool) -> tuple[Path, Path]:
    """The telemetry CSV and manifest of a run folder (or, if allowed, of a CSV file)."""
    if not target.exists():
        what = "run folder or telemetry CSV" if allow_csv else "run folder"
        raise Fail(f"{target}: no such {what}")
    if target.is_dir():
        csv = target / "telemetry.csv"
        if not csv.is_file():
            raise Fail(f"{target}: no telemetry.csv (not a coland run folder)")
    elif allow_csv:
        csv = target
    else:
        raise Fail(f"{target}: is a file, expected a run folder")
    manifest = csv.parent / "manifest.json"
    if not manifest.is_file():
        raise Fail(f"{csv}: no manifest.json next to it (it holds the scenario the run was "
                    "flown with, which the metrics and figures need)")
    return csv, manifest


def _load_run(csv: Path, manifest: Path) -> tuple[Any, Any]:
    """The telemetry table of ``csv`` and the scenario recorded in ``manifest``."""
    from coland.harness.scenario import scenario_from_dict
    from coland.records.telemetry_csv import TelemetryError, read_telemetry

    doc = _read_json(manifest, "a run's manifest (JSON)")
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise Fail(f"{manifest}: expected an object with a 'scenario' object, found none")
    try:
        sc = scenario_from_dict(doc["scenario"], source=f"{manifest}: scenario",
                                resolved=True)
        df = read_telemetry(csv)
    except (ScenarioError, TelemetryError) as exc:
        raise Fail(str(exc)) from None
    except OSError as exc:
        raise Fail(f"{csv}: cannot be read: {exc.strerror or exc}") from None
    return df, sc


def _read_json(path: Path, expected: str) -> Any:
    """The JSON document of ``path``, or one line saying why it is not one."""
    from coland.records.files import read_json_file

    return read_json_file(path, "file", expected, Fail)


def _write_run_figures(df: Any, sc: Any, folder: Path, label: str = "") -> list[Path]:
    from coland.api import write_figures

    out_folder(folder, label)
    try:
        return write_figures(df, sc, folder)
    except OSError as exc:
        raise write_failure(label, folder, exc) from None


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


@click.command("plot")
@click.argument("run_dir", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Folder for the PNG files (default: RUN_DIR/figures; files are replaced).")
def plot_cmd(run_dir: Path, out: Path | None) -> None:
    """Redraw the figures of RUN_DIR from its telemetry.csv and manifest.json.

    Writes states.png (the paper's Figures 3/5), actuators.png (Figures 4/6),
    trajectory.png and, for a coordinated run, consensus.png (each follower's altitude
    against its target), and prints their paths.
    """
    csv, manifest = _run_files(run_dir, allow_csv=False)
    df, sc = _load_run(csv, manifest)
    folder, label = (out, "--out ") if out is not None else (run_dir / "figures", "")
    for path in _write_run_figures(df, sc, folder, label):
        click.echo(str(path))


@click.command("replay")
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

    from coland.api import metrics_for
    from coland.records.rundir import write_json

    csv, manifest = _run_files(target, allow_csv=True)
    df, sc = _load_run(csv, manifest)
    recorded_path = csv.parent / "metrics.json"
    recorded = None  # read before anything is written: a corrupt file leaves nothing behind
    if recorded_path.is_file():
        recorded = _read_json(recorded_path, "a run's metrics (JSON)")
        if not isinstance(recorded, dict):
            raise Fail(f"{recorded_path}: expected a JSON object (a run's metrics), found "
                       f"{type(recorded).__name__}")
    try:  # the JSON form, as metrics.json holds it: tuples become lists
        metrics = json.loads(json.dumps(metrics_for(df, sc), allow_nan=False))
    except ValueError as exc:
        raise Fail(f"{csv}: cannot compute metrics: {exc}") from None
    folder, label = (out, "--out ") if out is not None else (csv.parent / "replay", "")
    out_folder(folder, label)
    try:
        write_json(metrics, folder / "metrics.json")
    except OSError as exc:
        raise write_failure(label, folder / "metrics.json", exc) from None
    figures = _write_run_figures(df, sc, folder / "figures", label)
    click.echo(f"replay of {csv}: scenario {sc.name}, {df['agent'].nunique()} agents, "
               f"{len(df)} rows")
    click.echo(format_summary(metrics))
    for path in [folder / "metrics.json", *figures]:
        click.echo(f"wrote {path}")
    if recorded is None:
        click.echo(f"metrics: no {recorded_path} to compare with")
        return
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
    from coland.records.telemetry_csv import TelemetryError, read_telemetry

    names = [Path(r).name for r in runs]
    unique = len(set(names)) == len(names)
    tables = []
    for r, name in zip(runs, names, strict=True):
        csv = Path(r) / "telemetry.csv"
        if not csv.is_file():
            raise Fail(f"{r}: no telemetry.csv (needed by --plot)")
        try:
            tables.append((name if unique else str(r), read_telemetry(csv)))
        except TelemetryError as exc:
            raise Fail(str(exc)) from None
        except OSError as exc:
            raise Fail(f"{csv}: cannot be read: {exc.strerror or exc}") from None
    return tables


def _write_compare_plot(tables: list[tuple[str, Any]], path: Path) -> None:
    from coland.plots.compare import compare_figure
    from coland.plots.style import save_figure

    try:
        fig = compare_figure(tables)
    except ValueError as exc:
        raise Fail(f"--plot: {exc}") from None
    try:
        save_figure(fig, path, dpi=150)
    except OSError as exc:
        raise write_failure("--plot ", path, exc) from None
    click.echo(f"wrote {path}")

# --- end of coland plot / replay / compare --plot ---------------------------------------------
