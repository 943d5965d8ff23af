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
              help="Fuzzy parameter file (JSON, see `coland fis`) or a shipped name: tuned "
                   "(the NSGA-II result, the default controller), hand-tuned. Flies the fuzzy "
                   "allocator.")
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


def _out_folder(folder: Path, label: str = "") -> None:
    """Create output folder ``folder`` (``label``, e.g. "--out ", prefixes the messages)."""
    if folder.exists() and not folder.is_dir():
        raise _Fail(f"{label}{folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _Fail(f"{label}{folder}: cannot create the folder: {exc}") from None



# The command groups live in their own modules; importing them registers their commands on main.
from . import cli_files, cli_fis, cli_tuning  # noqa: E402, F401
from .cli_files import (  # noqa: E402, F401
    _compare_telemetry,
    _write_compare_plot,
    metrics_diff,  # noqa: E402, F401
)
from .cli_tuning import _PARETO_METHODS  # noqa: E402, F401
