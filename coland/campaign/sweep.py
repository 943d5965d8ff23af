"""``--sweep NAME=v1,v2,...``: the campaign's samples flown at each value of one scenario field.

``NAME`` is a dotted path into the fully resolved scenario (``Scenario.to_dict()``, the names
``docs/scenario-reference.md`` lists), e.g. ``atmosphere.turbulence.windspeed_at_20ft_kt`` or
``atmosphere.wind.speed_mps``; ``agents.<field>`` sets the field of every agent,
``agents.<id>.<field>`` of one. The value **replaces** the nominal value (the dispersion's
offsets are then drawn around it), and every value flies the same samples: sample ``i`` has the
same seed and the same offsets at every value, so the success rates are paired. Values take the
type of the field they replace: numbers for a number (an integer field takes integers only),
the words themselves for a text field (``atmosphere.turbulence.intensity=light,moderate``),
``true``/``false`` for a flag. The swept scenario is validated like a file: a value out of range,
or one its other fields would ignore (a W20 under a preset intensity), is one line naming the
sweep and the field.

**A grid** (``--sweep`` given twice, :func:`parse_grid`): the product of two sweeps, the first
name outer, the second inner (cell ``c`` is value ``c // n2`` of the first name and ``c % n2``
of the second, :func:`grid_cells`); every cell flies the same samples, paired like the values
of one sweep. Two is the limit (:data:`MAX_NAMES`): a third name multiplies the runs again and
has no figure. The two names must set different fields (a name given twice, or
``agents.x_m`` with ``agents.A1.x_m``, is an error), and every cell is validated as a scenario
(a pair of values may be out of bounds together though each is valid alone), so a bad cell is a
line naming both ``--sweep`` values before anything flies.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

from coland.harness.scenario import Scenario, ScenarioError, scenario_from_dict


def parse_sweep(text: str, scenario: Scenario) -> tuple[str, tuple[Any, ...]]:
    """``(name, values)`` of ``NAME=v1,v2,...`` for ``scenario`` (ScenarioError naming
    ``--sweep`` when the name is unknown, a value has the wrong type or repeats)."""
    name, eq, rest = text.partition("=")
    name = name.strip()
    if not eq or not name or not rest.strip():
        raise ScenarioError(f"--sweep {text!r}: expected NAME=v1,v2,... (e.g. "
                            "atmosphere.wind.speed_mps=0,5,10)")
    nominal = _get(scenario.to_dict(), name)
    values = tuple(_parse(v.strip(), nominal, name) for v in rest.split(","))
    if len(set(map(repr, values))) != len(values):
        raise ScenarioError(f"--sweep {name}: a value is repeated ({rest})")
    for v in values:
        apply_sweep(scenario, name, v)  # every value must give a valid scenario now
    return name, values


def apply_sweep(scenario: Scenario, name: str, value: Any) -> Scenario:
    """``scenario`` with field ``name`` set to ``value`` (validated again)."""
    data = scenario.to_dict()
    _set(data, name, value)
    return scenario_from_dict(data, source=f"--sweep {name}={value}", resolved=True)


MAX_NAMES = 2
"""Names a grid may sweep (``--sweep`` given at most twice)."""

Axis = tuple[str, tuple[Any, ...]]
"""``(name, values)`` of one swept field."""


def parse_grid(texts: Sequence[str], scenario: Scenario) -> tuple[Axis, ...]:
    """The axes of ``--sweep`` given once per text (module doc); ScenarioError naming
    ``--sweep`` for a third name, a name given twice, two names setting one field, or a cell
    that is not a valid scenario."""
    if len(texts) > MAX_NAMES:
        names = ", ".join(t.partition("=")[0].strip() for t in texts)
        raise ScenarioError(f"--sweep: at most {MAX_NAMES} names, got {len(texts)} ({names})")
    axes = tuple(parse_sweep(t, scenario) for t in texts)
    data = scenario.to_dict()
    seen: dict[tuple[int, Any], str] = {}
    for name, _ in axes:
        if any(name == other for other in seen.values()):
            raise ScenarioError(f"--sweep {name}: given twice (one --sweep per name)")
        for node, key in _targets(data, name):
            other = seen.setdefault((id(node), key), name)
            if other != name:
                raise ScenarioError(f"--sweep {name}: sets the same field as --sweep {other}")
    if len(axes) > 1:
        for cell in grid_cells(axes):
            apply_cell(scenario, axes, cell)
    return axes


def grid_cells(axes: Sequence[Axis]) -> list[tuple[Any, ...]]:
    """The cells of the grid, the first name outer (module doc)."""
    return list(itertools.product(*(values for _, values in axes)))


def apply_cell(scenario: Scenario, axes: Sequence[Axis], cell: Sequence[Any]) -> Scenario:
    """``scenario`` with every axis's field set to the cell's value (validated again)."""
    data = scenario.to_dict()
    for (name, _), value in zip(axes, cell, strict=True):
        _set(data, name, value)
    where = " ".join(f"--sweep {name}={value}" for (name, _), value in zip(axes, cell,
                                                                            strict=True))
    return scenario_from_dict(data, source=where, resolved=True)


def _targets(data: dict[str, Any], name: str) -> list[tuple[Any, str]]:
    """The (container, key) pairs ``name`` addresses in ``data``."""
    parts = name.split(".")
    if parts[0] == "agents" and len(parts) >= 2:
        agents = data.get("agents", [])
        ids = [a["id"] for a in agents]
        if parts[1] in ids and len(parts) >= 3:
            pick, rest = [agents[ids.index(parts[1])]], parts[2:]
        else:
            pick, rest = agents, parts[1:]
        out = []
        for a in pick:
            out += _walk(a, rest, name)
        return out
    return _walk(data, parts, name)


def _walk(node: Any, parts: list[str], name: str) -> list[tuple[Any, str]]:
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            key: Any = int(part)
        elif isinstance(node, dict) and part in node:
            key = part
        else:
            raise ScenarioError(f"--sweep {name}: no field {'.'.join(parts[:k + 1])!r} in the "
                                "resolved scenario (see `coland scenario reference`)")
        if last:
            if isinstance(node[key], dict | list):
                raise ScenarioError(f"--sweep {name}: is a table, not a value")
            return [(node, key)]
        node = node[key]
    raise ScenarioError(f"--sweep {name}: empty name")


def _get(data: dict[str, Any], name: str) -> Any:
    node, key = _targets(data, name)[0]
    return node[key]


def _set(data: dict[str, Any], name: str, value: Any) -> None:
    for node, key in _targets(data, name):
        node[key] = value


def _parse(text: str, nominal: Any, name: str) -> Any:
    """``text`` as a value of the type of ``nominal``."""
    bad = ScenarioError(f"--sweep {name}: {text!r} is not a value of this field (its nominal "
                        f"value is {nominal!r})")
    if isinstance(nominal, bool):
        if text.lower() not in ("true", "false"):
            raise bad
        return text.lower() == "true"
    if isinstance(nominal, int | float):
        try:
            v = float(text)
        except ValueError:
            raise bad from None
        if not math.isfinite(v):
            raise ScenarioError(f"--sweep {name}: {text!r} is not a finite number")
        if isinstance(nominal, int):
            if v != int(v):
                raise ScenarioError(f"--sweep {name}: {text!r}: the field takes integers")
            return int(v)
        return v
    if isinstance(nominal, str):
        if not text:
            raise bad
        return text
    raise bad


__all__ = ["MAX_NAMES", "Axis", "apply_cell", "apply_sweep", "grid_cells", "parse_grid",
           "parse_sweep"]
