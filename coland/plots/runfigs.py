"""A run's figure files (``figures/`` of a run folder): which figures, and in which process.

:func:`write_run_figures` draws ``states.png``, ``actuators.png`` and ``trajectory.png`` from
the telemetry table. On a machine with two or more cores it draws ``states.png`` (the largest)
in a forked child process while this process draws the other two, so the figures cost about
half their CPU time in wall time. The child inherits the table and the imported modules
(nothing is pickled or imported again) and leaves by ``os._exit``; an exception in it comes
back through a pipe and is raised here, as if the figure had been drawn here. Where ``fork``
is not the platform's (Windows, macOS), inside a worker process (a process pool or a Dask
worker already uses the cores) or while other Python threads run, every figure is drawn here,
one after the other.

With the run's scenario (``scenario=``), a run whose coordination mode is ``consensus`` or
``leader_follower`` also gets ``consensus.png`` (:mod:`coland.plots.consensus`: each follower's
actual altitude minus its target against time), drawn here after the other three and returned
last (:func:`figure_names`). The three figures are drawn exactly as without it.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from coland.harness.scenario import Obstacle, Scenario
from coland.plots.flight import actuators_figure, states_figure, trajectory_figure
from coland.plots.style import save_figure

FIGURES = ("states.png", "actuators.png", "trajectory.png")
"""The files of every run's ``figures/`` folder, in this order."""
CONSENSUS_FIGURE = "consensus.png"
"""The consensus error figure of a coordinated run (module doc)."""


def figure_names(scenario: Scenario | None = None) -> tuple[str, ...]:
    """The figure files :func:`write_run_figures` writes for a run of ``scenario``."""
    from coland.plots.consensus import targets

    if scenario is not None and targets(scenario) is not None:
        return (*FIGURES, CONSENSUS_FIGURE)
    return FIGURES


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def parallel_default() -> bool:
    """Whether :func:`write_run_figures` forks by default here: Linux, two or more cores, not
    inside a worker process of a pool (whose parent already keeps the cores busy), and no
    other Python thread running (a fork copies only the calling thread: a lock another thread
    holds would stay held in the child)."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork") and _cores() >= 2
            and multiprocessing.parent_process() is None and threading.active_count() == 1)


def write_run_figures(df: pd.DataFrame, obstacle: Obstacle | None, title: str, folder: Path,
                      dpi: int = 150, parallel: bool | None = None,
                      scenario: Scenario | None = None) -> list[Path]:
    """Draw the run's figures into ``folder`` (PNG); return their paths in
    :func:`figure_names` order. Existing files are replaced.

    Args:
        df: The run's telemetry table.
        obstacle: The scenario's obstacle (trajectory figure), if any.
        title: Figure title (one line: the scenario's description or name).
        folder: Existing folder to write into.
        dpi: Resolution of the PNG files.
        parallel: Draw ``states.png`` in a forked process (default: :func:`parallel_default`).
        scenario: The run's scenario: with a coordination mode that has one, ``consensus.png``
            too (module doc).

    Raises:
        OSError: A file cannot be written (from whichever process drew it).
    """
    draw: dict[str, Callable[[], object]] = {
        "states.png": lambda: states_figure(df, title=title),
        "actuators.png": lambda: actuators_figure(df, title=title),
        "trajectory.png": lambda: trajectory_figure(df, obstacle, title=title),
    }
    names = figure_names(scenario)
    paths = [folder / name for name in names]

    def save(name: str) -> None:
        save_figure(draw[name](), folder / name, dpi=dpi)

    if CONSENSUS_FIGURE in names:
        from coland.plots.consensus import draw_consensus

        sc = scenario
        assert sc is not None  # figure_names gives the figure only with a scenario
        draw[CONSENSUS_FIGURE] = lambda: draw_consensus(df, sc, title=title)
    if not (parallel_default() if parallel is None else parallel):
        for name in names:  # one open figure at a time
            save(name)
        return paths
    join = _fork(lambda: save("states.png"))
    try:
        for name in names[1:]:
            save(name)
    finally:
        join()
    return paths


def _fork(job: Callable[[], None]) -> Callable[[], None]:
    """Run ``job`` in a forked child; return a function that waits for it and raises the
    child's exception (the exception itself if it pickles, else a RuntimeError naming it)."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 0
        try:
            os.close(r)
            job()
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
            code = 1
            try:
                blob = pickle.dumps(exc)
            except Exception:  # noqa: BLE001
                blob = pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))
            try:
                os.write(w, blob)
            except OSError:
                pass
        finally:
            os._exit(code)
    os.close(w)

    def join() -> None:
        with os.fdopen(r, "rb") as f:
            blob = f.read()
        _, status = os.waitpid(pid, 0)
        if blob:
            raise pickle.loads(blob)  # noqa: S301 - our own child's exception
        if os.WIFSIGNALED(status) or os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"the process drawing a figure ended with status {status}")

    return join
