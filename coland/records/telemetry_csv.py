"""The telemetry CSV file format: written so that reading it back restores every float64 bit.

Files are plain CSV (header line, ``\\n`` line endings, UTF-8). Floats are written in their
shortest round-trip representation, so :func:`read_telemetry` restores every float64 bit for bit,
including ``NaN``, ``inf`` and ``-0.0``; the same frame always gives the same bytes. The columns
and their units are :mod:`coland.harness.telemetry`'s.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from coland.harness.telemetry import COLUMNS, INT_COLUMNS, STR_COLUMNS, as_int64, canonical_columns
from coland.records.files import decode_utf8

_NA_TOKENS: list[str] = ["NaN", "nan", ""]
_STR_DTYPE = "str"  # the default string dtype of the installed pandas
# pandas >= 3 parses floats exactly by default (and deprecates float_precision); pandas 2 needs
# the "round_trip" parser, its default "high" parser can be off by one ulp.
_READ_KWARGS: dict[str, str] = (
    {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
)


class TelemetryError(ValueError):
    """A telemetry file or table does not follow the schema."""


def write_csv(df: pd.DataFrame, path: Path) -> None:
    """Write a telemetry table as CSV that :func:`read_telemetry` restores exactly.

    Columns are written in canonical order (core columns, extra columns in the frame's order,
    then ``status``). Floats use their shortest round-trip repr, ``NaN`` is written as ``NaN``,
    lines end in ``\\n``; the output depends only on the frame, so equal frames give equal bytes.

    Args:
        df: Telemetry table with at least the :data:`COLUMNS`.
        path: Destination file.

    Raises:
        TelemetryError: If columns are missing or an integer column holds non-integral values.
    """
    _check_columns(list(df.columns), str(path))
    extras = [c for c in df.columns if c not in COLUMNS]
    out = _coerce(df[list(canonical_columns(extras))], str(path))
    out.to_csv(path, index=False, lineterminator="\n", na_rep="NaN", encoding="utf-8")


def read_telemetry(path: Path) -> pd.DataFrame:
    """Read a telemetry CSV written by :func:`write_csv`, validating the header.

    Args:
        path: Telemetry CSV file.

    Returns:
        The table with columns in file order and dtypes restored (``tick``/``wow`` int64,
        ``agent``/``status`` strings, every other column float64).

    Raises:
        TelemetryError: If the file is empty, not UTF-8, truncated (it does not end with a
            newline: :func:`write_csv` ends every line with one), the header lacks required
            columns or repeats a column, a line has the wrong number of values, or a value
            cannot be parsed with its column's type. The message names the file and, for the
            last three, the line.
        OSError: If the file cannot be read.
    """
    source = str(path)
    data = Path(path).read_bytes()
    if not data.strip():
        raise TelemetryError(f"{source}: empty file, expected a header line")
    text = decode_utf8(data, source, "a telemetry CSV", TelemetryError)
    if not text.endswith("\n"):
        raise TelemetryError(f"{source}: truncated at line {text.count(chr(10)) + 1}: the file "
                             "ends in the middle of that line (coland ends every line with a "
                             "newline)")
    names = next(csv.reader([text[: text.index("\n")].rstrip("\r")]), [])
    _check_columns(names, source)
    floats = [c for c in names if c not in INT_COLUMNS and c not in STR_COLUMNS]
    try:
        df = pd.read_csv(
            io.StringIO(text),
            dtype={
                **{c: np.float64 for c in floats},
                **{c: str for c in (*INT_COLUMNS, *STR_COLUMNS)},
            },
            keep_default_na=False,
            na_values={c: _NA_TOKENS for c in floats},
            skip_blank_lines=False,  # a blank line is an error, and line numbers stay right
            **_READ_KWARGS,
        )
        return _coerce(df, source)
    except ValueError as exc:  # pandas' parser errors and TelemetryError
        where = _locate(text, names)
        if where is not None:
            raise TelemetryError(f"{source}: {where}") from None
        if isinstance(exc, TelemetryError):
            raise
        raise TelemetryError(f"{source}: cannot parse telemetry: {exc}") from None


def _locate(text: str, names: list[str]) -> str | None:
    """The first line of ``text`` (after the header ``names``) with the wrong number of values
    or a value its column's type refuses, described in words; None if there is none."""
    reader = csv.reader(io.StringIO(text, newline=""))
    next(reader)
    for row in reader:
        n = reader.line_num
        if len(row) != len(names):
            if not row:
                return f"line {n} is empty, expected {len(names)} values"
            return f"line {n} has {len(row)} values, the header has {len(names)}"
        for name, value in zip(names, row, strict=True):
            if name in STR_COLUMNS:
                if value == "":
                    return f"line {n}, column {name!r}: empty, expected a string"
            elif name in INT_COLUMNS:
                if not _integral(value):
                    return f"line {n}, column {name!r}: {value!r} is not an integer"
            elif value not in _NA_TOKENS and not _number(value):
                return f"line {n}, column {name!r}: {value!r} is not a number"
    return None


def _number(value: str) -> bool:
    try:
        float(value)
    except ValueError:
        return False
    return True


def _integral(value: str) -> bool:
    try:
        v = float(value)
    except ValueError:
        return False
    return math.isfinite(v) and v == round(v)


def _check_columns(names: list[str], source: str) -> None:
    """Raise TelemetryError naming ``source`` if core columns are missing or names repeat."""
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise TelemetryError(f"{source}: missing telemetry columns {missing}")
    dupes = sorted({c for c in names if names.count(c) > 1})
    if dupes:
        raise TelemetryError(f"{source}: repeated telemetry columns {dupes}")


def _coerce(df: pd.DataFrame, source: str) -> pd.DataFrame:
    """Return a copy of ``df`` with schema dtypes, raising TelemetryError naming ``source``."""
    out = {}
    for name in df.columns:
        col = df[name]
        if name in STR_COLUMNS:
            if col.isna().any():
                raise TelemetryError(f"{source}: column {name!r} has missing values")
            out[name] = col.astype(_STR_DTYPE)
        else:
            try:
                if name in INT_COLUMNS:
                    values = as_int64(pd.to_numeric(col).to_numpy(), name)
                else:
                    values = col.to_numpy(dtype=np.float64)
            except (ValueError, TypeError) as exc:
                raise TelemetryError(f"{source}: column {name!r}: {exc}") from exc
            out[name] = pd.Series(values, index=df.index)
    return pd.DataFrame(out, index=df.index, columns=df.columns)
