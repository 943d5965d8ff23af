"""The two FIS as MATLAB Fuzzy Logic Toolbox ``.fis`` files (export and import) and as JSON.

A ``.fis`` file is what MATLAB's ``readfis`` reads and ``writefis`` writes: a ``[System]``
section (Mamdani, min AND, max OR, min implication, max aggregation, centroid), one section per
input and output variable (``Range``, and ``MFk='label':'gaussmf',[sigma center]``: MATLAB's
``gaussmf`` takes σ first) and ``[Rules]`` in MATLAB's indexed syntax ``i j, o (weight) :
connection`` (1-based set indices, connection 1 = AND).

Exact round trip. Every number is written with ``repr(float)``, the shortest text that reads
back as the same double (MATLAB's parser rounds correctly too). The spans come back exactly from
the ``Range`` lines, but the σ/spacing ratios do not always: σ = ratio·spacing is rounded, and
for spacings below 1 several ratios give the same σ. So the exported file also carries the five
decision variables as comment lines ``% coland-param <name> = <value>`` at the top, before
``[System]`` (``readfis`` skips lines that start with ``%``). On import those values are used
only after checking that sampling them (:func:`spec.sample`) reproduces the file's ranges,
centers and σ bit for bit; a file whose sets were edited by hand while the comment stayed is an
error. A file without the comment (e.g. re-saved by MATLAB's ``writefis``, which drops comments
and prints 15 significant digits) is accepted when it describes one of our systems to a relative
1e-9; its ratios are then the doubles that reproduce σ exactly when there is one, else σ/spacing.

Anything that is not one of our two systems (other set counts or shapes, uneven or asymmetric
centers, several σ in a variable, inputs with different σ ratios, other operators, another rule
table) raises :class:`FisFormatError`, naming the line and the field.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coland import __version__
from coland.controllers.fuzzy import spec
from coland.records.files import read_user_file, write_text_atomic
from coland.records.rundir import write_json

FORMATS = ("fis", "json")
JSON_FORMAT = "coland-fis"
JSON_VERSION = 1

#: ``[System]`` keys and the values our systems have (Name is checked separately).
_SYSTEM = {"Type": "mamdani", "Version": 2.0, "NumInputs": 2, "NumOutputs": 1,
           "NumRules": spec.N_IN * spec.N_IN, "AndMethod": "min", "OrMethod": "max",
           "ImpMethod": "min", "AggMethod": "max", "DefuzzMethod": "centroid"}
_SECTIONS = ("System", "Input1", "Input2", "Output1", "Rules")
#: Relative tolerance for files without the coland-param comment (MATLAB prints %.15g).
_RTOL = 1e-9

_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_NUM_RE = re.compile(rf"^{_NUM}$")
_SECTION_RE = re.compile(r"^\[(\w+)\]$")
_MF_RE = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE_RE = re.compile(rf"^(\d+)\s+(\d+)\s*,\s*(\d+)\s*\(\s*({_NUM})\s*\)\s*:\s*(\d+)$")
_PARAM_TAG = "coland-param"
_PARAM_RE = re.compile(rf"^%\s*{_PARAM_TAG}\s+(\w+)\s*=\s*(\S+)$")


class FisFormatError(ValueError):
    """A ``.fis`` file that is not one of our two systems; the message names line and field."""


# ----------------------------------------------------------------------------------- export --

def to_fis_text(fis: spec.FisDef, block: np.ndarray) -> str:
    """The MATLAB ``.fis`` text of ``fis`` with one 5-parameter row.

    Args:
        fis: :data:`spec.TVC` or :data:`spec.ELEVATOR`.
        block: (span 1, span 2, span out, input σ ratio, output σ ratio), shape (5,) or (1, 5),
            inside the bounds of :data:`spec.VARIABLES`.

    Raises:
        ValueError: If ``block`` has the wrong shape or a value outside the bounds.
    """
    b = _check_block(fis, block)
    s = spec.sample(fis, b[None, :])
    names = _names(fis)
    lines = [f"% {fis.name}.fis: the '{fis.name}' fuzzy inference system of coland "
             f"{__version__} (MATLAB Fuzzy Logic Toolbox format: readfis('{fis.name}.fis')).",
             "% The coland-param lines are the exact decision variables of these sets; "
             "'coland fis import' checks them against the sets.",
             *(f"% {_PARAM_TAG} {n} = {_num(v)}" for n, v in zip(names, b, strict=True)),
             "[System]", f"Name='{fis.name}'"]
    for key, value in _SYSTEM.items():
        lines.append(f"{key}={value:.1f}" if key == "Version" else
                     f"{key}='{value}'" if isinstance(value, str) else f"{key}={value}")
    variables = (("Input1", fis.inputs[0], b[0], s.centers1[0], s.sigma1[0], spec.IN_LABELS),
                 ("Input2", fis.inputs[1], b[1], s.centers2[0], s.sigma2[0], spec.IN_LABELS),
                 ("Output1", fis.output, b[2], s.centerso[0], s.sigmao[0], spec.OUT_LABELS))
    for section, name, span, centers, sigma, labels in variables:
        lines += ["", f"[{section}]", f"Name='{name}'", f"Range=[{_num(-span)} {_num(span)}]",
                  f"NumMFs={len(labels)}"]
        lines += [f"MF{m + 1}='{lab}':'gaussmf',[{_num(sigma)} {_num(c)}]"
                  for m, (lab, c) in enumerate(zip(labels, centers, strict=True))]
    lines += ["", "[Rules]"]
    lines += [f"{i + 1} {j + 1}, {fis.rules[i, j] + 1} (1) : 1"
              for i in range(spec.N_IN) for j in range(spec.N_IN)]
    return "\n".join(lines) + "\n"


def to_json_document(fis: spec.FisDef, block: np.ndarray) -> dict[str, Any]:
    """The full JSON description of ``fis`` with one 5-parameter row (what ``fmt="json"``
    writes): operators, the 5 parameters with names, bounds and meaning, every variable with its
    range and sets (label, center, σ), and the 49 rules as label triples."""
    b = _check_block(fis, block)
    s = spec.sample(fis, b[None, :])
    variables = [(fis.inputs[0], b[0], s.centers1[0], s.sigma1[0], spec.IN_LABELS,
                  fis.n_points_in),
                 (fis.inputs[1], b[1], s.centers2[0], s.sigma2[0], spec.IN_LABELS,
                  fis.n_points_in),
                 (fis.output, b[2], s.centerso[0], s.sigmao[0], spec.OUT_LABELS,
                  fis.n_points_out)]
    desc = [{"name": name, "range": [float(-span), float(span)], "n_points": int(n_points),
             "sets": [{"label": lab, "type": "gaussmf", "center": float(c),
                       "sigma": float(sigma)} for lab, c in zip(labels, centers, strict=True)]}
            for name, span, centers, sigma, labels, n_points in variables]
    return {
        "format": JSON_FORMAT, "version": JSON_VERSION, "name": fis.name, "type": "mamdani",
        "membership": "gaussmf: exp(-(x - center)^2 / (2 sigma^2))",
        "methods": {"and": "min", "or": "max", "implication": "min", "aggregation": "max",
                    "defuzzification": "centroid"},
        "parameters": [{"name": v.name, "value": float(x), "lower": v.lower, "upper": v.upper,
                        "doc": v.doc} for v, x in zip(_variables(fis), b, strict=True)],
        "inputs": desc[:2], "output": desc[2],
        "rules": [[spec.IN_LABELS[i], spec.IN_LABELS[j], spec.OUT_LABELS[fis.rules[i, j]]]
                  for i in range(spec.N_IN) for j in range(spec.N_IN)],
    }


def export_fis(x: np.ndarray, out_dir: str | Path, fmt: str = "fis") -> list[Path]:
    """Write both FIS of the 10-vector ``x`` into ``out_dir`` (created if missing).

    Writes ``tvc.fis`` and ``elevator.fis`` (``fmt="fis"``) or ``tvc.json`` and
    ``elevator.json`` (``fmt="json"``), each atomically; existing files are replaced.

    Returns:
        The written paths, TVC first.

    Raises:
        ValueError: For an unknown ``fmt`` or an invalid ``x``.
        OSError: If the folder or a file cannot be written.
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    a = _check_vector(x)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    blocks = spec.split(a[None, :])
    paths = []
    for fis in spec.SYSTEMS:
        path = out / f"{fis.name}.{fmt}"
        if fmt == "fis":
            _write_text(path, to_fis_text(fis, blocks[fis.name][0]))
        else:
            write_json(to_json_document(fis, blocks[fis.name][0]), path)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------------- import --

def from_fis_text(text: str, source: str = "<text>") -> tuple[spec.FisDef, np.ndarray]:
    """Parse a ``.fis`` text and recover which of our systems it is and its 5 parameters.

    Args:
        text: The file's content.
        source: Name used at the start of error messages (the file path).

    Returns:
        The matching :data:`spec.SYSTEMS` entry (identified by ``Name``) and its block (5,):
        bit-identical to the exported one when the coland-param comment is present.

    Raises:
        FisFormatError: If the text is not one of our two systems, naming the line and field.
    """
    try:
        return _parse(text)
    except FisFormatError as exc:
        raise FisFormatError(f"{source}: {exc}") from None


def read_fis(path: str | Path) -> tuple[spec.FisDef, np.ndarray]:
    """:func:`from_fis_text` of a file; a missing or unreadable file is a FisFormatError."""
    text = read_user_file(Path(path), ".fis file", "a .fis file", FisFormatError)
    return from_fis_text(text, source=str(path))


def import_fis(paths: Sequence[str | Path], base: np.ndarray | None = None) -> np.ndarray:
    """The 10-vector of the ``.fis`` files in ``paths`` (each FIS identified by its Name).

    Args:
        paths: One or two files: ``tvc`` and/or ``elevator`` systems, in any order.
        base: 10-vector supplying the block of a system that is not among ``paths``; without
            it both systems must be given.

    Raises:
        FisFormatError: For a malformed file, a system given twice or missing (without
            ``base``), or a vector outside the spec bounds.
    """
    if not 1 <= len(paths) <= len(spec.SYSTEMS):
        raise FisFormatError(f"expected 1 or {len(spec.SYSTEMS)} .fis files, got {len(paths)}")
    found: dict[str, tuple[Path, np.ndarray]] = {}
    for p in paths:
        fis, block = read_fis(p)
        if fis.name in found:
            raise FisFormatError(f"{p}: a second '{fis.name}' system (the first is in "
                                 f"{found[fis.name][0]}); give one tvc and one elevator file")
        found[fis.name] = (Path(p), block)
    x = np.full(len(spec.NAMES), np.nan) if base is None else _check_vector(base).copy()
    for fis in spec.SYSTEMS:
        if fis.name in found:
            x[_indices(fis)] = found[fis.name][1]
        elif base is None:
            raise FisFormatError(f"no '{fis.name}' system among "
                                 f"{', '.join(str(p) for p in paths)} (a file is identified by "
                                 f"its [System] Name='{fis.name}')")
    return x


# ---------------------------------------------------------------------------------- helpers --

def _names(fis: spec.FisDef) -> tuple[str, ...]:
    return tuple(v.name for v in _variables(fis))


def _variables(fis: spec.FisDef) -> tuple[spec.Variable, ...]:
    return tuple(spec.VARIABLES[k] for k in _indices(fis))


def _indices(fis: spec.FisDef) -> np.ndarray:
    """Positions of this system's 5 variables in the 10-vector (from :func:`spec.split`)."""
    return spec.split(np.arange(len(spec.VARIABLES))[None, :])[fis.name][0]


def _check_block(fis: spec.FisDef, block: np.ndarray) -> np.ndarray:
    b = np.asarray(block, dtype=float).reshape(-1)
    if b.shape != (5,):
        raise ValueError(f"{fis.name}: expected 5 parameters, got {np.shape(block)}")
    for v, value in zip(_variables(fis), b, strict=True):
        if not (math.isfinite(value) and v.lower <= value <= v.upper):
            raise ValueError(f"{v.name}: must be a finite number in [{v.lower}, {v.upper}] "
                             f"(got {float(value)!r})")
    return b


def _check_vector(x: np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 2 and a.shape[0] == 1:
        a = a[0]
    if a.shape != (len(spec.NAMES),):
        raise ValueError(f"expected {len(spec.NAMES)} fuzzy parameters, got shape {a.shape}")
    return spec.check_vector(a)[0]


def _num(v: float) -> str:
    return repr(float(v))


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` atomically (:func:`.files.write_text_atomic`)."""
    write_text_atomic(path, text)


# ----------------------------------------------------------------------------------- parser --

@dataclass(frozen=True)
class _Entry:
    line: int
    key: str
    value: str


@dataclass(frozen=True)
class _Var:
    """One parsed variable section: its span and, per set, (line, center, sigma)."""

    section: str
    range_line: int
    span: float
    sets: tuple[tuple[int, float, float], ...]


def _fail(line: int, what: str) -> FisFormatError:
    return FisFormatError(f"line {line}: {what}" if line else what)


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
            if re.match(rf"^%\s*{_PARAM_TAG}\b", line):
                params.append((no, line))
            continue
        m = _SECTION_RE.match(line)
        if m:
            current = m.group(1)
            if current not in _SECTIONS:
                raise _fail(no, f"unknown section [{current}] (expected "
                                f"{', '.join(f'[{s}]' for s in _SECTIONS)})")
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
    for name in _SECTIONS:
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


def _parse(text: str) -> tuple[spec.FisDef, np.ndarray]:
    sections, starts, params = _split_sections(text)
    fis = _parse_system(sections["System"], starts["System"])
    in1 = _parse_var(sections["Input1"], "Input1", starts["Input1"], fis.inputs[0], spec.IN_LABELS)
    in2 = _parse_var(sections["Input2"], "Input2", starts["Input2"], fis.inputs[1], spec.IN_LABELS)
    out = _parse_var(sections["Output1"], "Output1", starts["Output1"], fis.output,
                     spec.OUT_LABELS)
    _parse_rules(fis, sections["Rules"], starts["Rules"])
    comment = _parse_params(fis, params)
    block = _exact_block(fis, comment, (in1, in2, out)) if comment is not None else \
        _recovered_block(fis, (in1, in2, out))
    for v, value in zip(_variables(fis), block, strict=True):
        if not v.lower <= value <= v.upper:
            raise FisFormatError(f"{v.name} = {float(value)!r} (from the sets) is outside the "
                                 f"bounds [{v.lower}, {v.upper}] of spec.VARIABLES")
    return fis, block


def _parse_system(entries: list[_Entry], start: int) -> spec.FisDef:
    kv = _keyed(entries, "System", start, ("Name", *_SYSTEM))
    name = _string(kv["Name"], "System")
    systems = {f.name: f for f in spec.SYSTEMS}
    if name not in systems:
        raise _fail(kv["Name"].line, f"[System] Name: expected one of "
                                     f"{', '.join(map(repr, systems))}, got {name!r}")
    for key, want in _SYSTEM.items():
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
               labels: tuple[str, ...]) -> _Var:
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
    return _Var(section, kv["Range"].line, rng[1], tuple(sets))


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
    names = _names(fis)
    found: dict[str, tuple[int, float]] = {}
    for no, line in params:
        m = _PARAM_RE.match(line)
        if not m:
            raise _fail(no, f"expected '% {_PARAM_TAG} <name> = <number>', got {line[:60]!r}")
        name, text = m.group(1), m.group(2)
        if name not in names:
            raise _fail(no, f"{_PARAM_TAG} {name}: not a parameter of the '{fis.name}' system "
                            f"(expected {', '.join(names)})")
        if name in found:
            raise _fail(no, f"{_PARAM_TAG} {name}: given twice (first on line {found[name][0]})")
        if not _NUM_RE.match(text):
            raise _fail(no, f"{_PARAM_TAG} {name}: expected a finite number, got {text!r}")
        found[name] = (no, float(text))
    for name in names:
        if name not in found:
            raise _fail(params[0][0], f"{_PARAM_TAG} {name}: missing (give all five "
                                      f"{_PARAM_TAG} lines or none)")
    return [found[n] for n in names]


def _sampled_sets(fis: spec.FisDef, block: np.ndarray) -> tuple[tuple[np.ndarray, float], ...]:
    s = spec.sample(fis, block[None, :])
    return ((s.centers1[0], float(s.sigma1[0])), (s.centers2[0], float(s.sigma2[0])),
            (s.centerso[0], float(s.sigmao[0])))


def _exact_block(fis: spec.FisDef, comment: list[tuple[int, float]],
                 variables: tuple[_Var, _Var, _Var]) -> np.ndarray:
    """The comment's block, after checking that it reproduces the file's sets bit for bit."""
    block = np.array([v for _, v in comment])
    want = block.tolist()  # Python floats, for messages
    names = _names(fis)
    hint = (f"; the sets and the {_PARAM_TAG} lines disagree (edited by hand?): delete the "
            f"% {_PARAM_TAG} lines to import the sets as they are")
    for k, var in enumerate(variables):
        if var.span != block[k]:
            raise _fail(var.range_line, f"[{var.section}] Range: span {var.span!r} differs from "
                                        f"{_PARAM_TAG} {names[k]} = {want[k]!r} (line "
                                        f"{comment[k][0]}){hint}")
    for var, (centers, sigma) in zip(variables, _sampled_sets(fis, block), strict=True):
        for m, (line, c, sg) in enumerate(var.sets):
            if sg != sigma or c != centers[m]:
                raise _fail(line, f"[{var.section}] MF{m + 1}: [sigma center] = [{sg!r} {c!r}] "
                                  f"differs from the [{sigma!r} {float(centers[m])!r}] that the "
                                  f"{_PARAM_TAG} lines give{hint}")
    return block


def _recovered_block(fis: spec.FisDef, variables: tuple[_Var, _Var, _Var]) -> np.ndarray:
    """Spans from the ranges, ratios from σ/spacing (exact when some double reproduces σ)."""
    spacings = []
    for var in variables:
        half = (len(var.sets) - 1) // 2
        spacing = var.span / half
        for m, (line, c, _) in enumerate(var.sets):
            want = spacing * (m - half)
            if abs(c - want) > _RTOL * var.span:
                raise _fail(line, f"[{var.section}] MF{m + 1}: center {c!r}, expected {want!r}: "
                                  f"our sets are evenly spaced, span*k/{half} over the Range")
        spacings.append(spacing)
    sig = [var.sets[0][2] for var in variables]
    r_in = _ratio([(sig[0], spacings[0]), (sig[1], spacings[1])], variables[1])
    r_out = _ratio([(sig[2], spacings[2])], variables[2])
    block = np.array([variables[0].span, variables[1].span, variables[2].span, r_in, r_out])
    for var, (_, sigma) in zip(variables, _sampled_sets(fis, block), strict=True):
        line, _, sg = var.sets[0]
        if abs(sg - sigma) > _RTOL * sigma:
            raise _fail(line, f"[{var.section}] MF1: sigma {sg!r} does not match the recovered "
                              f"ratio ({sigma!r})")
    return block


def _ratio(pairs: list[tuple[float, float]], last: _Var) -> float:
    """The ratio r with r·spacing == σ for every (σ, spacing) pair, nearest σ/spacing of the
    first; else (rounded files) the mean of σ/spacing, which must agree to 1e-9."""
    q = pairs[0][0] / pairs[0][1]
    candidates = [q]
    up = down = q
    for _ in range(4):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        candidates += [up, down]
    for r in candidates:
        if all(r * spacing == sigma for sigma, spacing in pairs):
            return r
    qs = [sigma / spacing for sigma, spacing in pairs]
    if max(qs) - min(qs) > _RTOL * max(qs):
        raise _fail(last.sets[0][0], f"[{last.section}]: sigma/spacing {qs[-1]!r} differs from "
                                     f"input 1's {qs[0]!r} (the inputs share one sigma ratio)")
    return float(np.mean(qs))


__all__ = ["FORMATS", "FisFormatError", "export_fis", "from_fis_text", "import_fis",
           "read_fis", "to_fis_text", "to_json_document"]
