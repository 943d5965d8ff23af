"""What a resume reads from an optimisation folder: ``optimize.json`` and ``checkpoint.npz``
(:mod:`coland.tuning.checkpoint`), checked against each other; a folder with only the old
pickled ``checkpoint.pkl`` is refused in one line (never unpickled: :mod:`coland.tuning.legacy`
converts it on its owner's request)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from coland.records.files import read_json_file
from coland.tuning.checkpoint import (
    CHECKPOINT,
    LEGACY_CHECKPOINT,
    STATE_FORMAT,
    Checkpoint,
    CheckpointError,
    breeding,
    is_int,
    read_checkpoint,
)
from coland.tuning.history import HISTORY, STATE, count_rows


def legacy_message(folder: Path) -> str:
    """The one line refusing a pickled checkpoint, with the way out."""
    pkl = folder / LEGACY_CHECKPOINT
    return (f"{pkl}: pickled checkpoints are no longer read (loading one runs whatever code "
            f"it holds); if you wrote this folder yourself, convert it once with `python -m "
            f"coland.tuning.legacy convert {_quote(folder)}` (that does unpickle it), then "
            "resume; otherwise start a new run with the same settings (it reproduces the same "
            "history)")


def _quote(p: Path) -> str:
    import shlex

    return shlex.quote(str(p))


def read_state(folder: Path) -> dict[str, Any]:
    """``optimize.json`` of ``folder``, checked: a JSON object of format ``coland-optimize``
    with settings, scenarios and integer progress.

    Raises:
        CheckpointError: Missing, unreadable, not an object, wrong format, bad fields.
    """
    st = folder / STATE
    if not st.is_file():
        raise CheckpointError(f"{folder}: no {STATE} (not a coland optimisation folder)")
    state = read_json_file(st, "optimisation state", "optimize.json", CheckpointError)
    if not isinstance(state, dict):
        raise CheckpointError(f"{st}: expected a JSON object")
    if state.get("format", STATE_FORMAT) != STATE_FORMAT:
        raise CheckpointError(f"{st}: format: expected {STATE_FORMAT!r}, got "
                              f"{state.get('format')!r}")
    if not isinstance(state.get("settings"), dict):
        raise CheckpointError(f"{st}: settings: expected an object")
    if not isinstance(state.get("scenarios"), list) or not state["scenarios"]:
        raise CheckpointError(f"{st}: scenarios: expected a non-empty list")
    for key in ("generations_done", "target_generations"):
        if key in state and not is_int(state[key], 0):
            raise CheckpointError(f"{st}: {key}: expected an integer >= 0, got "
                                  f"{state[key]!r}")
    return state


def load(folder: Path) -> tuple[dict[str, Any], Checkpoint | None, int]:
    """The state (``optimize.json``, its progress set from the checkpoint), the checkpoint
    (None: the run stopped before its first generation) and the generations done of the run
    in ``folder``. Never unpickles anything.

    Raises:
        CheckpointError: No folder, no or unreadable state file or checkpoint, a pickled
            checkpoint only, a checkpoint of other settings.
    """
    if not folder.is_dir():
        raise CheckpointError(f"{folder}: no such optimisation folder")
    state = read_state(folder)
    ck_path = folder / CHECKPOINT
    ck: Checkpoint | None = None
    if ck_path.is_file():
        ck = read_checkpoint(ck_path)
        recorded, current = (breeding(s) for s in (ck.meta.get("settings"),
                                                    state["settings"]))
        if recorded is not None and recorded != current:
            raise CheckpointError(f"{ck_path}: bred with other settings than {folder / STATE}'s "
                                  f"({recorded} vs {current})")
        done = ck.generations_done
    elif (folder / LEGACY_CHECKPOINT).exists():
        raise CheckpointError(legacy_message(folder))
    elif state.get("generations_done", 0) == 0:
        done = 0  # stopped before its first generation: it starts again from its seed
    else:
        raise CheckpointError(f"{folder}: no {CHECKPOINT} ({STATE} records "
                              f"{state['generations_done']} generation(s) done)")
    state["generations_done"] = done
    # evaluations up to the checkpoint: the history rows that will be kept
    n_eval = ck.meta["n_eval"] if ck is not None else 0
    hist = folder / HISTORY
    try:
        have = count_rows(hist, done)
    except OSError as exc:
        raise CheckpointError(f"{hist}: cannot be read: {exc.strerror or exc}") from None
    if have < n_eval:
        raise CheckpointError(f"{hist}: {have} evaluation(s) up to generation {done}, the "
                              f"checkpoint counts {n_eval} (the history was cut or edited)")
    state["n_eval"] = n_eval
    return state, ck, done
