"""``coland optimize`` and ``coland pareto``: NSGA-II tuning of the fuzzy sets."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from coland.cli.common import Fail, check_backend, finite
from coland.harness.scenario import ScenarioError

# --- coland optimize: NSGA-II tuning of the fuzzy sets (coland/harness/tuning) ----------------

_TELEMETRY = ("pareto", "all", "none")  # tuning.runs.TELEMETRY_MODES (imported lazily)

_TABLE3 = {"pop": 60, "gens": 1000, "eta_c": 15.0, "eta_m": 15.0, "pm": 0.10, "pc": 0.9,
           "seed": 0}


_PRESETS = ("paper", "issue13")  # tuning.problem_spec.PRESETS (imported lazily)
_DEFAULT_PRESET = "issue13"  # tuning.problem_spec.DEFAULT_PRESET (a test checks they agree)


@click.command("optimize")
@click.option("--scenario", "scenarios", multiple=True, metavar="S",
              default=(), show_default="the --problem's: scenario1.v1 (paper), "
                                        "scenario1.v2 and scenario2.v2 (issue13)",
              help="Scenario to fly in every evaluation (repeatable; a .toml file or a shipped "
                   "name).")
@click.option("--problem", "preset", type=click.Choice(_PRESETS), default=_DEFAULT_PRESET,
              show_default=True,
              help="What is optimised: 'issue13' (both v2 scenarios, F = J1, J2, Table 2, "
                   "whole-flight tracking bound, the extended vector, starting from the shipped "
                   "vectors: what the default vector tuned2 was tuned on) or 'paper' (the ten "
                   "fuzzy variables on scenario1.v1, random start: what tuned was tuned on). "
                   "The options below change one part of it.")
@click.option("--decision", type=click.Choice(("paper", "extended")), default=None,
              show_default="the --problem's",
              help="Decision vector: the ten fuzzy variables, or with k_q_s, k_h_degpm and "
                   "gamma_lead_s.")
@click.option("--robust", type=click.Choice(("none", "issue13")), default=None,
              show_default="the --problem's",
              help="Robust samples flown with each scenario (issue13: two turbulence samples "
                   "of each scenario and an elevator fault, scored with the nominal flight).")
@click.option("--score", type=click.Choice(("mean", "p95", "nominal")), default=None,
              show_default="the --problem's (mean)",
              help="How a scenario's flights (nominal + samples) combine into J and ISE_h: "
                   "their mean or p95 of ratios to the hand-tuned vector's, or the nominal "
                   "flight alone (the samples then count only as landings, G_robust).")
@click.option("--tracking/--no-tracking", "tracking", default=None,
              show_default="the --problem's",
              help="Bound the whole-flight ISE of h - h_ref at the hand-tuned vector's level.")
@click.option("--lag-bound/--no-lag-bound", "lag_bound", default=None,
              show_default="the --problem's",
              help="Bound each scenario's whole-flight peak |hdot - hdot_ref| at the hand-tuned "
                   "vector's (+1 %, the acceptance gate's measure).")
@click.option("--initial", "initial", multiple=True,
              type=click.Choice(("tuned2", "tuned", "hand-tuned")),
              show_default="the --problem's: none (paper), tuned and hand-tuned (issue13)",
              help="A shipped vector to put into the first population (repeatable; the rest "
                   "is uniform random).")
@click.option("--random-start", "random_start", is_flag=True, default=False,
              show_default="off: the --problem's --initial",
              help="Start from a uniform random population only (no --initial vectors).")
@click.option("--pop", type=int, default=_TABLE3["pop"], show_default=True,
              help="Population size (Table 3).")
@click.option("--gens", type=int, default=_TABLE3["gens"], show_default=True,
              help="Generations (Table 3); with --resume: generations to add (not given: what "
                   "is left of the planned total).")
@click.option("--seed", type=int, default=_TABLE3["seed"], show_default=True,
              help="Random seed.")
@click.option("--eta-c", "eta_c", type=float, default=_TABLE3["eta_c"], callback=finite,
              show_default=True, help="SBX distribution index η_c (Table 3).")
@click.option("--eta-m", "eta_m", type=float, default=_TABLE3["eta_m"], callback=finite,
              show_default=True, help="Polynomial mutation distribution index η_m (Table 3).")
@click.option("--pm", type=float, default=_TABLE3["pm"], callback=finite, show_default=True,
              help="Mutation probability per variable (Table 3).")
@click.option("--pc", type=float, default=_TABLE3["pc"], callback=finite, show_default=True,
              help="Crossover probability per mating (the paper gives none; pymoo's default).")
@click.option("--workers", type=int, default=None,
              show_default=f"all local cores, {os.cpu_count() or 1} here",
              help="Evaluation processes (results do not depend on it).")
@click.option("--dask", "dask", metavar="ADDRESS", default=None,
              show_default="none: local processes",
              help="Evaluate on a Dask distributed cluster: a scheduler address "
                   "(tcp://host:8786; its workers are used, --workers is refused) or 'local' "
                   "(a LocalCluster of --workers processes on 127.0.0.1, closed at exit).")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              show_default="runs/<UTC stamp>-optimize",
              help="Folder to create (or an empty one).")
@click.option("--resume", "resume_dir", type=click.Path(path_type=Path), default=None,
              show_default="none: a new run",
              help="Continue the optimisation in this folder from its checkpoint.")
@click.option("--telemetry", type=click.Choice(_TELEMETRY), default=_TELEMETRY[0],
              show_default=True,
              help="Run folders to write: 'pareto' every Pareto member's at the end "
                   "(DIR/pareto/<eval>/<scenario>/), 'all' also every evaluation's as it is "
                   "made (DIR/evals/<eval>/<scenario>/), 'none'. Kept for --resume.")
@click.option("--progress/--no-progress", "progress", default=None,
              show_default="on a terminal only",
              help="Show the progress bar (default: only when stderr is a terminal, so logs of "
                   "batch jobs stay clean).")
def optimize_cmd(scenarios: tuple[str, ...], pop: int, gens: int, seed: int, eta_c: float,
                 eta_m: float, pm: float, pc: float, workers: int | None, dask: str | None,
                 out: Path | None, resume_dir: Path | None, telemetry: str,
                 progress: bool | None, preset: str = _DEFAULT_PRESET,
                 decision: str | None = None, robust: str | None = None,
                 score: str | None = None, tracking: bool | None = None,
                 initial: tuple[str, ...] = (), random_start: bool = False,
                 lag_bound: bool | None = None) -> None:
    """Tune the fuzzy allocator with NSGA-II: minimise J1, J2 under Table 2's constraints.

    The default problem (--problem issue13) is what the default vector tuned2 was tuned on:
    both v2 scenarios; the ten fuzzy variables plus the damper, guidance gain, path lead and
    the moment allocation's T_ref; whole-flight tracking (ISE of h and peak |hdot - hdot_ref|)
    bounded at the hand-tuned vector's level (the hand-tuned vector is flown first to measure
    the bounds); a first population that holds the shipped vectors tuned and hand-tuned
    (--initial). --problem paper is the paper's problem (scenario1.v1, the ten variables, a
    random start: what tuned was tuned on). optimize.json records the problem (a resume keeps
    it); history.csv also has the hypervolume of the front per generation (hv).

    Writes optimize.json, history.csv (one row per evaluation, appended every generation),
    checkpoint.npz (the optimiser's state as data, every generation) and, at the end,
    pareto.csv and the run folders of the Pareto members (what `coland run` writes:
    DIR/pareto/<eval>/<scenario>/; see --telemetry; re-flown locally, so history.csv does not
    depend on it) into the folder. Resume with --resume DIR [--gens N]: the result equals an
    uninterrupted run, also after Ctrl-C or SIGTERM (the message prints the command) and
    before the first generation. A resume reads no pickle: folders with only the old
    checkpoint.pkl are refused. With --dask the evaluations run on a Dask cluster; results are
    the same on every backend. A worker process that dies is survived: its evaluation is
    retried once, then infeasible ("worker died (twice)").

    Cost: an issue13 evaluation flies both scenarios in 2.2 s of one core (tuned2's run, 2 400
    evaluations: its history.csv wall_s); a paper-scale run (60 × 1000 = 60 000
    evaluations of scenario1) takes about 11 h with 2 workers on a 2-core machine: 1.05 s per
    evaluation, speedup 1.60 (measured by `python bench/bench_tuning.py --pop 16` on the 2-core
    development machine, the fastest of four runs while it was shared); both scenarios: 2.29 s
    per evaluation, about 24 h. The time grows as --pop × --gens.
    """
    from coland.records.rundir import default_run_dir
    from coland.tuning.optimize import OptimizeError, Settings, optimize, resume

    dask = check_backend(workers, dask)
    if gens is not None and gens < 1:
        raise Fail(f"--gens: expected an integer >= 1, got {gens}")
    folder: Path | None = None
    try:
        with _sigterm_as_interrupt():
            if resume_dir is not None:
                flag = {"scenarios": "--scenario", "preset": "--problem"}
                given = [flag.get(name, f"--{name.replace('_', '-')}")
                         for name in ("scenarios", "pop", "seed", "eta_c", "eta_m", "pm", "pc",
                                      "out", "telemetry", "preset", "decision", "robust",
                                      "score", "tracking", "lag_bound", "initial",
                                      "random_start")
                         if _given(name)]
                if given:
                    raise Fail(f"{given[0]}: cannot be given with --resume (the run's settings "
                                f"are in {resume_dir / 'optimize.json'})")
                folder = resume_dir
                res = resume(resume_dir, more_gens=gens if _given("gens") else None,
                             workers=workers, dask=dask, progress=_show(progress))
            else:
                settings = Settings(pop_size=pop, n_gen=gens, eta_c=eta_c, eta_m=eta_m,
                                    prob_mutation_var=pm, prob_crossover=pc, seed=seed)
                _check_settings(settings)
                scs, problem = _problem(scenarios, preset, decision, robust, score, tracking,
                                        lag_bound)
                start = _start(preset, initial, random_start, pop)
                folder = out if out is not None else default_run_dir(Path("runs"), "optimize")
                res = optimize(scs, settings, folder, workers=workers, dask=dask,
                               progress=_show(progress), telemetry=telemetry,
                               problem=problem, initial=start)
    except (ScenarioError, OptimizeError) as exc:
        raise Fail(str(exc)) from None
    except KeyboardInterrupt as exc:
        click.echo(_interrupted(folder, workers, dask, exc), err=True)
        raise click.exceptions.Exit(143 if isinstance(exc, Terminated) else 130) from None
    feasible = int(res.pareto["feasible"].sum()) if len(res.pareto) else 0
    click.echo(f"optimize folder: {res.out}")
    click.echo(f"generations {res.generations}, evaluations {res.n_eval}, pareto.csv "
               f"{feasible} feasible non-dominated solution(s)"
               + ("" if feasible else " (no feasible evaluation yet: see history.csv reasons)"))
    if res.eval_runs is not None:
        _echo_runs(res.eval_runs, "evaluation run folders")
    if res.pareto_runs is not None:
        _echo_runs(res.pareto_runs, "pareto run folders")


def _problem(scenarios: tuple[str, ...], preset: str, decision: str | None,
             robust: str | None, score: str | None, tracking: bool | None,
             lag_bound: bool | None = None) -> tuple[Any, Any]:
    """The scenarios and the problem spec of the options (tuning.problem_spec.make_spec)."""
    from coland.harness.scenario import load_scenario
    from coland.tuning.problem_spec import PRESETS, ProblemError, make_spec

    p = PRESETS[preset]
    scs = [load_scenario(s) for s in (scenarios or p["scenarios"])]
    opts = {"decision": decision, "robust": robust, "score": score, "tracking": tracking,
            "lag_bound": lag_bound}
    kw = {k: (p[k] if v is None else v) for k, v in opts.items()}
    try:
        return scs, make_spec(scs, **kw)
    except ProblemError as exc:
        raise Fail(f"--problem {preset}: {exc}") from None


def _start(preset: str, initial: tuple[str, ...], random_start: bool,
           pop: int) -> tuple[str, ...]:
    """The shipped vectors that start the first population (the --problem's unless given)."""
    from coland.tuning.problem_spec import PRESETS

    if random_start and initial:
        raise Fail("--random-start: cannot be given with --initial")
    start = () if random_start else (initial or tuple(PRESETS[preset]["initial"]))
    if len(set(start)) != len(start):
        raise Fail(f"--initial: {start[0]!r} given twice")
    if len(start) > pop:
        raise Fail(f"--initial: {len(start)} vectors for --pop {pop}")
    return start


def _given(name: str) -> bool:
    """Whether option ``name`` of the running command was given (not its default)."""
    from click.core import ParameterSource

    source = click.get_current_context().get_parameter_source(name)
    return source is not None and source != ParameterSource.DEFAULT


class Terminated(KeyboardInterrupt):
    """SIGTERM during ``coland optimize``, raised like Ctrl-C so that the same clean stop runs
    (evaluations terminated, backend closed, partial run folders removed); exit 143."""


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While the block runs (in the main thread), SIGTERM raises :class:`Terminated`."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupted(folder: Path | None, workers: int | None, dask: str | None,
                 exc: BaseException) -> str:
    """The one line after Ctrl-C / SIGTERM: what is kept and the command that continues."""
    import json

    from coland.tuning.optimize import resume_command

    what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
    state_file = folder / "optimize.json" if folder is not None else None
    if state_file is None or not state_file.is_file():
        return f"coland: {what}; no optimisation folder was written"
    try:
        state = json.loads(state_file.read_text(encoding="utf-8"))
        done, target = int(state["generations_done"]), int(state["target_generations"])
        progress = f"{done} of {target} generation(s) done"
    except (OSError, ValueError, KeyError, TypeError):
        progress = "its completed generations are kept"
    return (f"coland: {what}: {folder}: {progress}; continue with "
            f"`{resume_command(folder, workers=workers, dask=dask)}`")


def _echo_runs(report: Any, label: str) -> None:
    """What a run-folder writer did (tuning.runs.WriteReport), failures as warnings."""
    for note in report.notes:
        click.echo(f"note: {note}")
    click.echo(f"{label}: {report.summary()}")
    for ev, err in sorted(report.errors.items()):
        click.echo(f"coland: warning: eval {ev}: run folder not written: {err}", err=True)


def _check_settings(settings: Any) -> None:
    """Settings errors with the option names of the command line."""
    from coland.tuning.optimize import OptimizeError

    option = {"pop_size": "--pop", "n_gen": "--gens", "eta_c": "--eta-c", "eta_m": "--eta-m",
              "prob_mutation_var": "--pm", "prob_crossover": "--pc", "seed": "--seed"}
    try:
        settings.check()
    except OptimizeError as exc:
        field, _, rest = str(exc).partition(": ")
        raise Fail(f"{option.get(field, field)}: {rest}") from None

# --- end of coland optimize -------------------------------------------------------------------


# --- coland pareto: the front of an optimisation and the operating point (tuning/decision.py) -

_PARETO_METHODS = ("lowest-cost", "pseudo-weights", "high-tradeoff", "asf")  # decision.METHODS


@click.command("pareto")
@click.argument("opt_dir", metavar="DIR", type=click.Path(path_type=Path))
@click.option("--choose", "do_choose", is_flag=True,
              help="Choose the operating point (lowest cost without oscillation near the "
                   "ground, flying the candidates) and write it as a parameter file.")
@click.option("--method", type=click.Choice(_PARETO_METHODS), default="lowest-cost",
              show_default=True, help="Order in which the front is tried (with --choose).")
@click.option("--weights", nargs=2, type=float, default=(0.5, 0.5), show_default=True,
              callback=finite, help="J1, J2 weights of pseudo-weights and asf.")
@click.option("--gate/--no-gate", "gate", default=None,
              show_default="on for runs of an issue-13 problem, off for the paper's",
              help="With --choose: a candidate must also be no worse than the hand-tuned "
                   "vector on scenario1 and scenario2 (whole-flight tracking lag, landing "
                   "together, Table 2's total violation, no oscillation; coland.tuning.gate).")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Parameter file to write with --choose (default: DIR/chosen_params.json).")
@click.option("--no-runs", is_flag=True,
              help="Do not (re)write the members' run folders in DIR/pareto.")
@click.option("--workers", type=int, default=None,
              help="Processes writing the run folders (default: all local cores).")
@click.option("--progress/--no-progress", "progress", default=None,
              help="Show the progress bar (default: only when stderr is a terminal).")
def pareto_cmd(opt_dir: Path, do_choose: bool, method: str, weights: tuple[float, float],
               out: Path | None, no_runs: bool, workers: int | None,
               progress: bool | None, gate: bool | None = None) -> None:
    """Print the Pareto front of the optimisation in DIR and draw DIR/pareto.png (Figure 2).

    The front is recomputed from history.csv (non-dominated feasible evaluations). With
    --choose, front points are flown again in the --method order on the optimisation's
    scenarios and the first that lands without oscillating near the ground is written as a
    parameter file for `coland run --params`. With no feasible evaluation, the least-violating
    one is written instead, and the output and the file's provenance say so.

    Unless --no-runs, the run folders of the front's members (what `coland run` writes) are
    completed in DIR/pareto/<eval>/<scenario>/: missing ones are flown (or copied from
    DIR/evals), complete ones kept, those of evaluations no longer on the front removed; with
    no feasible evaluation, the least-violating one's, in DIR/pareto/least-violating-<eval>/.
    """
    from coland.plots.pareto import pareto_figure
    from coland.plots.style import save_figure
    from coland.tuning.choice_file import write_choice
    from coland.tuning.decision import DecisionError, front_table, load_run
    from coland.tuning.evaluation import F_FAIL
    from coland.tuning.history import NO_FEASIBLE

    if out is not None and not do_choose:
        raise Fail("--out: only with --choose")
    if workers is not None and workers < 1:
        raise Fail(f"--workers: expected an integer >= 1, got {workers}")
    if gate is not None and not do_choose:
        raise Fail("--gate: only with --choose")
    try:
        run = load_run(opt_dir)
        use_gate = ("problem" in run.state) if gate is None else gate
        decision = _decide(run, method, weights, use_gate) if do_choose else None
    except DecisionError as exc:
        raise Fail(str(exc)) from None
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
        save_figure(pareto_figure(run.history, run.front, chosen, title=title,
                                 fail_value=F_FAIL, hv=_hv_series(run.history)), png, dpi=150)
    except OSError as exc:
        raise Fail(f"{png}: cannot write: {exc}") from None
    click.echo(f"wrote {png}")
    if not no_runs:
        _pareto_runs(run, workers, _show(progress))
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
                        "--gate" if decision.gate is not None else "--no-gate",
                        *(["--out", str(out)] if out is not None else [])])
    try:
        write_choice(path, run, decision, command)
    except OSError as exc:
        raise Fail(f"--out {path}: cannot write: {exc}") from None
    r = decision.row
    click.echo(f"chosen: eval {decision.eval} (generation {int(r['generation'])}), J1 "
               f"{r['F_J1']:.6g}, J2 {r['F_J2']:.6g} deg2 s, method {method}"
               + (f", fallback {decision.fallback}" if decision.fallback else ""))
    click.echo(f"wrote {path}")



def _decide(run: Any, method: str, weights: tuple[float, float], gate: bool) -> Any:
    """tuning.decision.choose, with the no-regression gate (tuning.gate) when asked."""
    from coland.tuning.decision import choose
    from coland.tuning.gate import gate_scenarios, gated_check
    from coland.tuning.history import x_columns

    if not gate:
        return choose(run, method=method, weights=weights)
    check, ref = gated_check(gate_scenarios(), len(x_columns(run.history)))
    decision = choose(run, method=method, weights=weights, check=check)
    decision.gate = ref
    decision.chosen_gate = check.passed.get(decision.eval)
    return decision


def _hv_series(history: Any) -> Any:
    """The hypervolume per generation of an issue-13 history (None without the column)."""
    if "hv" not in history.columns:
        return None
    return history.groupby("generation")["hv"].last()


def _show(progress: bool | None) -> bool:
    """Whether to show a progress bar: as asked, else only on a terminal."""
    return sys.stderr.isatty() if progress is None else progress


def _pareto_runs(run: Any, workers: int | None, progress: bool) -> None:
    """Complete DIR/pareto (tuning.runs.write_pareto_runs) and say what was done."""
    import os

    from coland.tuning.decision import DecisionError
    from coland.tuning.runs import write_pareto_runs

    try:
        scenarios = run.scenarios()
    except DecisionError as exc:
        click.echo(f"note: no run folders written: {exc}")
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    report = write_pareto_runs(run.folder, run.history, scenarios, workers=n,
                               progress=progress)
    _echo_runs(report, "pareto run folders")

# --- end of coland pareto ---------------------------------------------------------------------
