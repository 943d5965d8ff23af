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

:func:`coland.tuning.resume_state.load` reads ``optimize.json`` and the checkpoint for a
resume and checks both; the algorithm is rebuilt from the settings and the state put into it
(:func:`restore`). A folder that stopped before its first generation has no checkpoint: it
resumes from generation 0, which is a fresh start with its seed. The history rows the resume
keeps are those of generations up to the checkpoint; ``state["n_eval"]`` is their count (rows
written after it, before a kill, are re-flown identically: :func:`.history.truncate_history`).

Older folders hold ``checkpoint.pkl`` (:data:`LEGACY_CHECKPOINT`), the pickled algorithm. It is
never read on resume (unpickling runs whatever code the file names); ``resume_state.load``
refuses it in one line. The owner of such a folder can convert it once, knowingly, with
``python -m coland.tuning.legacy convert DIR`` (``legacy.convert_pickle``, which does unpickle
it; classes of the ``coland.harness.tuning`` layout load as the current ones,
:data:`MOVED_MODULES`).
"""

from __future__ import annotations

import io
import json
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


def is_int(v: Any, lo: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= lo


def _problems(ck: Checkpoint) -> str | None:
    """What is wrong with a checkpoint's members, or None."""
    m, a = ck.meta, ck.arrays
    if not is_int(m.get("generations_done"), 0) or not is_int(m.get("n_eval"), 0):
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
    if not is_int(m.get("n_iter"), 2) or m["n_iter"] != m["generations_done"] + 1:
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


def breeding(settings: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The settings the population depends on: all but ``n_gen`` (the planned total, which a
    resume may raise; NSGA-II's generations do not depend on it)."""
    if not isinstance(settings, Mapping):
        return None
    return {k: v for k, v in settings.items() if k != "n_gen"}


def _pymoo_version() -> str:
    import pymoo

    return str(pymoo.__version__)


__all__ = ["CHECKPOINT", "FORMAT", "LEGACY_CHECKPOINT", "MOVED_MODULES", "STATE_FORMAT",
           "VERSION", "Checkpoint", "CheckpointError", "algorithm_state", "breeding",
           "read_checkpoint", "restore", "write_checkpoint"]
