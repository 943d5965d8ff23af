"""``coland fis``: export, import and plot the two fuzzy inference systems."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from coland import __version__
from coland.cli.common import Fail, out_file, out_folder, write_failure

# --- coland fis: export, import and plot the two fuzzy inference systems ---------------------
# (formats in coland/records/fis_write.py, fis_read.py and coland/records/params.py, figures
# in coland/plots/fuzzy.py)

def _fis_params(path: Path | None) -> tuple[Any, str]:
    """The 10-vector of ``--params`` (or the default controller's) and where it came from."""
    from coland.records.params import ParamsError, default_params, load_params

    if path is None:
        return default_params(), "the defaults (the shipped tuned vector)"
    try:
        x, _ = load_params(path)
    except ParamsError as exc:
        raise Fail(str(exc)) from None
    return x, str(path)


_PARAMS_HELP = ("Parameter file (JSON, format coland-fuzzy-params) or a shipped name "
                "(tuned, hand-tuned); default: tuned, the default controller.")


@click.group("fis")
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
    from coland.records.fis_write import export_fis

    x, _ = _fis_params(params_path)
    out_folder(out, "--out ")
    try:
        paths = export_fis(x, out, fmt)
    except OSError as exc:
        raise write_failure("--out ", out, exc) from None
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

    from coland.controllers.fuzzy import spec
    from coland.records.fis_read import FisFormatError, import_fis, read_fis
    from coland.records.params import params_document, save_params

    if len(files) > len(spec.SYSTEMS):
        raise Fail(f"expected one or two .fis files, got {len(files)}")
    base, base_source = _fis_params(params_path)
    try:
        x = import_fis(files, base=base)
        sources = {read_fis(f)[0].name: str(f) for f in files}
    except FisFormatError as exc:
        raise Fail(str(exc)) from None
    if out is not None:
        out_file(out, "--out ")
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
        raise write_failure("--out ", out, exc) from None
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
    from coland.controllers.fuzzy import spec
    from coland.plots.fuzzy import membership_figure, surface_figure
    from coland.plots.style import save_figure

    x, _ = _fis_params(params_path)
    out_folder(out, "--out ")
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
                raise write_failure("--out ", path, exc) from None
            click.echo(str(path))

# --- end of coland fis ------------------------------------------------------------------------
