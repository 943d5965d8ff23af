"""Parse a ``.fis`` text into the fields of one of our two systems, checking every line.

Reads the layout described in :mod:`coland.records.fis_format`: the ``[System]`` values, the
three variable sections (symmetric ``Range``, the set labels in order, ``gaussmf`` with one σ
per variable), the full 7 × 7 rule table of the system and the optional coland-param comment
lines. Anything else raises :class:`~coland.records.fis_format.FisFormatError` naming the line
and the field. Turning the fields into decision variables is :mod:`coland.records.fis_read`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from coland.controllers.fuzzy import spec
from coland.records.fis_format import (
    PARAM_TAG,
    SECTIONS,
    SYSTEM,
    FisFormatError,
    param_names,
)
from coland.records.fis_format import format_error as _fail

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NUM_RE = re.compile(rf"^{_NUM}$")
_SECTION_RE = re.compile(r"^\[(\w+)\]$")
_MF_RE = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE_RE = re.compile(rf"^(\d+)\s+(\d+)\s*,\s*(\d+)\s*\(\s*({_NUM})\s*\)\s*:\s*(\d+)$")
_PARAM_RE = re.compile(rf"^%\s*{PARAM_TAG}\s+(\w+)\s*=\s*(\S+)$")


@dataclass(frozen=True)
class _Entry:
    line: int
    key: str
    value: str


@dataclass(frozen=True)
class ParsedVar:
    """One parsed variable section: its span and, per set, (line, center, sigma)."""

    section: str
    range_line: int
    span: float
    sets: tuple[tuple[int, float, float], ...]


@dataclass(frozen=True)
class ParsedFis:
    """A checked ``.fis`` text: which system, its variables (Input1, Input2, Output1) and the
    coland-param values as (line, value) in spec order, or None without the comment."""

    fis: spec.FisDef
    variables: tuple[ParsedVar, ParsedVar, ParsedVar]
    comment: list[tuple[int, float]] | None


def parse_fis(text: str) -> ParsedFis:
    """Split and check ``text`` (see the module docstring).

    Raises:
        FisFormatError: If the text is not one of our two systems, naming the line and field.
    """
    sections, starts, params = _split_sections(text)
    fis = _parse_system(sections["System"], starts["System"])
    in1 = _parse_var(sections["Input1"], "Input1", starts["Input1"], fis.inputs[0], spec.IN_LABELS)
    in2 = _parse_var(sections["Input2"], "Input2", starts["Input2"], fis.inputs[1], spec.IN_LABELS)
    out = _parse_var(sections["Output1"], "Output1", starts["Output1"], fis.output,
                     spec.OUT_LABELS)
    _parse_rules(fis, sections["Rules"], starts["Rules"])
    return ParsedFis(fis, (in1, in2, out), _parse_params(fis, params))


def _split_sections(text: str) -> tuple[dict[str, list[_Entry]], dict[str, int],
                                        list[tuple[int, str]]]:
    sections: dict[str, list[_Entry]] = {}
    starts: dict[str, int] = {}
    params: list[tuple[int, str]] = []
    current: str | None = None
    for no, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("%"):
            if re.match(rf"^%\s*{PARAM_TAG}\b", line):
                params.append((no, line))
            continue
        m = _SECTION_RE.match(line)
        if m:
            current = m.group(1)
            if current not in SECTIONS:
                raise _fail(no, f"unknown section [{current}] (expected "
                                f"{', '.join(f'[{s}]' for s in SECTIONS)})")
            if current in sections:
                raise _fail(no, f"section [{current}] appears twice")
            sections[current] = []
            starts[current] = no
            continue
        if current is None:
            hint = " (this looks like JSON; import reads .fis files)" if line[0] in "{[" else ""
            raise _fail(no, f"expected [System] first, got {line[:40]!r}{hint}")
        if current == "Rules":
            sections[current].append(_Entry(no, "", line))
            continue
        key, eq, value = line.partition("=")
        if not eq:
            raise _fail(no, f"[{current}]: expected key=value, got {line[:40]!r}")
        sections[current].append(_Entry(no, key.strip(), value.strip()))
    for name in SECTIONS:
        if name not in sections:
            raise FisFormatError(f"missing section [{name}]")
    return sections, starts, params


def _keyed(entries: list[_Entry], section: str, start: int, expected: Iterable[str]
           ) -> dict[str, _Entry]:
    out: dict[str, _Entry] = {}
    wanted = list(expected)
    for e in entries:
        if e.key not in wanted:
            raise _fail(e.line, f"[{section}] {e.key}: unknown key (expected "
                                f"{', '.join(wanted)})")
        if e.key in out:
            raise _fail(e.line, f"[{section}] {e.key}: given twice (first on line "
                                f"{out[e.key].line})")
        out[e.key] = e
    for key in wanted:
        if key not in out:
            raise _fail(start, f"[{section}]: missing key {key}")
    return out


def _string(e: _Entry, section: str) -> str:
    v = e.value
    if len(v) < 2 or v[0] != "'" or v[-1] != "'" or "'" in v[1:-1]:
        raise _fail(e.line, f"[{section}] {e.key}: expected a quoted string like 'name', "
                            f"got {v!r}")
    return v[1:-1]


def _number(text: str, e: _Entry, what: str) -> float:
    if not _NUM_RE.match(text):
        raise _fail(e.line, f"{what}: expected a finite number, got {text!r}")
    return float(text)


def _vector(e: _Entry, section: str) -> list[float]:
    v = e.value
    if not (v.startswith("[") and v.endswith("]")):
        raise _fail(e.line, f"[{section}] {e.key}: expected [lo hi], got {v!r}")
    return [_number(t, e, f"[{section}] {e.key}") for t in v[1:-1].replace(",", " ").split()]


def _parse_system(entries: list[_Entry], start: int) -> spec.FisDef:
    kv = _keyed(entries, "System", start, ("Name", *SYSTEM))
    name = _string(kv["Name"], "System")
    systems = {f.name: f for f in spec.SYSTEMS}
    if name not in systems:
        raise _fail(kv["Name"].line, f"[System] Name: expected one of "
                                     f"{', '.join(map(repr, systems))}, got {name!r}")
    for key, want in SYSTEM.items():
        e = kv[key]
        if isinstance(want, str):
            got: Any = _string(e, "System")
        else:
            got = _number(e.value, e, f"[System] {key}")
        if got != want:
            shown = repr(got) if isinstance(want, str) else e.value
            raise _fail(e.line, f"[System] {key}: expected {want!r}, got {shown}")
    return systems[name]


def _parse_var(entries: list[_Entry], section: str, start: int, name: str,
               labels: tuple[str, ...]) -> ParsedVar:
    n = len(labels)
    for e in entries:  # checked first: a wrong count would otherwise show as a missing MF key
        if e.key == "NumMFs" and _number(e.value, e, f"[{section}] NumMFs") != n:
            raise _fail(e.line, f"[{section}] NumMFs: expected {n}, got {e.value}")
    kv = _keyed(entries, section, start, ("Name", "Range", "NumMFs",
                                          *(f"MF{m + 1}" for m in range(n))))
    got = _string(kv["Name"], section)
    if got != name:
        raise _fail(kv["Name"].line, f"[{section}] Name: expected {name!r}, got {got!r}")
    e = kv["Range"]
    rng = _vector(e, section)
    if len(rng) != 2 or not rng[1] > 0 or rng[0] != -rng[1]:
        raise _fail(e.line, f"[{section}] Range: expected a symmetric [-span span] with span > 0,"
                            f" got {e.value}")
    sets = []
    for m, label in enumerate(labels):
        e = kv[f"MF{m + 1}"]
        mm = _MF_RE.match(e.value)
        if not mm:
            raise _fail(e.line, f"[{section}] {e.key}: expected 'label':'gaussmf',[sigma center]"
                                f", got {e.value!r}")
        if mm.group(1) != label:
            raise _fail(e.line, f"[{section}] {e.key}: expected set label {label!r}, got "
                                f"{mm.group(1)!r}")
        if mm.group(2) != "gaussmf":
            raise _fail(e.line, f"[{section}] {e.key}: expected type 'gaussmf', got "
                                f"{mm.group(2)!r}")
        p = [_number(t, e, f"[{section}] {e.key}") for t in mm.group(3).replace(",", " ").split()]
        if len(p) != 2 or not p[0] > 0:
            raise _fail(e.line, f"[{section}] {e.key}: expected [sigma center] with sigma > 0, "
                                f"got [{mm.group(3)}]")
        sets.append((e.line, p[1], p[0]))
    sigma0 = sets[0][2]
    for line, _, sigma in sets[1:]:
        if sigma != sigma0:
            raise _fail(line, f"[{section}]: sigma {sigma!r} differs from MF1's {sigma0!r} "
                              "(our systems have one sigma per variable)")
    return ParsedVar(section, kv["Range"].line, rng[1], tuple(sets))


def _parse_rules(fis: spec.FisDef, entries: list[_Entry], start: int) -> None:
    seen: dict[tuple[int, int], int] = {}
    for e in entries:
        m = _RULE_RE.match(e.value)
        if not m:
            raise _fail(e.line, f"[Rules]: expected 'i j, o (1) : 1' (1-based set indices), got"
                                f" {e.value!r}")
        i, j, o, conn = int(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(5))
        if not (1 <= i <= spec.N_IN and 1 <= j <= spec.N_IN and 1 <= o <= spec.N_OUT):
            raise _fail(e.line, f"[Rules]: set indices must be 1..{spec.N_IN}, 1..{spec.N_IN}, "
                                f"1..{spec.N_OUT} (no 0 = don't care, no negation), got "
                                f"{e.value!r}")
        if float(m.group(4)) != 1.0:
            raise _fail(e.line, f"[Rules]: weight must be 1, got {m.group(4)}")
        if conn != 1:
            raise _fail(e.line, f"[Rules]: connection must be 1 (AND), got {conn}")
        if (i, j) in seen:
            raise _fail(e.line, f"[Rules]: a second rule for {spec.IN_LABELS[i - 1]}, "
                                f"{spec.IN_LABELS[j - 1]} (first on line {seen[i, j]})")
        seen[i, j] = e.line
        want = int(fis.rules[i - 1, j - 1]) + 1
        if o != want:
            raise _fail(e.line, f"[Rules]: {spec.IN_LABELS[i - 1]}, {spec.IN_LABELS[j - 1]} -> "
                                f"{spec.OUT_LABELS[o - 1]} (set {o}), expected "
                                f"{spec.OUT_LABELS[want - 1]} (set {want}) of the diagonal rule "
                                "base")
    n = spec.N_IN * spec.N_IN
    if len(seen) != n:
        missing = next((i, j) for i in range(1, spec.N_IN + 1) for j in range(1, spec.N_IN + 1)
                       if (i, j) not in seen)
        raise _fail(start, f"[Rules]: {len(seen)} rules, expected {n} (e.g. no rule for "
                           f"{spec.IN_LABELS[missing[0] - 1]}, "
                           f"{spec.IN_LABELS[missing[1] - 1]})")


def _parse_params(fis: spec.FisDef, params: list[tuple[int, str]]
                  ) -> list[tuple[int, float]] | None:
    if not params:
        return None
    names = param_names(fis)
    found: dict[str, tuple[int, float]] = {}
    for no, line in params:
        m = _PARAM_RE.match(line)
        if not m:
            raise _fail(no, f"expected '% {PARAM_TAG} <name> = <number>', got {line[:60]!r}")
        name, text = m.group(1), m.group(2)
        if name not in names:
            raise _fail(no, f"{PARAM_TAG} {name}: not a parameter of the '{fis.name}' system "
                            f"(expected {', '.join(names)})")
        if name in found:
            raise _fail(no, f"{PARAM_TAG} {name}: given twice (first on line {found[name][0]})")
        if not _NUM_RE.match(text):
            raise _fail(no, f"{PARAM_TAG} {name}: expected a finite number, got {text!r}")
        found[name] = (no, float(text))
    for name in names:
        if name not in found:
            raise _fail(params[0][0], f"{PARAM_TAG} {name}: missing (give all five "
                                      f"{PARAM_TAG} lines or none)")
    return [found[n] for n in names]


__all__ = ["ParsedFis", "ParsedVar", "parse_fis"]
