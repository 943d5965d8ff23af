"""``coland campaign``: Monte Carlo landing campaigns (:mod:`coland.campaign`), and
``coland campaign compare``."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import click

from coland.cli.common import Fail, check_backend
from coland.harness.scenario import ScenarioError

_TELEMETRY = ("failed", "all", "none")  # campaign.fly.TELEMETRY_MODES (imported lazily)


class _CampaignGroup(click.Group):
    """``coland campaign SCENARIO ...`` flies a campaign, ``coland campaign compare A B``
    compares two: a group whose default command is ``run``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("-h", "--help"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


@click.group("campaign", cls=_CampaignGroup)
def campaign_group() -> None:
    """Monte Carlo landing campaigns over a scenario's [dispersion] table.

    \b
    coland campaign SCENARIO --runs N [--seed S] [--workers K | --dask ADDRESS|local]
                    [--out DIR] [--telemetry failed|all|none] [--sweep NAME=v1,v2,...
                    [--sweep NAME2=w1,w2,...]]
    coland campaign --resume DIR [--workers K | --dask ...]
    coland campaign compare DIR_A DIR_B [--json] [--out FILE]

    `coland campaign run --help` lists the options of a campaign.
    """


@campaign_group.command("run")
@click.argument("scenario", required=False)
@click.option("--runs", type=int, default=None,
              help="Dispersed samples to fly (at every --sweep value).")
@click.option("--seed", type=int, default=None, show_default="the scenario's seed",
              help="Campaign seed: run K flies sample K of it (`coland run SCENARIO --sample "
                   "K` flies it alone).")
@click.option("--workers", type=int, default=None,
              show_default=f"all local cores, {os.cpu_count() or 1} here",
              help="Local processes flying the runs (results do not depend on it).")
@click.option("--dask", metavar="ADDRESS", default=None, show_default="none: local processes",
              help="Fly on a Dask cluster: a scheduler address (tcp://host:8786) or 'local' "
                   "(a LocalCluster of --workers processes).")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              show_default="runs/<UTC stamp>-<scenario>-campaign",
              help="Campaign folder to create (written as OUT.partial until complete).")
@click.option("--resume", "resume_dir", type=click.Path(path_type=Path), default=None,
              help="Complete the interrupted campaign in this folder.")
@click.option("--telemetry", type=click.Choice(_TELEMETRY), default="failed", show_default=True,
              help="Run folders to keep under DIR/runs/run-XXXXX: of every failed run, of all "
                   "runs, or none.")
@click.option("--sweep", multiple=True, metavar="NAME=v1,v2,...",
              help="Fly the --runs samples at each value of one scenario field (a dotted name, "
                   "e.g. atmosphere.wind.speed_mps=0,5,10) and report the success per value. "
                   "Given twice: at every cell of the two fields' grid (the first name outer), "
                   "e.g. --sweep coordination.links.latency_s=0,0.5,1 --sweep "
                   "coordination.links.loss=0,0.2,0.5.")
@click.option("--controller", type=str, default=None,
              help="Longitudinal controller (overrides the scenario): fuzzy, pid or "
                   "'package.module:ClassName'. Two campaigns of one scenario and seed with two "
                   "controllers fly the same samples (`coland campaign compare`).")
@click.option("--params", "params_file", type=click.Path(path_type=Path), default=None,
              help="Fuzzy parameter file (JSON) or a shipped name (tuned, hand-tuned, ...) to "
                   "fly instead of the scenario's vector (the fuzzy allocator, its other "
                   "fields as the scenario says); the samples are the same, so two campaigns "
                   "with two vectors compare paired.")
@click.option("--no-figures", is_flag=True,
              help="Do not draw DIR/figures/ (touchdowns.png, ecdf.png, sweep.png: success "
                   "against one swept field, or heat maps of success and p95 touchdown spread "
                   "over two).")
@click.option("--progress/--no-progress", default=None, show_default="on a terminal only",
              help="Show the progress bar (successes so far, ETA) on stderr.")
def campaign_run_cmd(scenario: str | None, runs: int | None, seed: int | None,
                     workers: int | None, dask: str | None, out: Path | None,
                     resume_dir: Path | None, telemetry: str, sweep: tuple[str, ...],
                     controller: str | None, no_figures: bool, progress: bool | None,
                     params_file: Path | None = None) -> None:
    """Fly a campaign of SCENARIO (a .toml file or a shipped name): --runs samples of its
    [dispersion] table, in parallel.

    Writes DIR/campaign.json (settings), DIR/runs.jsonl (the checkpoint, a line per run as it
    completes), and at the end DIR/runs.csv (a row per run, in run order), DIR/summary.json
    (success rate with its exact 95 % interval, percentiles of the touchdown quantities,
    terminations, goals), DIR/timing.json, the run folders (--telemetry) and the figures
    (DIR/figures/). Prints the summary table. Ctrl-C or SIGTERM stops cleanly (exit 130 /
    143); --resume DIR completes the campaign with the same result as an uninterrupted one.
    Exit 2 on bad input.
    """
    from coland.campaign import runner
    from coland.campaign.store import CampaignError
    from coland.records.params import ParamsError

    executor = _executor(workers, dask)
    show = sys.stderr.isatty() if progress is None else progress
    folder: Path | None = resume_dir
    try:
        with _sigterm_as_interrupt():
            if resume_dir is not None:
                given = [f"--{n}" for n in ("runs", "seed", "out", "sweep", "telemetry",
                                             "controller")
                         if _given(n)] + (["--params"] if _given("params_file") else []) \
                    + (["SCENARIO"] if scenario is not None else [])
                if given:
                    raise Fail(f"{given[0]}: cannot be given with --resume (the campaign's "
                               f"settings are in {resume_dir}/campaign.json)")
                res = runner.resume(resume_dir, executor, show)
                if not res.flown:
                    click.echo(f"campaign folder: {res.folder} (complete already; nothing "
                               "flown)")
            else:
                settings, folder = _plan(scenario, runs, seed, telemetry, sweep, out,
                                         controller, params_file)
                res = runner.start(settings, folder, executor, show)
    except (ScenarioError, CampaignError, ParamsError) as exc:
        raise Fail(str(exc)) from None
    except runner.CampaignInterrupted as exc:
        from coland.cli.tuning import Terminated

        term = isinstance(exc.cause, Terminated)
        what = "terminated (SIGTERM)" if term else "interrupted"
        click.echo(f"coland: {what}: {exc.folder}.partial: {exc.done} of {exc.total} runs "
                   f"kept; continue with `{_resume_command(exc.folder, workers, dask)}`",
                   err=True)
        raise click.exceptions.Exit(143 if term else 130) from None
    except KeyboardInterrupt:  # before the campaign folder existed
        click.echo("coland: interrupted; no campaign folder was written", err=True)
        raise click.exceptions.Exit(130) from None
    _report(res)
    if not no_figures and res.flown:
        _figures(res.folder)


def _figures(folder: Path) -> None:
    """Draw the campaign's figures; a failure is a warning (the campaign is complete)."""
    from coland.campaign.figures import draw
    from coland.campaign.store import CampaignFolder

    try:
        with CampaignFolder.resume(folder) as done:
            paths = draw(folder, done.settings)
    except (OSError, ValueError) as exc:
        click.echo(f"coland: warning: {folder}: figures not drawn: {exc}", err=True)
        return
    click.echo("figures: " + ", ".join(str(p) for p in paths))


def _plan(scenario: str | None, runs: int | None, seed: int | None, telemetry: str,
          sweep: tuple[str, ...], out: Path | None, controller: str | None,
          params_file: Path | None = None) -> tuple[Any, Path]:
    from coland.api import apply_overrides, prepare, resolve
    from coland.campaign import runner
    from coland.campaign.store import CampaignError, taken_message
    from coland.records.rundir import default_run_dir

    if scenario is None:
        raise Fail("SCENARIO: missing (or give --resume DIR)")
    if runs is None:
        raise Fail("--runs: missing (how many samples to fly)")
    sc, source = resolve(scenario)
    if params_file is not None or controller is not None:
        from coland.records.params import load_params

        params = load_params(params_file)[0] if params_file is not None else None
        sc = apply_overrides(sc, params=params, controller=controller)
        source += (f", --params {params_file}" if params_file is not None else "") \
            + (f", --controller {controller}" if controller is not None else "")
    prepare(scenario, sc)  # the aircraft and a user's controller, before any folder exists
    settings = runner.plan(sc, source, runs=runs, seed=seed, telemetry=telemetry,
                           sweep=list(sweep))
    folder = out if out is not None else default_run_dir(Path("runs"), f"{sc.name}-campaign")
    msg = taken_message(folder)
    if msg is not None:
        raise CampaignError(f"--out {msg}")
    return settings, folder


def _executor(workers: int | None, dask: str | None) -> Any:
    from coland.parallel import make_executor

    dask = check_backend(workers, dask)
    n = workers if workers is not None else (os.cpu_count() or 1)
    return make_executor(n, dask)


def _resume_command(folder: Path, workers: int | None, dask: str | None) -> str:
    parts = ["coland campaign --resume", str(folder)]
    if dask is not None:
        parts += ["--dask", dask]
    if workers is not None:
        parts += ["--workers", str(workers)]
    return " ".join(parts)


def _report(res: Any) -> None:
    from coland.campaign.report import format_summary

    click.echo(f"campaign folder: {res.folder}")
    click.echo(format_summary(res.summary))


def _given(name: str) -> bool:
    from click.core import ParameterSource

    source = click.get_current_context().get_parameter_source(name)
    return source is not None and source != ParameterSource.DEFAULT


def _sigterm_as_interrupt() -> Any:
    from coland.cli.tuning import _sigterm_as_interrupt as sigterm

    return sigterm()


@campaign_group.command("compare")
@click.argument("dir_a", type=click.Path(path_type=Path))
@click.argument("dir_b", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the comparison as JSON.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Also write the comparison as JSON into this file.")
def campaign_compare_cmd(dir_a: Path, dir_b: Path, as_json: bool, out: Path | None) -> None:
    """Compare two campaigns flown on the same samples (e.g. two controllers): paired
    per-run differences B - A of the metrics and McNemar's exact test on success."""
    import json

    from coland.campaign.compare import compare
    from coland.campaign.report import format_comparison
    from coland.campaign.store import CampaignError
    from coland.cli.common import out_file, write_failure
    from coland.records.rundir import write_json

    try:
        doc = compare(dir_a, dir_b)
    except CampaignError as exc:
        raise Fail(str(exc)) from None
    if out is not None:
        out_file(out, "--out ")
        try:
            write_json(doc, out)
        except OSError as exc:
            raise write_failure("--out ", out, exc) from None
    click.echo(json.dumps(doc, indent=2) if as_json else format_comparison(doc))
