"""Import the two FIS from MATLAB ``.fis`` files: the decision variables a file describes.

:mod:`coland.records.fis_parse` checks the text; this module recovers the five decision
variables of the system from its fields and assembles the 10-vector from one or two files
(:mod:`coland.records.fis_write` writes them).

A file written by coland carries its five decision variables as ``% coland-param <name> =
<value>`` comment lines. Those values are used only after checking that sampling them
(:func:`spec.sample`) reproduces the file's ranges, centers and σ bit for bit, so the round trip
is exact; a file whose sets were edited by hand while the comment stayed is an error. A file
without the comment (e.g. re-saved by MATLAB's ``writefis``, which drops comments and prints 15
significant digits) is accepted when it describes one of our systems to a relative 1e-9; its
ratios are then the doubles that reproduce σ exactly when there is one, else σ/spacing.

Anything that is not one of our two systems (other set counts or shapes, uneven or asymmetric
centers, several σ in a variable, inputs with different σ ratios, other operators, another rule
table) raises :class:`FisFormatError`, naming the line and the field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from coland.controllers.fuzzy import spec
from coland.records.files import read_user_file
from coland.records.fis_format import (
    PARAM_TAG,
    FisFormatError,
    check_vector,
    indices_of,
    param_names,
    variables_of,
)
from coland.records.fis_format import format_error as _fail
from coland.records.fis_parse import ParsedVar, parse_fis

#: Relative tolerance for files without the coland-param comment (MATLAB prints %.15g).
_RTOL = 1e-9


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
    x = np.full(len(spec.NAMES), np.nan) if base is None else check_vector(base).copy()
    for fis in spec.SYSTEMS:
        if fis.name in found:
            x[indices_of(fis)] = found[fis.name][1]
        elif base is None:
            raise FisFormatError(f"no '{fis.name}' system among "
                                 f"{', '.join(str(p) for p in paths)} (a file is identified by "
                                 f"its [System] Name='{fis.name}')")
    return x


def _parse(text: str) -> tuple[spec.FisDef, np.ndarray]:
    parsed = parse_fis(text)
    fis, variables = parsed.fis, parsed.variables
    block = _exact_block(fis, parsed.comment, variables) if parsed.comment is not None else \
        _recovered_block(fis, variables)
    for v, value in zip(variables_of(fis), block, strict=True):
        if not v.lower <= value <= v.upper:
            raise FisFormatError(f"{v.name} = {float(value)!r} (from the sets) is outside the "
                                 f"bounds [{v.lower}, {v.upper}] of spec.VARIABLES")
    return fis, block


def _sampled_sets(fis: spec.FisDef, block: np.ndarray) -> tuple[tuple[np.ndarray, float], ...]:
    s = spec.sample(fis, block[None, :])
    return ((s.centers1[0], float(s.sigma1[0])), (s.centers2[0], float(s.sigma2[0])),
            (s.centerso[0], float(s.sigmao[0])))


def _exact_block(fis: spec.FisDef, comment: list[tuple[int, float]],
                 variables: tuple[ParsedVar, ParsedVar, ParsedVar]) -> np.ndarray:
    """The comment's block, after checking that it reproduces the file's sets bit for bit."""
    block = np.array([v for _, v in comment])
    want = block.tolist()  # Python floats, for messages
    names = param_names(fis)
    hint = (f"; the sets and the {PARAM_TAG} lines disagree (edited by hand?): delete the "
            f"% {PARAM_TAG} lines to import the sets as they are")
    for k, var in enumerate(variables):
        if var.span != block[k]:
            raise _fail(var.range_line, f"[{var.section}] Range: span {var.span!r} differs from "
                                        f"{PARAM_TAG} {names[k]} = {want[k]!r} (line "
                                        f"{comment[k][0]}){hint}")
    for var, (centers, sigma) in zip(variables, _sampled_sets(fis, block), strict=True):
        for m, (line, c, sg) in enumerate(var.sets):
            if sg != sigma or c != centers[m]:
                raise _fail(line, f"[{var.section}] MF{m + 1}: [sigma center] = [{sg!r} {c!r}] "
                                  f"differs from the [{sigma!r} {float(centers[m])!r}] that the "
                                  f"{PARAM_TAG} lines give{hint}")
    return block


def _recovered_block(fis: spec.FisDef, variables: tuple[ParsedVar, ParsedVar, ParsedVar]
                     ) -> np.ndarray:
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


def _ratio(pairs: list[tuple[float, float]], last: ParsedVar) -> float:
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


__all__ = ["FisFormatError", "from_fis_text", "import_fis", "read_fis"]
