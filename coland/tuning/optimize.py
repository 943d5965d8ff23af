"""NSGA-II over the fuzzy parameters, checkpointed every generation and resumable exactly.

>>> res = optimize(["scenario1"], Settings(pop_size=60, n_gen=1000, seed=0),
...                out="runs/opt")                                   # doctest: +SKIP
>>> res = resume("runs/opt", more_gens=100)                          # doctest: +SKIP

Settings: :mod:`.algorithm` (Table 3).

The run folder holds:

* ``optimize.json`` — settings, seed, scenarios (resolved), versions, progress, the backend of
  the last call; atomic;
* ``history.csv`` — one row per evaluation, appended after each generation (schema:
  :mod:`.history`);
* ``checkpoint.npz`` — the algorithm's state after the last complete generation, as data
  (population, counters, the random generator's state; never a pickle), replaced atomically
  (:mod:`.checkpoint`);
* ``pareto.csv`` — at the end of a call: :func:`.history.pareto_front` of the whole history
  (header only when nothing was feasible);
* ``pareto/<eval id>/<scenario>/`` — at the end of a call (``telemetry`` ``"pareto"``, the
  default, or ``"all"``): the run folder ``coland run`` writes, of every Pareto member on every
  scenario (``pareto/least-violating-<eval id>/`` when nothing is feasible);
* ``evals/<eval id>/<scenario>/`` — with ``telemetry="all"``: every evaluation's run folder,
  written after its generation, before the history row. Both are re-flown in local processes
  after the evaluations (:mod:`.runs`), so the history does not depend on the setting.
  ``optimize.json``'s ``telemetry`` keeps the setting for a resume (absent: ``"pareto"``).

Loop (pymoo 0.6.2; README, design notes): the algorithm is set up with the termination and seed
(what ``minimize()`` does; never via ``NSGA2(termination=...)``, which pymoo overwrites) and
stepped with ``algorithm.next()`` one generation at a time, so the checkpoint is taken between
generations, when its generation counter is consistent. The generation's evaluations are read
from the offspring pymoo just evaluated (``algorithm.off``: the problem puts F, G, the reason
and the wall time in pymoo's ``out``, :mod:`.problem`). The random generator lives in the
algorithm (``algorithm.random_state``, a numpy Generator; pymoo 0.6.2 never draws from
``np.random``'s global state) and its state is checkpointed with the population. A resume
rebuilds a fresh NSGA-II from ``optimize.json``'s settings, its problem from the scenarios
recorded there (every call flies them as recorded, so the first call flies what a resume does),
sets it up with the termination and seed, and restores the checkpoint's state into it
(:func:`.checkpoint.restore`). History rows are appended before the checkpoint is replaced; a
resume first drops rows of generations after the checkpoint (a run killed in between re-flies
them identically). Hence 5 + 5 resumed generations equal 10 straight, evaluation for
evaluation. A run stopped before its first generation (no checkpoint yet) resumes from
generation 0: the same as a fresh start with its seed.

After a resume, ``optimize.json``'s ``settings.n_gen`` is the new planned total (a straight run
with these settings makes the same history), ``generations_done`` the total done, and
``calls`` lists each call (first generation, target, backend, start time).

Backends (:mod:`.executors`, :func:`.executors.make_executor`): in-process (``workers=1``), a
spawn process pool (``workers=N``), or Dask (``dask="local"``: a LocalCluster of ``workers``
processes on 127.0.0.1, closed after the generations or on an interrupt;
``dask="tcp://host:port"``: an existing scheduler's workers, ``workers`` unused); or an
``executor`` passed in (its owner closes it). Results are identical on every backend; a worker
that dies is retried once, then its evaluation is infeasible "worker died (twice)".
"""

from __future__ import annotations

import dataclasses
import os
import platform
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pymoo
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.termination.max_gen import MaximumGenerationTermination

from coland import __version__
from coland.harness.scenario import Scenario, ScenarioError, scenario_from_dict
from coland.records.rundir import creatable_message, write_json
from coland.tuning import checkpoint, resume_state
from coland.tuning.algorithm import OptimizeError, Settings, make_algorithm
from coland.tuning.checkpoint import CHECKPOINT, LEGACY_CHECKPOINT
from coland.tuning.executors import Executor, make_executor
from coland.tuning.generations import run_generations
from coland.tuning.history import (
    HISTORY,
    PARETO,
    STATE,
    pareto_front,
    read_history,
    truncate_history,
    write_table,
)
from coland.tuning.problem import LandingProblem
from coland.tuning.problem_spec import PAPER, ProblemSpec, from_json, hand_tuned_x, initial_x
from coland.tuning.robust import measure_reference
from coland.tuning.runs import (
    DEFAULT_TELEMETRY,
    EVALS_DIR,
    Writer,
    WriteReport,
    check_telemetry,
    write_pareto_runs,
)

FORMAT = checkpoint.STATE_FORMAT
VERSION = 1
"""The ``format`` and ``version`` of ``optimize.json``."""


@dataclass(frozen=True)
class OptimizeResult:
    """What an optimisation call leaves: its folder, progress, the Pareto set and the run
    folders written (``pareto_runs``: None with ``telemetry="none"``; ``eval_runs``: None
    unless ``telemetry="all"``; :class:`.runs.WriteReport`)."""

    out: Path
    generations: int
    n_eval: int
    pareto: pd.DataFrame
    history: Path
    pareto_runs: Any = None
    eval_runs: Any = None


def optimize(scenarios: Sequence[Scenario], settings: Settings, out: str | Path, *,
             workers: int | None = None, dask: str | None = None,
             executor: Executor | None = None, progress: bool = True,
             telemetry: str = "pareto", problem: ProblemSpec | None = None,
             initial: Sequence[str] = ()) -> OptimizeResult:
    """Run NSGA-II for ``settings.n_gen`` generations into the new folder ``out``.

    Args:
        scenarios: Scenarios every evaluation flies (resolved objects).
        settings: NSGA-II settings and seed.
        out: Run folder; must not exist or be an empty folder.
        workers: Evaluation processes; all local cores when None. With ``dask="local"`` the
            number of LocalCluster workers; ignored with a scheduler address.
        dask: None (local processes), ``"local"`` (a LocalCluster on 127.0.0.1) or the
            address of an existing Dask scheduler (``tcp://host:8786``). Results are the same.
        executor: Evaluate on this executor instead (:mod:`.executors`; not with ``workers`` or
            ``dask``); it is started here and left open for its owner to close.
        progress: Show a progress bar on stderr.
        telemetry: Run folders to write (:data:`.runs.TELEMETRY_MODES`): ``"pareto"`` (the
            Pareto members' at the end), ``"all"`` (every evaluation's too, as it is made) or
            ``"none"``. Kept in ``optimize.json`` for :func:`resume`; no effect on the history.
        problem: What is optimised (:mod:`.problem_spec`, e.g. from
            :func:`.problem_spec.make_spec`); None: the paper's problem. Unless it is the
            paper's, the hand-tuned vector is flown first on its set (in this process) and its
            values recorded as ``problem.reference`` in ``optimize.json`` (the tracking bound,
            the robust landings, the hypervolume's normalisation).
        initial: Shipped vectors (``spec.SHIPPED`` names) that start the first population
            (:func:`.problem_spec.initial_x`; extras: the first scenario's values); recorded in
            ``optimize.json`` as ``initial`` (names and rows) for a resume and the provenance.

    Raises:
        OptimizeError: Invalid settings, workers, telemetry or folder; a Dask scheduler that
            cannot be reached (checked before the folder is made).
    """
    settings.check()
    try:
        check_telemetry(telemetry)
    except ValueError as exc:
        raise OptimizeError(str(exc)) from None
    if executor is None:
        _workers(workers)
    folder = Path(out)
    check_out(folder)
    records = [sc.to_dict() for sc in scenarios]
    sp = PAPER if problem is None else problem
    try:
        nominal = _scenarios(records, "scenarios")
        sp = sp.check()
        x0 = initial_x(sp, nominal[0], list(initial)) if initial else None
        algorithm = make_algorithm(settings, x0)  # both checked before any flight
        if not sp.is_paper and sp.reference is None:
            ref = measure_reference(nominal, sp, hand_tuned_x(sp, nominal[0]))
            sp = dataclasses.replace(sp, reference=ref)
        lp = LandingProblem(nominal, problem=sp)
    except ValueError as exc:
        raise OptimizeError(str(exc)) from None
    ex, owned = _executor(workers, dask, executor)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if owned:
            ex.close()
        raise OptimizeError(f"{folder}: cannot create the folder: "
                            f"{exc.strerror or exc}") from None
    except BaseException:
        if owned:
            ex.close()
        raise
    algorithm.setup(lp, termination=MaximumGenerationTermination(settings.n_gen),
                    seed=settings.seed)
    state = {"format": FORMAT, "version": VERSION, "settings": asdict(settings),
             "seed": settings.seed, "scenarios": records,
             **({} if sp.is_paper else {"problem": sp.to_json()}),
             **({} if x0 is None else {"initial": {"names": list(initial),
                                                   "x": x0.tolist()}}),
             "versions": _versions(), "created_utc": _now(),
             "target_generations": settings.n_gen, "generations_done": 0, "n_eval": 0,
             "finished": False, "telemetry": telemetry,
             "calls": [_call("optimize", 0, settings.n_gen)]}
    try:
        write_json(state, folder / STATE)
    except BaseException:
        if owned:
            ex.close()
        raise
    return _drive(algorithm, ex, owned, folder, state, settings.n_gen, progress)


def check_out(folder: Path) -> None:
    """Raise OptimizeError (one line naming the path) unless ``folder`` can become a new
    optimisation folder: absent (and creatable) or an empty folder. An optimisation folder is
    pointed to ``--resume``. Nothing is created."""
    if folder.is_dir():
        if not any(folder.iterdir()):
            return
        if (folder / STATE).is_file():
            raise OptimizeError(f"{folder}: is an optimisation folder already; continue it "
                                f"with `{resume_command(folder)}` or choose another --out")
        raise OptimizeError(f"{folder}: exists and is not an empty folder (choose another "
                            "--out)")
    if folder.exists() or folder.is_symlink():
        raise OptimizeError(f"{folder}: is a file, not a folder (choose another --out)")
    msg = creatable_message(folder)
    if msg is not None:
        raise OptimizeError(msg)


def resume_command(folder: str | Path, *, workers: int | None = None,
                   dask: str | None = None) -> str:
    """The shell command that continues the run in ``folder`` (to its planned total)."""
    import shlex

    words = ["coland", "optimize", "--resume", shlex.quote(str(folder))]
    if dask is not None:
        words += ["--dask", shlex.quote(dask)]
    if workers is not None:
        words += ["--workers", str(workers)]
    return " ".join(words)


def _scenarios(records: Sequence[Any], where: str) -> list[Scenario]:
    """The scenarios as ``optimize.json`` records them (what every call flies)."""
    try:
        return [scenario_from_dict(d, source=f"{where}[{i}]", resolved=True)
                for i, d in enumerate(records)]
    except ScenarioError as exc:
        raise OptimizeError(str(exc)) from None


def _now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _call(command: str, done: int, target: int) -> dict[str, Any]:
    """One entry of ``optimize.json``'s ``calls`` (the backend is filled in by the loop)."""
    return {"command": command, "from_generation": done, "target_generations": target,
            "started_utc": _now()}


def resume(out: str | Path, *, more_gens: int | None = None, workers: int | None = None,
           dask: str | None = None, executor: Executor | None = None,
           progress: bool = True) -> OptimizeResult:
    """Continue the run in ``out`` from its checkpoint.

    Args:
        out: Run folder written by :func:`optimize`.
        more_gens: Generations to add to the completed ones; None continues to the planned
            total (what is left of an interrupted run; nothing for a finished one).
        workers: Evaluation processes; all local cores when None (see :func:`optimize`).
        dask: Dask backend, as for :func:`optimize` (the run's original backend is not
            reused: each call chooses its own; results do not depend on it).
        executor: Evaluate on this executor instead, as for :func:`optimize`.
        progress: Show a progress bar on stderr.

    The run's ``telemetry`` setting is kept (``"pareto"`` for a folder whose ``optimize.json``
    predates it).

    Raises:
        OptimizeError: No usable checkpoint or state file, invalid ``more_gens``/workers, an
            unreachable Dask scheduler.
    """
    folder = Path(out)
    if executor is None:
        _workers(workers)
    if more_gens is not None and (isinstance(more_gens, bool) or not isinstance(more_gens, int)
                                  or more_gens < 1):
        raise OptimizeError(f"gens: expected an integer >= 1, got {more_gens!r}")
    state, algorithm, done = load_algorithm(folder)
    planned = state.get("target_generations", state["settings"]["n_gen"])
    target = planned if more_gens is None else done + more_gens
    target = max(target, done)
    algorithm.termination = MaximumGenerationTermination(target)
    st = folder / STATE
    ex, owned = _executor(workers, dask, executor)
    try:
        truncate_history(folder / HISTORY, done, state["n_eval"])
        # the new plan is recorded before the first generation: an interrupted resume
        # continues to it with a plain `--resume DIR`
        state["target_generations"] = target
        state["settings"] = {**state["settings"], "n_gen": target}
        state.setdefault("calls", []).append(_call("resume", done, target))
        state["finished"] = done >= target
        write_json(state, st)
    except BaseException:
        if owned:
            ex.close()
        raise
    return _drive(algorithm, ex, owned, folder, state, target, progress)


def load_algorithm(folder: str | Path) -> tuple[dict[str, Any], NSGA2, int]:
    """The run in ``folder`` rebuilt from data: its state (``optimize.json``, progress from the
    checkpoint), a fresh NSGA-II of its settings on the problem of its recorded scenarios, set
    up with its seed and the checkpoint's state restored (:mod:`.checkpoint`), and the
    generations done. Nothing is unpickled; the problem evaluates in this process until it is
    given an executor. The termination is the planned total's (a resume replaces it).

    Raises:
        OptimizeError: No usable folder, state file or checkpoint (one line naming the file).
    """
    folder = Path(folder)
    try:
        state, ck, done = resume_state.load(folder)
    except checkpoint.CheckpointError as exc:
        raise OptimizeError(str(exc)) from None
    st = folder / STATE
    _state_telemetry(state, folder)
    try:
        settings = Settings(**state["settings"]).check()
    except (TypeError, OptimizeError) as exc:
        raise OptimizeError(f"{st}: settings: {exc}") from None
    try:
        sp = from_json(state.get("problem"), f"{st}: problem")
        problem = LandingProblem(_scenarios(state["scenarios"], f"{st}: scenarios"),
                                 problem=sp)
    except ValueError as exc:
        raise OptimizeError(str(exc)) from None
    try:
        algorithm = make_algorithm(settings, _initial(state, problem.n_var, st))
    except OptimizeError as exc:
        raise OptimizeError(f"{st}: {exc}") from None
    planned = max(state.get("target_generations", settings.n_gen), done, 1)
    algorithm.setup(problem, termination=MaximumGenerationTermination(planned),
                    seed=settings.seed)
    if ck is not None:
        try:
            checkpoint.restore(algorithm, ck)
        except checkpoint.CheckpointError as exc:
            raise OptimizeError(f"{folder / CHECKPOINT}: {exc}") from None
    return state, algorithm, done


def _initial(state: dict[str, Any], n_var: int, where: Path) -> np.ndarray | None:
    """The first population's given rows recorded in ``state`` (None: a random start)."""
    rec = state.get("initial")
    if rec is None:
        return None
    try:
        x = np.array(rec["x"], dtype=float)
        ok = x.ndim == 2 and x.shape[1] == n_var and np.all(np.isfinite(x))
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        raise OptimizeError(f"{where}: initial: expected rows of {n_var} finite numbers")
    return x


def _executor(workers: int | None, dask: str | None,
              executor: Executor | None) -> tuple[Executor, bool]:
    """The call's executor, started (so that a bad Dask address fails before any work), and
    whether this call owns (closes) it."""
    if executor is not None:
        if workers is not None or dask is not None:
            raise OptimizeError("executor: cannot be given with workers or dask")
        ex, owned = executor, False
    else:
        try:
            ex, owned = make_executor(_workers(workers), dask), True
        except ValueError as exc:
            raise OptimizeError(str(exc)) from None
    try:
        ex.start()
    except Exception as exc:  # noqa: BLE001 - whatever distributed raises: one line
        if owned:
            ex.close()
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise OptimizeError(f"{ex.name}: cannot start or connect: {msg}") from None
    return ex, owned


def _state_telemetry(state: dict[str, Any], folder: Path) -> str:
    """The run's telemetry setting (default ``"pareto"``: state files from before it)."""
    state.setdefault("telemetry", DEFAULT_TELEMETRY)
    try:
        return check_telemetry(state["telemetry"])
    except ValueError as exc:
        raise OptimizeError(f"{folder / STATE}: {exc}") from None


def _workers(workers: int | None) -> int:
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise OptimizeError(f"workers: expected an integer >= 1, got {workers!r}")
    return n


def _versions() -> dict[str, str]:
    import jsbsim

    return {"coland": __version__, "pymoo": pymoo.__version__, "jsbsim": jsbsim.__version__,
            "numpy": np.__version__, "pandas": pd.__version__,
            "python": platform.python_version()}


def _drive(algorithm: NSGA2, executor: Executor, owned: bool, folder: Path,
           state: dict[str, Any], target: int, progress: bool) -> OptimizeResult:
    """Step ``algorithm`` to ``target`` generations on ``executor`` (closed after them when
    ``owned``), recording each one; then the Pareto set and (telemetry ``pareto``/``all``) its
    run folders."""
    mode = _state_telemetry(state, folder)
    eval_runs = (WriteReport(root=folder / EVALS_DIR, noun="evaluation(s) this call")
                 if mode == "all" else None)
    problem: LandingProblem = algorithm.problem
    with Writer(problem.scenarios, executor.local_workers) as writer:
        problem.executor = executor
        try:
            done = run_generations(algorithm, executor, folder, state, target, progress,
                                   writer, eval_runs)
        finally:
            if owned:
                executor.close()
        history = read_history(folder / HISTORY)
        front = pareto_front(history)
        write_table(front, folder / PARETO)
        state["finished"] = done >= target
        state["pareto_size"] = len(front)
        write_json(state, folder / STATE)
        pareto_runs = None
        if mode != "none":
            pareto_runs = write_pareto_runs(folder, history, problem.scenarios,
                                            progress=progress, writer=writer)
    return OptimizeResult(out=folder, generations=done, n_eval=state["n_eval"], pareto=front,
                          history=folder / HISTORY, pareto_runs=pareto_runs,
                          eval_runs=eval_runs)


__all__ = ["CHECKPOINT", "HISTORY", "LEGACY_CHECKPOINT", "PARETO", "STATE", "OptimizeError",
           "OptimizeResult", "Settings", "check_out", "load_algorithm", "make_algorithm",
           "optimize", "resume", "resume_command"]
