"""Converting an old, trusted, pickled checkpoint (``checkpoint.pkl``) into the data file
``checkpoint.npz``: ``python -m coland.tuning.legacy convert DIR``.

This **unpickles** the file, which runs whatever code it names: only for a folder you wrote
yourself. A resume never calls it (:mod:`coland.tuning.resume_state` refuses the pickle).
Classes of the ``coland.harness.tuning`` layout load as the current ones
(:data:`coland.tuning.checkpoint.MOVED_MODULES`).
"""

from __future__ import annotations

import pickle
import sys
from pathlib import Path
from typing import Any

from coland.tuning.checkpoint import (
    CHECKPOINT,
    LEGACY_CHECKPOINT,
    MOVED_MODULES,
    STATE_FORMAT,
    CheckpointError,
    write_checkpoint,
)
from coland.tuning.resume_state import _quote, read_state


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(MOVED_MODULES.get(module, module), name)


def convert_pickle(folder: str | Path) -> int:
    """Convert ``folder``'s ``checkpoint.pkl`` into ``checkpoint.npz`` and delete the pickle.
    Returns the generations done.

    This **unpickles** the file, which runs whatever code it names: only for a folder you
    wrote yourself. A resume never calls it.

    Raises:
        CheckpointError: No pickle, an unreadable one, not a coland checkpoint.
    """
    d = Path(folder)
    pkl = d / LEGACY_CHECKPOINT
    if not pkl.is_file():
        raise CheckpointError(f"{pkl}: no such file")
    state = read_state(d)
    try:
        with open(pkl, "rb") as fh:
            blob = _Unpickler(fh).load()  # noqa: S301 - the owner asked for it, knowingly
    except Exception as exc:  # noqa: BLE001 - any unreadable pickle
        raise CheckpointError(f"{pkl}: cannot be loaded: {type(exc).__name__}: {exc}") from None
    if not isinstance(blob, dict) or blob.get("format") != STATE_FORMAT \
            or "algorithm" not in blob:
        raise CheckpointError(f"{pkl}: not a coland optimisation checkpoint")
    algorithm = blob["algorithm"]
    try:
        write_checkpoint(algorithm, d / CHECKPOINT, settings=state["settings"])
    except (RuntimeError, AttributeError) as exc:
        raise CheckpointError(f"{pkl}: cannot be converted: {exc}") from None
    pkl.unlink()
    return int(algorithm.n_iter - 1)


def main(argv: list[str] | None = None) -> int:
    """``python -m coland.tuning.legacy convert DIR``: :func:`convert_pickle`."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] != "convert":
        print("usage: python -m coland.tuning.legacy convert DIR\n"
              "  Convert DIR/checkpoint.pkl (an optimisation folder you wrote yourself: this "
              "unpickles it,\n  which runs the code it names) into DIR/checkpoint.npz for "
              "`coland optimize --resume DIR`.", file=sys.stderr)
        return 2
    try:
        done = convert_pickle(args[1])
    except CheckpointError as exc:
        print(f"coland: error: {exc}", file=sys.stderr)
        return 2
    folder = Path(args[1])
    print(f"{folder / CHECKPOINT}: written ({done} generation(s) done); {LEGACY_CHECKPOINT} "
          f"removed; continue with `coland optimize --resume {_quote(folder)}`")
    return 0


if __name__ == "__main__":
    sys.exit(main())
