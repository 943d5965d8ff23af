"""Executors whose worker processes die on purpose (the ``dying_executor`` fixture).

:class:`DieOnFirstAttempts` wraps an evaluation task: for the rows it is told about it exits
its worker process (``os._exit(1)``, as a crash in native code or the OOM killer would end it)
on their first N attempts, then evaluates normally. Attempts are counted in files of a folder
(the process that counted dies, so the count cannot live in it). It refuses to kill the process
that made it (the test process). :class:`DyingPool` and :class:`DyingDask` are the library's
executors with their task wrapped so; rows are planned by their running number over the
executor's ``map`` calls (history's ``eval`` for an optimisation that starts on it).

This module is imported by the workers (spawn) to unpickle the task: it is a plain module of
the test folder, on ``sys.path`` like ``conftest``.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coland.tuning.executors import DaskExecutor, PoolExecutor


def _tag(key: bytes) -> str:
    return hashlib.sha1(key).hexdigest()


class DieOnFirstAttempts:
    """The task ``fn``, except that row ``x`` exits its worker on its first ``plan[x]``
    attempts (``plan`` keyed by ``x.tobytes()``)."""

    def __init__(self, fn, plan: dict[bytes, int], folder: Path, parent_pid: int) -> None:
        self.fn = fn
        self.plan = plan
        self.folder = Path(folder)
        self.parent_pid = parent_pid

    def __call__(self, x: np.ndarray):
        key = np.asarray(x, dtype=float).tobytes()
        times = self.plan.get(key, 0)
        if times:
            tag = _tag(key)
            attempt = sum(1 for _ in self.folder.glob(f"{tag}-*"))
            (self.folder / f"{tag}-{attempt}").touch(exist_ok=False)
            if attempt < times:
                if os.getpid() == self.parent_pid:
                    raise RuntimeError("DieOnFirstAttempts: refusing to kill the test process")
                os._exit(1)
        return self.fn(x)


class _Dying:
    """Mixin: ``map`` wraps the task in :class:`DieOnFirstAttempts` for the planned rows."""

    def plan_deaths(self, plan: dict[int, int], folder: Path) -> None:
        """Row ``i`` (running number over ``map`` calls) dies on its first ``plan[i]``
        attempts; attempts counted in ``folder``."""
        self._plan = dict(plan)
        self._folder = Path(folder)
        self._folder.mkdir(parents=True, exist_ok=True)
        self._seen = 0
        self._tags: dict[int, str] = {}

    @property
    def attempts(self) -> int:
        """Attempts made at the planned rows so far (the files counted)."""
        return sum(1 for _ in self._folder.iterdir())

    def attempts_at(self, i: int) -> int:
        """Attempts that started at planned row ``i``. A row lost with a neighbour's dying
        worker before a worker took it up made none."""
        return sum(1 for _ in self._folder.glob(f"{self._tags[i]}-*"))

    def map(self, fn, rows: Sequence[np.ndarray]):
        rows = [np.asarray(r, dtype=float) for r in rows]
        first, self._seen = self._seen, self._seen + len(rows)
        plan = {rows[i - first].tobytes(): n for i, n in self._plan.items()
                if 0 <= i - first < len(rows)}
        self._tags.update({i: _tag(rows[i - first].tobytes()) for i in self._plan
                           if 0 <= i - first < len(rows)})
        return super().map(DieOnFirstAttempts(fn, plan, self._folder, os.getpid()), rows)


class DyingPool(_Dying, PoolExecutor):
    """:class:`PoolExecutor` whose planned rows kill their worker."""


class DyingDask(_Dying, DaskExecutor):
    """:class:`DaskExecutor` whose planned rows kill their worker."""


class SlowOrInterrupt:
    """A task that sleeps ``slow_s`` on row ``slow`` and raises KeyboardInterrupt on row
    ``interrupt`` (as Ctrl-C reaching the parent while evaluations run); others ``fn``."""

    def __init__(self, fn, slow: bytes, interrupt: bytes, slow_s: float = 120.0) -> None:
        self.fn, self.slow, self.interrupt, self.slow_s = fn, slow, interrupt, slow_s

    def __call__(self, x: np.ndarray):
        import time

        key = np.asarray(x, dtype=float).tobytes()
        if key == self.slow:
            time.sleep(self.slow_s)
        if key == self.interrupt:
            time.sleep(1.0)  # the slow one has started
            raise KeyboardInterrupt
        return self.fn(x)
