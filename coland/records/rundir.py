"""Run folders that are either complete or visibly incomplete, and atomic JSON files.

A run writes into ``<name>.partial`` and renames it to ``<name>`` only when everything has been
written, so a folder without the suffix is always a finished run: a crash, an exception or
Ctrl-C never leaves a half-written folder that looks complete.
"""

from __future__ import annotations

import json
import os
import shutil
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType

from coland.records.files import write_text_atomic

PARTIAL_SUFFIX = ".partial"


def partial_path(final: Path) -> Path:
    """Return the in-progress sibling of a run folder, ``final`` with ``.partial`` appended."""
    return final.with_name(final.name + PARTIAL_SUFFIX)


class RunDir:
    """Context manager that builds a run folder under a temporary name.

    On enter it creates ``<final>.partial`` (and missing parents); files are written into
    :attr:`path`. On a clean exit the folder is renamed to ``final``; on any exception,
    including ``KeyboardInterrupt``, the partial folder is removed and the exception propagates.

    Args:
        final: The folder the finished run should occupy; it must not exist yet.

    Example:
        >>> with RunDir(root / "20261213T144210Z-approach") as run:  # doctest: +SKIP
        ...     write_json(result, run.path / "metrics.json")
    """

    def __init__(self, final: Path) -> None:
        self.final = Path(final)
        self.partial = partial_path(self.final)
        self._state = "new"  # new -> open -> done | failed

    @property
    def path(self) -> Path:
        """Folder to write into: the partial folder while open, ``final`` after success.

        Raises:
            RuntimeError: Before the context is entered or after it failed.
        """
        if self._state == "open":
            return self.partial
        if self._state == "done":
            return self.final
        raise RuntimeError(f"run folder {self.final} is not available (state: {self._state})")

    def __enter__(self) -> RunDir:
        """Create the partial folder; refuse if the run or a stale partial already exists."""
        if self._state != "new":
            raise RuntimeError(f"RunDir({self.final}) can be entered only once")
        if self.final.exists():
            raise FileExistsError(
                f"run folder {self.final} already exists; pick a new name rather than overwrite"
            )
        self.final.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.partial.mkdir()
        except FileExistsError:
            raise FileExistsError(
                f"{self.partial} already exists: another run is writing it or an earlier run "
                "was killed; remove it to reuse this name"
            ) from None
        self._state = "open"
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> bool:
        """Rename partial → final on success; otherwise delete the partial folder."""
        if exc_type is not None:
            self._state = "failed"
            # Never mask the original exception; a leftover is still marked ".partial".
            shutil.rmtree(self.partial, ignore_errors=True)
            return False
        if self.final.exists():  # rename() would silently replace an empty folder
            self._state = "failed"
            raise FileExistsError(
                f"run folder {self.final} appeared while the run was writing; "
                f"its output is left in {self.partial}"
            )
        os.rename(self.partial, self.final)
        self._state = "done"
        return False


def default_run_dir(root: Path, scenario_name: str, now: datetime | None = None) -> Path:
    """Return a fresh run-folder path ``root/<UTC timestamp>-<scenario_name>``.

    The timestamp looks like ``20261213T144210Z``. If that folder (or its ``.partial``) exists,
    ``-2``, ``-3``, … is appended until the name is free. Nothing is created.

    Args:
        root: Folder holding the runs.
        scenario_name: Scenario name; a single path component.
        now: Timezone-aware time of the run; defaults to the current time.

    Returns:
        A path under ``root`` that neither exists nor has a partial sibling.

    Raises:
        ValueError: If ``scenario_name`` is not a plain folder name or ``now`` is naive.
    """
    if (
        not scenario_name
        or scenario_name in (".", "..")
        or any(sep in scenario_name for sep in ("/", "\\", os.sep))
    ):
        raise ValueError(f"scenario_name must be a plain folder name, got {scenario_name!r}")
    if now is None:
        now = datetime.now(UTC)
    elif now.tzinfo is None or now.utcoffset() is None:
        raise ValueError(f"now must be timezone-aware, got naive {now.isoformat()}")
    base = f"{now.astimezone(UTC):%Y%m%dT%H%M%SZ}-{scenario_name}"
    candidate = Path(root) / base
    n = 1
    while candidate.exists() or partial_path(candidate).exists():
        n += 1
        candidate = Path(root) / f"{base}-{n}"
    return candidate


def write_json(obj: object, path: Path) -> None:
    """Write ``obj`` as JSON atomically: readers see the old file or the whole new one.

    Keys keep insertion order, ``indent=2``, a trailing newline; ``NaN``/``inf`` are refused
    (``allow_nan=False``) so every file is standard JSON. The text goes to a temporary file in
    the same folder, which then replaces ``path`` with :func:`os.replace`.

    Args:
        obj: JSON-serialisable object (plain Python types).
        path: Destination file; its folder must exist.

    Raises:
        TypeError: If ``obj`` holds a type JSON cannot represent.
        ValueError: If ``obj`` holds a NaN or infinite float.
    """
    path = Path(path)
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"  # fails before any file exists
    write_text_atomic(path, text)
