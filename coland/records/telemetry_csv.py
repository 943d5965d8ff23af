"""The telemetry CSV file format: written so that reading it back restores every float64 bit.

Files are plain CSV (header line, ``\\n`` line endings, UTF-8). Floats are written in their
shortest round-trip representation, so :func:`read_telemetry` restores every float64 bit for bit,
including ``NaN``, ``inf`` and ``-0.0``; the same frame always gives the same bytes. The columns
and their units are :mod:`coland.harness.telemetry`'s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from coland.harness.telemetry import COLUMNS, INT_COLUMNS, STR_COLUMNS, as_int64, canonical_columns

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
        TelemetryError: If the file is empty, the header lacks required columns or repeats a
            column, or a value cannot be parsed with its column's type.
    """
    source = str(path)
    try:
        header = pd.read_csv(path, header=None, nrows=1, dtype=str, keep_default_na=False)
    except pd.errors.EmptyDataError:
        raise TelemetryError(f"{source}: empty file, expected a header line") from None
    names = [str(c) for c in header.iloc[0].tolist()]
    _check_columns(names, source)
    floats = [c for c in names if c not in INT_COLUMNS and c not in STR_COLUMNS]
    try:
        df = pd.read_csv(
            path,
            dtype={
                **{c: np.float64 for c in floats},
                **{c: str for c in (*INT_COLUMNS, *STR_COLUMNS)},
            },
            keep_default_na=False,
            na_values={c: _NA_TOKENS for c in floats},
            encoding="utf-8",
            **_READ_KWARGS,
        )
    except ValueError as exc:
        raise TelemetryError(f"{source}: cannot parse telemetry: {exc}") from exc
    return _coerce(df, source)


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
