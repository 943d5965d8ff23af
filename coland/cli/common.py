"""What every ``coland`` command shares: the one-line error (exit 2), number checks, output
folders and the run summary."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

BAD_INPUT = 2


class Fail(click.ClickException):
    exit_code = BAD_INPUT

    def show(self, file: Any = None) -> None:
        click.echo(f"coland: error: {self.format_message()}", err=True)


def finite(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    vals = value if isinstance(value, tuple) else (value,)
    for v in vals:
        if v is not None and isinstance(v, float) and not math.isfinite(v):
            raise click.BadParameter(f"must be a finite number (got {v})", ctx=ctx, param=param)
    return value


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


def out_folder(folder: Path, label: str = "") -> None:
    """Create output folder ``folder`` and its missing parents (``label``, e.g. "--out ",
    prefixes the messages): one line when a file is in the way or it cannot be created."""
    from coland.records.rundir import creatable_message

    msg = creatable_message(folder)
    if msg is not None:
        raise Fail(f"{label}{msg}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise Fail(f"{label}{folder}: cannot create the folder: {exc.strerror or exc}") from None


def out_file(path: Path, label: str = "") -> None:
    """Make ready to write file ``path``: not a folder, its folder created if missing."""
    from coland.records.rundir import creatable_message

    if path.is_dir():
        raise Fail(f"{label}{path}: is a folder, expected a file name")
    msg = creatable_message(path.parent if path.exists() else path)
    if msg is not None:
        raise Fail(f"{label}{msg}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise Fail(f"{label}{path}: cannot create its folder: {exc.strerror or exc}") from None


def write_failure(label: str, path: Path, exc: OSError) -> Fail:
    """The one line for an ``OSError`` met writing ``path``: the reason in words."""
    where = f" {exc.filename}" if exc.filename and str(exc.filename) != str(path) else ""
    return Fail(f"{label}{path}: cannot write{where}: {exc.strerror or exc}")
