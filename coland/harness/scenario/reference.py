"""The scenario reference, generated from the schema so it cannot drift: every field of every
table with its type, unit, default, range and meaning (``docs/scenario-reference.md``, kept
current by ``tests/harness/test_scenario_reference.py``; ``coland scenario reference`` prints
it), and the commented starting file ``coland scenario new`` writes."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any

from coland.controllers.fuzzy import spec
from coland.harness.scenario.dispersion_table import Distribution
from coland.harness.scenario.schema import AgentIC, Scenario, toml_key

DISPERSION_NAMES = (
    "`<name>`: a dotted path to a number of the resolved scenario (`atmosphere.wind.speed_mps`, "
    "`atmosphere.gusts.0.magnitude_mps`); `agents.<field>` (every agent, independently) or "
    "`agents.<id>.<field>`; derived: `agents[.<id>].gamma_deg` (adds to θ), "
    "`aero.<coef>` (relative: a fraction of the aircraft file's `aero/coef/<coef>`), "
    "`atmosphere.headwind_mps` and `atmosphere.crosswind_mps` (components of the reference-"
    "height wind; from the right positive), `atmosphere.turbulence.windspeed_at_20ft_kt` and "
    "`.severity` (a preset becomes custom). Each value is an offset added to the nominal value; "
    "integers are rounded half to even; a distribution that can leave the field's range is an "
    "error (an untruncated normal checked at ±6σ). Sampling: "
    "`coland.harness.scenario.dispersion.sample_scenario`.")

_UNITS = {"_m": "m", "_mps": "m/s", "_mps2": "m/s²", "_deg": "deg", "_degps": "deg/s",
          "_s": "s", "_hz": "Hz", "_ps": "1/s", "_ps2": "1/s²", "_degpm": "deg/m",
          "_per_mps": "1/(m/s)", "_per_m": "1/m", "_radpm": "rad/m"}


def _unit(name: str) -> str:
    for suffix in sorted(_UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return _UNITS[suffix]
    return "-"


def _type(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return f"{_type(args[0])} (optional)"
    if origin is tuple:
        return "array"
    if origin is dict:
        return "table"
    if dataclasses.is_dataclass(tp):
        return "table"
    return {float: "number", int: "integer", str: "string", bool: "boolean"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _range(meta: Any) -> str:
    if meta.get("choices"):
        return " \\| ".join(f"`{c}`" for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    right = ")" if meta.get("hi_open") else "]"
    return f"{left}{'-∞' if lo is None else _num(lo)}, {'∞' if hi is None else _num(hi)}{right}"


def _num(v: float) -> str:
    if isinstance(v, int) or float(v).is_integer() and abs(v) < 1e15:
        return f"{int(v)}"
    return f"{v:g}"


def _default(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        v = f.default
    elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        v = f.default_factory()  # type: ignore[misc]
        if dataclasses.is_dataclass(v):
            return "(table)"
    else:
        return "**required**"
    if v is None:
        return "none"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, float):
        return f"`{v:g}`"
    if isinstance(v, tuple | dict) and not v:
        return "empty"
    return f"`{v}`"


def _tables(cls: type, path: str) -> list[tuple[str, type]]:
    """(TOML path, dataclass) of ``cls`` and every table inside it, depth first."""
    out = [(path, cls)]
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        inner = tp
        if typing.get_origin(tp) in (types.UnionType, typing.Union):  # Optional[...]
            inner = [a for a in typing.get_args(tp) if a is not type(None)][0]
        if typing.get_origin(inner) is tuple:
            inner = typing.get_args(inner)[0]
            if dataclasses.is_dataclass(inner):
                name = f"{path.strip('[]')}.{f.name}" if path else f.name
                out += _tables(inner, f"[[{name}]]")  # an array of tables
            continue
        if typing.get_origin(inner) is dict and dataclasses.is_dataclass(
                typing.get_args(inner)[1]):  # a table of named entries ([dispersion])
            name = f"{path.strip('[]')}.{f.name}" if path else f.name
            out += _tables(typing.get_args(inner)[1], f'[{name}."<name>"]')
            continue
        if dataclasses.is_dataclass(inner):
            out += _tables(inner, f"[{path.strip('[]') + '.' if path else ''}{f.name}]")
    return out


def reference_markdown() -> str:
    """The scenario reference as Markdown."""
    lines = [
        "# Scenario reference",
        "",
        "Generated from the schema by `coland scenario reference` (do not edit by hand; "
        "`tests/harness/test_scenario_reference.py` checks that this file is current).",
        "",
        "A scenario is a TOML file. Every field below may be omitted unless it is **required**; "
        "an omitted field takes its default, which is the recommended configuration (the one "
        "the shipped scenarios fly). Unknown keys, wrong types, NaN, out-of-range values and "
        "keys that the scenario's own choices would ignore are errors naming the file and the "
        "field. Units are in the field names. `coland scenario check FILE` validates a file "
        "without flying it; `coland scenario new NAME --agents N` writes a commented starting "
        "file.",
        "",
    ]
    hints_cache: dict[type, dict[str, Any]] = {}
    for path, cls in _tables(Scenario, ""):
        title = path or "top level"
        lines += [f"## {title}", "", " ".join((cls.__doc__ or "").strip().split("\n\n")[0]
                                             .split()), ""]
        lines += ["| field | type | unit | default | range | meaning |",
                  "|---|---|---|---|---|---|"]
        hints = hints_cache.setdefault(cls, typing.get_type_hints(cls))
        for f in dataclasses.fields(cls):
            tp = hints[f.name]
            if dataclasses.is_dataclass(tp) or (typing.get_origin(tp) is tuple and
                                                 dataclasses.is_dataclass(
                                                     typing.get_args(tp)[0])):
                continue  # a table of its own, below
            if typing.get_origin(tp) in (types.UnionType, typing.Union) and any(
                    dataclasses.is_dataclass(a) for a in typing.get_args(tp)):
                continue
            doc = f.metadata.get("doc", "").replace("|", "\\|")
            key = toml_key(f.name)
            lines.append(f"| `{key}` | {_type(tp)} | {_unit(f.name)} | {_default(f)} | "
                         f"{_range(f.metadata)} | {doc} |")
        if cls is Distribution:
            lines += ["", DISPERSION_NAMES]
        if cls.__name__ == "FuzzyConfig":
            lines += ["", "`params`: the table below, or the name of a shipped set ("
                      + ", ".join(f"`{s}`" for s in spec.SHIPPED) + "); parameters missing "
                      "from the table come from the set `params_name` names."]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def starting_file(name: str, n_agents: int) -> str:
    """A commented scenario file for ``n_agents`` aircraft: the defaults, spelled out where a
    user is likely to change them; it loads and flies as written."""
    if n_agents < 1:
        raise ValueError("--agents: at least one agent is required")
    top = max(560.0, 460.0 + 50.0 * (n_agents - 1))
    agents = []
    for k in range(n_agents):
        h = top - 50.0 * k
        lane = 60.0 * (k - (n_agents - 1) / 2.0)
        agents.append(f'[[agents]]\nid = "A{k + 1}"\n'
                      f'altitude_m = {h:<10.1f}# CG height above the runway [m]\n'
                      f'lane_offset_m = {lane:<7.1f}# parallel approach lanes, 60 m apart\n')
    ic = AgentIC(id="x", altitude_m=1.0)
    return f"""# {name}: {n_agents} aircraft. Written by `coland scenario new`; every field is
# documented in docs/scenario-reference.md. Omitted fields take the recommended defaults: the
# tuned fuzzy allocator (allocation by moment), the managed speed brake, consensus over a
# complete graph led by the first agent, a jerk-limited reference, the flare, obstacle avoidance.
name = "{name}"
description = "{n_agents} aircraft from {top - 50.0 * (n_agents - 1):.0f}-{top:.0f} m"
duration_s = 400.0         # simulated time limit [s]
seed = 0

[coordination]
mode = "consensus"         # consensus | leader_follower | none
leader = "A1"              # the first (highest) agent leads
graph = "complete"         # complete | star | chain | ring | custom (with adjacency)

[controller]
longitudinal = "fuzzy"     # fuzzy (tuned NSGA-II vector) | pid | "package.module:ClassName"

[limits]
separation_threshold_m = 20.0

# A ground obstacle (a wall across every lane), optional: uncomment to fly over one.
# [obstacle]
# x_m = 10333.0            # along-track centre [m]
# top_m = 50.0             # height [m]
# clearance_margin_m = 10.0

# One table per aircraft; by default speed {ic.speed_mps:g} m/s, α {ic.alpha_deg:g}°,
# θ {ic.theta_deg:g}° (the paper's Table 4: a trimmed 3° glide). Other fields: the reference.
""" + "\n".join(agents)
