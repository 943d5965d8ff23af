"""The resumable state of an optimisation folder: ``checkpoint.pkl`` and ``optimize.json``.

``checkpoint.pkl`` (:data:`CHECKPOINT`) is the pickled pymoo algorithm after the last complete
generation — its random generator, population and problem (:class:`.problem.LandingProblem`
pickles its scenarios, no executor) — in a ``{"format", "version", "generations_done",
"algorithm"}`` envelope, replaced atomically after every generation (:func:`write_checkpoint`).

:func:`load` reads both files for a resume and checks the envelope. The history rows the
resume keeps are those of generations up to the checkpoint; ``state["n_eval"]`` is their count
(rows written after it, before a kill, are re-flown identically: :func:`.history.
truncate_history`).

Migration: a checkpoint written before the package layout of ``coland.tuning`` (its problem
pickled as ``coland.harness.tuning.problem.LandingProblem``) loads as the current class
(:data:`MOVED_MODULES`); the problem drops the backend attributes older pickles carry
(:meth:`.problem.LandingProblem.__setstate__`).
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

from coland.records.files import write_bytes_atomic
from coland.tuning.history import HISTORY, STATE, read_history

CHECKPOINT = "checkpoint.pkl"
FORMAT = "coland-optimize"
VERSION = 1

MOVED_MODULES = {"coland.harness.tuning.problem": "coland.tuning.problem"}
"""Modules named in older checkpoints → where their classes live now."""


class CheckpointError(ValueError):
    """An unusable run folder for a resume; the message names the file."""


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(MOVED_MODULES.get(module, module), name)


def write_checkpoint(algorithm: Any, path: str | Path) -> None:
    """Pickle ``algorithm`` (after a complete generation) to ``path``, atomically."""
    blob = pickle.dumps({"format": FORMAT, "version": VERSION,
                         "generations_done": algorithm.n_iter - 1, "algorithm": algorithm},
                        protocol=pickle.HIGHEST_PROTOCOL)
    write_bytes_atomic(Path(path), blob)


def load(folder: Path) -> tuple[dict[str, Any], Any, int]:
    """The state (``optimize.json``, its progress set from the checkpoint), the algorithm and
    the generations done of the run in ``folder``.

    Raises:
        CheckpointError: No folder, no or unreadable checkpoint or state file, wrong format or
            version.
    """
    if not folder.is_dir():
        raise CheckpointError(f"{folder}: no such optimisation folder")
    ck, st = folder / CHECKPOINT, folder / STATE
    for p in (ck, st):
        if not p.is_file():
            raise CheckpointError(f"{folder}: no {p.name} (not a coland optimisation folder, "
                                  "or it stopped before its first generation)")
    try:
        state = json.loads(st.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{st}: cannot be read as JSON: {exc}") from None
    try:
        with open(ck, "rb") as fh:
            blob = _Unpickler(fh).load()  # noqa: S301 - our own checkpoint
    except Exception as exc:  # noqa: BLE001 - any unreadable pickle
        raise CheckpointError(f"{ck}: cannot be loaded: {type(exc).__name__}: {exc}") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{ck}: not a coland optimisation checkpoint")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"{ck}: version: expected {VERSION}, got "
                              f"{blob.get('version')!r}")
    done = int(blob["generations_done"])
    state["generations_done"] = done
    # evaluations up to the checkpoint: the history rows that will be kept
    hist = folder / HISTORY
    state["n_eval"] = int((read_history(hist)["generation"] <= done).sum()) \
        if hist.exists() else 0
    return state, blob["algorithm"], done


__all__ = ["CHECKPOINT", "FORMAT", "MOVED_MODULES", "VERSION", "CheckpointError", "load",
           "write_checkpoint"]
