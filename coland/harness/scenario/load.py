"""Scenario files: TOML → the frozen dataclasses of :mod:`.schema`, and the shipped scenarios.

``load_scenario(path_or_name)`` is the one loader; errors are :class:`ScenarioError` naming the
file and the field (``agents[1].altitude_m``). Unknown keys, wrong types, missing required keys,
NaN and out-of-range values are errors.

Shipped scenarios are versioned files ``coland/scenarios/<name>.v<k>.toml``: a change of
behaviour is a new version, never an edit. The name ``scenario1`` resolves to its latest version,
``scenario1.v1`` to that one (:func:`resolve_shipped`); a test pins what each version flies.

``[controller.fuzzy] params`` is a table of the 10 fuzzy parameters (missing ones are taken from
the shipped set named by ``params_name``, default ``tuned``) or the name of a shipped set
(``params = "tuned"``), which the scenario may pin by its hash (``params_sha256``).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any

from coland.controllers.fuzzy import spec
from coland.controllers.fuzzy.config import FuzzyConfig
from coland.harness.scenario.schema import Scenario, ScenarioError, toml_key
from coland.harness.scenario.validate import key_name, type_hints, type_name

_VERSIONED = re.compile(r"^(?P<name>[A-Za-z0-9][A-Za-z0-9_+-]*)\.v(?P<version>[1-9][0-9]*)$")


class _BuildError(Exception):
    def __init__(self, field_name: str, message: str) -> None:
        super().__init__(f"{field_name}: {message}")


def _convert(value: Any, tp: Any, name: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(value, args[0], name)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise _BuildError(name, f"expected a table, got {type(value).__name__}")
        return _build(tp, value, name + ".")
    if origin is dict:
        if not isinstance(value, dict):
            raise _BuildError(name, f"expected a table, got {type(value).__name__}")
        item = typing.get_args(tp)[1]
        if item is Any:
            return dict(value)
        # typed values (aero_scale's numbers, dispersion's entries): each converted
        return {k: _convert(v, item, key_name(name, k)) for k, v in value.items()}
    if origin is tuple:
        (item,) = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if not isinstance(value, list):
            raise _BuildError(name, f"expected an array of tables, got {type(value).__name__}")
        return tuple(_convert(v, item, f"{name}[{i}]") for i, v in enumerate(value))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _BuildError(name, f"expected a number, got {type(value).__name__} {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _BuildError(name, f"expected an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise _BuildError(name, f"expected a string, got {type(value).__name__} {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise _BuildError(name, f"expected true or false, got {value!r}")
        return value
    raise _BuildError(name, f"unsupported type {type_name(tp)}")  # pragma: no cover


def _build(cls: type, data: dict[str, Any], prefix: str) -> Any:
    hints = type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    keys = {toml_key(name): name for name in fields}  # ``from`` is the field ``from_``
    unknown = [k for k in data if k not in keys]
    if unknown:
        raise _BuildError(f"{prefix}{unknown[0]}",
                          f"unknown key (expected one of: {', '.join(keys)})")
    if cls is FuzzyConfig:
        data = _named_params(data, prefix)
    kwargs: dict[str, Any] = {}
    for key, fname in keys.items():
        f = fields[fname]
        if key in data:
            kwargs[fname] = _convert(data[key], hints[fname], prefix + key)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise _BuildError(prefix + key, "required key is missing")
    if cls is Scenario:
        # Scenario.__post_init__ validates the whole tree; report with field names here instead.
        obj = object.__new__(cls)
        for fname, f in fields.items():
            if fname in kwargs:
                val = kwargs[fname]
            elif f.default is not dataclasses.MISSING:
                val = f.default
            else:
                val = f.default_factory()
            object.__setattr__(obj, fname, val)
        errors = obj.errors()
        if errors:
            raise _BuildError(errors[0].split(":", 1)[0], errors[0].split(":", 1)[1].strip())
        return obj
    return cls(**kwargs)




def _named_params(data: dict[str, Any], prefix: str) -> dict[str, Any]:
    """``[controller.fuzzy]`` with ``params`` as a shipped name or a (partial) table turned into
    a full table of values and the name it came from."""
    data = dict(data)
    params = data.get("params")
    name = data.get("params_name")
    if isinstance(params, str):
        if name is not None and name != params:
            raise _BuildError(prefix + "params_name", f"{name!r} contradicts params = {params!r}")
        name = params
        params = {}
    elif params is not None and not isinstance(params, dict):
        raise _BuildError(prefix + "params", f"expected a table or the name of a shipped set, "
                          f"got {type(params).__name__} {params!r}")
    elif params is not None and name is None:
        name = ""  # values given: they come from no shipped set unless it is named
    if name is None:
        name = spec.DEFAULT_NAME
    if name and name not in spec.SHIPPED:
        raise _BuildError(prefix + ("params" if isinstance(data.get("params"), str)
                                    else "params_name"),
                          f"must be one of {', '.join(spec.SHIPPED)} (got {name!r})")
    base = dict(zip(spec.NAMES, spec.shipped_vector(name or spec.DEFAULT_NAME).tolist(),
                    strict=True))
    unknown = [k for k in (params or {}) if k not in base]
    if unknown:
        raise _BuildError(f"{prefix}params.{unknown[0]}",
                          f"unknown key (expected one of: {', '.join(spec.NAMES)})")
    data["params"] = {**base, **(params or {})}
    data["params_name"] = name
    return data


#: Keys that a coordination mode does not use: given in a file, they would be ignored.
_UNUSED_BY_MODE = {
    "consensus": ("lambda1_ps2", "lambda2_ps"),
    "leader_follower": ("graph", "adjacency", "k_consensus_ps"),
    "none": ("leader", "graph", "adjacency", "k_consensus_ps", "lambda1_ps2", "lambda2_ps"),
}
_WHY_UNUSED = {"consensus": "consensus (eq. 11) has no λ1, λ2",
               "leader_follower": "every follower tracks the leader directly (eq. 12)",
               "none": "no agent coordinates"}


def _ignored(data: dict[str, Any]) -> None:
    """_BuildError for a key of a scenario file that its own choices make meaningless."""
    coord = data.get("coordination")
    if isinstance(coord, dict):
        mode = coord.get("mode", "consensus")
        unused = _UNUSED_BY_MODE.get(mode, ())
        if mode == "leader_follower" and coord.get("feedback") == "measured":
            unused = ("k_consensus_ps",)  # the graph carries the links (controllers/measured.py)
        for key in unused:
            if key in coord:
                raise _BuildError(f"coordination.{key}", f"has no effect in mode {mode!r} "
                                  f"({_WHY_UNUSED[mode]}); remove it")
    ctl = data.get("controller")
    if isinstance(ctl, dict):
        flies = ctl.get("longitudinal", "fuzzy")
        for table in ("pid", "fuzzy"):
            if table in ctl and flies != table:
                raise _BuildError(f"controller.{table}", f"has no effect: longitudinal is "
                                  f"{flies!r}; remove the table or fly {table!r}")


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>", *,
                       resolved: bool = False) -> Scenario:
    """Build and validate a :class:`Scenario` from a TOML-shaped dict; errors name ``source``.

    A scenario file may not hold keys that its own choices ignore (``graph`` in leader–follower
    mode, a ``[controller.pid]`` table while the fuzzy allocator flies, …); ``resolved`` dicts
    (manifests, which list every field of every component) are exempt.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a table, got {type(data).__name__}")
    try:
        if not resolved:
            _ignored(data)
        return _build(Scenario, data, "")
    except _BuildError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def shipped_scenarios() -> dict[str, list[int]]:
    """Every shipped scenario name with its versions, oldest first."""
    out: dict[str, list[int]] = {}
    for entry in resources.files("coland.scenarios").iterdir():
        stem = entry.name.removesuffix(".toml")
        m = _VERSIONED.match(stem)
        if entry.name.endswith(".toml") and m:
            out.setdefault(m["name"], []).append(int(m["version"]))
    return {k: sorted(v) for k, v in sorted(out.items())}


def resolve_shipped(name: str) -> str | None:
    """The versioned name (``scenario1.v1``) a shipped name or version stands for, or None when
    ``name`` is not shipped."""
    shipped = shipped_scenarios()
    m = _VERSIONED.match(name)
    if m:
        return name if int(m["version"]) in shipped.get(m["name"], []) else None
    return f"{name}.v{shipped[name][-1]}" if name in shipped else None


def shipped_version(record: dict[str, Any]) -> str | None:
    """The shipped version (``scenario1.v2``) whose resolved scenario is ``record`` (a
    ``Scenario.to_dict()``, as run records keep it), or None when no shipped version resolves
    to it (a user's file, or a record of an older schema)."""
    name = record.get("name")
    for v in reversed(shipped_scenarios().get(name, []) if isinstance(name, str) else []):
        if load_scenario(f"{name}.v{v}").to_dict() == record:
            return f"{name}.v{v}"
    return None


def shipped_names() -> list[str]:
    """Every name a shipped scenario answers to: each name and each of its versions."""
    return [n for name, versions in shipped_scenarios().items()
            for n in (name, *(f"{name}.v{v}" for v in versions))]


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a TOML file, or a shipped one by name (``scenario1`` = its latest
    version, ``scenario1.v1``)."""
    text, source = read_source(path_or_name)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    return scenario_from_dict(data, source)


def read_source(path_or_name: str | Path) -> tuple[str, str]:
    """The TOML text of a scenario file or shipped name, and how to name it in messages."""
    version = resolve_shipped(str(path_or_name)) if isinstance(path_or_name, str) else None
    if version is not None:
        res = resources.files("coland.scenarios").joinpath(f"{version}.toml")
        return res.read_text(encoding="utf-8"), f"{version} (shipped)"
    p = Path(path_or_name)
    if not p.exists():
        names = ", ".join(shipped_scenarios())
        raise ScenarioError(f"{p}: no such scenario file; shipped scenarios: {names}")
    if p.is_dir():
        raise ScenarioError(f"{p}: is a folder, expected a .toml scenario file")
    try:
        return p.read_text(encoding="utf-8"), str(p)
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot be read: {exc}") from None
