"""Export the two FIS: MATLAB Fuzzy Logic Toolbox ``.fis`` text and a JSON description.

The ``.fis`` layout (sections, ``gaussmf`` with σ first, the indexed rules) is described in
:mod:`coland.records.fis_format`; :mod:`coland.records.fis_read` reads the files back.

Exact round trip. Every number is written with ``repr(float)``, the shortest text that reads
back as the same double (MATLAB's parser rounds correctly too). The spans come back exactly from
the ``Range`` lines, but the σ/spacing ratios do not always: σ = ratio·spacing is rounded, and
for spacings below 1 several ratios give the same σ. So the exported file also carries the five
decision variables as comment lines ``% coland-param <name> = <value>`` at the top, before
``[System]``, which the import checks against the sets and then uses as they are.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from coland import __version__
from coland.controllers.fuzzy import spec
from coland.records.files import write_text_atomic
from coland.records.fis_format import PARAM_TAG, SYSTEM, check_vector, param_names, variables_of
from coland.records.rundir import write_json

#: What :func:`export_fis` writes: MATLAB ``.fis`` text or the JSON description.
FORMATS = ("fis", "json")
#: ``format`` and ``version`` of the JSON description.
JSON_FORMAT = "coland-fis"
JSON_VERSION = 1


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
    names = param_names(fis)
    lines = [f"% {fis.name}.fis: the '{fis.name}' fuzzy inference system of coland "
             f"{__version__} (MATLAB Fuzzy Logic Toolbox format: readfis('{fis.name}.fis')).",
             "% The coland-param lines are the exact decision variables of these sets; "
             "'coland fis import' checks them against the sets.",
             *(f"% {PARAM_TAG} {n} = {_num(v)}" for n, v in zip(names, b, strict=True)),
             "[System]", f"Name='{fis.name}'"]
    for key, value in SYSTEM.items():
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
                        "doc": v.doc} for v, x in zip(variables_of(fis), b, strict=True)],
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
    a = check_vector(x)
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


def _check_block(fis: spec.FisDef, block: np.ndarray) -> np.ndarray:
    b = np.asarray(block, dtype=float).reshape(-1)
    if b.shape != (5,):
        raise ValueError(f"{fis.name}: expected 5 parameters, got {np.shape(block)}")
    for v, value in zip(variables_of(fis), b, strict=True):
        if not (math.isfinite(value) and v.lower <= value <= v.upper):
            raise ValueError(f"{v.name}: must be a finite number in [{v.lower}, {v.upper}] "
                             f"(got {float(value)!r})")
    return b


def _num(v: float) -> str:
    return repr(float(v))


def _write_text(path: Path, text: str) -> None:
    """Write ``text`` atomically (:func:`.files.write_text_atomic`)."""
    write_text_atomic(path, text)


__all__ = ["FORMATS", "JSON_FORMAT", "JSON_VERSION", "export_fis", "to_fis_text",
           "to_json_document"]
