"""``coland scenario check|new|reference``: validate a scenario file without flying it, write a
commented starting file, print the field reference."""

from __future__ import annotations

from pathlib import Path

import click

from coland.cli.common import Fail
from coland.harness.scenario import ScenarioError


@click.group("scenario")
def scenario_group() -> None:
    """Scenario files: check one, start a new one, print the field reference."""


@scenario_group.command("check")
@click.argument("files", nargs=-1, required=True)
def check_cmd(files: tuple[str, ...]) -> None:
    """Validate FILES (scenario files, shipped names or run manifests) without flying them.

    Loads each as `coland run` would: every field, the aircraft, a user's controller (imported
    and built). Prints one line per file; the first invalid one ends with its error (exit 2).
    """
    from coland.api import prepare, resolve
    from coland.harness.stack import build_stack

    for name in files:
        try:
            sc, source = resolve(name)
            build_stack(sc, prepare(name, sc))  # as `coland run` does, without flying
        except ScenarioError as exc:
            raise Fail(str(exc)) from None
        c = sc.coordination
        click.echo(f"{source}: ok — {len(sc.agents)} agent(s), {sc.controller.longitudinal} "
                   f"controller, coordination {c.mode}"
                   + (f" ({c.graph})" if c.mode == "consensus" else "")
                   + f", {sc.duration_s:g} s at {sc.rate_hz} Hz"
                   + (f", obstacle at x = {sc.obstacle.x_m:g} m" if sc.obstacle else ""))


@scenario_group.command("new")
@click.argument("name")
@click.option("--agents", "n_agents", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="How many aircraft.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="File to write (default: NAME.toml; never overwritten).")
def new_cmd(name: str, n_agents: int, out: Path | None) -> None:
    """Write a commented starting scenario NAME for --agents aircraft (it flies as written)."""
    from coland.harness.scenario import scenario_from_dict
    from coland.harness.scenario.reference import starting_file

    path = out or Path(f"{name}.toml")
    text = starting_file(name, n_agents)
    import tomllib

    try:
        scenario_from_dict(tomllib.loads(text), source=str(path))
    except ScenarioError as exc:  # e.g. a name that is no folder name
        raise Fail(str(exc)) from None
    if path.exists():
        raise Fail(f"{path}: exists (choose another --out; scenario files are never "
                   "overwritten)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("x", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise Fail(f"{path}: cannot be written: {exc.strerror or exc}") from None
    click.echo(f"wrote {path} ({n_agents} agent(s)); fly it with: coland run {path}")


@scenario_group.command("reference")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Write the Markdown here instead of printing it.")
def reference_cmd(out: Path | None) -> None:
    """Print every scenario field: type, unit, default, range, meaning (Markdown)."""
    from coland.harness.scenario.reference import reference_markdown

    text = reference_markdown()
    if out is None:
        click.echo(text, nl=False)
        return
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise Fail(f"{out}: cannot be written: {exc.strerror or exc}") from None
    click.echo(f"wrote {out}")
