"""The fuzzy parameter file: the 10 decision variables of the two FIS (spec.VARIABLES) as JSON.

A parameter file is what the optimiser writes and what a run, ``coland fis export`` and
``coland fis plot`` read::

    {
      "format": "coland-fuzzy-params",
      "version": 1,
      "variables": {"tvc_in1_span_mps": 3.0, ..., "ele_out_sigma_ratio": 0.6},
      "provenance": {"command": "...", "seed": 0, "date_utc": "..."}
    }

``variables`` holds every name of :data:`spec.NAMES` exactly once (order free); ``provenance``
is free-form and optional. Floats are written with Python's shortest round-trip repr, so
save → load gives bit-identical values. The loader is strict: unknown or duplicated keys, a
missing variable, a bool or string where a number belongs, NaN/Infinity (also as the
non-standard JSON literals) and values outside the spec bounds are errors that name the file and
the field.

Shipped vectors have names that every ``--params`` accepts in place of a file (a file of that
name in the working folder wins): ``tuned`` — the default controller, the NSGA-II result of
:data:`spec.TUNED_FILE`, whose provenance says how it was produced — and ``hand-tuned``, the
hand-tuned vector :data:`spec.HAND_TUNED` it replaced.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from coland.controllers.fuzzy import spec
from coland.records.files import read_user_file
from coland.records.rundir import write_json

FORMAT = "coland-fuzzy-params"
VERSION = 1
_TOP_KEYS = ("format", "version", "variables", "provenance")


class ParamsError(ValueError):
    """A parameter file or vector that cannot be used; the message names the file and field."""


SHIPPED = tuple(spec.SHIPPED)
"""Names of the shipped parameter vectors (see the module docstring)."""


def default_params() -> np.ndarray:
    """The default controller's vector (a copy of :data:`spec.DEFAULT`, the tuned one)."""
    return spec.DEFAULT.copy()


def shipped_params(name: str) -> tuple[np.ndarray, dict[str, Any]]:
    """A shipped vector and its provenance, by name (one of :data:`SHIPPED`).

    Raises:
        ParamsError: For a name that is not shipped.
    """
    if spec.SHIPPED.get(name) is not None:
        return load_params(spec.SHIPPED[name])
    if name == "hand-tuned":
        return spec.HAND_TUNED.copy(), {"source": "hand-guided search on scenario1 and "
                                        "scenario2 (controllers/fuzzy/spec.py)"}
    raise ParamsError(f"{name}: not a shipped parameter vector (shipped: {', '.join(SHIPPED)})")


def params_document(x: np.ndarray, provenance: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON document of a parameter vector (what :func:`save_params` writes).

    Args:
        x: The 10 decision variables in spec order, shape (10,) or (1, 10).
        provenance: Free-form JSON-serialisable description of where ``x`` comes from.

    Raises:
        ParamsError: If ``x`` has the wrong shape, is not finite or is outside the bounds.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim == 2 and a.shape[0] == 1:
        a = a[0]
    if a.shape != (len(spec.NAMES),):
        raise ParamsError(f"expected {len(spec.NAMES)} fuzzy parameters, got shape {a.shape}")
    try:
        spec.check_vector(a)
    except ValueError as exc:
        raise ParamsError(str(exc)) from None
    if provenance is not None and not isinstance(provenance, dict):
        raise ParamsError(f"provenance must be a dict, got {type(provenance).__name__}")
    return {"format": FORMAT, "version": VERSION,
            "variables": {name: float(v) for name, v in zip(spec.NAMES, a, strict=True)},
            "provenance": dict(provenance or {})}


def save_params(path: str | Path, x: np.ndarray, provenance: dict[str, Any] | None = None
                ) -> None:
    """Write ``x`` as a parameter file, atomically (temporary file + ``os.replace``).

    Args:
        path: Destination; its folder must exist. An existing file is replaced.
        x: The 10 decision variables in spec order.
        provenance: Free-form JSON-serialisable description (command, budget, seed, date, ...).

    Raises:
        ParamsError: If ``x`` is not a valid vector (see :func:`params_document`).
        TypeError: If ``provenance`` holds something JSON cannot represent.
        ValueError: If ``provenance`` holds NaN or an infinite float.
        OSError: If the file cannot be written.
    """
    write_json(params_document(x, provenance), Path(path))


def load_params(path: str | Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a parameter file, or a shipped vector by name (:data:`SHIPPED`).

    Returns:
        The vector (10,) in spec order, and the provenance dict (empty when absent).

    Raises:
        ParamsError: For a missing or unreadable file, invalid JSON, a wrong format or version,
            an unknown, duplicated or missing key, a value that is not a finite number, or a
            value outside the bounds of :data:`spec.VARIABLES`. The message starts with the file
            name and names the field.
    """
    p = Path(path)
    if str(path) in SHIPPED and not p.exists():
        return shipped_params(str(path))
    if not p.exists():
        raise ParamsError(f"{p}: no such parameter file; shipped names: {', '.join(SHIPPED)}")
    text = read_user_file(p, "parameter file", "a JSON parameter file", ParamsError)
    try:
        doc = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except _FieldError as exc:
        raise ParamsError(f"{p}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ParamsError(f"{p}: not valid JSON: {exc}") from None
    try:
        return _from_document(doc)
    except _FieldError as exc:
        raise ParamsError(f"{p}: {exc}") from None


class _FieldError(Exception):
    """Internal: a field-level problem, prefixed with the file name by :func:`load_params`."""


def _reject_constant(name: str) -> float:
    raise _FieldError(f"{name} is not allowed (values must be finite numbers)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _FieldError(f"{k}: duplicated key")
        out[k] = v
    return out


def _from_document(doc: Any) -> tuple[np.ndarray, dict[str, Any]]:
    if not isinstance(doc, dict):
        raise _FieldError(f"expected a JSON object at the top level, got {_kind(doc)}")
    unknown = [k for k in doc if k not in _TOP_KEYS]
    if unknown:
        raise _FieldError(f"{unknown[0]}: unknown key (expected {', '.join(_TOP_KEYS)})")
    for key in ("format", "version", "variables"):
        if key not in doc:
            raise _FieldError(f"{key}: missing")
    if doc["format"] != FORMAT:
        raise _FieldError(f"format: expected {FORMAT!r}, got {doc['format']!r}")
    version = doc["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version != VERSION:
        raise _FieldError(f"version: expected {VERSION}, got {version!r}")
    variables = doc["variables"]
    if not isinstance(variables, dict):
        raise _FieldError(f"variables: expected an object, got {_kind(variables)}")
    for name in variables:
        if name not in spec.NAMES:
            raise _FieldError(f"variables.{name}: unknown variable (expected the names of "
                              f"spec.VARIABLES: {', '.join(spec.NAMES)})")
    x = np.empty(len(spec.VARIABLES))
    for k, v in enumerate(spec.VARIABLES):
        if v.name not in variables:
            raise _FieldError(f"variables.{v.name}: missing")
        x[k] = _number(variables[v.name], v)
    provenance = doc.get("provenance", {})
    if not isinstance(provenance, dict):
        raise _FieldError(f"provenance: expected an object, got {_kind(provenance)}")
    return x, provenance


def _number(value: Any, v: spec.Variable) -> float:
    field = f"variables.{v.name}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _FieldError(f"{field}: expected a number, got {_kind(value)} {value!r}")
    try:
        f = float(value)
    except OverflowError:  # an integer beyond the float range
        f = math.inf
    why = spec.bound_error(v, f)
    if why:
        raise _FieldError(f"{field}: {why}")
    return f


def _kind(value: Any) -> str:
    return {dict: "an object", list: "an array", str: "a string", bool: "a bool",
            type(None): "null"}.get(type(value), type(value).__name__)


__all__ = ["FORMAT", "VERSION", "ParamsError", "default_params", "load_params",
           "params_document", "save_params"]
