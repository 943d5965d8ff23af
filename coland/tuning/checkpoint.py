"""The resumable state of an optimisation folder, kept as data: ``checkpoint.npz``.

A folder received from elsewhere must not run code when it is resumed, so nothing here is
pickled. ``checkpoint.npz`` (:data:`CHECKPOINT`) holds what pymoo 0.6.2's NSGA-II needs for its
next generation, and nothing else, after the last complete generation; it is one file, replaced
atomically after every generation (:func:`write_checkpoint`), so it is always whole and
self-consistent. It is a plain ``numpy.savez`` archive: ``np.load(path, allow_pickle=False)``
reads it, and a member that would need pickle is refused on load.

What the next generation depends on (read from pymoo 0.6.2's ``Algorithm``,
``GeneticAlgorithm``, ``NSGA2``, ``Mating``, ``TournamentSelection``/``binary_tournament``,
``SBX``, ``PM``, ``RankAndCrowding``, ``Survival``, ``DefaultDuplicateElimination``,
``Evaluator``, ``Individual`` and ``Population``):

* the population ``algorithm.pop``, in order: per individual ``X``, ``F``, ``G``, ``H``, the
  cached constraint violation ``CV`` (feasibility is ``CV <= 0``, derived), the set of
  evaluated keys, and its ``data`` dictionary — ``rank`` and ``crowding`` (set by the survival on
  the feasible individuals it ranked; the binary tournament compares by them, so they are kept
  where present and absent where absent), ``n_gen``/``n_iter`` and the problem's extra outputs
  (``raw``, ``reason``, ``wall_s``: :data:`.problem.OUT_KEYS`), each with its Python/numpy type;
* the counters: ``algorithm.n_iter`` (pymoo's "generation to come", = generations done + 1),
  ``algorithm.evaluator.n_eval`` and whether the algorithm is initialised;
* the random generator: pymoo 0.6.2 does **not** draw from numpy's global (legacy)
  ``np.random`` state; ``Algorithm.setup`` makes ``algorithm.random_state =
  np.random.default_rng(seed)`` and every operator (sampling, selection, crossover, mutation,
  the survival's random tie-break) is handed that Generator. Its whole state is its bit
  generator's ``state`` dictionary (PCG64: two 128-bit integers and the cached 32-bit half),
  stored exactly in the JSON.

Nothing else carries over: the operators hold only their settings (rebuilt from
``optimize.json``'s, :func:`.algorithm.make_algorithm`), the duplicate elimination and the
mating cache nothing between generations, ``algorithm.opt`` is recomputed from the population,
``algorithm.off`` is replaced by the next generation, and the termination is set by each call.
The archive's member ``meta`` is that JSON (a 0-d string array): format, version, generations
done, counters, the generator's state, the settings the population was bred with and the types
of the individuals' data; the other members are the arrays (``pop_X`` …, ``data_<key>`` with a
``has_<key>`` mask).

:func:`load` reads ``optimize.json`` and the checkpoint for a resume and checks both; the
algorithm is rebuilt from the settings and the state put into it (:func:`restore`). A folder
that stopped before its first generation has no checkpoint: it resumes from generation 0, which
is a fresh start with its seed. The history rows the resume keeps are those of generations up to
the checkpoint; ``state["n_eval"]`` is their count (rows written after it, before a kill, are
re-flown identically: :func:`.history.truncate_history`).

Older folders hold ``checkpoint.pkl`` (:data:`LEGACY_CHECKPOINT`), the pickled algorithm. It is
never read on resume (unpickling runs whatever code the file names); :func:`load` refuses it in
one line. The owner of such a folder can convert it once, knowingly, with
``python -m coland.tuning.checkpoint convert DIR`` (:func:`convert_pickle`, which does unpickle
it; classes of the ``coland.harness.tuning`` layout load as the current ones,
:data:`MOVED_MODULES`).
"""

from __future__ import annotations

import io
import json
import pickle
import sys
import time
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pymoo.core.individual import Individual
from pymoo.core.population import Population

from coland.records.files import write_bytes_atomic
from coland.tuning.history import HISTORY, STATE, count_rows

CHECKPOINT = "checkpoint.npz"
LEGACY_CHECKPOINT = "checkpoint.pkl"
FORMAT = "coland-optimize-checkpoint"
VERSION = 1
STATE_FORMAT = "coland-optimize"
"""The ``format`` of ``optimize.json``."""

MOVED_MODULES = {"coland.harness.tuning.problem": "coland.tuning.problem"}
"""Modules named in older pickled checkpoints → where their classes live now (conversion)."""

_BIT_GENERATOR = "PCG64"
"""The bit generator of ``np.random.default_rng`` (what pymoo 0.6.2's ``setup`` makes)."""

_FIELDS = ("X", "F", "G", "H")
_DERIVATIVES = ("dF", "dG", "dH", "ddF", "ddG", "ddH")

# the types an individual's data values may have, and how each is stored and restored
_STORE: dict[str, tuple[Any, Any]] = {
    "int": (np.int64, int),
    "bool": (np.bool_, bool),
    "bool_": (np.bool_, np.bool_),
    "float": (np.float64, float),
    "float64": (np.float64, np.float64),
    "int64": (np.int64, np.int64),
    "str": (np.str_, str),
    "array": (np.float64, lambda row: np.array(row, dtype=np.float64)),
}


class CheckpointError(ValueError):
    """An unusable run folder for a resume; the message names the file."""


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint read from disk (:func:`read_checkpoint`): the JSON ``meta`` and the
    arrays (plain numpy arrays, no objects)."""

    meta: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def generations_done(self) -> int:
        return int(self.meta["generations_done"])


# --- algorithm → data -------------------------------------------------------------------------

def _kind(v: Any) -> str:
    """The storage type of one data value (RuntimeError for a type that cannot be stored)."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, np.bool_):
        return "bool_"
    if isinstance(v, np.float64):
        return "float64"
    if isinstance(v, np.int64):
        return "int64"
    if isinstance(v, int):
        return "int"
    if isinstance(v, float):
        return "float"
    if isinstance(v, str):
        return "str"
    if isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype == np.float64:
        return "array"
    raise RuntimeError(f"checkpoint: cannot store a population value of type "
                       f"{type(v).__name__} as data")


def algorithm_state(algorithm: Any, settings: Mapping[str, Any] | None = None
                    ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The JSON ``meta`` and the arrays of ``algorithm`` between two generations (module doc).

    Raises:
        RuntimeError: The algorithm holds state this format does not know (derivatives, a
            non-default constraint-violation config, a data value of another type, another bit
            generator) — a checkpoint that would not resume exactly is never written.
    """
    bitgen = algorithm.random_state.bit_generator
    rng = bitgen.state
    if rng.get("bit_generator") != _BIT_GENERATOR:
        raise RuntimeError(f"checkpoint: random generator {rng.get('bit_generator')!r}, "
                           f"expected {_BIT_GENERATOR}")
    initialized = bool(algorithm.is_initialized)
    meta: dict[str, Any] = {
        "format": FORMAT, "version": VERSION,
        "generations_done": int(algorithm.n_iter - 1) if initialized else 0,
        "is_initialized": initialized,
        "n_iter": int(algorithm.n_iter) if initialized else None,
        "n_eval": int(algorithm.evaluator.n_eval),
        "random_state": rng,
        "settings": dict(settings) if settings is not None else None,
        "pymoo": _pymoo_version(),
        "data": [], "evaluated": [],
    }
    arrays: dict[str, np.ndarray] = {}
    if not initialized:
        return meta, arrays
    pop = algorithm.pop
    inds: list[Individual] = list(pop)
    if not inds:
        raise RuntimeError("checkpoint: an initialised algorithm with an empty population")
    default = Individual.default_config()
    for i, ind in enumerate(inds):
        if ind.config != default:
            raise RuntimeError(f"checkpoint: individual {i} has a non-default config")
        for d in _DERIVATIVES:
            if np.asarray(getattr(ind, "_" + d)).size:
                raise RuntimeError(f"checkpoint: individual {i} holds derivatives {d}")
    for f in _FIELDS:
        rows = [np.asarray(getattr(ind, "_" + f), dtype=np.float64) for ind in inds]
        if len({r.shape for r in rows}) != 1 or rows[0].ndim != 1:
            raise RuntimeError(f"checkpoint: population {f} rows of unequal shapes")
        arrays[f"pop_{f}"] = np.stack(rows)
    cv = [ind._CV for ind in inds]
    arrays["pop_has_CV"] = np.array([c is not None for c in cv], dtype=bool)
    arrays["pop_CV"] = np.array([np.asarray(c, dtype=np.float64).reshape(1) if c is not None
                                 else np.full(1, np.nan) for c in cv])
    evaluated = sorted({k for ind in inds for k in ind.evaluated})
    if not all(isinstance(k, str) for k in evaluated):
        raise RuntimeError("checkpoint: evaluated keys that are not strings")
    meta["evaluated"] = evaluated
    arrays["pop_evaluated"] = np.array([[k in ind.evaluated for k in evaluated]
                                        for ind in inds], dtype=bool).reshape(len(inds),
                                                                              len(evaluated))
    keys: list[str] = []
    for ind in inds:  # first-seen order (dictionary order of the first individual first)
        keys.extend(k for k in ind.data if k not in keys)
    for key in keys:
        if not isinstance(key, str) or not key.isidentifier():
            raise RuntimeError(f"checkpoint: population data key {key!r} is not a name")
        present = [key in ind.data for ind in inds]
        values = [ind.data[key] for ind in inds if key in ind.data]
        kinds = {_kind(v) for v in values}
        if len(kinds) != 1:
            raise RuntimeError(f"checkpoint: population data {key!r} of mixed types "
                               f"{sorted(kinds)}")
        kind = kinds.pop()
        dtype = _STORE[kind][0]
        if kind == "array":
            shapes = {v.shape for v in values}
            if len(shapes) != 1:
                raise RuntimeError(f"checkpoint: population data {key!r} of unequal lengths")
            width = shapes.pop()[0]
            full = np.full((len(inds), width), np.nan)
            it = iter(values)
            for i, p in enumerate(present):
                if p:
                    full[i] = next(it)
        elif kind == "str":
            it = iter(values)
            full = np.array([next(it) if p else "" for p in present], dtype=np.str_)
        else:
            it = iter(values)
            full = np.array([next(it) if p else 0 for p in present], dtype=dtype)
        arrays[f"data_{key}"] = full
        arrays[f"has_{key}"] = np.array(present, dtype=bool)
        meta["data"].append([key, kind])
    return meta, arrays


def write_checkpoint(algorithm: Any, path: str | Path,
                     settings: Mapping[str, Any] | None = None) -> None:
    """Write ``algorithm``'s state (between generations) to ``path`` as an npz archive,
    atomically; ``settings`` (the optimisation's, as in ``optimize.json``) are recorded."""
    meta, arrays = algorithm_state(algorithm, settings)
    buf = io.BytesIO()
    np.savez(buf, meta=np.array(json.dumps(meta, allow_nan=False)), **arrays)
    write_bytes_atomic(Path(path), buf.getvalue())


# --- data → algorithm -------------------------------------------------------------------------

def read_checkpoint(path: str | Path) -> Checkpoint:
    """Read and check a checkpoint archive (never unpickles: ``allow_pickle=False``).

    Raises:
        CheckpointError: Unreadable, not an npz archive, a member that needs pickle, wrong
            format or version, inconsistent members.
    """
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise CheckpointError(f"{p}: cannot be read as a checkpoint archive: {why}") from None
    if not isinstance(arrays, dict) or "meta" not in arrays:
        raise CheckpointError(f"{p}: not a coland optimisation checkpoint (no meta)")
    raw = arrays.pop("meta")
    try:
        meta = json.loads(str(raw[()]))
    except (ValueError, TypeError, IndexError) as exc:
        raise CheckpointError(f"{p}: meta is not JSON: {exc}") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{p}: not a coland optimisation checkpoint")
    if meta.get("version") != VERSION:
        raise CheckpointError(f"{p}: version: expected {VERSION}, got {meta.get('version')!r}")
    ck = Checkpoint(meta=meta, arrays=arrays)
    msg = _problems(ck)
    if msg is not None:
        raise CheckpointError(f"{p}: {msg}")
    return ck


def _int(v: Any, lo: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= lo


def _problems(ck: Checkpoint) -> str | None:
    """What is wrong with a checkpoint's members, or None."""
    m, a = ck.meta, ck.arrays
    if not _int(m.get("generations_done"), 0) or not _int(m.get("n_eval"), 0):
        return "generations_done and n_eval: expected integers >= 0"
    if not isinstance(m.get("is_initialized"), bool):
        return "is_initialized: expected true or false"
    rng = m.get("random_state")
    if (not isinstance(rng, dict) or rng.get("bit_generator") != _BIT_GENERATOR
            or not isinstance(rng.get("state"), dict)):
        return f"random_state: expected the state of a {_BIT_GENERATOR} bit generator"
    try:
        np.random.PCG64().state = rng
    except (TypeError, ValueError, KeyError) as exc:
        return f"random_state: {exc}"
    if not m["is_initialized"]:
        return None if m["generations_done"] == 0 and not a else \
            "an uninitialised algorithm with a population or generations"
    if not _int(m.get("n_iter"), 2) or m["n_iter"] != m["generations_done"] + 1:
        return "n_iter: expected generations_done + 1"
    names = [f"pop_{f}" for f in _FIELDS] + ["pop_CV", "pop_has_CV", "pop_evaluated"]
    for name in names:
        if name not in a:
            return f"no member {name}"
    n = len(a["pop_X"])
    if n < 1:
        return "an empty population"
    for name in names:
        x = a[name]
        want = np.bool_ if name in ("pop_has_CV", "pop_evaluated") else np.float64
        if x.dtype != want or len(x) != n or x.ndim != (1 if name == "pop_has_CV" else 2):
            return f"{name}: expected {n} rows of {np.dtype(want).name}"
    ev = m.get("evaluated")
    if not isinstance(ev, list) or not all(isinstance(k, str) for k in ev) \
            or a["pop_evaluated"].shape[1] != len(ev):
        return "evaluated: expected the list of the evaluated keys"
    data = m.get("data")
    if not isinstance(data, list):
        return "data: expected a list of [key, type]"
    known = set(names)
    for item in data:
        if (not isinstance(item, list) or len(item) != 2 or not isinstance(item[0], str)
                or item[1] not in _STORE):
            return f"data: bad entry {item!r}"
        key, kind = item
        for name in (f"data_{key}", f"has_{key}"):
            if name not in a or len(a[name]) != n:
                return f"{name}: expected {n} rows"
            known.add(name)
        if a[f"has_{key}"].dtype != np.bool_:
            return f"has_{key}: expected booleans"
        x = a[f"data_{key}"]
        ok = (x.dtype.kind == "U" and x.ndim == 1 if kind == "str" else
              x.dtype == np.float64 and x.ndim == 2 if kind == "array" else
              x.dtype == _STORE[kind][0] and x.ndim == 1)
        if not ok:
            return f"data_{key}: not stored as {kind}"
    extra = sorted(set(a) - known)
    if extra:
        return f"unknown member {extra[0]}"
    return None


def restore(algorithm: Any, ck: Checkpoint) -> Any:
    """Put the checkpoint's state into ``algorithm``: a fresh NSGA-II made from the same
    settings and ``setup`` with its problem, termination and seed (nothing stepped yet).
    Returns it.

    Raises:
        CheckpointError: The population does not fit the problem (variables, objectives,
            constraints).
    """
    m, a = ck.meta, ck.arrays
    algorithm.random_state.bit_generator.state = m["random_state"]
    algorithm.evaluator.n_eval = int(m["n_eval"])
    if not m["is_initialized"]:
        return algorithm
    problem = algorithm.problem
    for name, width in (("pop_X", problem.n_var), ("pop_F", problem.n_obj),
                        ("pop_G", problem.n_ieq_constr), ("pop_H", problem.n_eq_constr)):
        if a[name].shape[1] != width:
            raise CheckpointError(f"{name}: {a[name].shape[1]} column(s), the problem has "
                                  f"{width}")
    n = len(a["pop_X"])
    inds = []
    restorers = [(key, _STORE[kind][1]) for key, kind in m["data"]]
    for i in range(n):
        ind = Individual()
        for f in _FIELDS:
            setattr(ind, "_" + f, a[f"pop_{f}"][i].copy())
        ind._CV = a["pop_CV"][i].copy() if a["pop_has_CV"][i] else None
        ind.evaluated = {k for k, e in zip(m["evaluated"], a["pop_evaluated"][i], strict=True)
                         if e}
        for key, make in restorers:
            if a[f"has_{key}"][i]:
                v = a[f"data_{key}"][i]
                ind.data[key] = make(v.item() if isinstance(v, np.generic) else v)
        inds.append(ind)
    algorithm.pop = Population(inds)
    algorithm.off = None
    algorithm.n_iter = int(m["n_iter"])
    algorithm.is_initialized = True
    algorithm.start_time = time.time()
    algorithm._set_optimum()
    return algorithm


# --- the folder -------------------------------------------------------------------------------

def legacy_message(folder: Path) -> str:
    """The one line refusing a pickled checkpoint, with the way out."""
    pkl = folder / LEGACY_CHECKPOINT
    return (f"{pkl}: pickled checkpoints are no longer read (loading one runs whatever code "
            f"it holds); if you wrote this folder yourself, convert it once with `python -m "
            f"coland.tuning.checkpoint convert {_quote(folder)}` (that does unpickle it), then "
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
    try:
        state = json.loads(st.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{st}: cannot be read as JSON: {exc}") from None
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
        if key in state and not _int(state[key], 0):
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


# --- converting an old, trusted, pickled checkpoint -------------------------------------------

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


def breeding(settings: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The settings the population depends on: all but ``n_gen`` (the planned total, which a
    resume may raise; NSGA-II's generations do not depend on it)."""
    if not isinstance(settings, Mapping):
        return None
    return {k: v for k, v in settings.items() if k != "n_gen"}


def _pymoo_version() -> str:
    import pymoo

    return str(pymoo.__version__)


def main(argv: list[str] | None = None) -> int:
    """``python -m coland.tuning.checkpoint convert DIR``: :func:`convert_pickle`."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] != "convert":
        print("usage: python -m coland.tuning.checkpoint convert DIR\n"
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



__all__ = ["CHECKPOINT", "FORMAT", "LEGACY_CHECKPOINT", "MOVED_MODULES", "STATE_FORMAT",
           "VERSION", "Checkpoint", "CheckpointError", "algorithm_state", "breeding",
           "convert_pickle", "legacy_message", "load", "read_checkpoint", "read_state",
           "restore", "write_checkpoint"]


if __name__ == "__main__":
    sys.exit(main())
